//! The node hierarchy: the default scene walked iteratively (a deep or
//! cyclic hierarchy can neither overflow the stack nor loop), each node's
//! world matrix composed in f64 and handed to what it places (meshes, lights,
//! cameras).

use glam::{DMat4, DQuat, DVec3};

use crate::error::{Result, SceneError};

use super::Loader;

impl Loader<'_> {
    /// How many times the walk will place each mesh (by mesh index): the
    /// nodes reachable from the roots, each once, as [`Loader::walk`] visits
    /// them. Lets the budget see every instanced copy before the first is
    /// made.
    pub(super) fn mesh_placements(&self) -> Vec<u64> {
        let nodes: Vec<::gltf::Node<'_>> = self.doc.nodes().collect();
        let mut uses = vec![0u64; self.doc.meshes().len()];
        let mut visited = vec![false; nodes.len()];
        let mut stack = self.roots(&nodes);
        while let Some(i) = stack.pop() {
            let Some(node) = nodes.get(i) else {
                continue;
            };
            if std::mem::replace(&mut visited[i], true) {
                continue;
            }
            if let Some(u) = node.mesh().and_then(|m| uses.get_mut(m.index())) {
                *u += 1;
            }
            stack.extend(node.children().map(|c| c.index()));
        }
        uses
    }

    /// The root nodes: the default scene's (or the first scene's), else
    /// every node that is nobody's child.
    fn roots(&self, nodes: &[::gltf::Node<'_>]) -> Vec<usize> {
        let doc = self.doc;
        match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => {
                let mut is_child = vec![false; nodes.len()];
                for n in nodes {
                    for c in n.children() {
                        if let Some(f) = is_child.get_mut(c.index()) {
                            *f = true;
                        }
                    }
                }
                (0..nodes.len()).filter(|&i| !is_child[i]).collect()
            }
        }
    }

    pub(super) fn walk(&mut self) -> Result<()> {
        let nodes: Vec<::gltf::Node<'_>> = self.doc.nodes().collect();
        let roots = self.roots(&nodes);
        let mut visited = vec![false; nodes.len()];
        // Iterative, so a deep hierarchy cannot overflow the call stack.
        let mut stack: Vec<(usize, DMat4)> = roots
            .into_iter()
            .rev()
            .map(|i| (i, DMat4::IDENTITY))
            .collect();
        while let Some((i, parent)) = stack.pop() {
            let Some(node) = nodes.get(i) else {
                continue;
            };
            if std::mem::replace(&mut visited[i], true) {
                // glTF requires disjoint trees; a second parent or a cycle
                // would instance (or loop) without bound.
                self.warn(format!(
                    "node {i} is reached more than once (it has several parents or is its own ancestor); used once"
                ));
                continue;
            }
            let label = node
                .name()
                .map_or_else(|| format!("node {i}"), |n| format!("node `{n}`"));
            let world = parent * self.local_transform(node, &label)?;
            if !world.is_finite() {
                return Err(SceneError::parse(
                    self.path,
                    label,
                    "world transform is not finite",
                ));
            }
            if let Some(mesh) = node.mesh() {
                if node.skin().is_some() {
                    self.warn(format!(
                        "{label}: skinning is ignored; the mesh is placed by the node transform"
                    ));
                }
                self.mesh(&mesh, world)?;
            }
            if let Some(light) = node.light() {
                self.light(&light, node, world, &label);
            }
            if let Some(camera) = node.camera() {
                self.camera(camera.index(), node, world, &label)?;
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child.index(), world));
            }
        }
        Ok(())
    }

    fn local_transform(&mut self, node: &::gltf::Node<'_>, label: &str) -> Result<DMat4> {
        let m = match node.transform() {
            ::gltf::scene::Transform::Matrix { matrix } => {
                DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
            }
            ::gltf::scene::Transform::Decomposed {
                translation,
                rotation,
                scale,
            } => {
                let q = DQuat::from_array(rotation.map(f64::from));
                let q = if q.length_squared() > 1e-12 && q.is_finite() {
                    q.normalize()
                } else {
                    self.warn(format!(
                        "{label}: rotation {rotation:?} is not a quaternion; identity used"
                    ));
                    DQuat::IDENTITY
                };
                DMat4::from_scale_rotation_translation(
                    DVec3::from(scale.map(f64::from)),
                    q,
                    DVec3::from(translation.map(f64::from)),
                )
            }
        };
        if !m.is_finite() {
            return Err(SceneError::parse(
                self.path,
                label,
                "transform is not finite",
            ));
        }
        Ok(m)
    }
}
