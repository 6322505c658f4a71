//! Angular-error statistics for comparing reconstructed normals with the
//! full mesh's.

use glam::Vec3;

/// Angular error summary, in degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AngularError {
    /// Number of samples.
    pub count: usize,
    /// Mean.
    pub mean: f32,
    /// Median.
    pub p50: f32,
    /// 95th percentile.
    pub p95: f32,
    /// 99th percentile.
    pub p99: f32,
    /// Largest.
    pub max: f32,
    /// Samples more than 90° off: normals facing away from the truth (flipped).
    pub over_90: usize,
}

/// Angle between two unit vectors in degrees (robust near 0° and 180°).
pub fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

impl AngularError {
    /// Summary of `errors` (degrees); zero for an empty list.
    pub fn from_degrees(mut errors: Vec<f32>) -> AngularError {
        if errors.is_empty() {
            return AngularError::default();
        }
        errors.sort_unstable_by(f32::total_cmp);
        let n = errors.len();
        let at = |q: f64| errors[((q * n as f64) as usize).min(n - 1)];
        AngularError {
            count: n,
            mean: (errors.iter().map(|&e| f64::from(e)).sum::<f64>() / n as f64) as f32,
            p50: at(0.5),
            p95: at(0.95),
            p99: at(0.99),
            max: errors[n - 1],
            over_90: n - errors.partition_point(|&e| e <= 90.0),
        }
    }
}

impl std::fmt::Display for AngularError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "mean {:6.2}°  p50 {:6.2}°  p95 {:6.2}°  p99 {:6.2}°  max {:6.2}°  >90° {}  (n = {})",
            self.mean, self.p50, self.p95, self.p99, self.max, self.over_90, self.count
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_and_flips() {
        let e = AngularError::from_degrees((0..100).map(|i| i as f32 * 1.5).collect());
        assert_eq!(
            (e.count, e.p50, e.p95, e.p99, e.max),
            (100, 75.0, 142.5, 148.5, 148.5)
        );
        assert_eq!(e.over_90, 39);
        assert!((e.mean - 74.25).abs() < 1e-4);
        assert!((angle_deg(Vec3::X, Vec3::Y) - 90.0).abs() < 1e-5);
        assert_eq!(angle_deg(Vec3::X, Vec3::X), 0.0);
    }
}
