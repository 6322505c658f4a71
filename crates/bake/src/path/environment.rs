//! The environment map as a light source: sampled at a query point and at
//! every shading point, and the MIS weight of the map found by a ray.

use std::f32::consts::FRAC_1_PI;

use glam::Vec3;

use super::{PathTracer, Shading, TraceStats, power_heuristic};
use crate::sampling::{EnvironmentSampler, Rng};

impl PathTracer<'_> {
    /// At a query point that is not a surface (a grid vertex) whose own
    /// directions are drawn with density `query_pdf`: one sample of the
    /// environment map, visible from `origin`, as `(direction, L·w/p)` with
    /// the power-heuristic weight `w` against the query's density; `None`
    /// without an importance-sampled map or when the sample is blocked.
    pub fn sample_environment_at(
        &self,
        origin: Vec3,
        query_pdf: f32,
        rng: &mut Rng,
        stats: &mut TraceStats,
    ) -> Option<(Vec3, Vec3)> {
        let env = self.environment.as_ref().filter(|e| e.importance)?;
        let s = env.sample(rng)?;
        stats.shadow_rays += 1;
        if self
            .tracer
            .occluded_from(origin, s.direction, f32::INFINITY, None)
        {
            return None;
        }
        Some((
            s.direction,
            s.radiance * (power_heuristic(s.pdf, query_pdf) / s.pdf),
        ))
    }

    /// One MIS-weighted sample of the environment map at shading point `at`
    /// (rays from `p`, normal `n`): `Le · cos · w / pdf` (BRDF by the caller).
    pub(super) fn sample_environment(
        &self,
        env: &EnvironmentSampler,
        at: &Shading,
        rng: &mut Rng,
        stats: &mut TraceStats,
    ) -> Vec3 {
        let (p, n, from) = (at.p, at.n, at.hit.global);
        let Some(s) = env.sample(rng) else {
            return Vec3::ZERO;
        };
        let cos = n.dot(s.direction);
        if cos <= 0.0 {
            return Vec3::ZERO;
        }
        stats.shadow_rays += 1;
        if self
            .tracer
            .occluded_from(p, s.direction, f32::INFINITY, Some(from))
        {
            return Vec3::ZERO;
        }
        s.radiance * (cos * power_heuristic(s.pdf, cos * FRAC_1_PI) / s.pdf)
    }
}

/// The MIS weight of the environment map found by a ray in direction `d`:
/// 1 for the query's own direction (not a BSDF sample) or when the map is
/// not light-sampled, else the power heuristic of the BSDF pdf against the
/// map's.
pub(super) fn environment_weight(env: &EnvironmentSampler, bsdf_pdf: Option<f32>, d: Vec3) -> f32 {
    match bsdf_pdf {
        Some(pb) if env.importance => power_heuristic(pb, env.pdf(d)),
        _ => 1.0,
    }
}
