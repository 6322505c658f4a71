//! Vertex relocation ("virtual offset"): a grid vertex inside an object, or
//! too close to a surface, is baked from a nearby free position so that it
//! carries the light of the side it serves.
//!
//! For a vertex at lattice position `p` in a grid whose smallest cell edge
//! is `cell`, with `R = search_radius · cell` and `c = clearance · cell`:
//!
//! ```text
//! rays    the 26 directions (dx, dy, dz) ∈ {−1, 0, 1}³ \ 0, normalised, from p
//! back    rays whose first hit is the unlit side of a single-sided surface
//! inside  back > backface_threshold · 26 (the bake's threshold for invalid vertices)
//! if inside and a back hit lies within R:   h = the nearest,   p' = h.point + N_h · c
//! else while the nearest hit h is nearer than c (at most 3 times: a corner has 3 surfaces):
//!     p' = p' + N_h · (c − (p' − h.point)·N_h)
//! else p' = p
//! ```
//!
//! `N_h` is the unit normal of `h`'s lit side (the side `p'` ends up on); a
//! hit is "within R" or "nearer than c" along its ray. A move is kept only
//! when `p'` has fewer back rays than `p` and is not inside (or, in the
//! too-close case, has no more back rays and no hit nearer than `c / 2`):
//! a vertex on a floor under a box must not move into the box. Otherwise the
//! vertex stays where it is (and the bake's back-face ratio may still tag it
//! invalid). The offset `p' − p` is stored per vertex
//! ([`ivg_grid::BakedGrid::relocation`], grid file channels `offset.*`) so the
//! geometry-aware lookup ([`ivg_grid::interpolation`]) tests the side of the
//! position the vertex was baked at.
//!
//! Deterministic (no random numbers): the same layout and geometry give the
//! same offsets, so shards and resumed bakes agree. Cost: at most 52 rays a
//! vertex against hundreds to thousands of bake paths.

use glam::Vec3;

use crate::path::PathTracer;

/// Where a grid vertex inside an object, or too close to a surface, is baked
/// from: a nearby free position, so that it carries the light of the side it
/// serves (the rule: `crates/bake/src/vertex/relocation.rs`). Distances are
/// in units of the grid's smallest cell edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relocation {
    /// Whether vertices move at all.
    pub enabled: bool,
    /// How far a vertex looks for the surface it is behind or close to (> 0).
    pub search_radius: f32,
    /// Distance a moved vertex keeps from the surface it moved past (> 0,
    /// below `search_radius`).
    pub clearance: f32,
}

impl Default for Relocation {
    fn default() -> Relocation {
        Relocation::DEFAULT
    }
}

impl Relocation {
    /// On, search radius 0.5 cell, clearance 0.1 cell. On against off is
    /// measured (crates/bake/examples/leaks.rs: the Cornell box with one 8³
    /// grid, plain trilinear, 32.5% [30.2, 34.6] → 24.0% [22.1, 25.8]
    /// relative RMS error; invalid vertices 204 → 12 of 512); the radius
    /// and clearance themselves were not swept.
    pub const DEFAULT: Relocation = Relocation {
        enabled: true,
        search_radius: 0.5,
        clearance: 0.1,
    };

    /// No relocation: every vertex is baked at its lattice position.
    pub const OFF: Relocation = Relocation {
        enabled: false,
        search_radius: 0.5,
        clearance: 0.1,
    };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |x: f32| x.is_finite() && x > 0.0;
        if !(ok(self.search_radius) && ok(self.clearance) && self.clearance < self.search_radius) {
            return Err(format!(
                "search_radius {} and clearance {} must be finite, > 0, clearance < search_radius",
                self.search_radius, self.clearance
            ));
        }
        Ok(())
    }

    /// One line for reports.
    pub fn describe(&self) -> String {
        if self.enabled {
            format!(
                "on (search radius {} cell, clearance {} cell)",
                self.search_radius, self.clearance
            )
        } else {
            "off".to_string()
        }
    }
}

/// What the 26 rays from a point found.
struct Probe {
    /// Rays whose first hit, at any distance, is an unlit side.
    back: u32,
    /// The nearest unlit hit within the radius: its point and lit-side normal.
    nearest_back: Option<(Vec3, Vec3)>,
    /// The nearest lit hit within the radius: distance, point, normal.
    nearest: Option<(f32, Vec3, Vec3)>,
}

fn directions() -> impl Iterator<Item = Vec3> {
    (0..27).filter(|&i| i != 13).map(|i| {
        Vec3::new(
            (i % 3) as f32 - 1.0,
            ((i / 3) % 3) as f32 - 1.0,
            (i / 9) as f32 - 1.0,
        )
        .normalize()
    })
}

fn probe(tracer: &PathTracer<'_>, p: Vec3, radius: f32) -> Probe {
    let mut out = Probe {
        back: 0,
        nearest_back: None,
        nearest: None,
    };
    let mut best_back = f32::INFINITY;
    for d in directions() {
        let Some(hit) = tracer.tracer().closest_hit(p, d, f32::INFINITY) else {
            continue;
        };
        let lit = tracer.lit_side(&hit);
        // The normal of the side the ray arrived on.
        let n = if hit.front { hit.normal } else { -hit.normal };
        if !lit {
            out.back += 1;
            if hit.t <= radius && hit.t < best_back {
                best_back = hit.t;
                out.nearest_back = Some((hit.point, -n));
            }
        } else if hit.t <= radius && out.nearest.is_none_or(|(t, _, _)| hit.t < t) {
            out.nearest = Some((hit.t, hit.point, n));
        }
    }
    out
}

/// Where the vertex at `p` of a grid with smallest cell edge `cell` is baked
/// (module doc): `p` itself when relocation is off or no move helps.
/// `backface_threshold` is the bake's ([`crate::BakeSettings`]): a vertex
/// counts as inside when more than that fraction of the 26 rays first hit an
/// unlit side.
pub(crate) fn relocate(
    tracer: &PathTracer<'_>,
    p: Vec3,
    cell: f32,
    settings: &Relocation,
    backface_threshold: f32,
) -> Vec3 {
    if !settings.enabled || cell.is_nan() || cell <= 0.0 {
        return p;
    }
    let radius = settings.search_radius * cell;
    let clearance = settings.clearance * cell;
    let inside = |back: u32| back as f32 > backface_threshold * 26.0;
    let here = probe(tracer, p, radius);
    let here_back = here.back;
    if let (true, Some((point, n))) = (inside(here.back), here.nearest_back) {
        let moved = point + n * clearance;
        let there = probe(tracer, moved, radius);
        return if there.back < here.back && !inside(there.back) {
            moved
        } else {
            p
        };
    }
    // Too close: push away from the nearest surface, then from the next
    // (a vertex in a corner touches up to three), then check the result.
    let mut moved = p;
    let mut probed = here;
    for _ in 0..PUSHES {
        let Some((_, point, n)) = probed.nearest else {
            break;
        };
        let distance = (moved - point).dot(n);
        if distance >= clearance * 0.999 {
            break;
        }
        moved += n * (clearance - distance);
        probed = probe(tracer, moved, radius);
    }
    let near = probed.nearest.is_some_and(|(t, _, _)| t < clearance * 0.5);
    if moved != p && probed.back <= here_back && !inside(probed.back) && !near {
        return moved;
    }
    p
}

/// Pushes away from surfaces a too-close vertex may make (module doc).
const PUSHES: usize = 3;

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn twenty_six_unit_directions() {
        let d: Vec<Vec3> = directions().collect();
        assert_eq!(d.len(), 26);
        assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-6));
        assert!(Relocation::DEFAULT.validate().is_ok());
        let bad = Relocation {
            clearance: 1.0,
            ..Relocation::DEFAULT
        };
        assert!(bad.validate().is_err());
    }
}
