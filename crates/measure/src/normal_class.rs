//! Classes of shading normals, for errors that depend on direction: the
//! paper's reconstruction is exact on the axes and worst at diagonals.

use glam::Vec3;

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
