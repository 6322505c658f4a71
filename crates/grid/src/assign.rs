//! The object→grid rule: which grid an object's indirect light comes from.
//! The renderer and the accuracy instrument both follow it, so what is
//! measured is what is drawn.
//!
//! ```text
//! source(o) = Own(g)       the grid g whose layout names o
//!           | Borrowed(g)  else the 3D grid enclosing_grid picks for o's world bounds
//!           | None         else: no indirect light
//! ```
//!
//! [`enclosing_grid`] looks only at grids that some object of the list owns,
//! among the 3D grids whose box contains the centre of the object's bounds:
//! one that contains the whole object if any, the smallest by volume. A
//! prop standing in a statue's grid borrows that grid rather than go dark.

use glam::Vec3;
use ivg_scene::Object;

use crate::grid::{GridKind, GridLayout};

/// Where an object's indirect light comes from (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridSource {
    /// The grid (an index into the grids given) baked for this object.
    Own(usize),
    /// The enclosing 3D grid of another object, lent to this one.
    Borrowed(usize),
    /// No grid: the object gets no indirect light.
    None,
}

impl GridSource {
    /// The grid's index, own or borrowed.
    pub fn grid(self) -> Option<usize> {
        match self {
            GridSource::Own(i) | GridSource::Borrowed(i) => Some(i),
            GridSource::None => None,
        }
    }
}

/// An object's world-space bounds (its mesh's bounds moved by its f64
/// origin, made relative to the scene origin as the mesh is).
pub fn world_bounds(object: &Object) -> (Vec3, Vec3) {
    let (b, shift) = (object.mesh.bounds(), object.mesh.origin.as_vec3());
    (b.min + shift, b.max + shift)
}

/// The source of each object, given as `(name, world bounds)`, among
/// `grids` (module doc; baked grids or their layouts alone): grids are
/// matched to objects by name.
pub fn grid_sources<G: AsRef<GridLayout>>(
    objects: &[(&str, (Vec3, Vec3))],
    grids: &[G],
) -> Vec<GridSource> {
    fn name<G: AsRef<GridLayout>>(g: &G) -> &str {
        g.as_ref().object.as_str()
    }
    let owner = |g: &G| objects.iter().position(|(n, _)| *n == name(g));
    let owned: Vec<usize> = (0..grids.len())
        .filter(|&i| owner(&grids[i]).is_some())
        .collect();
    let candidates: Vec<&G> = owned.iter().map(|&i| &grids[i]).collect();
    objects
        .iter()
        .map(|(object, bounds)| {
            if let Some(i) = grids.iter().position(|g| name(g) == *object) {
                GridSource::Own(i)
            } else if let Some(c) = enclosing_grid(*bounds, &candidates) {
                GridSource::Borrowed(owned[c])
            } else {
                GridSource::None
            }
        })
        .collect()
}

/// The grid an object without a grid of its own reads: among the 3D grids
/// whose box contains the centre of the object's world `bounds`, one that
/// contains the whole object if any, the smallest by volume; `None` when
/// no 3D grid contains the centre (the object then gets no indirect light).
pub fn enclosing_grid<G: AsRef<GridLayout>>(bounds: (Vec3, Vec3), grids: &[G]) -> Option<usize> {
    let centre = (bounds.0 + bounds.1) * 0.5;
    let boxes = grids.iter().map(|g| {
        let l = g.as_ref();
        let (lo, hi) = (l.origin, l.origin + l.extent);
        let slack = Vec3::splat(1e-4) * (hi - lo).max_element();
        (l.kind, lo - slack, hi + slack)
    });
    boxes
        .enumerate()
        .filter(|(_, (kind, lo, hi))| {
            *kind == GridKind::Volume && centre.cmpge(*lo).all() && centre.cmple(*hi).all()
        })
        .map(|(i, (_, lo, hi))| {
            let whole = bounds.0.cmpge(lo).all() && bounds.1.cmple(hi).all();
            (i, !whole, (hi - lo).element_product())
        })
        .min_by(|a, b| {
            (a.1, a.2)
                .partial_cmp(&(b.1, b.2))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .map(|(i, _, _)| i)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::grid::BakedGrid;

    /// A grid of `object` over the box `[lo, lo + extent]`, values zero.
    fn grid(object: &str, kind: GridKind, lo: Vec3, extent: Vec3) -> BakedGrid {
        let layout = GridLayout {
            object: object.into(),
            kind,
            resolution: [2, 2, 2],
            origin: lo,
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent,
            offset: 0.0,
        };
        BakedGrid::from_values(layout, vec![[0.0; 54]; 8], Vec::new()).unwrap()
    }

    #[test]
    fn an_object_borrows_the_smallest_enclosing_volume_grid() {
        let room = grid(
            "room",
            GridKind::Volume,
            Vec3::ZERO,
            Vec3::new(2.0, 1.0, 1.0),
        );
        let small = grid("statue", GridKind::Volume, Vec3::ZERO, Vec3::ONE);
        let wall = grid(
            "wall",
            GridKind::Planar,
            Vec3::ZERO,
            Vec3::new(2.0, 1.0, 1.0),
        );
        let grids = [&wall, &room, &small];
        let prop = (Vec3::splat(0.4), Vec3::splat(0.6));
        assert_eq!(enclosing_grid(prop, &grids), Some(2));
        // Sticking out of the small grid: the room contains it whole.
        let long = (Vec3::new(0.4, 0.4, 0.4), Vec3::new(1.6, 0.6, 0.6));
        assert_eq!(enclosing_grid(long, &grids), Some(1));
        let outside = (Vec3::splat(5.0), Vec3::splat(6.0));
        assert_eq!(enclosing_grid(outside, &grids), None);
    }

    /// Own grids by name; a prop borrows among the grids the listed objects
    /// own, so a grid of an object not in the list is never lent.
    #[test]
    fn sources_are_own_then_borrowed_then_none() {
        let grids = [
            grid("statue", GridKind::Volume, Vec3::ZERO, Vec3::ONE),
            grid("elsewhere", GridKind::Volume, Vec3::splat(4.0), Vec3::ONE),
        ];
        let objects = [
            ("statue", (Vec3::splat(0.2), Vec3::splat(0.8))),
            ("vase", (Vec3::splat(0.4), Vec3::splat(0.6))),
            ("lamp", (Vec3::splat(4.4), Vec3::splat(4.6))),
        ];
        let sources = grid_sources(&objects, &grids);
        assert_eq!(
            sources,
            [
                GridSource::Own(0),
                GridSource::Borrowed(0),
                GridSource::None
            ]
        );
        let grids_read: Vec<Option<usize>> = sources.into_iter().map(GridSource::grid).collect();
        assert_eq!(grids_read, [Some(0), Some(0), None]);
    }
}
