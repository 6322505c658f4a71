//! Geometry-aware grid interpolation: which of a shading point's surrounding
//! grid vertices may light it, and with what weight.
//!
//! Plain trilinear interpolation (bilinear on a 2D grid) mixes every vertex
//! of the cell around a point, including vertices on the far side of a thin
//! wall and vertices inside objects (invalid, filled from neighbours): light
//! leaks through walls, box faces darken. [`GridFilter::GeometryAware`] weights
//! each of the 8 (3D) or 4 (2D) cell corners `c` of a shading point `p` with
//! unit normal `n` by
//!
//! ```text
//! p'    = p + h·n                                  lookup point (normal offset h)
//! t     = clamp(vertex coordinates of p')          as for plain trilinear
//! w_c   = Π_a (f_a or 1 − f_a)                     trilinear weight at t
//! x_c   = lattice position of c + virtual offset   (where c was baked, crate::relocation)
//! side  = clamp(((x_c − p)·n) / ε + 1, 0, 1)       1 in front of p's tangent plane, 0 beyond −ε
//! valid = 1 for VertexState::Valid, else 0
//! a_c   = w_c · valid · side,   weights a_c / Σ a_c
//! ```
//!
//! with `h = normal_offset · cell` and `ε = side_tolerance · cell`, `cell`
//! the grid's smallest cell edge. Fallback when `Σ a_c ≤ 10⁻⁴` (every corner
//! rejected): drop the side test (`a_c = w_c · valid`); if no corner is valid
//! either, plain trilinear `w_c` over the stored (filled or zero) values, so
//! a point never reads less than the old lookup gave it. The ramp (rather
//! than a hard `> −ε` test) keeps the lighting continuous where a vertex
//! crosses a curved surface's tangent plane.
//!
//! [`GridFilter::Trilinear`] is the paper's plain lookup, kept for comparison and
//! for reproducing the paper's tables.
//!
//! The same weights are computed by the renderer (`shaders/grid.wgsl`,
//! `grid_weigh`, from the f16 meta slab of the grid texture) and by
//! [`crate::BakedGrid::irradiance_at`] here (from the f32 data): change both
//! or neither.
//!
//! Why these weights: they need no extra bake data beyond the validity and
//! virtual offset already stored (Unity's adaptive probe volumes weight by
//! validity and a similar normal test; DDGI's Chebyshev visibility needs
//! per-vertex depth moments, which the measurements have not asked for).

use glam::Vec3;
pub use ivg_scene::{GridFilter, UnknownGridFilter};

/// How a grid is interpolated at render time (written in the grid file's
/// header by the bake that made it; see the module doc for the formulas).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interpolation {
    /// Plain or geometry-aware.
    pub filter: GridFilter,
    /// Normal offset `h` of the lookup point, in units of the grid's
    /// smallest cell edge (≥ 0).
    pub normal_offset: f32,
    /// Width `ε` of the side ramp, in units of the smallest cell edge (> 0).
    pub side_tolerance: f32,
}

impl Default for Interpolation {
    /// The measured default ([`Interpolation::DEFAULT`]).
    fn default() -> Interpolation {
        Interpolation::DEFAULT
    }
}

impl Interpolation {
    /// Geometry-aware, `h` = 0, `ε` = 0.25 cell: the best of a sweep of
    /// `h` ∈ {0, 0.1, 0.25, 0.5} × `ε` ∈ {0.05, 0.1, 0.25, 0.5} cell on the
    /// Cornell box with one 8³ grid (relative RMS error 23.1% [21.1, 24.9]
    /// against 26.8% [24.9, 28.7] at `h` = `ε` = 0.1); the Lucy and
    /// Mediterranean rooms do not tell the settings apart (all within
    /// 11.4–11.5% and 15.3–15.4%). Command: `cargo run -p ivg-bake --example
    /// leaks -- SCENE 512 2048 256` (crates/bake/examples/leaks.rs).
    pub const DEFAULT: Interpolation = Interpolation {
        filter: GridFilter::GeometryAware,
        normal_offset: 0.0,
        side_tolerance: 0.25,
    };

    /// The paper's plain trilinear lookup.
    pub const TRILINEAR: Interpolation = Interpolation {
        filter: GridFilter::Trilinear,
        normal_offset: 0.0,
        side_tolerance: 0.1,
    };

    /// The measured settings of `filter`: [`Interpolation::DEFAULT`] or
    /// [`Interpolation::TRILINEAR`] (what a scene file's `grid_filter` picks).
    pub const fn of(filter: GridFilter) -> Interpolation {
        match filter {
            GridFilter::Trilinear => Interpolation::TRILINEAR,
            GridFilter::GeometryAware => Interpolation::DEFAULT,
        }
    }

    /// Checks ranges, naming the setting.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.normal_offset.is_finite() && self.normal_offset >= 0.0) {
            return Err(format!(
                "normal_offset {} must be finite and ≥ 0",
                self.normal_offset
            ));
        }
        if !(self.side_tolerance.is_finite() && self.side_tolerance > 0.0) {
            return Err(format!(
                "side_tolerance {} must be finite and > 0",
                self.side_tolerance
            ));
        }
        Ok(())
    }

    /// One line for reports: `geometry-aware (normal offset 0 cell, side tolerance 0.25 cell)`.
    pub fn describe(&self) -> String {
        match self.filter {
            GridFilter::Trilinear => "trilinear".to_string(),
            GridFilter::GeometryAware => format!(
                "geometry-aware (normal offset {} cell, side tolerance {} cell)",
                self.normal_offset, self.side_tolerance
            ),
        }
    }
}

/// Below this total weight a corner set counts as all rejected.
pub(crate) const MIN_WEIGHT: f32 = 1e-4;

/// One cell corner as the weights see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    /// Trilinear weight at the lookup point.
    pub trilinear: f32,
    /// Where the corner vertex was baked (lattice position + virtual offset).
    pub position: Vec3,
    /// Whether the vertex is [`crate::VertexState::Valid`].
    pub valid: bool,
}

/// The renormalised weights of `corners` for the shading point `p` with unit
/// normal `n`, side ramp width `epsilon` (world units), as the module doc
/// defines them (fallbacks included). The result sums to 1 unless every
/// trilinear weight is 0.
pub fn corner_weights<const N: usize>(
    corners: &[Corner; N],
    p: Vec3,
    n: Vec3,
    epsilon: f32,
) -> [f32; N] {
    let side = |c: &Corner| ((c.position - p).dot(n) / epsilon + 1.0).clamp(0.0, 1.0);
    let valid = |c: &Corner| if c.valid { 1.0 } else { 0.0 };
    let aware: [f32; N] =
        std::array::from_fn(|i| corners[i].trilinear * valid(&corners[i]) * side(&corners[i]));
    if let Some(w) = normalised(aware) {
        return w;
    }
    let valid_only: [f32; N] = std::array::from_fn(|i| corners[i].trilinear * valid(&corners[i]));
    if let Some(w) = normalised(valid_only) {
        return w;
    }
    corners.map(|c| c.trilinear)
}

fn normalised<const N: usize>(w: [f32; N]) -> Option<[f32; N]> {
    let sum: f32 = w.iter().sum();
    (sum > MIN_WEIGHT).then(|| w.map(|x| x / sum))
}

/// The eight corners' vertex indices per axis and trilinear weights at
/// clamped vertex coordinates `t` of a grid with `resolution` vertices:
/// corner `c` (bit 0 = x, 1 = y, 2 = z) is vertex `idx[c]` with weight
/// `w[c]`; duplicated corners on a boundary carry weight 0.
pub fn cell_corners(t: Vec3, resolution: [u32; 3]) -> ([[usize; 3]; 8], [f32; 8]) {
    let res = resolution.map(|r| r as usize);
    let mut lo = [0usize; 3];
    let mut hi = [0usize; 3];
    let mut f = [0f32; 3];
    for a in 0..3 {
        let fl = t[a].floor();
        lo[a] = (fl.max(0.0) as usize).min(res[a].saturating_sub(1));
        hi[a] = (lo[a] + 1).min(res[a].saturating_sub(1));
        f[a] = t[a] - fl;
    }
    let mut idx = [[0usize; 3]; 8];
    let mut w = [0f32; 8];
    for c in 0..8 {
        let mut weight = 1.0;
        for a in 0..3 {
            let up = c >> a & 1 == 1;
            idx[c][a] = if up { hi[a] } else { lo[a] };
            weight *= if up { f[a] } else { 1.0 - f[a] };
        }
        w[c] = weight;
    }
    (idx, w)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn corner(x: f32, valid: bool) -> Corner {
        Corner {
            trilinear: 0.5,
            position: Vec3::new(x, 0.0, 0.0),
            valid,
        }
    }

    #[test]
    fn rejects_the_far_side_and_invalid_vertices_and_renormalises() {
        // p at x = 0 facing +x: the vertex at x = −1 is behind, the one at +1 in front.
        let w = corner_weights(
            &[corner(-1.0, true), corner(1.0, true)],
            Vec3::ZERO,
            Vec3::X,
            0.1,
        );
        assert_eq!(w, [0.0, 1.0]);
        // Inside the ramp: −ε/2 gets half its weight.
        let w = corner_weights(
            &[corner(-0.05, true), corner(1.0, true)],
            Vec3::ZERO,
            Vec3::X,
            0.1,
        );
        assert!((w[0] - 0.5 / 1.5).abs() < 1e-6, "{w:?}");
        // An invalid vertex in front is rejected too.
        let w = corner_weights(
            &[corner(0.5, false), corner(1.0, true)],
            Vec3::ZERO,
            Vec3::X,
            0.1,
        );
        assert_eq!(w, [0.0, 1.0]);
    }

    #[test]
    fn all_rejected_falls_back_to_valid_then_to_trilinear() {
        // Both behind: the side test is dropped, validity kept.
        let w = corner_weights(
            &[corner(-1.0, true), corner(-2.0, false)],
            Vec3::ZERO,
            Vec3::X,
            0.1,
        );
        assert_eq!(w, [1.0, 0.0]);
        // Nothing valid: plain trilinear.
        let w = corner_weights(
            &[corner(1.0, false), corner(-2.0, false)],
            Vec3::ZERO,
            Vec3::X,
            0.1,
        );
        assert_eq!(w, [0.5, 0.5]);
    }

    #[test]
    fn cell_corners_are_trilinear_and_clamped() {
        let (idx, w) = cell_corners(Vec3::new(0.25, 1.0, 0.0), [3, 2, 1]);
        // y at the last vertex: lo = hi = 1, the upper corners weigh 0.
        assert_eq!(idx[0], [0, 1, 0]);
        assert_eq!(idx[1], [1, 1, 0]);
        assert!((w[0] - 0.75).abs() < 1e-6 && (w[1] - 0.25).abs() < 1e-6);
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn names_round_trip_and_settings_are_checked() {
        for f in [GridFilter::Trilinear, GridFilter::GeometryAware] {
            assert_eq!(f.name().parse::<GridFilter>().unwrap(), f);
            assert_eq!(Interpolation::of(f).filter, f);
        }
        assert!(
            "nearest"
                .parse::<GridFilter>()
                .unwrap_err()
                .to_string()
                .contains("trilinear")
        );
        assert!(Interpolation::DEFAULT.validate().is_ok());
        let bad = Interpolation {
            side_tolerance: 0.0,
            ..Interpolation::DEFAULT
        };
        assert!(bad.validate().unwrap_err().contains("side_tolerance"));
    }
}
