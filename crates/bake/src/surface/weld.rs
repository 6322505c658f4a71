//! Which vertices of a surface bake's mesh share one fitted value.
//!
//! Model files split a vertex wherever its texture coordinates or normals
//! change (Sponza's OBJ has 57K vertices for 60K triangles), so each
//! triangle of such a mesh is an island: the least-squares fit could not
//! pool samples across the seam, every vertex would be fitted from its own
//! few triangles (more noise), and neighbours would disagree along the
//! seam. Vertices at the same position whose normals agree to
//! [`SAME_NORMAL`] are one unknown of the fit; vertices split at a crease
//! (normals further apart) stay apart, because the hemisphere each
//! estimates differs.
//!
//! Layout: `class[v]` is the unknown of vertex `v`, classes numbered in the
//! order of their first vertex (deterministic).

use std::collections::HashMap;

use glam::Vec3;

/// Cosine above which two normals at one position are the same normal
/// (about 8°).
pub const SAME_NORMAL: f32 = 0.99;

/// The vertices' classes and how many there are (module doc).
pub fn weld(positions: &[Vec3], normals: &[Vec3]) -> (Vec<u32>, usize) {
    let mut at: HashMap<[u32; 3], Vec<u32>> = HashMap::new();
    let mut class = Vec::with_capacity(positions.len());
    let mut count = 0u32;
    for (v, p) in positions.iter().enumerate() {
        let key = p.to_array().map(|x| (x + 0.0).to_bits());
        let there = at.entry(key).or_default();
        let n = normals[v];
        let same = there
            .iter()
            .find(|&&first| normals[first as usize].dot(n) >= SAME_NORMAL);
        match same {
            Some(&first) => class.push(class[first as usize]),
            None => {
                there.push(v as u32);
                class.push(count);
                count += 1;
            }
        }
    }
    (class, count as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seam_is_welded_and_a_crease_is_not() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::ZERO, Vec3::ZERO, Vec3::X];
        let n = [Vec3::Y, Vec3::Y, Vec3::Y, Vec3::Z, Vec3::Y];
        let (class, count) = weld(&p, &n);
        assert_eq!(class, [0, 1, 0, 2, 1]);
        assert_eq!(count, 3);
    }

    /// A square split along its diagonal with the diagonal's vertices
    /// doubled (a texture seam): samples on one triangle reach the other's
    /// vertices through the welded pair, as on an unsplit square.
    #[test]
    fn samples_reach_across_a_welded_seam() {
        use crate::surface::fit::{TriangleSums, fit};
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::ZERO,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
        ];
        let triangles = [[0u32, 1, 2], [3, 4, 5]];
        let (class, count) = weld(&p, &[Vec3::Z; 6]);
        assert_eq!(count, 4);
        let welded: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| t.map(|v| class[v as usize]))
            .collect();
        let mut sums = vec![TriangleSums::new(1), TriangleSums::new(1)];
        for b in [[0.6, 0.2, 0.2], [0.2, 0.6, 0.2], [0.2, 0.2, 0.6]] {
            sums[0].add(b, &[3.0]);
        }
        let f = fit(count, &welded, &sums, 1, 0.01).per_vertex(&class, 1);
        assert_eq!(f.values[0], f.values[3]);
        assert_eq!(f.values[2], f.values[4]);
        // Vertex 5 has no samples of its own but neighbours that do.
        assert!((f.values[5] - 3.0).abs() < 1e-3, "{:?}", f.values);
        assert!(f.sampled[3] && !f.sampled[5]);
    }

    #[test]
    fn minus_zero_is_zero() {
        let p = [Vec3::new(0.0, 1.0, 0.0), Vec3::new(-0.0, 1.0, 0.0)];
        let (class, count) = weld(&p, &[Vec3::Y; 2]);
        assert_eq!((class, count), (vec![0, 0], 1));
    }
}
