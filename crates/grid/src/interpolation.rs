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
//! x_c   = lattice position of c + virtual offset   (where c was baked, ivg_bake's relocation)
//! side  = clamp(((x_c − p)·n) / ε + 1, 0, 1)       1 in front of p's tangent plane, 0 beyond −ε
//! valid = 1 for VertexState::Valid, else 0
//! a_c   = w_c · valid · side,   weights a_c / Σ a_c
//! ```
//!
//! with `h = normal_offset · cell` and `ε = side_tolerance · cell`, `cell`
//! the grid's smallest cell edge. The ramp (rather than a hard `> −ε` test)
//! keeps the lighting continuous where a vertex crosses a curved surface's
//! tangent plane.
//!
//! **Extrapolation.** Renormalising onto the accepted corners reads the
//! light of the layer in front of the surface, up to a cell away, where it
//! may already have fallen off (a box front lit by the floor before it, a
//! face turned to a coloured wall). So part `α` of a rejected corner's
//! weight is extrapolated linearly from the two vertices in front of it
//! instead, along the lattice axis `a` nearest the normal (the largest
//! `|n·u_a|`, the lowest axis on a tie): with the corners `c` on the cell's
//! back face (the side `n·u_a` points away from), their neighbour `f`
//! across the cell and the vertex `b` one step beyond the cell,
//!
//! ```text
//! r_c = w_c − a_c                                  the weight the tests took from c
//! s   = 1 − n₂² / n₁²                              n₁, n₂: the largest and second |n·u_a|
//! m_c = r_c · s · accept_f · accept_b              accept = valid · side, as above
//! f gets + m_c·(1 + α),  b gets − m_c·α,  Σ a_c += m_c
//! ```
//!
//! (`c`'s value is replaced by `v_f + α(v_f − v_b)`), then all weights are
//! divided by the new sum: they still sum to 1, and `b`'s is negative. The
//! strength `s` is 1 on an axis-aligned surface and falls to 0 where the
//! nearest axis changes (a normal halfway between two axes), so the lookup
//! stays continuous over a curved surface; `α = 0` is the lookup without
//! it. One axis rather than all three: on the Cornell box the probe error
//! is the same (7.01% against 7.00%, measured side by side with
//! crates/bake/examples/leaks.rs), and a lookup reads 4 vertices beyond the
//! cell instead of 12.
//!
//! Fallback when the sum is `≤ 10⁻⁴` (every corner rejected): drop the side
//! test and the extrapolation (`a_c = w_c · valid`); if no corner is valid
//! either, plain trilinear `w_c` over the stored (filled or zero) values, so
//! a point never reads less than the old lookup gave it.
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
    /// How far a rejected corner's weight is extrapolated from the two
    /// vertices in front of it (`α` in the module doc): 0 renormalises onto
    /// the accepted corners (the lookup before extrapolation), 1 is linear
    /// extrapolation; in `[0, 1]`.
    pub extrapolation: f32,
}

impl Default for Interpolation {
    /// The measured default ([`Interpolation::DEFAULT`]).
    fn default() -> Interpolation {
        Interpolation::DEFAULT
    }
}

impl Interpolation {
    /// Geometry-aware, `h` = 0, `ε` = 0.25 cell, no extrapolation.
    ///
    /// `h` and `ε`: the best of a sweep of `h` ∈ {0, 0.1, 0.25, 0.5} × `ε` ∈
    /// {0.05, 0.1, 0.25, 0.5} on the Cornell box with one 8³ grid; the Lucy
    /// and Mediterranean rooms do not tell them apart. Against Mitsuba 3's
    /// image, `ε` = 0.1 turns the tall box's face to the red wall redder
    /// (red/green 1.13× against 1.08×).
    ///
    /// Extrapolation ([`Interpolation::EXTRAPOLATED`]) is off by default
    /// because of its frame cost, measured side by side:
    /// - it lowers the Cornell box's probe error from 9.32% [8.66, 9.93] to
    ///   7.01% [6.46, 7.51] (paired Δe² −3.77e-3 [−4.43e-3, −3.11e-3]) and
    ///   its image error from 7.9% to 7.3%, lifting the box fronts from
    ///   0.88×/0.95× to 0.99×/0.99× of Mitsuba's;
    /// - in the Lucy and Mediterranean rooms it changes nothing measurable
    ///   (8,192 probes: paired Δe² −2.9e-5 [−9.0e-5, +3.2e-5] and +4.4e-5
    ///   [−9.2e-6, +9.8e-5]), and `α` = 1 raises the error on their statues;
    /// - on lavapipe it makes the indirect light 1.34–1.40× as costly
    ///   (Cornell box, 800×800, two runs), because a software rasteriser
    ///   runs the four extra vertex reads masked wherever one fragment
    ///   needs them.
    ///
    /// A scene turns it on with `[bake] grid_extrapolation = 0.5`.
    /// Commands: `cargo run --release -p ivg-bake --example leaks -- SCENE
    /// 4096 2048 1024` (crates/bake/examples/leaks.rs), the image check in
    /// the README, and `cargo run --release -p ivg-render --example
    /// grid_filters -- SCENE` for the frame cost.
    pub const DEFAULT: Interpolation = Interpolation {
        filter: GridFilter::GeometryAware,
        normal_offset: 0.0,
        side_tolerance: 0.25,
        extrapolation: 0.0,
    };

    /// The default with half of each rejected corner's weight extrapolated
    /// (`α` = 0.5: the best of `α` ∈ {0.25, 0.5, 0.75, 1} on the Cornell
    /// box; see [`Interpolation::DEFAULT`] for its gain and cost).
    pub const EXTRAPOLATED: Interpolation = Interpolation {
        extrapolation: 0.5,
        ..Interpolation::DEFAULT
    };

    /// The paper's plain trilinear lookup.
    pub const TRILINEAR: Interpolation = Interpolation {
        filter: GridFilter::Trilinear,
        normal_offset: 0.0,
        side_tolerance: 0.1,
        extrapolation: 0.0,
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
        if !(0.0..=1.0).contains(&self.extrapolation) {
            return Err(format!(
                "extrapolation {} must be in [0, 1]",
                self.extrapolation
            ));
        }
        Ok(())
    }

    /// One line for reports: `geometry-aware (normal offset 0 cell, side
    /// tolerance 0.25 cell, extrapolation 0)`.
    pub fn describe(&self) -> String {
        match self.filter {
            GridFilter::Trilinear => "trilinear".to_string(),
            GridFilter::GeometryAware => format!(
                "geometry-aware (normal offset {} cell, side tolerance {} cell, extrapolation {})",
                self.normal_offset, self.side_tolerance, self.extrapolation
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

/// A grid vertex as a lookup sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeVertex {
    /// Where it was baked (lattice position + virtual offset).
    pub position: Vec3,
    /// Whether it is [`crate::VertexState::Valid`].
    pub valid: bool,
}

/// The grid a lookup reads: its vertex counts, its unit axes and its
/// vertices by lattice index.
pub struct Lattice<F: Fn([usize; 3]) -> LatticeVertex> {
    /// `[nx, ny, nz]`.
    pub resolution: [u32; 3],
    /// Unit direction of each lattice axis.
    pub axes: [Vec3; 3],
    /// The vertex at a lattice index.
    pub vertex: F,
}

/// Most vertices a lookup reads: the cell's 8 corners and the four vertices
/// one step beyond the cell along the axis nearest the normal
/// ([`lookup_weights`]).
pub const MAX_TAPS: usize = 12;

/// The vertices a lookup reads and their weights, in the renderer's order:
/// the 8 cell corners (bit 0 = x, 1 = y, 2 = z), then the four vertices
/// beyond the cell along the extrapolation's axis (the back face's corners
/// in corner order).
/// Unused taps weigh 0; weights sum to 1 and may be negative (extrapolation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookupWeights {
    /// Lattice index and weight of each tap.
    pub taps: [([usize; 3], f32); MAX_TAPS],
}

/// The weights of the lookup at vertex coordinates `t` (of the lookup
/// point) for the shading point `p` with unit normal `n`, as the module doc
/// defines them: geometry-aware, with `settings.extrapolation` of each
/// rejected corner's weight moved onto the two vertices in front of it
/// along the axis nearest `n`, and the fallbacks. `cell` is the grid's smallest cell edge.
pub fn lookup_weights<F: Fn([usize; 3]) -> LatticeVertex>(
    lattice: &Lattice<F>,
    t: Vec3,
    (p, n): (Vec3, Vec3),
    settings: &Interpolation,
    cell: f32,
) -> LookupWeights {
    let (idx, trilinear) = cell_corners(t, lattice.resolution);
    let epsilon = (settings.side_tolerance * cell).max(f32::MIN_POSITIVE);
    let accept = |v: LatticeVertex| {
        let side = ((v.position - p).dot(n) / epsilon + 1.0).clamp(0.0, 1.0);
        if v.valid { side } else { 0.0 }
    };
    let corners = idx.map(|i| (lattice.vertex)(i));
    let mut taps = [([0usize; 3], 0f32); MAX_TAPS];
    for c in 0..8 {
        taps[c] = (idx[c], trilinear[c] * accept(corners[c]));
    }
    let accepted: [f32; 8] = std::array::from_fn(|c| taps[c].1);
    let mut total: f32 = accepted.iter().sum();
    if settings.extrapolation > 0.0 {
        let rejected: [f32; 8] = std::array::from_fn(|c| trilinear[c] - accepted[c]);
        total += extrapolate_axis(
            lattice,
            (&idx, &rejected),
            n,
            settings.extrapolation,
            &accept,
            &mut taps,
        );
    }
    if total > MIN_WEIGHT {
        for tap in &mut taps {
            tap.1 /= total;
        }
        return LookupWeights { taps };
    }
    let fallback: [Corner; 8] = std::array::from_fn(|c| Corner {
        trilinear: trilinear[c],
        position: corners[c].position,
        valid: corners[c].valid,
    });
    let w = corner_weights(&fallback, p, n, f32::INFINITY);
    let mut taps = [([0usize; 3], 0f32); MAX_TAPS];
    for c in 0..8 {
        taps[c] = (idx[c], w[c]);
    }
    LookupWeights { taps }
}

/// The lattice axis nearest the unit normal `n` (the largest `|n·u_a|`, the
/// lowest on a tie) and the extrapolation's strength `s = 1 − n₂²/n₁²`
/// along it (module doc).
pub fn extrapolation_axis(axes: &[Vec3; 3], n: Vec3) -> (usize, f32) {
    let sq = axes.map(|u| n.dot(u) * n.dot(u));
    let mut axis = 0;
    if sq[1] > sq[axis] {
        axis = 1;
    }
    if sq[2] > sq[axis] {
        axis = 2;
    }
    let largest = sq[axis];
    let second = sq[0].min(sq[1]).max(sq[0].max(sq[1]).min(sq[2]));
    (axis, (1.0 - second / largest.max(1e-12)).clamp(0.0, 1.0))
}

/// Moves `α` of each back-face corner's rejected weight along the axis
/// nearest `n` onto the vertex in front of it (`1 + α`) and the one beyond
/// the cell (`−α`), scaled by the strength `s` and by how far both are
/// accepted; fills the four taps after the corners and returns the weight
/// it added.
fn extrapolate_axis<F: Fn([usize; 3]) -> LatticeVertex>(
    lattice: &Lattice<F>,
    (idx, rejected): (&[[usize; 3]; 8], &[f32; 8]),
    n: Vec3,
    alpha: f32,
    accept: &impl Fn(LatticeVertex) -> f32,
    taps: &mut [([usize; 3], f32); MAX_TAPS],
) -> f32 {
    let (axis, strength) = extrapolation_axis(&lattice.axes, n);
    let along = n.dot(lattice.axes[axis]);
    let (lo, hi) = (idx[0][axis], idx[7][axis]);
    let forward = along > 0.0;
    let beyond = if forward {
        Some(hi + 1)
    } else {
        lo.checked_sub(1)
    };
    let Some(beyond) = beyond.filter(|&b| hi > lo && b < lattice.resolution[axis] as usize) else {
        return 0.0;
    };
    let back_bit = usize::from(!forward);
    let mut added = 0.0;
    let mut slot = 8;
    for c in 0..8 {
        if c >> axis & 1 != back_bit {
            continue;
        }
        let front = c ^ (1 << axis);
        let mut far = idx[c];
        far[axis] = beyond;
        taps[slot].0 = far;
        let moved = if rejected[c] > 0.0 {
            rejected[c]
                * strength
                * accept((lattice.vertex)(idx[front]))
                * accept((lattice.vertex)(far))
        } else {
            0.0
        };
        if moved > 0.0 {
            taps[front].1 += moved * (1.0 + alpha);
            taps[slot].1 -= moved * alpha;
            added += moved;
        }
        slot += 1;
    }
    added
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

    /// A unit lattice of 2×2×4 vertices, those at z = `invalid_z` invalid,
    /// and the lookup of `E = 1 + z` at (0.5, 0.5, 0.5) facing `n`: the
    /// layer z = 0 lies behind the tangent plane.
    fn lookup_of_a_ramp(alpha: f32, n: Vec3, invalid_z: Option<usize>) -> (f32, f32) {
        let lattice = Lattice {
            resolution: [2, 2, 4],
            axes: [Vec3::X, Vec3::Y, Vec3::Z],
            vertex: |[i, j, k]: [usize; 3]| LatticeVertex {
                position: Vec3::new(i as f32, j as f32, k as f32),
                valid: invalid_z != Some(k),
            },
        };
        let settings = Interpolation {
            extrapolation: alpha,
            ..Interpolation::DEFAULT
        };
        let p = Vec3::splat(0.5);
        let w = lookup_weights(&lattice, p, (p, n), &settings, 1.0);
        let sum = w.taps.iter().map(|t| t.1).sum();
        let value = w
            .taps
            .iter()
            .map(|&([_, _, k], x)| x * (1.0 + k as f32))
            .sum();
        (sum, value)
    }

    #[test]
    fn extrapolation_recovers_a_linear_ramp_behind_the_tangent_plane() {
        // Renormalised onto the layer in front: E(1) = 2.
        let (sum, value) = lookup_of_a_ramp(0.0, Vec3::Z, None);
        assert!(
            (sum - 1.0).abs() < 1e-6 && (value - 2.0).abs() < 1e-6,
            "{value}"
        );
        // Linear extrapolation from z = 1 and 2: the true E(0.5) = 1.5.
        let (sum, value) = lookup_of_a_ramp(1.0, Vec3::Z, None);
        assert!(
            (sum - 1.0).abs() < 1e-6 && (value - 1.5).abs() < 1e-6,
            "{value}"
        );
        // Half of it: 1.75.
        let (_, value) = lookup_of_a_ramp(0.5, Vec3::Z, None);
        assert!((value - 1.75).abs() < 1e-6, "{value}");
        // An invalid vertex beyond the cell stops the extrapolation there.
        let (sum, value) = lookup_of_a_ramp(1.0, Vec3::Z, Some(2));
        assert!(
            (sum - 1.0).abs() < 1e-6 && (value - 2.0).abs() < 1e-6,
            "{value}"
        );
        // A tilted normal moves only its z share: still weights summing to 1.
        let (sum, value) = lookup_of_a_ramp(1.0, Vec3::new(0.6, 0.0, 0.8), None);
        assert!(
            (sum - 1.0).abs() < 1e-6 && value > 1.5 && value < 2.0,
            "{value}"
        );
    }

    #[test]
    fn extrapolation_follows_the_nearest_axis_and_fades_where_it_changes() {
        let axes = [Vec3::X, Vec3::Y, Vec3::Z];
        assert_eq!(extrapolation_axis(&axes, Vec3::NEG_Y), (1, 1.0));
        let (axis, s) = extrapolation_axis(&axes, Vec3::new(0.6, 0.0, -0.8));
        assert_eq!(axis, 2);
        assert!((s - (1.0 - 0.36 / 0.64)).abs() < 1e-6, "{s}");
        // Halfway between x and z: no extrapolation from either side, so the
        // lookup does not jump where the nearest axis changes.
        for t in [-1e-3f32, 0.0, 1e-3] {
            let n = Vec3::new(1.0 + t, 0.0, 1.0).normalize();
            let (_, s) = extrapolation_axis(&axes, n);
            assert!(s < 3e-3, "{t}: {s}");
        }
        // A tie goes to the lowest axis.
        assert_eq!(extrapolation_axis(&axes, Vec3::ONE.normalize()).0, 0);
    }

    #[test]
    fn without_extrapolation_the_lookup_is_the_corner_weights() {
        let lattice = Lattice {
            resolution: [3, 3, 3],
            axes: [Vec3::X, Vec3::Y, Vec3::Z],
            vertex: |[i, j, k]: [usize; 3]| LatticeVertex {
                position: Vec3::new(i as f32, j as f32, k as f32)
                    + Vec3::splat(0.05 * (i + k) as f32),
                valid: (i + 2 * j + k) % 4 != 1,
            },
        };
        let settings = Interpolation {
            extrapolation: 0.0,
            ..Interpolation::DEFAULT
        };
        for (p, n) in [
            (Vec3::new(0.3, 1.2, 0.7), Vec3::new(0.0, 0.6, -0.8)),
            (Vec3::new(1.5, 0.5, 1.9), Vec3::X),
            (Vec3::new(0.1, 0.1, 0.1), -Vec3::ONE.normalize()),
        ] {
            let w = lookup_weights(&lattice, p, (p, n), &settings, 1.0);
            let (idx, trilinear) = cell_corners(p, lattice.resolution);
            let corners: [Corner; 8] = std::array::from_fn(|c| {
                let v = (lattice.vertex)(idx[c]);
                Corner {
                    trilinear: trilinear[c],
                    position: v.position,
                    valid: v.valid,
                }
            });
            let want = corner_weights(&corners, p, n, settings.side_tolerance);
            for c in 0..8 {
                assert_eq!(w.taps[c], (idx[c], want[c]), "{p} {n}");
            }
            assert!(w.taps[8..].iter().all(|t| t.1 == 0.0));
        }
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
        let bad = Interpolation {
            extrapolation: 1.5,
            ..Interpolation::DEFAULT
        };
        assert!(bad.validate().unwrap_err().contains("extrapolation"));
    }
}
