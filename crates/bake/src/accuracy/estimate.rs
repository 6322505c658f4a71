//! A grid set's estimate at the probes: what the renderer's lookup returns
//! at each probe's point and shading normal.
//!
//! Probe `i` on object `o` reads the grid whose `layout.object` names `o`
//! (matched by name, as the renderer matches them), through
//! [`BakedGrid::irradiance_at`] in the chosen basis; a probe whose object
//! has no grid in the set reads the grid the renderer lends it
//! ([`crate::grid::enclosing_grid`]) or, without one, gets zero, as the
//! renderer gives it no indirect light. Storage precision: at [`Precision::F16`] every stored value (the
//! paper's 54 and the SH 27) is first rounded to f16 as a grid file of that
//! precision stores it; [`Precision::F32`] uses them as baked.

use glam::Vec3;
use half::f16;
use ivg_scene::Scene;

use super::probe::Probe;
use crate::basis::Basis;
use crate::error::Result;
use crate::exr_file::Precision;
use crate::grid::{BakedGrid, enclosing_grid};

/// The irradiance (RGB) each probe gets from `grids` (module doc).
pub fn grid_estimates(
    scene: &Scene,
    grids: &[BakedGrid],
    probes: &[Probe],
    basis: Basis,
    precision: Precision,
) -> Result<Vec<Vec3>> {
    let stored: Vec<BakedGrid> = match precision {
        Precision::F32 => grids.to_vec(),
        Precision::F16 => grids.iter().map(rounded_to_f16).collect(),
    };
    let all: Vec<&BakedGrid> = stored.iter().collect();
    let by_object: Vec<Option<&BakedGrid>> = scene
        .objects
        .iter()
        .map(|o| {
            stored
                .iter()
                .find(|g| g.layout.object == o.name)
                .or_else(|| {
                    let b = o.mesh.bounds();
                    let shift = o.mesh.origin.as_vec3();
                    enclosing_grid((b.min + shift, b.max + shift), &all).map(|i| all[i])
                })
        })
        .collect();
    probes
        .iter()
        .map(|p| match by_object.get(p.object).copied().flatten() {
            Some(grid) => grid.irradiance_at(p.point, p.normal, basis),
            None => Ok(Vec3::ZERO),
        })
        .collect()
}

/// `grid` with its stored values rounded to f16 and back.
fn rounded_to_f16(grid: &BakedGrid) -> BakedGrid {
    let round = |x: &mut f32| *x = f16::from_f32(*x).to_f32();
    let mut g = grid.clone();
    g.irradiance.iter_mut().flatten().for_each(round);
    g.sh.iter_mut().flatten().for_each(round);
    g
}

/// A class of shading normals, for errors that depend on direction (the
/// paper's reconstruction is exact on the axes and worst at diagonals).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalClass {
    /// Within 20° of a world axis.
    Axis,
    /// Near a face diagonal: two components of about `1/√2`.
    FaceDiagonal,
    /// Near a body diagonal: three components of about `1/√3`.
    BodyDiagonal,
    /// Facing down (`n_y < −½`, the scene's up is +Y), whatever else.
    Downward,
}

impl NormalClass {
    /// Every class, in report order.
    pub const ALL: [NormalClass; 4] = [
        NormalClass::Axis,
        NormalClass::FaceDiagonal,
        NormalClass::BodyDiagonal,
        NormalClass::Downward,
    ];

    /// Its name in reports.
    pub const fn name(self) -> &'static str {
        match self {
            NormalClass::Axis => "axis-aligned",
            NormalClass::FaceDiagonal => "face-diagonal",
            NormalClass::BodyDiagonal => "body-diagonal",
            NormalClass::Downward => "downward",
        }
    }

    /// Whether the unit normal `n` belongs to this class. With sorted
    /// magnitudes `a0 ≥ a1 ≥ a2`: axis `a0 ≥ cos 20°`; face diagonal
    /// `a1 ≥ 0.55, a2 ≤ 0.3`; body diagonal `a2 ≥ 0.45`. Downward overlaps
    /// the others.
    pub fn contains(self, n: Vec3) -> bool {
        let mut a = n.abs().to_array();
        a.sort_by(|x, y| y.total_cmp(x));
        match self {
            NormalClass::Axis => a[0] >= 20f32.to_radians().cos(),
            NormalClass::FaceDiagonal => a[1] >= 0.55 && a[2] <= 0.3,
            NormalClass::BodyDiagonal => a[2] >= 0.45,
            NormalClass::Downward => n.y < -0.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_classes_match_their_directions() {
        let s = 1.0 / 3f32.sqrt();
        let f = std::f32::consts::FRAC_1_SQRT_2;
        let cases = [
            (Vec3::Y, [true, false, false, false]),
            (Vec3::NEG_Y, [true, false, false, true]),
            (Vec3::new(f, 0.0, f), [false, true, false, false]),
            (Vec3::new(s, -s, s), [false, false, true, true]),
            (
                Vec3::new(0.9, 0.3, 0.3).normalize(),
                [false, false, false, false],
            ),
        ];
        for (n, expect) in cases {
            let got = NormalClass::ALL.map(|c| c.contains(n));
            assert_eq!(got, expect, "{n}");
        }
    }
}
