//! Baking to a target error: adaptive paths per vertex in deterministic
//! rounds, a depth cutoff with bounded bias, and negligible light sources
//! left out.
//!
//! **Error measure.** A vertex's relative standard error is
//! `r_v = sqrt(Σ_δ se_δ²) / max(|I_v|, f · Ī_g)` with `se_δ` the replica
//! standard error of `I_δ · δ`
//! ([`VertexSample::std_error`](crate::VertexSample::std_error)),
//! `|I_v| = sqrt(Σ_δ (I_δ·δ)²)`, `Ī_g` the mean `|I|` over the valid
//! vertices of its grid after the last round and `f` =
//! [`AdaptiveSettings::floor`]: the floor keeps vertices that see almost
//! nothing (deep in a corner, under an object) from spending the cap on an
//! error nobody can see.
//!
//! **Allocation** ([`TargetAllocation`]). Per vertex, a vertex with `K` replicas
//! needs `K (r_v/E)²` (the error falls as `1/sqrt(K)`). Energy-weighted, the
//! target is the bake's `sqrt(Σ se_v² / Σ |I_v|²) ≤ E` (how the accuracy
//! instrument weighs error) and a vertex needs `s_v Σ_u s_u / (E² Σ_u |I_u|²)`
//! replicas, `s_v = se_v sqrt(K)` the spread of one replica: the fewest paths
//! for that total (Neyman allocation; sums over the valid vertices of all
//! grids).
//!
//! **Rounds.** A vertex's paths come in replicas of `M` paths
//! ([`AdaptiveSettings::replica_paths`]). Round 0 gives every vertex
//! `min_replicas`; each later round gives every valid vertex (back-face
//! ratio within the threshold) below the cap `samples_per_vertex / M` that
//! needs more than it has `K' = ⌈1.1 × needed⌉` replicas, at least `K + 1`
//! and at most `4K` (the estimate from few replicas is noisy). Replica `k` of a vertex always
//! uses the same streams, and each decision reads only that vertex's sums
//! and its grid's and the bake's sums from the previous round (summed in
//! index order), so
//! the result is bit-identical for a seed whatever the thread count. Each
//! round is a usable bake ([`AdaptiveBake::assemble`]), which is what a
//! progressive viewer swaps in.
//!
//! **Pilot.** Before round 0, one replica on every [`PILOT_STRIDE`]-th
//! vertex of each grid (its own streams, discarded afterwards) measures the
//! share of energy of every light source and bounce per grid
//! ([`crate::effects::EffectAccount`]).
//!
//! Both decisions spend a bias budget `b·E` ([`AdaptiveSettings::bias_fraction`],
//! default `b = 1/4`: bias adds to noise in quadrature, so the total error
//! grows by at most 3%).
//!
//! - *Negligible sources*: a punctual light, the emissive triangles or the
//!   environment whose share is below `b·E` in every grid is left out, and the
//!   report says so. The renderer still draws punctual lights' direct light.
//! - *Depth cutoff*: with `s_k` the measured share of bounce `k` in a grid
//!   and `ρ` the largest albedo of the scene (1 for textured materials), the
//!   light past depth `D` is estimated as
//!   `t(D) = max(Σ_{k>D} s_k, s_D · ρ/(1−ρ))` — the measured tail, or the
//!   geometric bound from bounce `D` when that is larger (each scattering
//!   keeps at most `ρ` of the energy). Paths stop at the smallest `D ≥ 1`
//!   with `t(D) ≤ b·E` in every grid (at most `max_bounces`): a bias of
//!   about `b·E` of the energy, downwards, stated in the plan.
//!
//! **Measured** (`examples/adaptive_bench.rs`, the Lucy room, fixed 2,048
//! paths against targets at its replica noise 0.0334, each with a control:
//! a fixed count with the same paths; noise = the accuracy instrument's
//! seed-to-seed part, 95% intervals). Fixed 2,048: 14.7 M paths, noise
//! 2.78% [2.66, 2.89]. Per vertex: 43.8 M paths, 2.58% [2.41, 2.74] (its
//! control 1.58%): dark vertices get the paths and weigh little. Energy-
//! weighted (the default): 17.5 M paths, 2.76% [2.64, 2.88] (its control
//! 2.55% [2.45, 2.65]): the fixed bake's noise at 1.2× its paths, and some
//! 2.2× fewer paths than per vertex for the same noise. Neither beats a
//! fixed count there: that room's vertices spread about evenly for their
//! energy, and 8 replicas estimate a spread to ±27%, so the allocation
//! follows its own noise. The stop is also slightly optimistic (replica
//! noise 0.0317 where the instrument sees the fixed bake's 0.0334): a
//! vertex whose estimate happens to be low stops.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use ivg_scene::Scene;
pub use ivg_scene::TargetAllocation;

use crate::bake::{Bake, finish_bake};
use crate::effects::account::EffectAccount;
use crate::effects::table::EffectTable;
use crate::error::Result;
use crate::settings::BakeSettings;

mod allocation;
mod pilot;
pub(crate) mod report;
mod rounds;
mod settings;

pub use allocation::paths_per_spread;
pub use pilot::{PILOT_STRIDE, Prepared, depth_cutoff, prepare};
pub use report::{AdaptiveReport, Decisions, RoundReport};
pub use rounds::AdaptiveBake;
pub use settings::AdaptiveSettings;

/// Bakes `scene` to `adaptive`'s target (module doc): [`prepare`], rounds
/// until [`AdaptiveBake::finished`], grids and report (with the plan
/// updated by the decisions). `progress(done, total)` counts vertex
/// updates over all rounds, `total` growing as rounds are planned.
pub fn bake_adaptive(
    scene: &Scene,
    settings: &BakeSettings,
    adaptive: &AdaptiveSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
    cancel: &AtomicBool,
) -> Result<Bake> {
    let start = Instant::now();
    let Prepared {
        baker,
        layouts,
        plan,
        decisions,
    } = prepare(scene, settings, adaptive)?;
    let mut bake = AdaptiveBake::new(&baker, layouts, *adaptive)?;
    let done = AtomicU64::new(0);
    let total = AtomicU64::new(0);
    let trace_start = Instant::now();
    while !bake.finished() {
        let upcoming = (0..bake.estimates.len())
            .filter(|&t| bake.wanted(t) > bake.estimates[t].replicas())
            .count() as u64;
        let all = total.fetch_add(upcoming, Ordering::Relaxed) + upcoming;
        progress(done.load(Ordering::Relaxed), all);
        let on_vertex = || {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d.is_multiple_of(64) {
                progress(d, total.load(Ordering::Relaxed));
            }
        };
        bake.round(&on_vertex, &|| cancel.load(Ordering::Relaxed))?;
    }
    let trace_seconds = trace_start.elapsed().as_secs_f64();
    let report = bake.report(&decisions);
    let assembly = bake.assemble()?;
    let traced_rays = assembly.stats.rays();
    let seconds = start.elapsed().as_secs_f64();
    let mut baked = finish_bake(scene, &baker, assembly, seconds, trace_seconds, traced_rays);
    baked.report.paths = report.total_paths;
    let mut measured = EffectAccount::default();
    for a in baker.accounts() {
        measured.merge(&a);
    }
    baked.report.effect_table = (measured.paths > 0).then(|| EffectTable::new(&plan, &measured));
    baked.report.plan = plan;
    for (label, share) in &decisions.skipped {
        baked.report.warnings.push(format!(
            "{label} left out: at most {:.3}% of any grid's energy, below the bias budget",
            100.0 * share
        ));
    }
    baked.report.adaptive = Some(report);
    Ok(baked)
}
