//! One surface point's hemisphere irradiance vector
//! ([`ivg_grid::Basis::HemisphereVector`]).
//!
//! Estimator: `m` directions `ω_i` uniform on the hemisphere around the
//! point's smooth normal `g` (pdf `1/2π`, a digitally shifted Sobol set
//! warped to the hemisphere), one path each, giving `L_i`:
//!
//! ```text
//! I_c ≈ (2π / m) Σ_i L_c,i ω_i          (so E_c(g) = g · I_c ≈ (2π/m) Σ L_c,i cos θ_i)
//! ```
//!
//! Uniform rather than cosine-weighted directions, because the tangential
//! components (what a tilted detail normal reads) would otherwise weigh
//! grazing samples by `1/cos θ`. Streams: the point's replica-0 stream of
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
        let w = uniform_hemisphere(normal, p.x, p.y);
        let (l, first) = tracer.incoming(point, w, params, &mut rng, &mut out.stats);
        back += u32::from(first == FirstHit::Back);
        if !l.is_finite() {
            continue;
        }
        for c in 0..3 {
            for e in 0..3 {
                out.vector[3 * c + e] += f64::from(l[c]) * f64::from(w[e]);
            }
        }
    }
    let scale = 2.0 * PI / f64::from(m.max(1));
    for x in &mut out.vector {
        *x *= scale;
    }
    out.backface_ratio = back as f32 / m.max(1) as f32;
    out
}
