//! The effect plan — what a bake and the renderer will simulate, decided
//! from the scene before any ray — and what each effect measurably
//! contributes and costs.
//!
//! **Plan** ([`EffectPlan::new`]): one [`PlanEntry`] per light source (each
//! punctual light; the emissive triangles; the environment), one per light
//! kind the scene lacks, the bounce depth, the 3D and 2D grids, and the
//! renderer passes the scene calls for (shadow pass, grid lookups, normal
//! maps, APO / atlas detail). Each entry has a [`Status`] — simulated,
//! absent, negligible or off — and says why. A target error
//! ([`crate::adaptive`]) may later mark a light source or the deepest
//! bounces negligible.
//!
//! **Accounting** ([`PathAccount`]): the path tracer
//! ([`crate::path::PathTracer::incoming_accounted`]) reports every
//! contribution with its [`Source`] and bounce, and brackets its work with
//! `start`/`stop`. Bounce `k` is light that scattered `k` times before it
//! reached the grid vertex: emission or environment seen by segment `k+1`,
//! or a light sample taken at scattering point `k`. Work is timed per
//! punctual light (its `incident` evaluation and shadow ray), for the
//! emissive triangles' light sampling (all of it, whatever the bounce) and
//! per bounce for the continuation rays (the closest-hit ray that finds
//! scattering point `k` counts for bounce `k`). [`NoAccount`] compiles all of
//! it away; [`TimedAccount`] fills an [`EffectAccount`]:
//!
//! ```text
//! energy[s]   = Σ_paths Σ_contributions of source s   (RGB sum, equal weight per path)
//! energy_b[k] = Σ_paths Σ_contributions of bounce k
//! seconds[w]  = Σ time between start and stop of work w
//! ```
//!
//! The bake accounts only the first replica of every
//! [`ACCOUNTED_VERTEX_STRIDE`]-th vertex of each grid (1/64 of a fixed-count
//! bake's paths; in an adaptive bake, of round 0's): shares are ratios, so
//! the subset is enough, and the clock reads that timing needs cost 2–3% of
//! the bake when every vertex's first replica was timed. **Table** ([`EffectTable`]): effect · share of energy · share of
//! time · status, sources and bounces as two groups each summing to ≤ 100%
//! (the time left over is shading and sampling).

use std::time::Instant;

use glam::Vec3;
use ivg_scene::{EmitterPlan, GridSpec, LightKind, Scene};

pub use crate::path::account::{NoAccount, PathAccount, Source, Work};
use crate::settings::BakeSettings;

/// The bake accounts the first replica of vertices `0, S, 2S, …` of each
/// grid, `S` this stride (see the module doc).
pub const ACCOUNTED_VERTEX_STRIDE: u64 = 8;

/// Energy and seconds by source and bounce (module doc), summable.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EffectAccount {
    /// Paths accounted.
    pub paths: u64,
    /// Energy per punctual light (index of `Scene::lights`).
    pub punctual_energy: Vec<f64>,
    /// Energy of the emissive triangles.
    pub emissive_energy: f64,
    /// Energy of the environment.
    pub environment_energy: f64,
    /// Energy per bounce (index = bounce).
    pub bounce_energy: Vec<f64>,
    /// Seconds per punctual light.
    pub punctual_seconds: Vec<f64>,
    /// Seconds of emissive light sampling.
    pub emissive_seconds: f64,
    /// Seconds of environment-map light sampling.
    pub environment_seconds: f64,
    /// Seconds of continuation rays per bounce (index = bounce).
    pub bounce_seconds: Vec<f64>,
    /// Seconds of whole paths.
    pub path_seconds: f64,
    /// Light samples taken of the emissive triangles.
    pub emissive_samples: u64,
    /// Shadow-ray evaluations per punctual light.
    pub punctual_samples: Vec<u64>,
}

fn add_at<T: Copy + Default + std::ops::AddAssign>(v: &mut Vec<T>, i: usize, x: T) {
    if v.len() <= i {
        v.resize(i + 1, T::default());
    }
    v[i] += x;
}

impl EffectAccount {
    /// Adds `o` into `self`.
    pub fn merge(&mut self, o: &EffectAccount) {
        self.paths += o.paths;
        for (i, &x) in o.punctual_energy.iter().enumerate() {
            add_at(&mut self.punctual_energy, i, x);
        }
        self.emissive_energy += o.emissive_energy;
        self.environment_energy += o.environment_energy;
        for (i, &x) in o.bounce_energy.iter().enumerate() {
            add_at(&mut self.bounce_energy, i, x);
        }
        for (i, &x) in o.punctual_seconds.iter().enumerate() {
            add_at(&mut self.punctual_seconds, i, x);
        }
        self.emissive_seconds += o.emissive_seconds;
        self.environment_seconds += o.environment_seconds;
        for (i, &x) in o.bounce_seconds.iter().enumerate() {
            add_at(&mut self.bounce_seconds, i, x);
        }
        self.path_seconds += o.path_seconds;
        self.emissive_samples += o.emissive_samples;
        for (i, &x) in o.punctual_samples.iter().enumerate() {
            add_at(&mut self.punctual_samples, i, x);
        }
    }

    /// All energy (sources; equals the sum over bounces).
    pub(crate) fn total_energy(&self) -> f64 {
        self.punctual_energy.iter().sum::<f64>() + self.emissive_energy + self.environment_energy
    }

    /// The energy of `source`.
    pub fn energy(&self, source: Source) -> f64 {
        match source {
            Source::Punctual(i) => self.punctual_energy.get(i).copied().unwrap_or(0.0),
            Source::Emissive => self.emissive_energy,
            Source::Environment => self.environment_energy,
        }
    }

    /// `source`'s share of the energy (0 when there is none).
    pub fn energy_share(&self, source: Source) -> f64 {
        let t = self.total_energy();
        if t > 0.0 {
            self.energy(source) / t
        } else {
            0.0
        }
    }
}

/// Fills an [`EffectAccount`], timing work with [`Instant`].
#[derive(Clone, Debug)]
pub struct TimedAccount {
    /// What was accounted so far.
    pub account: EffectAccount,
    path_start: Instant,
    work_start: Instant,
}

impl Default for TimedAccount {
    fn default() -> Self {
        let now = Instant::now();
        TimedAccount {
            account: EffectAccount::default(),
            path_start: now,
            work_start: now,
        }
    }
}

impl PathAccount for TimedAccount {
    fn begin_path(&mut self) {
        self.path_start = Instant::now();
    }

    fn end_path(&mut self) {
        self.account.paths += 1;
        self.account.path_seconds += self.path_start.elapsed().as_secs_f64();
    }

    fn light(&mut self, source: Source, bounce: u32, value: Vec3) {
        let e = f64::from(value.element_sum());
        if !e.is_finite() {
            return;
        }
        let a = &mut self.account;
        match source {
            Source::Punctual(i) => add_at(&mut a.punctual_energy, i, e),
            Source::Emissive => a.emissive_energy += e,
            Source::Environment => a.environment_energy += e,
        }
        add_at(&mut a.bounce_energy, bounce as usize, e);
    }

    fn start(&mut self) {
        self.work_start = Instant::now();
    }

    fn stop(&mut self, work: Work) {
        let s = self.work_start.elapsed().as_secs_f64();
        let a = &mut self.account;
        match work {
            Work::Continuation { bounce } => add_at(&mut a.bounce_seconds, bounce as usize, s),
            Work::Punctual { light } => {
                add_at(&mut a.punctual_seconds, light, s);
                add_at(&mut a.punctual_samples, light, 1);
            }
            Work::Emissive => {
                a.emissive_seconds += s;
                a.emissive_samples += 1;
            }
            Work::Environment => a.environment_seconds += s,
        }
    }
}

/// Whether an effect is simulated, and if not, why not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Present and simulated.
    Simulated,
    /// Not in the scene: costs nothing.
    Absent,
    /// Present, but measured below the target error: left out.
    Negligible,
    /// Present but turned off by a setting (zero intensity, zero bounces).
    Off,
}

impl Status {
    /// Whether the effect is simulated.
    pub fn simulated(self) -> bool {
        self == Status::Simulated
    }

    /// Its word in reports.
    pub fn label(self) -> &'static str {
        match self {
            Status::Simulated => "simulated",
            Status::Absent => "absent",
            Status::Negligible => "negligible",
            Status::Off => "off",
        }
    }
}

/// What an entry of the plan is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Effect {
    /// A punctual light (index in `Scene::lights`).
    Light(usize),
    /// A kind of punctual light the scene has none of.
    MissingKind(&'static str),
    /// The emissive triangles.
    Emissive,
    /// The environment.
    Environment,
    /// Path depth.
    Bounces,
    /// Bounces past the depth cutoff of a target error.
    DeepBounces,
    /// 3D grids.
    VolumeGrids,
    /// 2D grids.
    PlanarGrids,
    /// The renderer's shadow-map pass (punctual lights).
    ShadowPass,
    /// The renderer's grid lookup in the direct pass.
    GridLookup,
    /// The renderer's normal-map variant.
    NormalMaps,
    /// The renderer's APO detail pass.
    ApoDetail,
    /// The renderer's atlas detail pass.
    AtlasDetail,
    /// The renderer's sky: the environment map where no geometry is.
    SkyBackground,
    /// The renderer's area lights: emitters' direct light per frame.
    AreaLights,
}

/// Why the grid lookup pass is there and how the bake's settings read the
/// grids.
fn grid_lookup_reason(settings: &BakeSettings) -> String {
    let i = &settings.interpolation;
    let extrapolated = if i.filter == ivg_grid::GridFilter::GeometryAware && i.extrapolation > 0.0 {
        format!(" (extrapolation {})", i.extrapolation)
    } else {
        String::new()
    };
    format!(
        "objects with grids; {}{extrapolated} lookup, relocation {}",
        i.filter,
        if settings.relocation.enabled {
            "on"
        } else {
            "off"
        }
    )
}

/// One line of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanEntry {
    /// What it is about.
    pub effect: Effect,
    /// Group: `light`, `depth`, `grids` or `render`.
    pub group: &'static str,
    /// What it is, e.g. ``spot `key` ``.
    pub label: String,
    /// Whether it is simulated.
    pub status: Status,
    /// Why, e.g. `present`, `none in the scene`.
    pub why: String,
}

/// Every effect of a scene and whether it is simulated (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct EffectPlan {
    /// In report order: lights, depth, grids, renderer passes.
    pub entries: Vec<PlanEntry>,
}

/// Emissive triangles of `scene` with positive emission.
pub fn emissive_triangle_count(scene: &Scene) -> usize {
    scene
        .objects
        .iter()
        .flat_map(|o| o.mesh.material_ids.iter().take(o.mesh.triangles.len()))
        .filter(|&&m| {
            scene
                .materials
                .get(m as usize)
                .is_some_and(|m| m.is_emissive())
        })
        .count()
}

fn kind_name(kind: &LightKind) -> &'static str {
    match kind {
        LightKind::Point => "point",
        LightKind::Spot { .. } => "spot",
        LightKind::Directional => "directional",
    }
}

impl EffectPlan {
    /// The plan of `scene` baked with `settings` (their uniform environment,
    /// bounce cap, grid lookup and relocation); no ray is traced.
    pub fn new(scene: &Scene, settings: &BakeSettings) -> EffectPlan {
        let (environment, max_bounces) = (settings.environment, settings.max_bounces);
        let mut entries = Vec::new();
        light_entries(&mut entries, scene, max_bounces);
        environment_entry(&mut entries, scene, environment);
        depth_entry(&mut entries, max_bounces);
        grid_entries(&mut entries, scene);
        render_entries(&mut entries, scene, settings);
        EffectPlan { entries }
    }

    /// The entry about `effect`, if any.
    pub fn entry(&self, effect: Effect) -> Option<&PlanEntry> {
        self.entries.iter().find(|e| e.effect == effect)
    }

    /// Sets `effect`'s status and reason (adds the entry if it is missing,
    /// with `label`).
    pub fn set(&mut self, effect: Effect, label: &str, status: Status, why: String) {
        match self.entries.iter_mut().find(|e| e.effect == effect) {
            Some(e) => {
                e.status = status;
                e.why = why;
            }
            None => self.entries.push(PlanEntry {
                effect,
                group: "depth",
                label: label.to_string(),
                status,
                why,
            }),
        }
    }

    /// Whether `effect` is simulated (false when the plan does not list it).
    pub fn simulated(&self, effect: Effect) -> bool {
        self.entry(effect).is_some_and(|e| e.status.simulated())
    }
}

/// The plan's light entries: each punctual light, each absent kind, the
/// emissive triangles.
fn light_entries(entries: &mut Vec<PlanEntry>, scene: &Scene, max_bounces: u32) {
    for (i, l) in scene.lights.iter().enumerate() {
        let on = l.intensity > 0.0 && l.color.max_element() > 0.0;
        let (status, why) = match (on, max_bounces) {
            (false, _) => (Status::Off, "zero intensity".to_string()),
            (true, 0) => (
                Status::Off,
                "max_bounces = 0: only direct light, drawn by the renderer".to_string(),
            ),
            (true, _) => (
                Status::Simulated,
                "present: next-event estimation at every bounce".to_string(),
            ),
        };
        push(
            entries,
            Effect::Light(i),
            "light",
            format!("{} `{}`", kind_name(&l.kind), l.name),
            status,
            why,
        );
    }
    for kind in ["point", "spot", "directional"] {
        if !scene.lights.iter().any(|l| kind_name(&l.kind) == kind) {
            push(
                entries,
                Effect::MissingKind(kind),
                "light",
                format!("{kind} lights"),
                Status::Absent,
                "none in the scene".into(),
            );
        }
    }
    let emissive = emissive_triangle_count(scene);
    let (status, why) = if emissive > 0 {
        (
            Status::Simulated,
            format!("{emissive} triangles, power-sampled with MIS"),
        )
    } else {
        (
            Status::Absent,
            "no emissive material: no area-light sampling".into(),
        )
    };
    push(
        entries,
        Effect::Emissive,
        "light",
        "emissive triangles".into(),
        status,
        why,
    );
}

/// The plan's environment entry: the uniform radiance and the map.
fn environment_entry(entries: &mut Vec<PlanEntry>, scene: &Scene, environment: Vec3) {
    let map = scene.bake.environment_map.as_ref().map(|m| {
        format!(
            "map {} ({}×{}, rotation {}°, intensity {}), importance-sampled",
            m.source.display(),
            m.width,
            m.height,
            m.rotation_deg,
            m.intensity
        )
    });
    let uniform = (environment.max_element() > 0.0).then(|| {
        format!(
            "uniform {:.4} {:.4} {:.4}",
            environment.x, environment.y, environment.z
        )
    });
    let parts: Vec<String> = [uniform, map].into_iter().flatten().collect();
    let (status, why) = if parts.is_empty() {
        (Status::Off, "environment radiance 0 and no map".into())
    } else {
        (Status::Simulated, parts.join(" + "))
    };
    push(
        entries,
        Effect::Environment,
        "light",
        "environment".into(),
        status,
        why,
    );
}

/// The plan's depth entry.
fn depth_entry(entries: &mut Vec<PlanEntry>, max_bounces: u32) {
    let (status, why) = if max_bounces > 0 {
        (
            Status::Simulated,
            "Russian roulette ends most paths sooner".to_string(),
        )
    } else {
        (Status::Off, "max_bounces = 0".to_string())
    };
    push(
        entries,
        Effect::Bounces,
        "depth",
        format!("bounces 1–{max_bounces}"),
        status,
        why,
    );
}

/// The plan's grid entries: 3D and 2D grids and the objects asking for them.
fn grid_entries(entries: &mut Vec<PlanEntry>, scene: &Scene) {
    let grids = |planar: bool| -> Vec<&str> {
        scene
            .objects
            .iter()
            .filter(|o| {
                matches!(o.grid, Some(GridSpec::Planar { .. })) == planar && o.grid.is_some()
            })
            .map(|o| o.name.as_str())
            .collect()
    };
    for (effect, planar, label) in [
        (Effect::VolumeGrids, false, "3D grids"),
        (Effect::PlanarGrids, true, "2D grids"),
    ] {
        let names = grids(planar);
        let (status, why) = if names.is_empty() {
            (Status::Absent, "no object asks for one".to_string())
        } else {
            (Status::Simulated, names.join(", "))
        };
        push(
            entries,
            effect,
            "grids",
            format!("{label} ({})", names.len()),
            status,
            why,
        );
    }
}

/// The plan's renderer-pass entries.
fn render_entries(entries: &mut Vec<PlanEntry>, scene: &Scene, settings: &BakeSettings) {
    let has = |yes: bool, present: &str, absent: &str| {
        if yes {
            (Status::Simulated, present.to_string())
        } else {
            (Status::Absent, absent.to_string())
        }
    };
    let any_grid = scene.objects.iter().any(|o| o.grid.is_some());
    let normal_maps = scene.materials.iter().any(|m| m.normal_map.is_some());
    let apo = scene.objects.iter().any(|o| o.detail.apo);
    let atlas = scene.objects.iter().any(|o| o.detail.atlas);
    let emitters = settings.emitter_plan(scene);
    let shadow_casters = match (scene.lights.is_empty(), emitters.is_per_frame()) {
        (false, false) => "punctual lights",
        (false, true) => "punctual and area lights",
        (true, _) => "area lights",
    };
    let passes = [
        (
            Effect::ShadowPass,
            "shadow pass",
            has(
                !scene.lights.is_empty() || emitters.is_per_frame(),
                shadow_casters,
                "no punctual or area light",
            ),
        ),
        (
            Effect::AreaLights,
            "area lights",
            match &emitters {
                EmitterPlan::None => (Status::Absent, "no emissive triangles".into()),
                EmitterPlan::PerFrame(_) => (
                    Status::Simulated,
                    format!(
                        "emitters' direct light {} with cube shadows; the grids keep their light after a bounce",
                        emitters.describe()
                    ),
                ),
                EmitterPlan::Baked(_) => (Status::Off, emitters.describe()),
            },
        ),
        (
            Effect::GridLookup,
            "grid lookup",
            has(any_grid, &grid_lookup_reason(settings), "no grid"),
        ),
        (
            Effect::NormalMaps,
            "normal-map variant",
            has(
                normal_maps,
                "materials with normal or bump maps",
                "no normal map",
            ),
        ),
        (
            Effect::ApoDetail,
            "APO detail",
            has(apo, "objects ask for it", "no object asks for it"),
        ),
        (
            Effect::AtlasDetail,
            "atlas detail",
            has(atlas, "objects ask for it", "no object asks for it"),
        ),
        (
            Effect::SkyBackground,
            "sky background",
            has(
                scene.bake.environment_map.is_some(),
                "the environment map",
                "no environment map",
            ),
        ),
    ];
    for (effect, label, (status, why)) in passes {
        push(entries, effect, "render", label.into(), status, why);
    }
}

/// Appends one plan entry.
fn push(
    entries: &mut Vec<PlanEntry>,
    effect: Effect,
    group: &'static str,
    label: String,
    status: Status,
    why: String,
) {
    entries.push(PlanEntry {
        effect,
        group,
        label,
        status,
        why,
    });
}

impl std::fmt::Display for EffectPlan {
    /// `effect plan:` then one line per entry: group, label, status, why.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "effect plan:")?;
        for e in &self.entries {
            writeln!(
                f,
                "  {:<7} {:<26} {:<10} {}",
                e.group,
                e.label,
                e.status.label(),
                e.why
            )?;
        }
        Ok(())
    }
}

/// One row of the measured table.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectRow {
    /// What it is.
    pub label: String,
    /// Share of the baked energy, in [0, 1].
    pub energy_share: f64,
    /// Share of the path-tracing time, in [0, 1].
    pub time_share: f64,
    /// Its status in the plan.
    pub status: Status,
}

/// Measured contribution and cost per effect (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct EffectTable {
    /// Light sources, then bounces.
    pub rows: Vec<EffectRow>,
    /// Paths the figures come from.
    pub paths: u64,
}

impl EffectTable {
    /// The table of `account` (all grids together) under `plan`.
    pub fn new(plan: &EffectPlan, account: &EffectAccount) -> EffectTable {
        let energy = account.total_energy();
        let time = account.path_seconds;
        let share = |x: f64, of: f64| if of > 0.0 { x / of } else { 0.0 };
        let mut rows = Vec::new();
        for e in plan.entries.iter().filter(|e| e.group == "light") {
            let (source, seconds) = match e.effect {
                Effect::Light(i) => (
                    Source::Punctual(i),
                    account.punctual_seconds.get(i).copied().unwrap_or(0.0),
                ),
                Effect::Emissive => (Source::Emissive, account.emissive_seconds),
                Effect::Environment => (Source::Environment, account.environment_seconds),
                _ => continue,
            };
            rows.push(EffectRow {
                label: e.label.clone(),
                energy_share: share(account.energy(source), energy),
                time_share: share(seconds, time),
                status: e.status,
            });
        }
        let depth = account
            .bounce_energy
            .len()
            .max(account.bounce_seconds.len());
        for k in 0..depth {
            rows.push(EffectRow {
                label: format!("bounce {k}"),
                energy_share: share(account.bounce_energy.get(k).copied().unwrap_or(0.0), energy),
                time_share: share(account.bounce_seconds.get(k).copied().unwrap_or(0.0), time),
                // Measured, so traced.
                status: Status::Simulated,
            });
        }
        EffectTable {
            rows,
            paths: account.paths,
        }
    }
}

impl std::fmt::Display for EffectTable {
    /// A table: effect · share of energy · share of time · status.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "measured contribution and cost ({} timed paths):",
            self.paths
        )?;
        writeln!(
            f,
            "  {:<26} {:>8} {:>8}  status",
            "effect", "energy", "time"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "  {:<26} {:>7.2}% {:>7.2}%  {}",
                r.label,
                100.0 * r.energy_share,
                100.0 * r.time_share,
                r.status.label()
            )?;
        }
        Ok(())
    }
}
