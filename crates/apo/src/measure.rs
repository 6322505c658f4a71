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
        }
    }
}

impl std::fmt::Display for AngularError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "mean {:6.2}°  p50 {:6.2}°  p95 {:6.2}°  p99 {:6.2}°  max {:6.2}°  (n = {})",
            self.mean, self.p50, self.p95, self.p99, self.max, self.count
        )
    }
}
