//! Progressive refinement of the viewer's grids: after the preview bake the
//! grids keep improving in the background, in rounds, up to the scene's
//! target, each round swapped in live.
//!
//! Round `r` (0 = the preview bake) traces `n_r = n_0 · 2^r` paths per
//! vertex (the last round only what is left to reach the target
//! [`refinement_target`], see [`schedule`]) with its own seed
//! ([`round_seed`]), so rounds are independent estimates of the same
//! integrals; [`ivg_bake::combine`] combines them per vertex as a
//! sample-weighted mean and estimates the error from their spread.
//!
//! The per-round bake is a [`RoundBaker`]: [`FixedCount`] traces the
//! round's count at every vertex the round names. With the scene's
//! `target_error` (`[bake] target_error`, the energy-weighted relative
//! noise of [`ivg_bake::adaptive`]) the rounds are adaptive: from the third
//! on (two rounds give every vertex a spread), a round names only the valid
//! vertices whose Neyman share of the target exceeds the paths they have
//! ([`Accumulator::needing`]), and the refinement ends once the combined
//! error is at most the target; the decision reads only the combination so
//! far, so rounds stay deterministic.
//!
//! Surface bakes refine with the grids: each round bakes them again at its
//! count and seed, and [`ivg_bake::surface::combine`] takes the
//! path-weighted mean with the rounds before, so a surface bake does not
//! stay at the preview's noise while the grids around it improve.
//!
//! Cache: each finished round's combined grids are an entry of the grid
//! cache under [`round_key`] (the preview round keeps the plain scene key);
//! a newer entry replaces the older refined one. Opening the scene again
//! starts from the best finished round ([`best_refined`]) and resumes there.
//! A resumed state is rebuilt from the grid files ([`Accumulator::from_grids`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ivg_bake::combine::{Accumulator, ErrorEstimate, RoundSamples};
use ivg_bake::{BakeSettings, VertexSample};
use ivg_grid::{BakedGrid, GridLayout, SurfaceBake};
use ivg_scene::Scene;

use crate::error::{Result, ViewerError};
use crate::job::{Job, Progress};

/// Per-round sample counts from `first` (the preview) doubling up to
/// `target` in all; the last round is cut to what is left (at least 2, the
/// bake's minimum). Just `[first]` when `target ≤ first`.
pub fn schedule(first: u32, target: u32) -> Vec<u32> {
    let first = first.max(2);
    let mut rounds = vec![first];
    let mut total = u64::from(first);
    let mut next = u64::from(first) * 2;
    while total < u64::from(target) {
        let n = next.min(u64::from(target) - total).max(2);
        rounds.push(n as u32);
        total += n;
        next *= 2;
    }
    rounds
}

/// Samples per vertex after each round of `rounds` (running sums).
pub fn cumulative(rounds: &[u32]) -> Vec<u32> {
    rounds
        .iter()
        .scan(0u32, |s, &n| {
            *s = s.saturating_add(n);
            Some(*s)
        })
        .collect()
}

/// The seed of round `round`: the scene's seed for the preview (so that
/// it is the same bake as before refinement existed), a SplitMix64 mix of
/// it for later rounds (independent RNG streams).
pub fn round_seed(seed: u64, round: usize) -> u64 {
    if round == 0 {
        return seed;
    }
    let mut z = seed ^ (round as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Paths per vertex the viewer refines to: the count the scene's bake
/// section asks for, or the production preset's when it names only the
/// preview preset (a scene that did not ask for a count wants converged
/// grids; the preview is what the viewer shows first anyway).
pub fn refinement_target(scene: &Scene) -> u32 {
    let config = &scene.bake;
    match (config.samples_per_vertex, config.preset) {
        (Some(n), _) => n,
        (None, ivg_scene::BakePreset::Preview) => BakeSettings::production().samples_per_vertex,
        (None, _) => BakeSettings::from_config(config).samples_per_vertex,
    }
}

/// The cache key of the grids after the rounds that reach `samples` per
/// vertex, for the scene key `key` of the preview bake.
pub fn round_key(key: u64, samples: u32) -> u64 {
    let mut h = ivg_scene::content_hash::Fnv64::default();
    h.text("ivg-progressive-1")
        .text(&format!("{key:016x} {samples}"));
    h.finish()
}

/// The best refined round in the cache: `(rounds done, grids)`, searching
/// from the last round of `rounds` down to the second (the preview's entry,
/// `key` itself, is the grid cache's plain entry). An unreadable entry is
/// skipped: a lower round may still be good.
pub fn best_refined(root: &Path, key: u64, rounds: &[u32]) -> Option<(usize, Vec<BakedGrid>)> {
    let totals = cumulative(rounds);
    (1..totals.len()).rev().find_map(|r| {
        match crate::cache::read(root, round_key(key, totals[r])) {
            Ok(Some(grids)) => Some((r + 1, grids)),
            Ok(None) => None,
            Err(e) => {
                log::warn!("refined grids in the cache unreadable, skipped: {e}");
                None
            }
        }
    })
}

/// One round to bake.
#[derive(Clone, Copy, Debug)]
pub struct RoundSpec<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The round's settings: its count in `samples_per_vertex` (the
    /// budget) and its seed.
    pub settings: &'a BakeSettings,
    /// The grids.
    pub layouts: &'a [GridLayout],
    /// The vertices to bake, ascending.
    pub vertices: &'a [u64],
}

/// What computes one round.
pub trait RoundBaker: Send + Sync {
    /// The round's samples of the vertices `round.vertices`.
    fn bake_round(
        &self,
        round: &RoundSpec<'_>,
        progress: &Progress,
        cancel: &AtomicBool,
    ) -> Result<RoundSamples>;
}

/// The same count (`settings.samples_per_vertex`) at every vertex baked.
#[derive(Clone, Copy, Debug, Default)]
pub struct FixedCount;

impl RoundBaker for FixedCount {
    fn bake_round(
        &self,
        &RoundSpec {
            scene,
            settings,
            layouts,
            vertices,
        }: &RoundSpec<'_>,
        progress: &Progress,
        cancel: &AtomicBool,
    ) -> Result<RoundSamples> {
        let baker = ivg_bake::Baker::new(scene, *settings)?;
        let total = vertices.len() as u64;
        let done = std::sync::atomic::AtomicU64::new(0);
        progress.set(0, total);
        let on_vertex = |_: u64, _: &VertexSample| {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d.is_multiple_of(64) || d == total {
                progress.set(d, total);
            }
        };
        let samples = ivg_bake::bake_vertices(&baker, layouts, vertices, &on_vertex, &|| {
            cancel.load(Ordering::Relaxed)
        })?;
        let paths = vec![settings.samples_per_vertex; samples.len()];
        Ok(RoundSamples {
            vertices: vertices.to_vec(),
            samples,
            paths,
        })
    }
}

/// A round swapped in.
#[derive(Debug)]
pub struct RoundUpdate {
    /// Rounds combined so far (the preview is round 1).
    pub rounds: usize,
    /// Paths per vertex so far.
    pub samples_per_vertex: u32,
    /// The combined grids.
    pub grids: Vec<BakedGrid>,
    /// The combined surface bakes (empty when the scene has none).
    pub surfaces: Vec<SurfaceBake>,
    /// Their estimated error.
    pub error: ErrorEstimate,
    /// Seconds the round took.
    pub seconds: f64,
    /// Vertices the round baked.
    pub vertices: usize,
    /// Paths the round traced.
    pub paths: u64,
    /// Where they were cached, or why not.
    pub cached: Result<PathBuf>,
}

/// What [`refine`] needs besides the scene.
#[derive(Clone, Debug)]
pub struct Refinement {
    /// The preview's settings (round 0's count and the scene's seed).
    pub settings: BakeSettings,
    /// Per-round counts ([`schedule`]).
    pub rounds: Vec<u32>,
    /// The preview's cache key.
    pub key: u64,
    /// The cache, if any.
    pub cache_root: Option<PathBuf>,
    /// The scene's target error: adaptive rounds that end once it is
    /// reached (module doc); `None`: every vertex in every round.
    pub target_error: Option<f64>,
    /// The surface bakes of the rounds done, refined beside the grids
    /// (module doc); empty when the scene has none.
    pub surfaces: Vec<SurfaceBake>,
}

/// Remaining time of the refinement at the rate of the last round:
/// `seconds_per_path × paths left` (the running round's share done
/// subtracted).
pub fn refinement_eta(
    seconds_per_path: f64,
    vertices: u64,
    rounds_left: &[u32],
    current_done: f32,
) -> Option<Duration> {
    let first = f64::from(*rounds_left.first()?) * f64::from(1.0 - current_done.clamp(0.0, 1.0));
    let rest: f64 = rounds_left.iter().skip(1).map(|&n| f64::from(n)).sum();
    let seconds = seconds_per_path * vertices as f64 * (first + rest);
    (seconds.is_finite() && seconds >= 0.0).then(|| Duration::from_secs_f64(seconds))
}

/// Runs the rounds after `acc.rounds()` of `plan.rounds`, calling `on_round`
/// after each with the combined grids (cached as they come), until the
/// plan's target error is reached or no vertex needs more. Stops with an
/// error naming the round on failure or cancel; the rounds already sent
/// stay valid.
pub fn refine(
    scene: &Scene,
    plan: &Refinement,
    mut acc: Accumulator,
    baker: &dyn RoundBaker,
    progress: &Progress,
    cancel: &AtomicBool,
    on_round: &dyn Fn(RoundUpdate),
) -> Result<Accumulator> {
    let totals = cumulative(&plan.rounds);
    let threshold = plan.settings.backface_threshold;
    // The refined entry this run supersedes (the preview's is kept).
    let mut previous_entry =
        (acc.rounds() >= 2).then(|| round_key(plan.key, totals[acc.rounds() as usize - 1]));
    let mut surfaces = plan.surfaces.clone();
    for (r, (&budget, &total)) in plan.rounds.iter().zip(&totals).enumerate() {
        if r < acc.rounds() as usize {
            continue;
        }
        if plan
            .target_error
            .is_some_and(|t| acc.rounds() >= 2 && acc.error(threshold).relative <= t)
        {
            break;
        }
        let vertices = acc.needing(plan.target_error, threshold);
        if vertices.is_empty() {
            break;
        }
        let settings = BakeSettings {
            samples_per_vertex: budget,
            seed: round_seed(plan.settings.seed, r),
            ..plan.settings
        };
        progress.stage(&format!(
            "refining: round {} of {} ({} → {} paths/vertex)",
            r + 1,
            plan.rounds.len(),
            total - budget,
            total
        ));
        let start = Instant::now();
        let round = baker
            .bake_round(
                &RoundSpec {
                    scene,
                    settings: &settings,
                    layouts: acc.layouts(),
                    vertices: &vertices,
                },
                progress,
                cancel,
            )
            .map_err(|e| ViewerError::Round {
                round: r + 1,
                source: Box::new(e),
            })?;
        acc.add(&round)?;
        if !surfaces.is_empty() {
            progress.stage(&format!(
                "refining: round {} of {}, surface bakes",
                r + 1,
                plan.rounds.len()
            ));
            let more = bake_surfaces(scene, &settings, progress, cancel).map_err(|e| {
                ViewerError::Round {
                    round: r + 1,
                    source: Box::new(e),
                }
            })?;
            surfaces = ivg_bake::surface::combine::combine_all(&surfaces, &more)?;
        }
        let grids = acc.grids(&plan.settings)?;
        let cached = cache_round(plan, r, total, &grids, &surfaces, &mut previous_entry);
        on_round(RoundUpdate {
            rounds: r + 1,
            samples_per_vertex: total,
            grids,
            surfaces: surfaces.clone(),
            error: acc.error(threshold),
            seconds: start.elapsed().as_secs_f64(),
            vertices: round.vertices.len(),
            paths: round.total_paths(),
            cached,
        });
    }
    Ok(acc)
}

/// One round's surface bakes, at the round's paths per vertex and seed.
fn bake_surfaces(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<Vec<SurfaceBake>> {
    let baker = ivg_bake::Baker::new(scene, *settings)?;
    let baked = ivg_bake::surface::bake_surfaces(
        &baker,
        scene,
        &|done, total| progress.set(done, total),
        &|| cancel.load(Ordering::Relaxed),
    )?;
    Ok(baked.into_iter().map(|(s, _)| s).collect())
}

/// Caches the grids and surface bakes after round `r` (0-based, `total`
/// paths per vertex so far): the preview under the plan's key, later
/// rounds under [`round_key`], each replacing `previous_entry`, the
/// refined entry it supersedes (which becomes this one).
fn cache_round(
    plan: &Refinement,
    r: usize,
    total: u32,
    grids: &[BakedGrid],
    surfaces: &[SurfaceBake],
    previous_entry: &mut Option<u64>,
) -> Result<PathBuf> {
    let key = if r == 0 {
        plan.key
    } else {
        round_key(plan.key, total)
    };
    let cached = match &plan.cache_root {
        Some(root) => {
            let written = crate::cache::write(root, key, grids, surfaces);
            if written.is_ok()
                && r > 0
                && let Some(old) = previous_entry.replace(key)
            {
                // Best effort: the older refined entry is superseded.
                let _ = std::fs::remove_dir_all(crate::cache::entry_dir(root, old));
            }
            written
        }
        None => Err(ViewerError::NoCacheFolder),
    };
    if r > 0 && previous_entry.is_none() {
        *previous_entry = Some(key);
    }
    cached
}

/// Why a refinement ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RefineEnd {
    /// The estimated error reached the scene's target error.
    TargetError(f64),
    /// Every round of the schedule ran: the scene's paths per vertex, with
    /// the estimated error above its target error if it has one.
    AllRounds {
        /// The target error not reached, if the scene has one.
        above_target: Option<f64>,
    },
    /// No vertex needed more paths for the target (its Neyman share met).
    SharesMet,
}

impl RefineEnd {
    /// How `acc` ended under `plan`.
    fn of(acc: &Accumulator, plan: &Refinement) -> RefineEnd {
        let error = acc.error(plan.settings.backface_threshold).relative;
        match plan.target_error {
            Some(t) if error <= t => RefineEnd::TargetError(t),
            _ if acc.rounds() as usize >= plan.rounds.len() => RefineEnd::AllRounds {
                above_target: plan.target_error,
            },
            _ => RefineEnd::SharesMet,
        }
    }
}

impl std::fmt::Display for RefineEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RefineEnd::TargetError(t) => write!(f, "target error {:.2}% reached", t * 100.0),
            RefineEnd::AllRounds { above_target: None } => {
                write!(f, "the scene's paths per vertex reached")
            }
            RefineEnd::AllRounds {
                above_target: Some(t),
            } => write!(
                f,
                "the scene's paths per vertex reached, above its target error {:.2}%",
                t * 100.0
            ),
            RefineEnd::SharesMet => write!(f, "no vertex needs more paths for the target error"),
        }
    }
}

/// The refinement thread as the UI sees it: rounds arrive on a channel as
/// they finish; the job's own result says how it ended.
#[derive(Debug)]
pub struct RefineJob {
    /// The thread (its result: how the refinement ended).
    pub job: Job<Result<RefineEnd>>,
    updates: std::sync::mpsc::Receiver<RoundUpdate>,
    /// Per-round paths per vertex, the preview first.
    pub rounds: Vec<u32>,
    /// Rounds combined in the grids shown.
    pub rounds_done: usize,
    /// Grid vertices.
    pub vertices: u64,
    /// Seconds per path of the last round (preview or refined), if known.
    pub seconds_per_path: Option<f64>,
    /// When the running round started.
    round_started: Instant,
}

impl RefineJob {
    /// Starts refining `scene` from `grids` (the combination of `rounds_done`
    /// rounds of `plan`) with `baker`; `seconds_per_path` seeds the ETA.
    pub fn start(
        scene: std::sync::Arc<Scene>,
        plan: Refinement,
        grids: &[BakedGrid],
        rounds_done: usize,
        seconds_per_path: Option<f64>,
        baker: std::sync::Arc<dyn RoundBaker>,
    ) -> Result<RefineJob> {
        let acc = Accumulator::from_grids(grids, rounds_done as u32);
        let vertices = acc.vertex_count() as u64;
        let rounds = plan.rounds.clone();
        let (sender, updates) = std::sync::mpsc::channel();
        let job = Job::spawn("refine", move |progress, cancel| {
            let send = |u: RoundUpdate| {
                // The UI may have closed the scene: nobody to tell.
                let _ = sender.send(u);
            };
            let acc = refine(&scene, &plan, acc, baker.as_ref(), progress, cancel, &send)?;
            Ok(RefineEnd::of(&acc, &plan))
        })?;
        Ok(RefineJob {
            job,
            updates,
            rounds,
            rounds_done,
            vertices,
            seconds_per_path,
            round_started: Instant::now(),
        })
    }

    /// The rounds finished since the last call, in order.
    pub fn take_rounds(&mut self) -> Vec<RoundUpdate> {
        let updates: Vec<RoundUpdate> = self.updates.try_iter().collect();
        if let Some(last) = updates.last() {
            self.seconds_per_path = Some(last.seconds / last.paths.max(1) as f64);
            self.rounds_done = last.rounds;
            self.round_started = Instant::now();
        }
        updates
    }

    /// Remaining time of the running round and of all rounds left.
    pub fn eta(&self) -> Option<(Duration, Duration)> {
        let left = self.rounds.get(self.rounds_done..)?;
        let done = self.job.progress().fraction().unwrap_or(0.0);
        let elapsed = self.round_started.elapsed().as_secs_f64();
        let paths = f64::from(*left.first()?) * self.vertices as f64;
        // The running round's own rate once it has some work done, else the last round's.
        let rate = if done > 0.05 {
            elapsed / (f64::from(done) * paths)
        } else {
            self.seconds_per_path?
        };
        let total = refinement_eta(rate, self.vertices, left, done)?;
        let round = refinement_eta(rate, self.vertices, &left[..1], done)?;
        Some((round, total))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn rounds_double_up_to_the_target_and_seeds_differ() {
        assert_eq!(schedule(256, 4096), [256, 512, 1024, 2048, 256]);
        assert_eq!(cumulative(&schedule(256, 4096)).last(), Some(&4096));
        assert_eq!(schedule(16, 16), [16]);
        assert_eq!(schedule(256, 100), [256]);
        assert_eq!(schedule(256, 257), [256, 2]);
        assert_eq!(cumulative(&[4, 8, 16]), [4, 12, 28]);
        assert_eq!(round_seed(7, 0), 7);
        let seeds: std::collections::HashSet<u64> = (0..32).map(|r| round_seed(7, r)).collect();
        assert_eq!(seeds.len(), 32);
        let mut scene = Scene::default();
        assert_eq!(
            refinement_target(&scene),
            BakeSettings::production().samples_per_vertex
        );
        scene.bake.samples_per_vertex = Some(1024);
        assert_eq!(refinement_target(&scene), 1024);
    }

    /// A few dozen vertices: a statue in a volume grid over a floor with a
    /// planar grid, one point light, two bounces.
    fn small_scene() -> Scene {
        let room = ivg_testdata::rooms::Room {
            samples_per_vertex: 112,
            camera: false,
            statue: Some(ivg_testdata::rooms::Statue {
                triangles: 500,
                ..Default::default()
            }),
            ..Default::default()
        };
        ivg_scene::scene_file::parse(Path::new("small.toml"), &room.toml()).unwrap()
    }

    fn preview(scene: &Scene) -> (BakeSettings, Vec<BakedGrid>) {
        let settings = BakeSettings {
            samples_per_vertex: 16,
            ..BakeSettings::from_config(&scene.bake)
        };
        let cancel = AtomicBool::new(false);
        let baked = ivg_bake::bake_with_progress(scene, &settings, &|_, _| {}, &cancel).unwrap();
        (settings, baked.grids)
    }

    /// Records the budget and seed of every round it bakes (the hook an
    /// adaptive baker plugs into).
    struct Recording(Mutex<Vec<(u32, u64)>>);

    impl RoundBaker for Recording {
        fn bake_round(
            &self,
            round: &RoundSpec<'_>,
            progress: &Progress,
            cancel: &AtomicBool,
        ) -> Result<RoundSamples> {
            if let Ok(mut calls) = self.0.lock() {
                calls.push((round.settings.samples_per_vertex, round.settings.seed));
            }
            FixedCount.bake_round(round, progress, cancel)
        }
    }

    /// A statue with a surface bake: every round bakes it again, the
    /// combination holds every round's points and comes nearer a converged
    /// bake than the preview was.
    #[test]
    fn surface_bakes_refine_with_the_grids() {
        let mut scene = small_scene();
        let statue = scene
            .objects
            .iter_mut()
            .find(|o| o.name == "statue")
            .unwrap();
        statue.grid = None;
        statue.surface = Some(ivg_scene::SurfaceSpec::DEFAULT);
        let settings = BakeSettings {
            samples_per_vertex: 16,
            ..BakeSettings::from_config(&scene.bake)
        };
        let cancel = AtomicBool::new(false);
        let baked = ivg_bake::bake_with_progress(&scene, &settings, &|_, _| {}, &cancel).unwrap();
        let plan = Refinement {
            settings,
            rounds: vec![16, 32, 64],
            key: 7,
            cache_root: None,
            target_error: None,
            surfaces: baked.surfaces.clone(),
        };
        let updates = Mutex::new(Vec::new());
        refine(
            &scene,
            &plan,
            Accumulator::from_grids(&baked.grids, 1),
            &FixedCount,
            &Progress::new("t"),
            &cancel,
            &|u| updates.lock().unwrap().push(u),
        )
        .unwrap();
        let updates = updates.into_inner().unwrap();
        let last = &updates.last().unwrap().surfaces[0];
        let points: u64 = [16, 32, 64]
            .map(|n| ivg_bake::surface::surface_point_total(&scene, n))
            .iter()
            .sum();
        assert_eq!(last.points, points);
        // Nearer a 1024-path bake than the preview was.
        let converged = BakeSettings {
            samples_per_vertex: 1024,
            seed: 99,
            ..settings
        };
        let truth = ivg_bake::bake_with_progress(&scene, &converged, &|_, _| {}, &cancel).unwrap();
        let off = |s: &SurfaceBake| {
            let c = &truth.surfaces[0].coefficients;
            let d: f64 = s
                .coefficients
                .iter()
                .zip(c)
                .map(|(a, b)| f64::from(a - b).powi(2))
                .sum();
            d.sqrt()
        };
        let ratio = off(last) / off(&baked.surfaces[0]);
        assert!(ratio < 0.7, "the refined bake is {ratio:.2}× as far off");
    }

    /// Rounds of 16, 32, 64 paths combine to their sample-weighted mean; the
    /// error estimated from their spread is within a factor 2 of the error
    /// measured against a 4096-path bake; each round is cached and the
    /// older refined entry removed; a second start resumes from the best
    /// entry and runs only the rounds left.
    #[test]
    fn rounds_combine_estimate_their_error_cache_and_resume() {
        let scene = small_scene();
        let (settings, grids) = preview(&scene);
        let root = std::env::temp_dir().join(format!("ivg-refine-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let plan = Refinement {
            settings,
            rounds: vec![16, 32, 64],
            key: 42,
            cache_root: Some(root.clone()),
            target_error: None,
            surfaces: Vec::new(),
        };
        let recording = Recording(Mutex::new(Vec::new()));
        let updates = Mutex::new(Vec::new());
        let cancel = AtomicBool::new(false);
        let acc = refine(
            &scene,
            &plan,
            Accumulator::from_grids(&grids, 1),
            &recording,
            &Progress::new("t"),
            &cancel,
            &|u| updates.lock().unwrap().push(u),
        )
        .unwrap();
        let updates = updates.into_inner().unwrap();
        assert_eq!(
            *recording.0.lock().unwrap(),
            [(32, round_seed(0, 1)), (64, round_seed(0, 2))]
        );
        assert_eq!(updates.iter().map(|u| u.rounds).collect::<Vec<_>>(), [2, 3]);
        assert_eq!(updates[1].samples_per_vertex, 112);
        assert!(updates.iter().all(|u| u.error.from_spread));
        assert!(
            updates[1].error.relative < updates[0].error.relative,
            "{updates:?}"
        );

        // The mean is the sample-weighted mean of the three rounds.
        let layouts = acc.layouts().to_vec();
        let all: Vec<u64> = (0..acc.vertex_count() as u64).collect();
        let round = |r: usize, n: u32| {
            let s = BakeSettings {
                samples_per_vertex: n,
                seed: round_seed(0, r),
                ..settings
            };
            FixedCount
                .bake_round(
                    &RoundSpec {
                        scene: &scene,
                        settings: &s,
                        layouts: &layouts,
                        vertices: &all,
                    },
                    &Progress::new("t"),
                    &cancel,
                )
                .unwrap()
        };
        let rounds = [round(1, 32), round(2, 64)];
        let combined = &updates[1].grids;
        let raw0 = Accumulator::from_grids(&grids, 1);
        for t in 0..acc.vertex_count() {
            let (v, v0) = (acc.irradiance(t).unwrap(), raw0.irradiance(t).unwrap());
            for i in [0, 13, 53] {
                let want = (16.0 * v0[i]
                    + 32.0 * f64::from(rounds[0].samples[t].irradiance[i])
                    + 64.0 * f64::from(rounds[1].samples[t].irradiance[i]))
                    / 112.0;
                assert!(
                    (v[i] - want).abs() <= 1e-5 * want.abs().max(1e-3),
                    "{t} {i}"
                );
            }
        }
        assert_eq!(combined[0].samples_per_vertex, 112);

        // Against a converged bake with its own seed.
        let reference = {
            let s = BakeSettings {
                samples_per_vertex: 4096,
                seed: 99,
                ..settings
            };
            ivg_bake::bake_with_progress(&scene, &s, &|_, _| {}, &cancel)
                .unwrap()
                .grids
        };
        let (mut err, mut signal) = (0.0f64, 0.0f64);
        for (g, r) in combined.iter().zip(&reference) {
            for v in 0..g.irradiance.len() {
                if g.state[v] != ivg_grid::VertexState::Valid {
                    continue;
                }
                for d in 0..6 {
                    let y = |x: &[f32; ivg_grid::FLOATS_PER_VERTEX]| {
                        (0..3)
                            .map(|c| {
                                let (i, sign) = ivg_bake::combine::projection(d, c);
                                sign * f64::from(x[i])
                            })
                            .sum::<f64>()
                            / 3.0
                    };
                    let (a, b) = (y(&g.irradiance[v]), y(&r.irradiance[v]));
                    err += (a - b).powi(2);
                    signal += a * a;
                }
            }
        }
        let measured = (err / signal).sqrt();
        let estimated = updates[1].error.relative;
        eprintln!(
            "relative error after 3 rounds: estimated {estimated:.4}, measured {measured:.4}"
        );
        assert!(
            estimated > measured / 2.0 && estimated < measured * 2.0,
            "estimated {estimated}, measured {measured}"
        );

        // The cache holds the best refined round only (and no preview entry
        // here: the preview was baked outside the refinement).
        let entries: Vec<_> = std::fs::read_dir(&root).unwrap().flatten().collect();
        assert_eq!(entries.len(), 1, "{entries:?}");
        let (done, cached) = best_refined(&root, 42, &plan.rounds).unwrap();
        assert_eq!(done, 3);
        assert_eq!(cached.len(), combined.len());
        let resumed = Accumulator::from_grids(&cached, 3);
        assert!(
            (resumed.error(settings.backface_threshold).relative / estimated - 1.0).abs() < 0.02
        );

        // Resuming with one more round runs only that round.
        let longer = Refinement {
            rounds: vec![16, 32, 64, 128],
            ..plan.clone()
        };
        let (done, cached) = best_refined(&root, 42, &longer.rounds).unwrap();
        assert_eq!(done, 3);
        let recording = Recording(Mutex::new(Vec::new()));
        let acc = refine(
            &scene,
            &longer,
            Accumulator::from_grids(&cached, done as u32),
            &recording,
            &Progress::new("t"),
            &cancel,
            &|_| {},
        )
        .unwrap();
        assert_eq!(*recording.0.lock().unwrap(), [(128, round_seed(0, 3))]);
        assert_eq!(acc.min_paths(), 240);
        assert_eq!(
            best_refined(&root, 42, &longer.rounds).map(|b| b.0),
            Some(4)
        );
        let entries = std::fs::read_dir(&root).unwrap().count();
        assert_eq!(entries, 1, "the round-3 entry was superseded");

        // A cancelled refinement stops with an error naming the round.
        let stop = AtomicBool::new(true);
        let r = refine(
            &scene,
            &longer,
            Accumulator::from_grids(&grids, 1),
            &FixedCount,
            &Progress::new("t"),
            &stop,
            &|_| {},
        );
        assert!(
            matches!(&r, Err(e @ ViewerError::Round { round: 2, .. }) if e.is_cancelled()),
            "{r:?}"
        );
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// With a target error, rounds after the second bake only the vertices
    /// whose Neyman share exceeds their paths, the refinement ends once the
    /// estimated error reaches the target, and it is deterministic.
    #[test]
    fn adaptive_rounds_bake_fewer_vertices_and_stop_at_the_target() {
        let scene = small_scene();
        let (settings, grids) = preview(&scene);
        let threshold = settings.backface_threshold;
        let cancel = AtomicBool::new(false);
        let plan = |target_error| Refinement {
            settings,
            rounds: vec![16, 32, 64, 128, 256, 512],
            key: 7,
            cache_root: None,
            target_error,
            surfaces: Vec::new(),
        };
        let run = |target_error| {
            let updates = Mutex::new(Vec::new());
            let acc = refine(
                &scene,
                &plan(target_error),
                Accumulator::from_grids(&grids, 1),
                &FixedCount,
                &Progress::new("t"),
                &cancel,
                &|u| updates.lock().unwrap().push(u),
            )
            .unwrap();
            (acc, updates.into_inner().unwrap())
        };
        let (fixed, fixed_updates) = run(None);
        let all = fixed.vertex_count();
        assert!(fixed_updates.iter().all(|u| u.vertices == all));
        // Half the error two rounds reach: a few rounds away.
        let target = fixed_updates[0].error.relative / 2.0;
        let (adaptive, updates) = run(Some(target));
        let counts: Vec<usize> = updates.iter().map(|u| u.vertices).collect();
        let errors: Vec<f64> = updates.iter().map(|u| u.error.relative).collect();
        eprintln!("target {target:.4}: vertices per round {counts:?} of {all}, errors {errors:?}");
        assert_eq!(counts[0], all, "the second round bakes every vertex");
        assert!(
            counts[1..].iter().any(|&n| n > 0 && n < all),
            "{counts:?} of {all}"
        );
        let last = errors.last().copied().unwrap();
        assert!(last <= target, "{errors:?} against {target}");
        assert!(
            errors[..errors.len() - 1].iter().all(|&e| e > target),
            "it goes on only while above the target: {errors:?}"
        );
        assert!(updates.len() < fixed_updates.len(), "{counts:?}");
        let spent: u64 = updates.iter().map(|u| u.paths).sum();
        let fixed_spent: u64 = fixed_updates.iter().map(|u| u.paths).sum();
        assert!(spent < fixed_spent);
        let (again, _) = run(Some(target));
        assert_eq!(
            again.grids(&settings).unwrap(),
            adaptive.grids(&settings).unwrap(),
            "deterministic"
        );
        assert!(adaptive.error(threshold).relative <= target);
        assert_eq!(
            RefineEnd::of(&adaptive, &plan(Some(target))),
            RefineEnd::TargetError(target)
        );
        assert_eq!(
            RefineEnd::of(&fixed, &plan(None)),
            RefineEnd::AllRounds { above_target: None }
        );
    }

    #[test]
    fn eta_counts_the_paths_left() {
        let eta = refinement_eta(1e-3, 10, &[100, 200], 0.5).unwrap();
        assert!((eta.as_secs_f64() - 1e-3 * 10.0 * 250.0).abs() < 1e-9);
        assert_eq!(refinement_eta(1e-3, 10, &[], 0.0), None);
    }
}
