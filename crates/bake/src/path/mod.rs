//! The path tracer: Lambertian surfaces, next-event estimation for punctual
//! lights and emissive triangles, MIS, Russian roulette and a uniform
//! environment.
//!
//! [`PathTracer::incoming`] estimates the radiance arriving at a point from
//! one direction — a grid vertex's sphere sample or a camera ray. The query
//! point is not a surface, so nothing is light-sampled there: for a grid
//! vertex this is exactly the bake's rule that punctual lights' direct light
//! *at the vertex* is left to the renderer, while emission and environment
//! seen directly are counted in full — unless the renderer draws the
//! emitters per frame ([`PathTracer::leave_to_renderer`]), when emission
//! seen directly is left out too. At every surface the path reaches,
//! punctual lights are sampled (light that reaches the vertex after ≥ 1
//! bounce), emissive triangles are sampled by power and combined with the
//! cosine-weighted BSDF sample by the power heuristic (β = 2, Veach 1997), and
//! the uniform environment is found by BSDF sampling only. An environment
//! map ([`crate::sampling::EnvironmentSampler`]) is also sampled at every surface, by
//! luminance, and combined with the BSDF sample by the same heuristic: its
//! two hooks are at the miss and after the emitter sample; a scene without
//! one builds no table and draws no extra random number.
//!
//! Conventions:
//! - Shading uses the geometric normal, facing the incoming ray: simplified
//!   meshes' vertex normals would break energy conservation and the analytic
//!   tests, and the renderer adds normal detail itself.
//! - A back face of a material that is not double-sided is black (absorbs and
//!   does not emit): it is the inside of a closed object.
//! - Emissive surfaces emit from their front side (both sides if
//!   double-sided), radiance = `emission × emission texture`.
//! - Punctual irradiance comes from [`ivg_scene::Light::incident`] only, so the
//!   glTF `KHR_lights_punctual` units, spot falloff and range window are the
//!   renderer's. A shading point exactly at a point light gets zero from it
//!   (the limit is infinite; see that function).
//! - `max_bounces` counts scattering events: with 0 the estimate is only what
//!   the query point sees directly (emission, environment); light from a
//!   punctual light needs 1.
//! - Russian roulette from bounce `rr_start_bounce` on, survival probability
//!   `min(max(β), 0.95)`, so throughput stays bounded and the estimator
//!   unbiased.
//!
//! Files: `account` (what the tracer reports while it traces, for the
//! effect plan), `material` (materials, UVs and textures per triangle), and
//! next-event estimation per kind of source: `punctual`, `emitters` (the
//! emissive triangles) and `environment` (the map).

use glam::Vec3;
use ivg_scene::{EmitterPlan, Light, Scene};
use std::f32::consts::FRAC_1_PI;

use crate::error::Result;
use crate::profile::stages::{self, Stage};
use crate::sampling::{EnvironmentSampler, Rng, cosine_hemisphere};
use crate::trace::{Hit, Tracer, offset_ray_origin};
use account::{NoAccount, PathAccount, Source, Work};
use emitters::Emitters;
use environment::environment_weight;
use material::{TriShade, check_textures, shade_table};
use punctual::LightReach;

pub(crate) mod account;
mod emitters;
mod environment;
mod material;
mod punctual;

/// What a path's first segment found (for the back-face ratio).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FirstHit {
    /// Nothing: the environment.
    Miss,
    /// A front face, or either face of a double-sided material.
    Front,
    /// A back face of a single-sided material.
    Back,
}

/// Parameters of one path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathParams {
    /// Maximum scattering events.
    pub max_bounces: u32,
    /// First bounce at which Russian roulette may end the path.
    pub rr_start_bounce: u32,
    /// Uniform environment radiance (linear RGB).
    pub environment: Vec3,
}

/// Counters a thread accumulates while tracing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceStats {
    /// Closest-hit rays.
    pub closest_rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
}

impl std::ops::Add for TraceStats {
    type Output = TraceStats;

    fn add(self, o: TraceStats) -> TraceStats {
        TraceStats {
            closest_rays: self.closest_rays + o.closest_rays,
            shadow_rays: self.shadow_rays + o.shadow_rays,
        }
    }
}

impl TraceStats {
    /// All rays.
    pub fn rays(&self) -> u64 {
        self.closest_rays + self.shadow_rays
    }
}

/// A shading point of a path: the hit, the normal facing the ray, the
/// offset origin of rays leaving it, the path throughput, the BRDF and the
/// bounce.
#[derive(Clone, Copy)]
struct Shading<'h> {
    hit: &'h Hit,
    n: Vec3,
    p: Vec3,
    beta: Vec3,
    brdf: Vec3,
    depth: u32,
}

/// A scene prepared for path tracing.
pub struct PathTracer<'a> {
    scene: &'a Scene,
    tracer: Tracer,
    shade: Vec<TriShade>,
    emitters: Option<Emitters>,
    /// Light sources left out as negligible ([`PathTracer::skip_sources`]).
    skipped: Skipped,
    /// The scene's environment map, importance-sampled (None without one).
    environment: Option<EnvironmentSampler>,
    /// `Scene::lights`, each with where it can reach (one slice to walk at
    /// every shading point).
    lights: Vec<(&'a Light, LightReach)>,
    /// Whether emission seen from the query point counts (false when the
    /// renderer draws the emitters' direct light per frame).
    emission_at_query: bool,
}

/// Light sources a path tracer leaves out.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Skipped {
    /// Punctual lights by index in `Scene::lights`.
    pub punctual: Vec<bool>,
    /// The emissive triangles (emission hits and their light sampling).
    pub emissive: bool,
}

impl<'a> PathTracer<'a> {
    /// The scene traced.
    pub(crate) fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// Builds the BVH and, only if the scene has emissive triangles, the
    /// light-sampling distribution.
    pub fn new(scene: &'a Scene) -> Result<PathTracer<'a>> {
        check_textures(scene)?;
        let mut tracer = Tracer::new(scene)?;
        let shade = shade_table(scene, &tracer)?;
        tracer.set_materials(|g| shade[g as usize].material);
        let emitters = if scene.has_emissive_triangles() {
            Emitters::new(scene, &tracer, &shade)
        } else {
            None
        };
        Ok(PathTracer {
            scene,
            tracer,
            shade,
            emitters,
            skipped: Skipped::default(),
            environment: scene
                .bake
                .environment_map
                .clone()
                .and_then(EnvironmentSampler::new),
            lights: scene
                .lights
                .iter()
                .map(|l| (l, LightReach::new(l)))
                .collect(),
            emission_at_query: true,
        })
    }

    /// Leaves what the query point sees of the emitters directly to the
    /// renderer when `plan` draws them per frame (as punctual lights'
    /// direct light always is); light they send after a bounce still counts.
    pub fn leave_to_renderer(&mut self, plan: &EmitterPlan) {
        self.emission_at_query = !plan.is_per_frame();
    }

    /// Leaves out the light sources `skipped` names (a negligible source
    /// under a target error, [`crate::adaptive`]); the environment is left
    /// out by zeroing [`PathParams::environment`].
    pub(crate) fn skip_sources(&mut self, skipped: Skipped) {
        self.skipped = skipped;
    }

    /// The emitters, unless they are skipped.
    fn active_emitters(&self) -> Option<&Emitters> {
        self.emitters.as_ref().filter(|_| !self.skipped.emissive)
    }

    /// The environment map's sampler, when the scene has a map that is not black.
    pub fn environment_map(&self) -> Option<&EnvironmentSampler> {
        self.environment.as_ref()
    }

    /// Turns the environment map's light sampling on or off (off: found by
    /// BSDF sampling only, for measuring what importance sampling gains).
    pub fn set_environment_importance(&mut self, on: bool) {
        if let Some(e) = &mut self.environment {
            e.importance = on;
        }
    }

    /// The ray tracer.
    pub fn tracer(&self) -> &Tracer {
        &self.tracer
    }

    /// Number of emissive triangles sampled (0 when none: no setup was made).
    pub fn emissive_triangle_count(&self) -> usize {
        self.emitters.as_ref().map_or(0, |e| e.ids.len())
    }

    /// Bytes held by the BVH and the light-sampling tables.
    pub fn memory_bytes(&self) -> usize {
        self.tracer.memory_bytes()
            + self.shade.len() * std::mem::size_of::<TriShade>()
            + self.emitters.as_ref().map_or(0, |e| {
                e.dist.memory_bytes() + e.ids.len() * 4 + e.area_pdf.len() * 4
            })
            + self
                .environment
                .as_ref()
                .map_or(0, |e| e.memory_bytes() + e.map().memory_bytes())
    }

    /// Radiance arriving at `origin` from the unit direction `dir` (i.e. `L(origin, dir)`
    /// for light travelling along `−dir`), and what the first segment hit.
    pub fn incoming(
        &self,
        origin: Vec3,
        dir: Vec3,
        params: &PathParams,
        rng: &mut Rng,
        stats: &mut TraceStats,
    ) -> (Vec3, FirstHit) {
        self.incoming_accounted(origin, dir, None, params, rng, stats, &mut NoAccount)
    }

    /// [`PathTracer::incoming`] for a query direction drawn with
    /// solid-angle density `query_pdf` while the environment map is also
    /// sampled at the query point ([`PathTracer::sample_environment_at`]):
    /// the map seen directly is then MIS-weighted against that sample. Tells
    /// `acc` which source and bounce each contribution comes from and where
    /// the time goes ([`crate::effects`]); accounting changes neither the
    /// random numbers nor the result.
    #[allow(clippy::too_many_arguments)]
    pub fn incoming_accounted<A: PathAccount>(
        &self,
        origin: Vec3,
        dir: Vec3,
        query_pdf: Option<f32>,
        params: &PathParams,
        rng: &mut Rng,
        stats: &mut TraceStats,
        acc: &mut A,
    ) -> (Vec3, FirstHit) {
        let mut radiance = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut o = origin;
        let mut d = dir;
        // Solid-angle pdf of the BSDF sample that chose `d` (None: not a BSDF sample).
        let mut bsdf_pdf: Option<f32> = None;
        let mut first = FirstHit::Miss;
        // The triangle the ray leaves (never hit again: see `Tracer::closest_hit_from`).
        let mut from: Option<u32> = None;
        let mut depth = 0u32;
        loop {
            stats.closest_rays += 1;
            acc.start();
            let found = self.tracer.closest_hit_from(o, d, f32::INFINITY, from);
            acc.stop(Work::Continuation { bounce: depth + 1 });
            let Some(hit) = found else {
                let pdf = if depth == 0 { query_pdf } else { bsdf_pdf };
                self.add_miss(d, pdf, beta, depth, params, &mut radiance, acc);
                break;
            };
            let m = self.hit_material(&hit);
            let lit_side = hit.front || m.double_sided;
            if depth == 0 {
                first = if lit_side {
                    FirstHit::Front
                } else {
                    FirstHit::Back
                };
            }
            if !lit_side {
                break;
            }
            let n = if hit.front { hit.normal } else { -hit.normal };
            if m.is_emissive() && (depth > 0 || self.emission_at_query) {
                self.add_emission(&hit, n, d, bsdf_pdf, beta, depth, &mut radiance, acc);
            }
            if depth >= params.max_bounces {
                break;
            }
            let albedo = self.albedo(&hit);
            if albedo.max_element() <= 0.0 {
                break;
            }
            let p = offset_ray_origin(hit.point, n);
            let brdf = albedo * FRAC_1_PI;
            let at = Shading {
                hit: &hit,
                n,
                p,
                beta,
                brdf,
                depth,
            };
            self.add_light_samples(&at, rng, stats, &mut radiance, acc);
            let Some((nd, pdf)) = self.scatter(n, albedo, &mut beta, &mut depth, params, rng)
            else {
                break;
            };
            bsdf_pdf = Some(pdf);
            o = p;
            d = nd;
            from = Some(hit.global);
        }
        (radiance, first)
    }

    /// What a ray that found nothing adds: the uniform environment, and the
    /// map MIS-weighted against the density `pdf` that chose `d`.
    #[allow(clippy::too_many_arguments)]
    fn add_miss<A: PathAccount>(
        &self,
        d: Vec3,
        pdf: Option<f32>,
        beta: Vec3,
        depth: u32,
        params: &PathParams,
        radiance: &mut Vec3,
        acc: &mut A,
    ) {
        *radiance += beta * params.environment;
        acc.light(Source::Environment, depth, beta * params.environment);
        if let Some(env) = &self.environment {
            let l = beta * env.radiance(d) * environment_weight(env, pdf, d);
            *radiance += l;
            acc.light(Source::Environment, depth, l);
        }
    }

    /// The emission of an emissive surface hit along `d`, MIS-weighted
    /// against the emitter sample when a BSDF sample (`bsdf_pdf`) chose `d`.
    #[allow(clippy::too_many_arguments)]
    fn add_emission<A: PathAccount>(
        &self,
        hit: &Hit,
        n: Vec3,
        d: Vec3,
        bsdf_pdf: Option<f32>,
        beta: Vec3,
        depth: u32,
        radiance: &mut Vec3,
        acc: &mut A,
    ) {
        let Some(em) = self.active_emitters() else {
            return;
        };
        let le = self.emission(hit.global, hit.bary);
        let weight = match bsdf_pdf {
            None => 1.0,
            Some(pb) => {
                let cos_l = n.dot(-d).abs().max(1e-12);
                let pl = em.area_pdf[hit.global as usize] * hit.t * hit.t / cos_l;
                power_heuristic(pb, pl)
            }
        };
        *radiance += beta * le * weight;
        acc.light(Source::Emissive, depth, beta * le * weight);
    }

    /// Next-event estimation at a shading point: every punctual light, then
    /// one emitter sample and one environment-map sample.
    fn add_light_samples<A: PathAccount>(
        &self,
        at: &Shading,
        rng: &mut Rng,
        stats: &mut TraceStats,
        radiance: &mut Vec3,
        acc: &mut A,
    ) {
        let _nee = stages::enter(Stage::Nee);
        let Shading {
            hit,
            n,
            p,
            beta,
            brdf,
            depth,
        } = *at;
        for (li, &(light, ref reach)) in self.lights.iter().enumerate() {
            if self.skipped.punctual.get(li).copied().unwrap_or(false) {
                continue;
            }
            acc.start();
            if let Some((e, cos)) = self.punctual(light, reach, hit, n, p, stats) {
                *radiance += beta * brdf * e * cos;
                acc.light(Source::Punctual(li), depth + 1, beta * brdf * e * cos);
            }
            acc.stop(Work::Punctual { light: li });
        }
        if let Some(em) = self.active_emitters() {
            acc.start();
            let l = beta * brdf * self.sample_emitter(em, at, rng, stats);
            acc.stop(Work::Emissive);
            *radiance += l;
            acc.light(Source::Emissive, depth + 1, l);
        }
        if let Some(env) = self.environment.as_ref().filter(|e| e.importance) {
            acc.start();
            let l = beta * brdf * self.sample_environment(env, at, rng, stats);
            acc.stop(Work::Environment);
            *radiance += l;
            acc.light(Source::Environment, depth + 1, l);
        }
    }

    /// The cosine-weighted BSDF sample leaving a surface of normal `n`, then
    /// Russian roulette: the new direction and its solid-angle pdf (`beta`
    /// and `depth` updated), or `None` when the path ends there.
    fn scatter(
        &self,
        n: Vec3,
        albedo: Vec3,
        beta: &mut Vec3,
        depth: &mut u32,
        params: &PathParams,
        rng: &mut Rng,
    ) -> Option<(Vec3, f32)> {
        let _sampling = stages::enter(Stage::Sampling);
        let nd = cosine_hemisphere(n, rng.next_f32(), rng.next_f32());
        let cos = nd.dot(n);
        if cos <= 0.0 {
            return None;
        }
        *beta *= albedo;
        *depth += 1;
        if *depth >= params.rr_start_bounce {
            let q = beta.max_element().min(0.95);
            if q.is_nan() || q <= 0.0 || rng.next_f32() >= q {
                return None;
            }
            *beta /= q;
        }
        if *depth >= params.max_bounces && !self.found_without_scattering(params) {
            // The next segment could only add what a ray finds without
            // scattering, and there is none: skip its ray.
            return None;
        }
        Some((nd, cos * FRAC_1_PI))
    }

    /// Whether a ray can find light without scattering (emission, the
    /// environment): if not, the segment after the last bounce is not traced.
    /// A new light source found by hitting or missing must be added here.
    fn found_without_scattering(&self, params: &PathParams) -> bool {
        self.active_emitters().is_some()
            || params.environment.max_element() > 0.0
            || self.environment.is_some()
    }
}

/// Veach's power heuristic (β = 2) for the strategy with pdf `a` against `b`.
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}
