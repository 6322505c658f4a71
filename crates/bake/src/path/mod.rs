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

use std::f32::consts::FRAC_1_PI;

use glam::{Vec2, Vec3};
use ivg_scene::{EmitterPlan, Light, LightKind, Material, Scene};

use crate::effects::{NoAccount, PathAccount, Source, Work};
use crate::error::{BakeError, Result};
use crate::sampling::EnvironmentSampler;
use crate::sampling::{Distribution, Rng, cosine_hemisphere, uniform_triangle};
use crate::stages::{self, Stage};
use crate::trace::{Hit, Tracer, offset_ray_origin};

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

/// Emissive triangles, sampled by power. Built only when the scene has any.
struct Emitters {
    dist: Distribution,
    /// Global ids in distribution order.
    ids: Vec<u32>,
    /// Area-measure pdf of each global id when sampled (0 for non-emitters).
    area_pdf: Vec<f32>,
}

/// Refuses a material whose texture does not exist or whose texels do not
/// match its size.
fn check_textures(scene: &Scene) -> Result<()> {
    for m in &scene.materials {
        for (what, t) in [
            ("base colour", m.base_color_texture),
            ("emission", m.emission_texture),
        ] {
            let Some(t) = t else { continue };
            let ok = scene.textures.get(t).is_some_and(|tex| {
                tex.width > 0
                    && tex.height > 0
                    && tex.rgba8.len() as u64 >= 4 * u64::from(tex.width) * u64::from(tex.height)
            });
            if !ok {
                return Err(BakeError::Geometry(format!(
                    "material `{}`: {what} texture {t} does not exist or its texels do not match its size",
                    m.name
                )));
            }
        }
    }
    Ok(())
}

/// The shading data of each of the tracer's triangles, refusing a material
/// index the scene does not have.
fn shade_table(scene: &Scene, tracer: &Tracer) -> Result<Vec<TriShade>> {
    let mut shade = Vec::with_capacity(tracer.triangle_count());
    for p in tracer.prims() {
        let object = &scene.objects[p.object as usize];
        let mesh = &object.mesh;
        let material = mesh
            .material_ids
            .get(p.triangle as usize)
            .copied()
            .unwrap_or(0);
        if material as usize >= scene.materials.len() {
            return Err(BakeError::Geometry(format!(
                "object `{}`: triangle {} uses material {material}, but the scene has {}",
                object.name,
                p.triangle,
                scene.materials.len()
            )));
        }
        shade.push(TriShade {
            material,
            object: p.object,
            vertices: mesh.triangles[p.triangle as usize],
        });
    }
    Ok(shade)
}

impl Emitters {
    /// The power distribution over the emissive triangles (power = emission
    /// sum × area × sides) and each one's area pdf; `None` when none has
    /// positive finite power.
    fn new(scene: &Scene, tracer: &Tracer, shade: &[TriShade]) -> Option<Emitters> {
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

/// Per-triangle shading data, indexed by global triangle id.
#[derive(Clone, Copy, Debug)]
struct TriShade {
    material: u32,
    /// Object index and the triangle's vertex indices, for UVs.
    object: u32,
    vertices: [u32; 3],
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

/// Where a punctual light can be non-zero, conservatively: a cheap test
/// that spares [`Light::incident`] (two cosines for a spot) at the shading
/// points it would give exactly zero anyway, which for a narrow spot is most
/// of them. It never excludes a point the light reaches, so results are
/// unchanged: the cone is widened by `MARGIN` in cosine and the range by
/// `MARGIN` relative, far above the f32 rounding of either formula.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct LightReach {
    /// A spot's `cos(outer cone) − MARGIN` when positive (narrower than a
    /// hemisphere), else `None`: no cone test.
    cos_outer: Option<f32>,
    /// `(range · (1 + MARGIN))²` of a positional light with a range.
    range2: Option<f32>,
}

impl LightReach {
    const MARGIN: f32 = 1e-4;

    /// The reach of `light`; no test at all unless its colour and intensity
    /// are finite (`0 · ∞` would not be zero).
    fn new(light: &Light) -> LightReach {
        if !(light.is_positional() && light.color.is_finite() && light.intensity.is_finite()) {
            return LightReach::default();
        }
        let cos_outer = match light.kind {
            LightKind::Spot {
                outer_cone_angle, ..
            } => Some(outer_cone_angle.cos() - Self::MARGIN).filter(|&c| c > 0.0),
            _ => None,
        };
        let range2 = light
            .range
            .filter(|&r| r > 0.0)
            .map(|r| (r * (1.0 + Self::MARGIN)).powi(2))
            .filter(|r2| r2.is_finite());
        LightReach { cos_outer, range2 }
    }

    /// Whether `light` certainly gives `point` no light: outside its range
    /// or its cone (`s < c·d` for `s` the distance along the axis, as
    /// `s < 0 ∨ s² < c²·d²`, without a square root).
    #[inline]
    fn excludes(&self, light: &Light, point: Vec3) -> bool {
        let v = point - light.position;
        let d2 = v.length_squared();
        if self.range2.is_some_and(|r2| d2 > r2) {
            return true;
        }
        self.cos_outer.is_some_and(|c| {
            let s = light.direction.dot(v);
            s < 0.0 || s * s < c * c * d2
        })
    }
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
pub struct Skipped {
    /// Punctual lights by index in `Scene::lights`.
    pub punctual: Vec<bool>,
    /// The emissive triangles (emission hits and their light sampling).
    pub emissive: bool,
}

impl<'a> PathTracer<'a> {
    /// Builds the BVH and, only if the scene has emissive triangles, the
    /// light-sampling distribution.
    pub fn new(scene: &'a Scene) -> Result<PathTracer<'a>> {
        check_textures(scene)?;
        let tracer = Tracer::new(scene)?;
        let shade = shade_table(scene, &tracer)?;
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

    /// Whether `hit` is on a lit side: a front face, or either face of a
    /// double-sided material ([`FirstHit`]).
    pub(crate) fn lit_side(&self, hit: &Hit) -> bool {
        hit.front || self.material(hit.global).double_sided
    }

    fn material(&self, g: u32) -> &Material {
        &self.scene.materials[self.shade[g as usize].material as usize]
    }

    fn uv(&self, g: u32, bary: Vec2) -> Option<Vec2> {
        let s = &self.shade[g as usize];
        let uvs = self.scene.objects[s.object as usize].mesh.uvs.as_ref()?;
        let [a, b, c] = s
            .vertices
            .map(|i| uvs.get(i as usize).copied().unwrap_or(Vec2::ZERO));
        Some(a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y)
    }

    /// `factor` times `texture` at the hit's UV; the UV is interpolated
    /// only for a texture that exists (most surfaces have none).
    fn textured(&self, factor: Vec3, texture: Option<usize>, g: u32, bary: Vec2) -> Vec3 {
        let Some(tex) = texture.and_then(|t| self.scene.textures.get(t)) else {
            return factor;
        };
        self.uv(g, bary)
            .map_or(factor, |uv| factor * tex.sample(uv).truncate())
    }

    fn albedo(&self, hit: &Hit) -> Vec3 {
        let m = self.material(hit.global);
        self.textured(m.base_color, m.base_color_texture, hit.global, hit.bary)
    }

    fn emission(&self, g: u32, bary: Vec2) -> Vec3 {
        let m = self.material(g);
        self.textured(m.emission, m.emission_texture, g, bary)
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
            let m = self.material(hit.global);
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

    /// Irradiance `E` and cosine of punctual `light` at a shading point
    /// (normal `n`, shadow rays from `p`), `None` when it faces away, is
    /// dark (outside its `reach` or not) or is occluded.
    fn punctual(
        &self,
        light: &Light,
        reach: &LightReach,
        hit: &Hit,
        n: Vec3,
        p: Vec3,
        stats: &mut TraceStats,
    ) -> Option<(Vec3, f32)> {
        if reach.excludes(light, hit.point) {
            return None;
        }
        let (e, wl, _) = light.incident(hit.point);
        let cos = n.dot(wl);
        if cos <= 0.0 || e.max_element() <= 0.0 {
            return None;
        }
        stats.shadow_rays += 1;
        let tmax = if matches!(light.kind, LightKind::Directional) {
            f32::INFINITY
        } else {
            (light.position - p).length()
        };
        (!self.tracer.occluded_from(p, wl, tmax, Some(hit.global))).then_some((e, cos))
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

    /// One MIS-weighted light sample of the emissive triangles at shading
    /// point `at` (rays from its offset origin `p`, normal `n`): returns `Le · cos · w / pdf`
    /// (the BRDF is applied by the caller).
    fn sample_emitter(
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
    fn sample_environment(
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
fn environment_weight(env: &EnvironmentSampler, bsdf_pdf: Option<f32>, d: Vec3) -> f32 {
    match bsdf_pdf {
        Some(pb) if env.importance => power_heuristic(pb, env.pdf(d)),
        _ => 1.0,
    }
}

/// Veach's power heuristic (β = 2) for the strategy with pdf `a` against `b`.
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// A short summary of the lights a scene's bake simulates, e.g.
/// `"punctual NEE: 1 spot; emissive triangles: none; environment: off"`.
pub(crate) fn effects_summary(
    lights: &[Light],
    emissive_triangles: usize,
    environment: Vec3,
) -> String {
    let (mut point, mut spot, mut dir) = (0, 0, 0);
    for l in lights {
        match l.kind {
            LightKind::Point => point += 1,
            LightKind::Spot { .. } => spot += 1,
            LightKind::Directional => dir += 1,
        }
    }
    let mut parts = Vec::new();
    for (n, what) in [(point, "point"), (spot, "spot"), (dir, "directional")] {
        if n > 0 {
            parts.push(format!("{n} {what}"));
        }
    }
    let punctual = if parts.is_empty() {
        "none".to_string()
    } else {
        parts.join(", ")
    };
    let emissive = if emissive_triangles == 0 {
        "none".to_string()
    } else {
        format!("{emissive_triangles} (power-sampled, MIS)")
    };
    let env = if environment.max_element() > 0.0 {
        format!(
            "uniform {:.4} {:.4} {:.4}",
            environment.x, environment.y, environment.z
        )
    } else {
        "off".to_string()
    };
    format!("punctual NEE: {punctual}; emissive triangles: {emissive}; environment: {env}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{Rng, uniform_sphere};

    /// A light's reach excludes only points it gives exactly zero, also
    /// right at the edge of its cone and range, and most points outside.
    #[test]
    fn light_reach_excludes_only_unlit_points() {
        let mut spot = Light::point("s", Vec3::new(0.5, 3.0, -1.0), Vec3::ONE, 300.0);
        spot.kind = LightKind::Spot {
            inner_cone_angle: 0.3,
            outer_cone_angle: 0.45,
        };
        spot.direction = Vec3::new(0.6, -1.0, 0.2).normalize();
        spot.range = Some(4.0);
        let reach = LightReach::new(&spot);
        let mut rng = Rng::new(5);
        let (mut excluded, mut lit) = (0, 0);
        for i in 0..200_000 {
            let d = uniform_sphere(rng.next_f32(), rng.next_f32());
            // Every other point on the cone's edge or the range's, give or
            // take a few ulps, where rounding decides.
            let (d, r) = if i % 2 == 0 {
                let t = (d - spot.direction * d.dot(spot.direction)).normalize_or(Vec3::X);
                let a = 0.45 + (rng.next_f32() - 0.5) * 1e-5;
                (spot.direction * a.cos() + t * a.sin(), 4.0 * rng.next_f32())
            } else {
                (d, 4.0 + (rng.next_f32() - 0.5) * 1e-3)
            };
            let point = spot.position + d * r;
            let e = spot.incident(point).0;
            if reach.excludes(&spot, point) {
                excluded += 1;
                assert_eq!(e, Vec3::ZERO, "{point}");
            } else if e.max_element() > 0.0 {
                lit += 1;
            }
        }
        assert!(
            excluded > 50_000 && lit > 10_000,
            "{excluded} excluded, {lit} lit"
        );
        // No cone test for a cone as wide as a hemisphere, none for a point
        // light without a range.
        spot.kind = LightKind::Spot {
            inner_cone_angle: 1.0,
            outer_cone_angle: std::f32::consts::FRAC_PI_2,
        };
        assert_eq!(LightReach::new(&spot).cos_outer, None);
        let point = Light::point("p", Vec3::ZERO, Vec3::ONE, 1.0);
        assert_eq!(LightReach::new(&point), LightReach::default());
    }
}
