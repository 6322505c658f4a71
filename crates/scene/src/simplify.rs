//! Mesh simplification with meshoptimizer's quadric-error simplifier.
//!
//! The bake and the renderer work on a simplified copy of each big scan
//! (the paper: 80K–150K triangles for scans of millions). Materials are kept
//! exactly: the mesh is cut into segments (the triangles of one group with
//! one material), each segment is simplified on its own, and the
//! vertices shared by two segments are locked so no crack opens between them.
//! A single-material scan is one segment with nothing locked, so the holes of
//! a scan may still close and its borders still move.
//!
//! The reported error is meshoptimizer's quadric error converted to scene
//! units: an estimate of the largest distance between the simplified surface
//! and the original one. Output vertices keep their original attributes
//! (position, normal, UV, tangent, colour); unused vertices are dropped.
//! The result is deterministic for a given input.

use meshopt::{SimplifyOptions, VertexDataAdapter};

use crate::mesh::{Mesh, MeshGroup};
use crate::scene::{Scene, SimplifyTarget};

/// A simplified mesh and what simplification cost.
#[derive(Clone, Debug)]
pub struct Simplified {
    /// The simplified mesh (same name, origin, materials and groups).
    pub mesh: Mesh,
    /// Triangles before.
    pub source_triangles: usize,
    /// Triangles asked for.
    pub target_triangles: usize,
    /// Estimated geometric deviation from the original, in scene units.
    pub error: f32,
}

/// Simplifies `mesh` towards `target`. A target at or above the current count
/// returns the mesh unchanged with zero error. The achieved count may stay
/// above the target where locked segment borders or tiny segments cannot be
/// reduced further.
pub fn simplify(mesh: &Mesh, target: SimplifyTarget) -> Simplified {
    let source_triangles = mesh.triangle_count();
    let target_triangles = target.target_count(source_triangles);
    if target_triangles >= source_triangles || source_triangles == 0 {
        return Simplified {
            mesh: mesh.clone(),
            source_triangles,
            target_triangles,
            error: 0.0,
        };
    }
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let bytes = meshopt::utilities::typed_to_bytes(&positions);
    let Ok(vertices) = VertexDataAdapter::new(bytes, std::mem::size_of::<[f32; 3]>(), 0) else {
        debug_assert!(false, "a [f32; 3] array is always a valid vertex stream");
        return Simplified {
            mesh: mesh.clone(),
            source_triangles,
            target_triangles,
            error: 0.0,
        };
    };
    let scale = meshopt::simplify_scale(&vertices);
    let segments = segments(mesh);
    let locks = segment_border_vertices(mesh, &segments);
    let ratio = target_triangles as f64 / source_triangles as f64;

    let mut triangles = Vec::with_capacity(target_triangles + segments.len());
    let mut material_ids = Vec::with_capacity(triangles.capacity());
    let mut groups: Vec<MeshGroup> = Vec::with_capacity(mesh.groups.len());
    let mut max_error = 0.0f32;
    for seg in &segments {
        let indices: Vec<u32> = seg
            .triangles
            .iter()
            .flat_map(|&t| mesh.triangles[t])
            .collect();
        let seg_target = ((seg.triangles.len() as f64 * ratio).round() as usize).max(1) * 3;
        let mut error = 0.0f32;
        let out = meshopt::simplify_with_locks(
            &indices,
            &vertices,
            &locks,
            seg_target,
            1.0,
            SimplifyOptions::None,
            Some(&mut error),
        );
        max_error = max_error.max(error);
        let start = triangles.len() as u32;
        triangles.extend(out.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
        material_ids.resize(triangles.len(), seg.material);
        let end = triangles.len() as u32;
        let group_name = &mesh.groups[seg.group].name;
        match groups.last_mut() {
            Some(g) if g.name == *group_name && g.triangles.end == start => g.triangles.end = end,
            _ => groups.push(MeshGroup {
                name: group_name.clone(),
                triangles: start..end,
            }),
        }
    }
    Simplified {
        mesh: compact(mesh, triangles, material_ids, groups),
        source_triangles,
        target_triangles,
        error: max_error * scale,
    }
}

/// What simplifying one object of a scene did.
#[derive(Clone, Debug)]
pub struct ObjectSimplification {
    /// The object's name.
    pub object: String,
    /// Triangles before.
    pub source_triangles: usize,
    /// Triangles after.
    pub triangles: usize,
    /// Estimated deviation in scene units.
    pub error: f32,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// The scene as the bake and the renderer use it: every object that asks for
/// simplification replaced by its simplified mesh (in parallel), the others
/// unchanged; an object with a surface bake keeps its full mesh as
/// [`crate::Object::scan`]. Returns the new scene and one entry per
/// simplified object.
pub fn simplify_scene(scene: &Scene) -> (Scene, Vec<ObjectSimplification>) {
    use rayon::prelude::*;
    let results: Vec<Option<(Mesh, ObjectSimplification)>> = scene
        .objects
        .par_iter()
        .map(|o| {
            let target = o.simplify?;
            let start = std::time::Instant::now();
            let s = simplify(&o.mesh, target);
            let info = ObjectSimplification {
                object: o.name.clone(),
                source_triangles: s.source_triangles,
                triangles: s.mesh.triangle_count(),
                error: s.error,
                seconds: start.elapsed().as_secs_f64(),
            };
            Some((s.mesh, info))
        })
        .collect();
    let mut out = scene.clone();
    let mut infos = Vec::new();
    for (object, result) in out.objects.iter_mut().zip(results) {
        if let Some((mesh, info)) = result {
            if object.surface.is_some() {
                object.scan = Some(std::sync::Arc::new(std::mem::take(&mut object.mesh)));
            }
            object.mesh = mesh;
            infos.push(info);
        }
    }
    (out, infos)
}

/// The triangles of one group that share one material.
struct Segment {
    group: usize,
    material: u32,
    triangles: Vec<usize>,
}

/// Segments in group order, materials in order of first use within a group.
fn segments(mesh: &Mesh) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for (g, group) in mesh.groups.iter().enumerate() {
        let first = out.len();
        for t in group.triangles.start as usize..group.triangles.end as usize {
            let material = mesh.material_ids[t];
            match out[first..].iter_mut().find(|s| s.material == material) {
                Some(s) => s.triangles.push(t),
                None => out.push(Segment {
                    group: g,
                    material,
                    triangles: vec![t],
                }),
            }
        }
    }
    out
}

/// Vertices used by more than one segment, locked so segments stay stitched.
fn segment_border_vertices(mesh: &Mesh, segments: &[Segment]) -> Vec<bool> {
    const UNSEEN: u32 = u32::MAX;
    let mut owner = vec![UNSEEN; mesh.positions.len()];
    let mut locked = vec![false; mesh.positions.len()];
    for (s, seg) in segments.iter().enumerate() {
        for tri in seg.triangles.iter().map(|&t| &mesh.triangles[t]) {
            for &v in tri {
                let o = &mut owner[v as usize];
                if *o == UNSEEN {
                    *o = s as u32;
                } else if *o != s as u32 {
                    locked[v as usize] = true;
                }
            }
        }
    }
    locked
}

/// The mesh restricted to the vertices `triangles` use, renumbered in order of first use.
fn compact(
    mesh: &Mesh,
    triangles: Vec<[u32; 3]>,
    material_ids: Vec<u32>,
    groups: Vec<MeshGroup>,
) -> Mesh {
    const UNUSED: u32 = u32::MAX;
    let mut remap = vec![UNUSED; mesh.positions.len()];
    let mut order = Vec::new();
    let triangles: Vec<[u32; 3]> = triangles
        .into_iter()
        .map(|t| {
            t.map(|v| {
                let r = &mut remap[v as usize];
                if *r == UNUSED {
                    *r = order.len() as u32;
                    order.push(v as usize);
                }
                *r
            })
        })
        .collect();
    let pick = |src: &[_]| order.iter().map(|&i| src[i]).collect::<Vec<_>>();
    Mesh {
        name: mesh.name.clone(),
        origin: mesh.origin,
        positions: pick(&mesh.positions),
        normals: pick(&mesh.normals),
        uvs: mesh
            .uvs
            .as_deref()
            .map(|v| order.iter().map(|&i| v[i]).collect()),
        tangents: mesh
            .tangents
            .as_deref()
            .map(|v| order.iter().map(|&i| v[i]).collect()),
        colors: mesh
            .colors
            .as_deref()
            .map(|v| order.iter().map(|&i| v[i]).collect()),
        triangles,
        material_ids,
        groups,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use std::path::Path;

    /// A bumpy height-field grid of n×n quads, material by half.
    fn grid(n: u32) -> Mesh {
        let mut m = Mesh {
            name: "grid".into(),
            ..Mesh::default()
        };
        for j in 0..=n {
            for i in 0..=n {
                let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
                m.positions
                    .push(Vec3::new(x, 0.05 * (6.0 * x).sin() * (5.0 * z).cos(), z));
            }
        }
        for j in 0..n {
            for i in 0..n {
                let v = j * (n + 1) + i;
                m.triangles.push([v, v + n + 1, v + 1]);
                m.triangles.push([v + 1, v + n + 1, v + n + 2]);
                let mat = u32::from(i >= n / 2);
                m.material_ids.extend([mat, mat]);
            }
        }
        m.finish(Path::new("grid")).unwrap().0
    }

    #[test]
    fn reaches_target_keeps_materials_and_is_deterministic() {
        let m = grid(64);
        let s = simplify(&m, SimplifyTarget::Ratio(0.1));
        let n = s.mesh.triangle_count();
        assert!(n as f64 <= 0.2 * m.triangle_count() as f64, "{n}");
        assert!(s.error > 0.0 && s.error < 0.05, "error {}", s.error);
        assert_eq!(s.mesh.material_ids.len(), n);
        // Every simplified triangle keeps the material of its side of the split.
        for (t, &mat) in s.mesh.material_ids.iter().enumerate() {
            let [a, b, c] = s.mesh.triangle_positions(t);
            let cx = (a.x + b.x + c.x) / 3.0;
            assert_eq!(mat, u32::from(cx >= 0.5), "triangle {t} at x={cx}");
        }
        assert!(
            s.mesh
                .triangles
                .iter()
                .flatten()
                .all(|&v| (v as usize) < s.mesh.positions.len())
        );
        let again = simplify(&m, SimplifyTarget::Ratio(0.1));
        assert_eq!(again.mesh, s.mesh);
    }

    #[test]
    fn scene_objects_that_ask_are_simplified() {
        let scene = crate::default_scene::build(crate::default_scene::DefaultSceneOptions {
            statue_triangles: 20_000,
            simplified_triangles: 2_000,
        });
        let (simple, infos) = simplify_scene(&scene);
        assert_eq!(infos.len(), 1);
        assert_eq!(infos[0].object, "statue");
        let statue = simple.objects.iter().find(|o| o.name == "statue").unwrap();
        assert_eq!(statue.mesh.triangle_count(), infos[0].triangles);
        assert!(
            infos[0].triangles <= 2_200 && infos[0].source_triangles > 19_000,
            "{:?}",
            infos[0]
        );
        // Walls asked for nothing and are untouched.
        assert_eq!(simple.objects[0].mesh, scene.objects[0].mesh);
    }

    #[test]
    fn target_above_count_is_identity() {
        let m = grid(4);
        let s = simplify(&m, SimplifyTarget::Triangles(1_000));
        assert_eq!(s.mesh, m);
        assert_eq!(s.error, 0.0);
    }
}
