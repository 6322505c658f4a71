//! tobj's models merged into one vertex and triangle list with its groups,
//! before recentring: attributes one model has and another lacks are filled
//! so that every vertex has the same attributes.

use std::path::Path;

use glam::{DVec3, Vec2, Vec3};

use crate::error::{Result, SceneError};
use crate::material::srgb_to_linear;
use crate::mesh::MeshGroup;

/// The merged geometry of all tobj models, before recentring.
#[derive(Default)]
pub(super) struct Geometry {
    pub(super) positions: Vec<DVec3>,
    pub(super) normals: Vec<Vec3>,
    pub(super) uvs: Vec<Vec2>,
    pub(super) colors: Vec<Vec3>,
    pub(super) any_normals: bool,
    pub(super) any_uvs: bool,
    pub(super) any_colors: bool,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) material_ids: Vec<Option<usize>>,
    pub(super) groups: Vec<MeshGroup>,
}

impl Geometry {
    /// Appends one tobj model (one group, or the part of a group between
    /// two `usemtl`), filling attributes other models have and it lacks:
    /// zero normals (which [`Mesh::finish`](crate::Mesh::finish) replaces by
    /// face normals), zero texture coordinates, white.
    pub(super) fn add(
        &mut self,
        path: &Path,
        model: &tobj::Model,
        warnings: &mut Vec<String>,
    ) -> Result<()> {
        let m = &model.mesh;
        if m.indices.is_empty() {
            return Ok(());
        }
        let n = m.positions.len() / 3;
        if !m.indices.len().is_multiple_of(3) || !m.face_arities.is_empty() {
            return Err(SceneError::invalid(
                path,
                format!("group `{}`: the faces did not triangulate", model.name),
            ));
        }
        let base = self.positions.len();
        let too_many = || SceneError::invalid(path, "more than 2³² vertices or triangles");
        let base32 = u32::try_from(base).map_err(|_| too_many())?;
        u32::try_from(base + n).map_err(|_| too_many())?;
        self.add_vertices(path, model, warnings);
        self.add_triangles(path, model, base32)
    }

    /// Appends the model's vertices (module doc of [`Geometry::add`]: the
    /// attributes it lacks are filled).
    fn add_vertices(&mut self, path: &Path, model: &tobj::Model, warnings: &mut Vec<String>) {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let base = self.positions.len();
        // Vertices read so far lack the attribute this model is the first to have.
        if !m.normals.is_empty() && !self.any_normals {
            self.any_normals = true;
            self.normals = vec![Vec3::ZERO; base];
        }
        if !m.texcoords.is_empty() && !self.any_uvs {
            self.any_uvs = true;
            self.uvs = vec![Vec2::ZERO; base];
        }
        if !m.vertex_color.is_empty() && !self.any_colors {
            self.any_colors = true;
            self.colors = vec![Vec3::ONE; base];
        }

        self.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| DVec3::new(p[0], p[1], p[2])),
        );
        if self.any_normals {
            if m.normals.len() == 3 * n {
                self.normals.extend(
                    m.normals
                        .chunks_exact(3)
                        .map(|v| DVec3::new(v[0], v[1], v[2]).as_vec3()),
                );
            } else {
                if !m.normals.is_empty() {
                    warnings.push(format!(
                        "{}: group `{}`: some faces have normals (`v//vn`) and some not; its normals are computed",
                        path.display(),
                        model.name
                    ));
                }
                self.normals.extend(std::iter::repeat_n(Vec3::ZERO, n));
            }
        }
        if self.any_uvs {
            if m.texcoords.len() == 2 * n {
                self.uvs.extend(
                    m.texcoords
                        .chunks_exact(2)
                        .map(|t| Vec2::new(t[0] as f32, (1.0 - t[1]) as f32)),
                );
            } else {
                if !m.texcoords.is_empty() {
                    warnings.push(format!(
                        "{}: group `{}`: some faces have texture coordinates (`v/vt`) and some not; they are dropped (set to 0)",
                        path.display(),
                        model.name
                    ));
                }
                self.uvs.extend(std::iter::repeat_n(Vec2::ZERO, n));
            }
        }
        if self.any_colors {
            if m.vertex_color.len() == 3 * n {
                self.colors.extend(m.vertex_color.chunks_exact(3).map(|c| {
                    let c = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)
                        .clamp(Vec3::ZERO, Vec3::ONE);
                    Vec3::from_array(c.to_array().map(srgb_to_linear))
                }));
            } else {
                self.colors.extend(std::iter::repeat_n(Vec3::ONE, n));
            }
        }
    }

    /// Appends the model's triangles (its vertices start at `base32`), their
    /// materials and its group.
    fn add_triangles(&mut self, path: &Path, model: &tobj::Model, base32: u32) -> Result<()> {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let too_many = || SceneError::invalid(path, "more than 2³² vertices or triangles");
        let first = self.triangles.len();
        for t in m.indices.chunks_exact(3) {
            let tri = [t[0], t[1], t[2]];
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(SceneError::invalid(
                    path,
                    format!("group `{}`: vertex index {bad} out of range", model.name),
                ));
            }
            self.triangles.push(tri.map(|i| i + base32));
        }
        let last = self.triangles.len();
        let (first32, last32) = (
            u32::try_from(first).map_err(|_| too_many())?,
            u32::try_from(last).map_err(|_| too_many())?,
        );
        self.material_ids
            .extend(std::iter::repeat_n(m.material_id, last - first));
        match self.groups.last_mut() {
            Some(g) if g.name == model.name && g.triangles.end == first32 => {
                g.triangles.end = last32;
            }
            _ => self.groups.push(MeshGroup {
                name: model.name.clone(),
                triangles: first32..last32,
            }),
        }
        Ok(())
    }
}
