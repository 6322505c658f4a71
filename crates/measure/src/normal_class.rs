//! Classes of shading normals, for errors that depend on direction: the
//! paper's reconstruction is exact on the axes and worst at diagonals.
//!
//! A class is a test on one unit normal ([`NormalClass::contains`]);
//! [`error_by_class`] measures an estimate on the probes of each class.

use glam::Vec3;

use crate::estimator::{ReferenceHalves, RelativeError};

/// A class of shading normals (module doc).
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

/// The noise-corrected error of `estimate` on the probes of each class, in
/// [`NormalClass::ALL`]'s order; `normal(i)` is probe `i`'s shading normal.
/// `None` where the class has no probe (or its reference is zero there).
pub fn error_by_class(
    reference: &ReferenceHalves,
    estimate: &[Vec3],
    normal: impl Fn(usize) -> Vec3,
) -> Vec<(NormalClass, Option<RelativeError>)> {
    NormalClass::ALL
        .iter()
        .map(|&c| {
            let keep = |i: usize| c.contains(normal(i));
            (c, reference.error_where(estimate, keep).ok())
        })
        .collect()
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

    #[test]
    fn errors_are_measured_on_each_class_alone() {
        let normals = [Vec3::Y, Vec3::X, Vec3::new(0.9, 0.3, 0.3).normalize()];
        let reference = ReferenceHalves::new(vec![Vec3::ONE; 3], vec![Vec3::ONE; 3]);
        // 10% high on the axis probes, exact on the third.
        let estimate = [Vec3::splat(1.1), Vec3::splat(1.1), Vec3::ONE];
        let by_class = error_by_class(&reference, &estimate, |i| normals[i]);
        let classes: Vec<NormalClass> = by_class.iter().map(|(c, _)| *c).collect();
        assert_eq!(classes, NormalClass::ALL);
        let axis = by_class[0].1.unwrap();
        assert!((axis.rms() - 0.1).abs() < 1e-6, "{axis}");
        assert_eq!(axis.count, 2);
        assert!(by_class[1..].iter().all(|(_, e)| e.is_none()));
    }
}
