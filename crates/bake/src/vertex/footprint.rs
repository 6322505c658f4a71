//! 2D grid vertices with none of their object under them.
//!
//! A 2D grid spans its object's bounding rectangle, and the object need not
//! fill it: an L-shaped floor, a wall with a window, a floor that runs on
//! through a doorway under the wall (Sponza's: its grid's last rows stand
//! behind the long walls, in a slot open to the sky, and read 0.76 where
//! the gallery floor before them gets 0.003). Such a vertex lights no point
//! of its object near it, yet the floor in front of the wall interpolates
//! it across the wall. It is *uncovered* when no triangle of its object
//! comes within half a cell of it in the plane, and baked as an invalid
//! vertex, so that the fill ([`super::fill`]) gives it its covered
//! neighbours' average.
//!
//! Data: a triangle covers the vertices whose half-cell squares meet its
//! bounding rectangle in vertex units (conservative: a slanted sliver covers
//! its rectangle); the rectangles are summed in a 2D difference array, so
//! the mask costs one pass over the triangles and one over the vertices.
//! 3D grids are read by other objects' surfaces too and keep every vertex.

use glam::Vec3;
use ivg_grid::{GridKind, GridLayout};
use ivg_scene::Scene;

/// Per vertex of `layout` (index order), whether it is uncovered (module
/// doc); empty for a 3D grid or an object the scene does not have.
pub(crate) fn uncovered(scene: &Scene, layout: &GridLayout) -> Vec<bool> {
    if layout.kind != GridKind::Planar {
        return Vec::new();
    }
    let Some(object) = scene.objects.iter().find(|o| o.name == layout.object) else {
        return Vec::new();
    };
    let [nu, nv, _] = layout.resolution.map(|r| r as usize);
    if nu < 2 || nv < 2 {
        return Vec::new();
    }
    let step = |a: usize, n: usize| layout.extent[a] / (n - 1) as f32;
    let (du, dv) = (step(0, nu), step(1, nv));
    if !(du > 0.0 && dv > 0.0) {
        return Vec::new();
    }
    let shift = object.mesh.origin.as_vec3();
    let to_grid = |p: Vec3| {
        let d = p + shift - layout.origin;
        (d.dot(layout.basis[0]) / du, d.dot(layout.basis[1]) / dv)
    };
    // Difference array of (nu + 1) × (nv + 1) counts.
    let mut diff = vec![0i32; (nu + 1) * (nv + 1)];
    let span = |lo: f32, hi: f32, n: usize| {
        let first = (lo - 0.5).ceil().max(0.0);
        let last = (hi + 0.5).floor().min((n - 1) as f32);
        (first <= last).then_some((first as usize, last as usize))
    };
    for t in 0..object.mesh.triangle_count() {
        let corners = object.mesh.triangle_positions(t).map(to_grid);
        let (smin, smax) = min_max(corners.map(|c| c.0));
        let (tmin, tmax) = min_max(corners.map(|c| c.1));
        let (Some((i0, i1)), Some((j0, j1))) = (span(smin, smax, nu), span(tmin, tmax, nv)) else {
            continue;
        };
        let at = |i: usize, j: usize| j * (nu + 1) + i;
        diff[at(i0, j0)] += 1;
        diff[at(i1 + 1, j0)] -= 1;
        diff[at(i0, j1 + 1)] -= 1;
        diff[at(i1 + 1, j1 + 1)] += 1;
    }
    let mut out = vec![false; nu * nv];
    let mut row = vec![0i32; nu + 1];
    for j in 0..nv {
        let mut running = 0i32;
        for i in 0..nu {
            row[i] += diff[j * (nu + 1) + i];
            running += row[i];
            out[j * nu + i] = running <= 0;
        }
    }
    out
}

fn min_max(v: [f32; 3]) -> (f32, f32) {
    let lo = v.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ivg_scene::{GridSize, GridSpec, Mesh, Object, PlaneFacing, shapes};

    /// An L-shaped floor: a 4 × 4 m square with its (+x, +z) quarter cut.
    fn l_floor() -> Scene {
        let quarter = |x: f32, z: f32| {
            let mut q = shapes::quad("q", 2.0, 2.0);
            q.transform(glam::Mat4::from_translation(Vec3::new(x, 0.0, z)));
            q
        };
        let mesh = Mesh::merge(
            "floor",
            vec![quarter(-1.0, -1.0), quarter(1.0, -1.0), quarter(-1.0, 1.0)],
        );
        let mut object = Object::new(mesh);
        object.grid = Some(GridSpec::Planar {
            resolution: GridSize::Cell(0.5),
            facing: PlaneFacing::Auto,
            offset: None,
        });
        let mut scene = Scene::default();
        scene.objects.push(object);
        scene
    }

    #[test]
    fn the_missing_quarter_of_an_l_shaped_floor_is_uncovered() {
        let scene = l_floor();
        let settings = crate::BakeSettings::from_config(&scene.bake);
        let layout = &crate::grid_layouts(&scene, &settings).unwrap()[0];
        let mask = uncovered(&scene, layout);
        assert_eq!(mask.len(), layout.vertex_count());
        let [nu, nv, _] = layout.resolution.map(|r| r as usize);
        // Vertices more than half a cell inside the missing quarter.
        let mut missing = 0;
        for j in 0..nv {
            for i in 0..nu {
                let p = layout.position(i as u32, j as u32, 0);
                let inside = p.x > 0.3 && p.z > 0.3;
                assert_eq!(mask[j * nu + i], inside, "vertex ({i}, {j}) at {p}");
                missing += usize::from(inside);
            }
        }
        assert_eq!(missing, 16, "a 4 × 4 block of the 9 × 9 vertices");
    }
}
