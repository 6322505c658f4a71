//! The pilot before round 0 and what it decides: light sources too weak to
//! matter and the depth at which paths stop, each within the bias budget.

use std::time::Instant;

use glam::Vec3;
use ivg_scene::Scene;
use rayon::prelude::*;

use super::report::Decisions;
use super::settings::AdaptiveSettings;
use crate::bake::grid_layouts;
use crate::baker::Baker;
use crate::effects::account::{EffectAccount, TimedAccount};
use crate::effects::plan::{Effect, EffectPlan, Status};
use crate::error::Result;
use crate::path::Skipped;
use crate::settings::BakeSettings;
use crate::vertex::replica::{VertexEstimate, VertexStream};
use ivg_grid::grid::GridLayout;

/// Every this many vertices of a grid is traced in the pilot.
pub const PILOT_STRIDE: usize = 4;

/// Seed salt of the pilot's streams (never those of the bake).
const PILOT_SALT: u64 = 0x5049_4C4F_5421_0001;

/// Position of vertex `v` of `layout` (as [`crate::bake::bake_vertices`] places it).
fn vertex_position(layout: &GridLayout, v: usize) -> Vec3 {
    let [nx, ny, _] = layout.resolution.map(|r| r as usize);
    let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
    layout.position(i as u32, j as u32, k as u32)
}

/// Largest albedo component of any material (1 for a textured one).
pub(crate) fn max_albedo(scene: &Scene) -> f32 {
    scene
        .materials
        .iter()
        .map(|m| {
            if m.base_color_texture.is_some() {
                m.base_color.max_element().max(1.0)
            } else {
                m.base_color.max_element()
            }
        })
        .fold(0.0, f32::max)
        .min(1.0)
}

/// The depth cutoff ([module doc](crate::adaptive)) from per-grid accounts: `(D, t(D))`, or
/// `None` when no depth below `max_bounces` is within `target`.
pub fn depth_cutoff(
    accounts: &[EffectAccount],
    rho: f32,
    target: f64,
    max_bounces: u32,
) -> Option<(u32, f64)> {
    let rho = f64::from(rho);
    let ratio = if rho < 1.0 {
        rho / (1.0 - rho)
    } else {
        f64::INFINITY
    };
    (1..max_bounces).find_map(|d| {
        let mut worst = 0.0f64;
        for a in accounts {
            let total = a.total_energy();
            if total <= 0.0 {
                continue;
            }
            let share = |k: usize| a.bounce_energy.get(k).copied().unwrap_or(0.0) / total;
            let measured: f64 = (d as usize + 1..a.bounce_energy.len()).map(share).sum();
            let s_d = share(d as usize);
            let bound = if s_d > 0.0 { s_d * ratio } else { 0.0 };
            worst = worst.max(measured.max(bound));
        }
        (worst <= target).then_some((d, worst))
    })
}

/// Light sources whose share is below `target` in every grid that has
/// energy: what to skip, with labels and largest shares.
pub(crate) fn negligible_sources(
    scene: &Scene,
    plan: &EffectPlan,
    accounts: &[EffectAccount],
    target: f64,
) -> (Skipped, bool, Vec<(Effect, String, f64)>) {
    use crate::path::account::Source;
    let mut skipped = Skipped {
        punctual: vec![false; scene.lights.len()],
        emissive: false,
    };
    let mut environment = false;
    let mut list = Vec::new();
    let lit: Vec<&EffectAccount> = accounts.iter().filter(|a| a.total_energy() > 0.0).collect();
    if lit.is_empty() {
        return (skipped, environment, list);
    }
    for e in plan
        .entries
        .iter()
        .filter(|e| e.status == Status::Simulated)
    {
        let source = match e.effect {
            Effect::Light(i) => Source::Punctual(i),
            Effect::Emissive => Source::Emissive,
            Effect::Environment => Source::Environment,
            _ => continue,
        };
        let worst = lit
            .iter()
            .map(|a| a.energy_share(source))
            .fold(0.0, f64::max);
        if worst < target {
            match source {
                Source::Punctual(i) => skipped.punctual[i] = true,
                Source::Emissive => skipped.emissive = true,
                Source::Environment => environment = true,
            }
            list.push((e.effect, e.label.clone(), worst));
        }
    }
    (skipped, environment, list)
}

/// Per-grid accounts of one replica on every [`PILOT_STRIDE`]-th vertex.
fn pilot(baker: &Baker<'_>, layouts: &[GridLayout], m: u32) -> Vec<EffectAccount> {
    let params = baker.settings().path_params();
    let seed = baker.settings().seed ^ PILOT_SALT;
    let mut out = Vec::new();
    for (g, layout) in layouts.iter().enumerate() {
        let accounts: Vec<EffectAccount> = (0..layout.vertex_count())
            .into_par_iter()
            .step_by(PILOT_STRIDE)
            .map(|v| {
                let at = VertexStream {
                    point: vertex_position(layout, v),
                    seed,
                    group: g as u64,
                    index: v as u64,
                };
                let mut acc = TimedAccount::default();
                VertexEstimate::default().add_replica(
                    baker.path_tracer(),
                    &params,
                    &at,
                    m,
                    &mut acc,
                );
                acc.account
            })
            .collect();
        let mut sum = EffectAccount::default();
        for a in &accounts {
            sum.merge(a);
        }
        out.push(sum);
    }
    out
}

/// A scene prepared for baking to a target error: the baker with the
/// pilot's decisions applied, the plan they updated, and the decisions.
pub struct Prepared<'a> {
    /// The baker (negligible sources left out, depth cut).
    pub baker: Baker<'a>,
    /// The grids to bake.
    pub layouts: Vec<GridLayout>,
    /// The effect plan with the decisions marked.
    pub plan: EffectPlan,
    /// What the pilot decided.
    pub decisions: Decisions,
}

/// Builds the baker, runs the pilot and applies its decisions ([module doc](crate::adaptive)):
/// the first step of [`bake_adaptive`](super::bake_adaptive), and of a
/// progressive bake that drives [`AdaptiveBake::round`](super::AdaptiveBake::round)
/// itself.
pub fn prepare<'a>(
    scene: &'a Scene,
    settings: &BakeSettings,
    adaptive: &AdaptiveSettings,
) -> Result<Prepared<'a>> {
    settings.validate()?;
    adaptive.validate(settings.samples_per_vertex)?;
    let layouts = grid_layouts(scene, settings)?;
    let mut baker = Baker::new(scene, *settings)?;
    let mut plan = EffectPlan::new(scene, settings);
    let pilot_start = Instant::now();
    let accounts = pilot(&baker, &layouts, adaptive.replica_paths);
    let mut decisions = Decisions {
        pilot_paths: accounts.iter().map(|a| a.paths).sum(),
        pilot_seconds: pilot_start.elapsed().as_secs_f64(),
        ..Decisions::default()
    };
    let mut effective = *settings;
    let target = adaptive.target_error * adaptive.bias_fraction;
    if adaptive.skip_negligible {
        let (skipped, no_environment, list) = negligible_sources(scene, &plan, &accounts, target);
        for (effect, label, share) in list {
            plan.set(
                effect,
                &label,
                Status::Negligible,
                format!(
                    "measured ≤ {:.3}% of every grid's energy, below the bias budget {:.3}%",
                    100.0 * share,
                    100.0 * target
                ),
            );
            decisions.skipped.push((label, share));
        }
        if no_environment {
            effective.environment = Vec3::ZERO;
        }
        baker.path_tracer_mut().skip_sources(skipped);
    }
    if adaptive.depth_cutoff
        && let Some((d, tail)) =
            depth_cutoff(&accounts, max_albedo(scene), target, settings.max_bounces)
    {
        effective.max_bounces = d;
        decisions.depth_cutoff = Some((d, tail));
        plan.set(
            Effect::DeepBounces,
            &format!("bounces {}–{}", d + 1, settings.max_bounces),
            Status::Negligible,
            format!(
                "estimated tail {:.3}% ≤ bias budget {:.3}%: paths stop at {d} (a downward bias of about that)",
                100.0 * tail,
                100.0 * target
            ),
        );
    }
    baker.set_path_settings(effective.max_bounces, effective.environment);
    Ok(Prepared {
        baker,
        layouts,
        plan,
        decisions,
    })
}
