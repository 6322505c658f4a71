//! The effect plan: every effect of a scene and whether it is simulated,
//! decided before any ray ([module doc](super)).

use glam::Vec3;
use ivg_scene::{EmitterPlan, GridSpec, LightKind, Scene};

use crate::settings::BakeSettings;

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
    /// Surface bakes (per-vertex indirect light, [`crate::surface`]).
    SurfaceBakes,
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

/// Every effect of a scene and whether it is simulated ([module doc](super)).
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
    let surfaces: Vec<&str> = scene
        .objects
        .iter()
        .filter(|o| o.surface.is_some())
        .map(|o| o.name.as_str())
        .collect();
    let (status, why) = if surfaces.is_empty() {
        (Status::Absent, "no object asks for one".to_string())
    } else {
        (Status::Simulated, surfaces.join(", "))
    };
    push(
        entries,
        Effect::SurfaceBakes,
        "grids",
        format!("surface bakes ({})", surfaces.len()),
        status,
        why,
    );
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
    let any_grid = scene.objects.iter().any(|o| o.bakes());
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
