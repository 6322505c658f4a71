//! Probe points on the surfaces the grids light, and the reference
//! irradiance at each, path-traced in two independent halves.
//!
//! Probes: `N` points drawn by area over the triangles of every object that
//! has a grid or a surface bake (the surfaces whose indirect light is
//! baked). With [`ProbeSettings::min_per_object`] `M > 0` they are drawn
//! per object instead, over every object that has a surface bake or has or
//! reads a grid (a prop reads the 3D grid that encloses it,
//! `ivg_grid::assign`): object `o` with area share
//! `W_o` gets `n_o = max(M, round(N·W_o))` probes drawn by area within it,
//! and the whole's figures weigh its probes by `W_o / n_o`
//! ([`ivg_measure::Strata`]), so a statue with 2% of the area gets an
//! interval of its own while the overall figure stays area-weighted.
//! Probe `i` uses its own RNG stream
//! `Rng::for_item(seed, PROBE_GROUP, i)`: pick a triangle with probability
//! ∝ area, a uniform point on it, and its shading normal (the mesh's vertex
//! normals interpolated, turned to the side of the geometric normal it is
//! nearest; the geometric normal where a mesh has none). A point inside
//! closed geometry is drawn again: one where more than the bake's back-face
//! threshold of [`BURIED_TEST_RAYS`] fixed cosine-distributed directions
//! first hit a back face (the floor under a box, a ceiling behind a lamp's
//! back), and so is a point *covered* by another object in contact: more
//! than [`COVERED_SHARE`] of those directions meet another object within
//! [`CONTACT`] of the scene's scale (the floor under a statue's base, the
//! base's underside on the floor). No camera sees such a point, a grid
//! vertex there would be invalid, and its error would weigh in the figures
//! like that of a visible wall: in the Mediterranean room 22 covered floor
//! probes of 946 under the statues held 76% of the floor's squared error
//! (the grid reads 0.87 there, the truth 0).
//! With a camera, only points that camera sees are kept (front-facing and
//! unoccluded). Both are rejection sampling with at most 1024 tries per
//! probe; [`ProbeSet::buried`] counts the buried draws.
//!
//! Reference at a probe `(p, n)` with geometric normal `g`: the irradiance the
//! grid lookup is meant to reproduce there, with the bake's light split
//! (punctual lights' direct light at `p` excluded, emission and environment
//! seen from `p` included unless the emitters are drawn per frame, light
//! after ≥ 1 bounce included):
//!
//! ```text
//! E(p, n) = ∫_{ω·n > 0} L_in(p, ω) (ω · n) dω  ≈  (π / M) Σ_j L_in(p, ω_j),   ω_j ~ cos θ / π
//! ```
//!
//! with `M` paths per half from [`PathTracer::incoming`] at `p` offset along
//! `g` (the robust offset of rays leaving a surface); directions below the surface (`ω·g ≤ 0`,
//! possible where `n ≠ g`) see the surface itself and count as zero. The
//! directions are a digitally shifted Sobol set warped to the cosine
//! hemisphere (stratified, unbiased); the two halves draw their shifts and
//! path continuations from different streams (`REFERENCE_GROUP + h`), so
//! they are independent as the estimator requires.

use std::f32::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::{Vec2, Vec3};
use ivg_measure::{ReferenceHalves, Strata};
use ivg_scene::{Camera, Scene};
use rayon::prelude::*;

use crate::error::{BakeError, Result};
use crate::path::{PathParams, PathTracer, TraceStats};
use crate::sampling::{Distribution, Rng, SphereSequence, cosine_hemisphere, uniform_triangle};
use crate::settings::BakeSettings;
use crate::trace::offset_ray_origin;
pub use ivg_grid::Probe;

/// RNG group of probe placement (grids use their index, pixels `u64::MAX`).
const PROBE_GROUP: u64 = u64::MAX - 1;
/// RNG groups of the reference halves: `REFERENCE_GROUP + h`, h ∈ {0, 1}.
const REFERENCE_GROUP: u64 = u64::MAX - 3;
/// Rejection tries per probe.
const VISIBILITY_TRIES: u32 = 1024;
/// Directions of the test for points inside closed geometry.
pub const BURIED_TEST_RAYS: u32 = 32;
/// Contact distance of the covered test, as a share of the scene's scale.
pub const CONTACT: f32 = 0.01;
/// Share of the test's directions that must meet another object within the
/// contact distance for a point to count as covered.
pub const COVERED_SHARE: f32 = 0.75;

/// Where probes go and how well their reference is traced.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSettings {
    /// Number of probes (≥ 1).
    pub count: usize,
    /// Seed of probe placement and of the reference halves.
    pub seed: u64,
    /// Reference paths per probe in each half (≥ 1).
    pub paths_per_half: u32,
    /// Keep only points this camera sees.
    pub visible_from: Option<Camera>,
    /// Probes at least on every object that has or reads a grid, drawn per
    /// object (module doc); 0 draws all `count` by area over the gridded
    /// objects together.
    pub min_per_object: usize,
}

impl ProbeSettings {
    /// 4096 probes by area, and at least 512 on every object that has or
    /// reads a grid; 256 paths per half.
    pub const fn standard() -> ProbeSettings {
        ProbeSettings {
            count: 4096,
            seed: 0x1D6_ACC,
            paths_per_half: 256,
            visible_from: None,
            min_per_object: 512,
        }
    }

    fn validate(&self) -> Result<()> {
        if self.min_per_object > 1 << 20 {
            return Err(BakeError::InvalidSetting {
                setting: "min_probes",
                message: format!("{} must be at most 1048576", self.min_per_object),
            });
        }
        if self.count == 0 || self.count > 1 << 24 {
            return Err(BakeError::InvalidSetting {
                setting: "probes",
                message: format!("{} must be in 1..=16777216", self.count),
            });
        }
        if self.paths_per_half == 0 {
            return Err(BakeError::InvalidSetting {
                setting: "paths_per_half",
                message: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// Probes and their two-half reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSet {
    /// The probes (with [`ProbeSettings::min_per_object`], object by object
    /// in scene order).
    pub probes: Vec<Probe>,
    /// Reference irradiance (RGB) per probe, two independent halves, with
    /// the strata the probes were drawn in.
    pub reference: ReferenceHalves,
    /// Rays traced for the reference.
    pub rays: u64,
    /// Draws rejected because they lay inside closed geometry or were
    /// covered by another object in contact (module doc).
    pub buried: u64,
    /// Wall-clock seconds of placement and reference.
    pub seconds: f64,
}

/// Probe placement and reference tracing on one scene (BVH built once).
pub struct Instrument<'a> {
    scene: &'a Scene,
    tracer: PathTracer<'a>,
    params: PathParams,
    backface_threshold: f32,
    /// Which objects have or read a grid (by scene index).
    lit: Vec<bool>,
}

impl<'a> Instrument<'a> {
    /// Prepares `scene` (its full geometry: the truth) with the bake's path
    /// settings (bounces, Russian roulette, environment).
    pub fn new(scene: &'a Scene, bake: &BakeSettings) -> Result<Instrument<'a>> {
        bake.validate()?;
        let mut tracer = PathTracer::new(scene)?;
        tracer.leave_to_renderer(&bake.emitter_plan(scene));
        let layouts = crate::grid_layouts(scene, bake)?;
        Ok(Instrument {
            scene,
            tracer,
            params: bake.path_params(),
            backface_threshold: bake.backface_threshold,
            lit: lit_objects(scene, &layouts),
        })
    }

    /// Places probes and traces their reference (module doc).
    pub fn probe_set(&self, settings: &ProbeSettings) -> Result<ProbeSet> {
        self.probe_set_with_progress(settings, &|_, _| {})
    }

    /// [`Instrument::probe_set`], calling `progress(done, total)` as the
    /// reference is traced (`total` = twice the probes: both halves).
    pub fn probe_set_with_progress(
        &self,
        settings: &ProbeSettings,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<ProbeSet> {
        settings.validate()?;
        let start = Instant::now();
        let plan = self.plan(settings)?;
        let (probes, buried) = self.place(settings, &plan)?;
        let done = AtomicU64::new(0);
        let tick = || {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d.is_multiple_of(64) || d == 2 * probes.len() as u64 {
                progress(d, 2 * probes.len() as u64);
            }
        };
        let (first, r1) = self.reference(&probes, settings, 0, &tick);
        let (second, r2) = self.reference(&probes, settings, 1, &tick);
        Ok(ProbeSet {
            probes,
            reference: ReferenceHalves::new(first, second).with_strata(plan.strata()),
            rays: r1 + r2,
            buried,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Global triangle ids and areas of each object (by scene index) that
    /// `keep` accepts.
    fn object_triangles(&self, keep: impl Fn(usize) -> bool) -> Vec<(Vec<u32>, Vec<f64>)> {
        let tracer = self.tracer.tracer();
        let mut out = vec![(Vec::new(), Vec::new()); self.scene.objects.len()];
        for (g, prim) in tracer.prims().iter().enumerate() {
            let o = prim.object as usize;
            if !keep(o) {
                continue;
            }
            let [a, b, c] = tracer.corners(g as u32);
            let area = 0.5 * f64::from((b - a).cross(c - a).length());
            if area > 0.0 && area.is_finite() {
                out[o].0.push(g as u32);
                out[o].1.push(area);
            }
        }
        out
    }

    /// Where the probes go (module doc): one stratum over the gridded
    /// objects, or one per object that has or reads a grid.
    fn plan(&self, settings: &ProbeSettings) -> Result<Placement> {
        let none = || BakeError::InvalidSetting {
            setting: "probes",
            message: "no object with a grid has a triangle of non-zero area to place probes on"
                .into(),
        };
        if settings.min_per_object == 0 {
            let per_object = self.object_triangles(|o| self.scene.objects[o].bakes());
            let (ids, areas): (Vec<u32>, Vec<f64>) = per_object
                .into_iter()
                .flat_map(|(ids, areas)| ids.into_iter().zip(areas))
                .unzip();
            let dist = Distribution::new(&areas).ok_or_else(none)?;
            let total = areas.iter().sum();
            return Ok(Placement {
                strata: vec![Stratum {
                    object: None,
                    ids,
                    dist,
                    probes: settings.count,
                    area: total,
                }],
            });
        }
        let per_object = self.object_triangles(|o| self.lit[o]);
        let total: f64 = per_object.iter().flat_map(|(_, a)| a).sum();
        let strata: Vec<Stratum> = per_object
            .into_iter()
            .enumerate()
            .filter_map(|(o, (ids, areas))| {
                let dist = Distribution::new(&areas)?;
                let area: f64 = areas.iter().sum();
                let by_area = (settings.count as f64 * area / total).round() as usize;
                Some(Stratum {
                    object: Some(o),
                    ids,
                    dist,
                    probes: by_area.max(settings.min_per_object),
                    area,
                })
            })
            .collect();
        if strata.is_empty() {
            return Err(none());
        }
        Ok(Placement { strata })
    }

    /// The probes and how many draws were buried.
    fn place(&self, settings: &ProbeSettings, plan: &Placement) -> Result<(Vec<Probe>, u64)> {
        let slots: Vec<&Stratum> = plan
            .strata
            .iter()
            .flat_map(|s| std::iter::repeat_n(s, s.probes))
            .collect();
        let placed: Vec<(Option<Probe>, u64)> = slots
            .par_iter()
            .enumerate()
            .map(|(i, stratum)| {
                let mut rng = Rng::for_item(settings.seed, PROBE_GROUP, i as u64);
                let mut buried = 0;
                let probe = (0..VISIBILITY_TRIES).find_map(|_| {
                    let g = stratum.ids[stratum.dist.sample(rng.next_f32())];
                    let bary = uniform_triangle(rng.next_f32(), rng.next_f32());
                    let probe = self.probe_on(g, bary);
                    if self.buried(&probe) {
                        buried += 1;
                        return None;
                    }
                    match &settings.visible_from {
                        Some(camera) if !self.sees(camera, &probe, g) => None,
                        _ => Some(probe),
                    }
                });
                (probe, buried)
            })
            .collect();
        let buried = placed.iter().map(|p| p.1).sum();
        let wanted = slots.len();
        let probes: Vec<Probe> = placed.into_iter().filter_map(|p| p.0).collect();
        if probes.len() < wanted {
            let seen = if settings.visible_from.is_some() {
                " the camera sees"
            } else {
                ""
            };
            return Err(BakeError::InvalidSetting {
                setting: "probes",
                message: format!(
                    "only {} of {} probes found a gridded surface{seen} outside closed geometry \
                     ({VISIBILITY_TRIES} tries each)",
                    probes.len(),
                    wanted
                ),
            });
        }
        Ok((probes, buried))
    }

    /// Whether no camera sees `probe` (module doc): of [`BURIED_TEST_RAYS`]
    /// fixed cosine-distributed directions, more than the back-face threshold
    /// first hit a back face (inside closed geometry), or more than
    /// [`COVERED_SHARE`] hit another object within [`CONTACT`] of the
    /// scene's scale (under a statue's base, or the base's underside on the
    /// floor).
    fn buried(&self, probe: &Probe) -> bool {
        let seq = SphereSequence::unshifted();
        let origin = offset_ray_origin(probe.point, probe.geometric_normal);
        let tracer = self.tracer.tracer();
        let contact = CONTACT * tracer.scale();
        let (mut back, mut covered) = (0u32, 0u32);
        for j in 0..BURIED_TEST_RAYS {
            let u = seq.point(j);
            let dir = cosine_hemisphere(probe.geometric_normal, u.x, u.y);
            let Some(hit) = tracer.closest_hit(origin, dir, f32::INFINITY) else {
                continue;
            };
            back += u32::from(!self.tracer.lit_side(&hit));
            let other = tracer.prims()[hit.global as usize].object as usize != probe.object;
            covered += u32::from(other && hit.t < contact);
        }
        let n = BURIED_TEST_RAYS as f32;
        back as f32 > self.backface_threshold * n || covered as f32 > COVERED_SHARE * n
    }

    /// The probe at barycentrics `bary` of global triangle `g`.
    fn probe_on(&self, g: u32, bary: Vec2) -> Probe {
        let tracer = self.tracer.tracer();
        let prim = tracer.prims()[g as usize];
        let [a, b, c] = tracer.corners(g);
        let w = Vec3::new(1.0 - bary.x - bary.y, bary.x, bary.y);
        let point = a * w.x + b * w.y + c * w.z;
        let geometric = (b - a).cross(c - a).normalize_or(Vec3::Y);
        let mesh = &self.scene.objects[prim.object as usize].mesh;
        let tri = mesh.triangles[prim.triangle as usize];
        let shading = tri
            .iter()
            .zip([w.x, w.y, w.z])
            .try_fold(Vec3::ZERO, |acc, (&v, wv)| {
                mesh.normals.get(v as usize).map(|n| acc + *n * wv)
            })
            .and_then(|n| n.try_normalize())
            .filter(|n| n.is_finite())
            .unwrap_or(geometric);
        // The lit side is the one the shading normal points to.
        let geometric = if shading.dot(geometric) < 0.0 {
            -geometric
        } else {
            geometric
        };
        Probe {
            point,
            normal: shading,
            geometric_normal: geometric,
            object: prim.object as usize,
        }
    }

    /// Whether `camera` sees `probe` (front-facing, first hit is triangle `g`
    /// or at the probe's distance).
    fn sees(&self, camera: &Camera, probe: &Probe, g: u32) -> bool {
        let to = probe.point - camera.position;
        let dist = to.length();
        let Some(dir) = to.try_normalize() else {
            return false;
        };
        if probe.geometric_normal.dot(dir) >= 0.0 || !camera_frustum_contains(camera, dir) {
            return false;
        }
        match self
            .tracer
            .tracer()
            .closest_hit(camera.position, dir, dist * 1.001)
        {
            Some(hit) => hit.global == g || hit.t >= dist * 0.999,
            None => true,
        }
    }

    /// Half `h` of the reference at every probe, and its ray count; `tick`
    /// after each probe.
    fn reference(
        &self,
        probes: &[Probe],
        settings: &ProbeSettings,
        h: u64,
        tick: &(dyn Fn() + Sync),
    ) -> (Vec<Vec3>, u64) {
        let results: Vec<(Vec3, u64)> = probes
            .par_iter()
            .enumerate()
            .map(|(i, probe)| {
                let mut rng = Rng::for_item(settings.seed, REFERENCE_GROUP + h, i as u64);
                let r = self.irradiance(probe, settings.paths_per_half, &mut rng);
                tick();
                r
            })
            .collect();
        let rays = results.iter().map(|r| r.1).sum();
        (results.into_iter().map(|r| r.0).collect(), rays)
    }

    /// `E(p, n)` from `m` cosine-distributed paths (module doc), and rays.
    fn irradiance(&self, probe: &Probe, m: u32, rng: &mut Rng) -> (Vec3, u64) {
        let seq = SphereSequence::new(rng);
        let origin = offset_ray_origin(probe.point, probe.geometric_normal);
        let mut stats = TraceStats::default();
        let mut sum = glam::DVec3::ZERO;
        for j in 0..m {
            let u = seq.point(j);
            let dir = cosine_hemisphere(probe.normal, u.x, u.y);
            if dir.dot(probe.geometric_normal) <= 0.0 {
                continue;
            }
            let (l, _) = self
                .tracer
                .incoming(origin, dir, &self.params, rng, &mut stats);
            if l.is_finite() {
                sum += l.as_dvec3();
            }
        }
        ((sum * f64::from(PI) / f64::from(m)).as_vec3(), stats.rays())
    }
}

/// Which objects have or read a grid among `layouts`: their own, or the 3D
/// grid that encloses them (the renderer's rule, `ivg_grid::assign`).
fn lit_objects(scene: &Scene, layouts: &[ivg_grid::GridLayout]) -> Vec<bool> {
    let objects: Vec<(&str, (Vec3, Vec3))> = scene
        .objects
        .iter()
        .map(|o| (o.name.as_str(), ivg_grid::world_bounds(o)))
        .collect();
    ivg_grid::grid_sources(&objects, layouts)
        .iter()
        .zip(&scene.objects)
        .map(|(s, o)| s.grid().is_some() || o.surface.is_some())
        .collect()
}

/// Where probes go: strata of triangles, each with its probe count.
struct Placement {
    strata: Vec<Stratum>,
}

/// One stratum: an object's triangles (or every gridded object's, for one
/// stratum over all), their area distribution and the probes drawn there.
struct Stratum {
    /// The object, for per-object strata.
    object: Option<usize>,
    ids: Vec<u32>,
    dist: Distribution,
    probes: usize,
    area: f64,
}

impl Placement {
    /// The estimator's strata: each probe's stratum and each stratum's area
    /// share (the default, one stratum, when there is only one).
    fn strata(&self) -> Strata {
        if self.strata.len() == 1 && self.strata[0].object.is_none() {
            return Strata::default();
        }
        let total: f64 = self.strata.iter().map(|s| s.area).sum();
        Strata {
            of_probe: (0..self.strata.len())
                .flat_map(|h| std::iter::repeat_n(h, self.strata[h].probes))
                .collect(),
            shares: self.strata.iter().map(|s| s.area / total).collect(),
        }
    }
}

/// Whether the unit world direction `dir` lies inside `camera`'s vertical
/// field of view and a square horizontal one of the same angle or wider
/// (its aspect ratio, 1 when the file fixes none).
fn camera_frustum_contains(camera: &Camera, dir: Vec3) -> bool {
    let local = camera.rotation.normalize().inverse() * dir;
    if local.z >= 0.0 {
        return false;
    }
    let tan = (camera.yfov * 0.5).tan();
    let aspect = camera.aspect_ratio.unwrap_or(1.0).max(1e-3);
    let (x, y) = (local.x / -local.z, local.y / -local.z);
    y.abs() <= tan && x.abs() <= tan * aspect
}
