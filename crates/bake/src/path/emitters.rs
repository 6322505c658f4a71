//! Emissive triangles as light sources: sampled by power, combined with the
//! BSDF sample by the power heuristic.

use std::f32::consts::FRAC_1_PI;

use glam::Vec3;
use ivg_scene::Scene;

use super::material::TriShade;
use super::{PathTracer, Shading, TraceStats, power_heuristic};
use crate::sampling::{Distribution, Rng, uniform_triangle};
use crate::trace::{Tracer, offset_ray_origin};

/// Emissive triangles, sampled by power. Built only when the scene has any.
pub(super) struct Emitters {
    pub(super) dist: Distribution,
    /// Global ids in distribution order.
    pub(super) ids: Vec<u32>,
    /// Area-measure pdf of each global id when sampled (0 for non-emitters).
    pub(super) area_pdf: Vec<f32>,
}

impl Emitters {
    /// The power distribution over the emissive triangles (power = emission
    /// sum × area × sides) and each one's area pdf; `None` when none has
    /// positive finite power.
    pub(super) fn new(scene: &Scene, tracer: &Tracer, shade: &[TriShade]) -> Option<Emitters> {
        let mut ids = Vec::new();
        let mut weights = Vec::new();
        for (g, s) in shade.iter().enumerate() {
            let m = &scene.materials[s.material as usize];
            if m.is_emissive() {
                let [a, b, c] = tracer.corners(g as u32);
                let area = 0.5 * f64::from((b - a).cross(c - a).length());
                let sides = if m.double_sided { 2.0 } else { 1.0 };
                let power = f64::from(m.emission.element_sum()) * area * sides;
                if power > 0.0 && power.is_finite() {
                    ids.push(g as u32);
                    weights.push(power);
                }
            }
        }
        Distribution::new(&weights).map(|dist| {
            let mut area_pdf = vec![0.0f32; shade.len()];
            for (k, &g) in ids.iter().enumerate() {
                let [a, b, c] = tracer.corners(g);
                let area = 0.5 * (b - a).cross(c - a).length();
                area_pdf[g as usize] = (dist.pmf(k) / f64::from(area)) as f32;
            }
            Emitters {
                dist,
                ids,
                area_pdf,
            }
        })
    }
}

impl PathTracer<'_> {
    /// One MIS-weighted light sample of the emissive triangles at shading
    /// point `at` (rays from its offset origin `p`, normal `n`): returns `Le · cos · w / pdf`
    /// (the BRDF is applied by the caller).
    pub(super) fn sample_emitter(
        &self,
        em: &Emitters,
        at: &Shading,
        rng: &mut Rng,
        stats: &mut TraceStats,
    ) -> Vec3 {
        let (p, n, from) = (at.p, at.n, at.hit.global);
        let k = em.dist.sample(rng.next_f32());
        let g = em.ids[k];
        let [a, b, c] = self.tracer.corners(g);
        let bary = uniform_triangle(rng.next_f32(), rng.next_f32());
        let q = a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y;
        let ng = (b - a).cross(c - a).try_normalize().unwrap_or(Vec3::Y);
        let to = q - p;
        let dist2 = to.length_squared();
        if dist2.is_nan() || dist2 <= 0.0 {
            return Vec3::ZERO;
        }
        let dist = dist2.sqrt();
        let wi = to / dist;
        let cos_s = n.dot(wi);
        let mut cos_l = -ng.dot(wi);
        let m = self.material(g);
        if m.double_sided {
            cos_l = cos_l.abs();
        }
        if cos_s <= 0.0 || cos_l <= 0.0 {
            return Vec3::ZERO;
        }
        let pl = em.area_pdf[g as usize] * dist2 / cos_l;
        if pl.is_nan() || pl <= 0.0 || !pl.is_finite() {
            return Vec3::ZERO;
        }
        let facing = if ng.dot(wi) < 0.0 { ng } else { -ng };
        let target = offset_ray_origin(q, facing);
        let to_t = target - p;
        let t_len = to_t.length();
        stats.shadow_rays += 1;
        if self
            .tracer
            .occluded_from(p, to_t / t_len, t_len, Some(from))
        {
            return Vec3::ZERO;
        }
        let le = self.emission(g, bary);
        let w = power_heuristic(pl, cos_s * FRAC_1_PI);
        le * (cos_s * w / pl)
    }
}
