//! One surface point's hemisphere irradiance vector
//! ([`ivg_grid::Basis::HemisphereVector`]).
//!
//! Estimator: `m` directions `ω_i` on the hemisphere around the point's
//! smooth normal `g`, drawn from the half-and-half mixture of the uniform
//! and the cosine-weighted densities, `p(ω) = (2a cos θ + 1 − a) / 2π` with
//! `a` = [`COSINE_SHARE`] (a digitally shifted Sobol set warped to it), one
//! path each, giving `L_i`:
//!
//! ```text
//! I_c ≈ (1 / m) Σ_i L_c,i ω_i / p(ω_i)          (E_c(g) = g · I_c)
//! ```
//!
//! The cosine half puts directions where the irradiance along `g` weighs
//! them; the uniform half bounds the weight at `2π / (1 − a)`, so the
//! tangential components (what a tilted detail normal reads) keep a finite
//! variance, as they would not under cosine weighting alone (`1/cos θ`).
//! Measured against uniform directions at the same paths: the relative
//! noise fell from 4.05% to 3.72% on the DamagedHelmet (1,024 paths) and
//! from 16.4% to 15.4% on Sponza's non-planar rest (256 paths), 1.18× and
//! 1.14× the efficiency. Streams: the point's replica-0 stream of
//! [`crate::vertex::replica`], so a point's estimate depends on its index
//! alone. An importance-sampled environment map is met by the paths
//! (unbiased, without its MIS sample).

use std::f64::consts::PI;

use glam::Vec3;

use crate::path::{FirstHit, PathParams, PathTracer, TraceStats};
use crate::sampling::{SphereSequence, uniform_hemisphere};
use crate::vertex::replica::replica_rng;

/// A point's estimate.
pub(crate) struct HemisphereSample {
    /// `I_c` at index `c·3 + e`.
    pub vector: [f64; 9],
    /// Fraction of the paths whose first hit was a back face.
    pub backface_ratio: f32,
    /// Rays traced.
    pub stats: TraceStats,
}

/// The estimate at `point` around the unit `normal` from `m` paths of the
/// streams of point `index` in RNG group `group` (module doc).
#[allow(clippy::too_many_arguments)]
pub(crate) fn hemisphere_sample(
    tracer: &PathTracer<'_>,
    params: &PathParams,
    seed: u64,
    group: u64,
    index: u64,
    point: Vec3,
    normal: Vec3,
    m: u32,
) -> HemisphereSample {
    let mut rng = replica_rng(seed, group, index, 0);
    let seq = SphereSequence::new(&mut rng);
    let mut out = HemisphereSample {
        vector: [0.0; 9],
        backface_ratio: 0.0,
        stats: TraceStats::default(),
    };
    let mut back = 0u32;
    for i in 0..m {
        let p = seq.point(i);
        let (cos, weight) = mixture_cos(p.x);
        let w = uniform_hemisphere(normal, cos, p.y);
        let (l, first) = tracer.incoming(point, w, params, &mut rng, &mut out.stats);
        back += u32::from(first == FirstHit::Back);
        if !l.is_finite() {
            continue;
        }
        for c in 0..3 {
            for e in 0..3 {
                out.vector[3 * c + e] += weight * f64::from(l[c]) * f64::from(w[e]);
            }
        }
    }
    let scale = 1.0 / f64::from(m.max(1));
    for x in &mut out.vector {
        *x *= scale;
    }
    out.backface_ratio = back as f32 / m.max(1) as f32;
    out
}

/// Share of the cosine-weighted density in the directions' mixture (module
/// doc; 0 would be uniform).
const COSINE_SHARE: f64 = 0.5;

/// `cos θ` of the mixture's direction for the uniform number `xi` (the
/// inverse of its CDF in `cos θ`, `F(u) = a u² + (1 − a) u`, so the Sobol
/// points keep their strata) and the weight `1 / pdf = 2π / (2au + 1 − a)`.
fn mixture_cos(xi: f32) -> (f32, f64) {
    let (a, xi) = (COSINE_SHARE, f64::from(xi));
    let b = 1.0 - a;
    let u = ((b * b + 4.0 * a * xi).sqrt() - b) / (2.0 * a);
    let u = u.clamp(0.0, 1.0);
    (u as f32, 2.0 * PI / (2.0 * a * u + b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inverse CDF inverts the CDF, and the weights integrate the
    /// hemisphere (2π) and `cos θ` over it (π).
    #[test]
    fn the_mixture_is_normalised() {
        let (a, b) = (COSINE_SHARE, 1.0 - COSINE_SHARE);
        let n = 100_000;
        let (mut solid, mut cosine) = (0.0, 0.0);
        for i in 0..n {
            let xi = (i as f32 + 0.5) / n as f32;
            let (u, w) = mixture_cos(xi);
            let u64 = f64::from(u);
            assert!((a * u64 * u64 + b * u64 - f64::from(xi)).abs() < 1e-6);
            solid += w / n as f64;
            cosine += w * u64 / n as f64;
        }
        assert!((solid - 2.0 * PI).abs() < 1e-3, "{solid}");
        assert!((cosine - PI).abs() < 1e-3, "{cosine}");
    }
}
