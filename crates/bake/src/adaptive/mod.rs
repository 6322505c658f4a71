//! Baking to a target error: adaptive paths per vertex in deterministic
//! rounds, a depth cutoff with bounded bias, and negligible light sources
//! left out.
//!
//! **Error measure.** A vertex's relative standard error is
//! `r_v = sqrt(Σ_δ se_δ²) / max(|I_v|, f · Ī_g)` with `se_δ` the replica
//! standard error of `I_δ · δ` ([`crate::vertex::replica`]), `|I_v| = sqrt(Σ_δ (I_δ·δ)²)`,
//! `Ī_g` the mean `|I|` over the valid vertices of its grid after the last
//! round and `f` = [`AdaptiveSettings::floor`]: the floor keeps vertices that
//! see almost nothing (deep in a corner, under an object) from spending the
//! cap on an error nobody can see.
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

use glam::Vec3;
use ivg_scene::Scene;
pub use ivg_scene::TargetAllocation;
use rayon::prelude::*;

use crate::bake::{Assembly, Bake, assemble_grids, finish_bake, grid_layouts};
use crate::baker::Baker;
use crate::effects::{Effect, EffectAccount, EffectPlan, EffectTable, Status, TimedAccount};
use crate::error::{BakeError, Result};
use crate::path::Skipped;
use crate::settings::BakeSettings;
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::replica::{VertexEstimate, VertexStream};
use crate::vertex::sample::VertexSample;
use ivg_grid::grid::GridLayout;

/// Every this many vertices of a grid is traced in the pilot.
pub const PILOT_STRIDE: usize = 4;

/// A round asks for `(r/E)²` times the replicas (the error falls as
/// `1/sqrt(paths)`), times this margin against stopping just short.
const GROWTH_MARGIN: f64 = 1.1;

/// At most this factor more replicas per round: the estimate `r` of a few
/// replicas is itself noisy.
const MAX_GROWTH: u32 = 4;

/// Seed salt of the pilot's streams (never those of the bake).
const PILOT_SALT: u64 = 0x5049_4C4F_5421_0001;

/// How to bake to a target error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// Target relative standard error `E` (module doc), in (0, 1]: of each
    /// vertex or of the whole bake, as [`AdaptiveSettings::allocation`] says.
    pub target_error: f64,
    /// How `E` is shared among the vertices.
    pub allocation: TargetAllocation,
    /// Paths per replica `M`.
    pub replica_paths: u32,
    /// Replicas of round 0 (≥ 2: the error needs two).
    pub min_replicas: u32,
    /// Floor `f` of the error's denominator, as a fraction of the grid's mean.
    pub floor: f64,
    /// Stop paths at the depth cutoff (module doc).
    pub depth_cutoff: bool,
    /// Leave out light sources below `b·E` in every grid.
    pub skip_negligible: bool,
    /// Bias budget `b` as a fraction of `E`: the depth cutoff and the
    /// negligible sources may each leave out at most `b·E` of the energy.
    /// Bias adds to the noise in quadrature, so `b = 1/4` costs at most 3%
    /// more total error; `b = 1` is the literal "below the target".
    pub bias_fraction: f64,
}

impl AdaptiveSettings {
    /// Settings for `target_error` under a cap of `max_paths` per vertex:
    /// energy-weighted, `M = clamp(max_paths / 64, 16, 256)`, 8 replicas in
    /// round 0, floor 0.1 (for a per-vertex target).
    pub fn new(target_error: f64, max_paths: u32) -> AdaptiveSettings {
        AdaptiveSettings {
            target_error,
            allocation: TargetAllocation::EnergyWeighted,
            replica_paths: (max_paths / 64).clamp(16, 256),
            min_replicas: 8,
            floor: 0.1,
            depth_cutoff: true,
            skip_negligible: true,
            bias_fraction: 0.25,
        }
    }

    /// Checks ranges against the bake's cap, naming the setting.
    pub fn validate(&self, max_paths: u32) -> Result<()> {
        let bad = |setting, message: String| Err(BakeError::InvalidSetting { setting, message });
        if !(self.target_error.is_finite() && self.target_error > 0.0 && self.target_error <= 1.0) {
            return bad(
                "target_error",
                format!("{} must be in (0, 1]", self.target_error),
            );
        }
        if self.replica_paths == 0 || self.min_replicas < 2 {
            return bad(
                "replica_paths",
                format!(
                    "{} paths × {} replicas: need ≥ 1 path and ≥ 2 replicas",
                    self.replica_paths, self.min_replicas
                ),
            );
        }
        if u64::from(self.replica_paths) * u64::from(self.min_replicas) > u64::from(max_paths) {
            return bad(
                "samples_per_vertex",
                format!(
                    "cap {max_paths} is below the first round ({} × {} paths)",
                    self.min_replicas, self.replica_paths
                ),
            );
        }
        if !(self.bias_fraction.is_finite() && (0.0..=1.0).contains(&self.bias_fraction)) {
            return bad(
                "bias_fraction",
                format!("{} must be in [0, 1]", self.bias_fraction),
            );
        }
        if !(self.floor.is_finite() && self.floor >= 0.0) {
            return bad("floor", format!("{} must be finite and ≥ 0", self.floor));
        }
        Ok(())
    }

    /// Replicas a vertex may have at most under a cap of `max_paths`.
    pub(crate) fn max_replicas(&self, max_paths: u32) -> u32 {
        (max_paths / self.replica_paths).max(self.min_replicas)
    }
}

/// A grid's sums over its valid vertices (see [`TargetAllocation`]).
#[derive(Clone, Copy, Debug, Default)]
struct GridSums {
    vertices: usize,
    /// `Σ |I_v|`.
    magnitude: f64,
    /// `Σ |I_v|²`.
    energy: f64,
    /// `Σ s_v`.
    spread: f64,
    /// `Σ s_v²`.
    spread_sq: f64,
    /// `Σ se_v²`.
    variance: f64,
}

impl GridSums {
    fn add(&mut self, e: &VertexEstimate) {
        let m = e.magnitude();
        let se = e.standard_error();
        self.vertices += 1;
        self.magnitude += m;
        self.energy += m * m;
        let spread = e.replica_spread();
        self.spread += spread;
        self.spread_sq += spread * spread;
        self.variance += se * se;
    }

    fn merge(&mut self, o: &GridSums) {
        self.vertices += o.vertices;
        self.magnitude += o.magnitude;
        self.energy += o.energy;
        self.spread += o.spread;
        self.spread_sq += o.spread_sq;
        self.variance += o.variance;
    }

    /// [`paths_per_spread`] of these vertices, in replicas.
    fn replicas_per_spread(&self, target: f64) -> f64 {
        paths_per_spread(self.spread, self.energy, target)
    }

    /// The fewest paths any split over these vertices needs for a given
    /// energy-weighted noise, as a share of a fixed count's:
    /// `(Σ s)² / (V · Σ s²)` (Neyman allocation `K_v ∝ s_v` against
    /// `K_v = K`; 1 when the spreads are all equal or unknown).
    fn allocation_bound(&self) -> f64 {
        if self.spread_sq > 0.0 {
            self.spread * self.spread / (self.vertices as f64 * self.spread_sq)
        } else {
            1.0
        }
    }

    fn noise(&self) -> f64 {
        if self.energy > 0.0 {
            (self.variance / self.energy).sqrt()
        } else {
            0.0
        }
    }
}

/// Neyman's rule for an energy-weighted noise `target`: a vertex whose one
/// path (or replica) spreads `s_v` needs `s_v` times this, `Σ s / (E² Σ |I|²)`
/// from the sums `spread = Σ s_u` and `energy = Σ |I_u|²` over the valid
/// vertices, in the unit `s` was measured in: the fewest paths that bring
/// `sqrt(Σ se² / Σ |I|²)` to `E`. 0 where nothing is received.
pub fn paths_per_spread(spread: f64, energy: f64, target: f64) -> f64 {
    let denominator = target * target * energy;
    if denominator > 0.0 {
        spread / denominator
    } else {
        0.0
    }
}

/// What one round did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundReport {
    /// Round number (0 first).
    pub round: u32,
    /// Vertices traced this round.
    pub vertices: usize,
    /// Paths traced this round.
    pub paths: u64,
    /// Vertices still above the target and below the cap afterwards.
    pub remaining: usize,
    /// Median relative error over valid vertices afterwards.
    pub median_error: f64,
    /// Largest relative error over valid vertices afterwards.
    pub max_error: f64,
    /// [`AdaptiveReport::allocation_bound`] from the spreads afterwards (after
    /// round 0 it already says whether adaptivity can pay on the scene).
    pub allocation_bound: f64,
    /// Seconds of the round.
    pub seconds: f64,
}

/// A bake to a target error, one round at a time (module doc).
pub struct AdaptiveBake<'b, 'a> {
    baker: &'b Baker<'a>,
    layouts: Vec<GridLayout>,
    adaptive: AdaptiveSettings,
    streams: Vec<VertexStream>,
    grid_of: Vec<usize>,
    /// Each vertex's relocation offset (baked position − lattice position).
    offsets: Vec<Vec3>,
    estimates: Vec<VertexEstimate>,
    /// Per grid, the floor of the error's denominator.
    floors: Vec<f64>,
    /// `Σ s_u / (E² Σ |I_u|²)` over all grids: replicas per unit of spread
    /// ([`TargetAllocation::EnergyWeighted`]).
    replicas_per_spread: f64,
    rounds: Vec<RoundReport>,
}

impl<'b, 'a> AdaptiveBake<'b, 'a> {
    /// A bake of `layouts`' vertices with `baker` to `adaptive`'s target;
    /// nothing is traced yet.
    pub fn new(
        baker: &'b Baker<'a>,
        layouts: Vec<GridLayout>,
        adaptive: AdaptiveSettings,
    ) -> Result<AdaptiveBake<'b, 'a>> {
        adaptive.validate(baker.settings().samples_per_vertex)?;
        let numbering = VertexNumbering::new(&layouts);
        let mut streams = Vec::new();
        let mut grid_of = Vec::new();
        let mut offsets = Vec::new();
        for t in 0..numbering.total() {
            let Some((g, v)) = numbering.locate(t) else {
                break;
            };
            let (point, lattice) = crate::bake::baked_position(baker, &layouts[g], v);
            streams.push(baker.stream(point, g as u64, v as u64));
            offsets.push(point - lattice);
            grid_of.push(g);
        }
        let n = streams.len();
        Ok(AdaptiveBake {
            baker,
            floors: vec![0.0; layouts.len()],
            replicas_per_spread: 0.0,
            layouts,
            adaptive,
            streams,
            grid_of,
            offsets,
            estimates: vec![VertexEstimate::default(); n],
            rounds: Vec::new(),
        })
    }

    /// The rounds done so far.
    pub fn rounds(&self) -> &[RoundReport] {
        &self.rounds
    }

    fn max_replicas(&self) -> u32 {
        self.adaptive
            .max_replicas(self.baker.settings().samples_per_vertex)
    }

    fn valid(&self, e: &VertexEstimate) -> bool {
        e.backface_ratio() <= self.baker.settings().backface_threshold
    }

    /// Vertex `t`'s relative error (module doc).
    pub(crate) fn relative_error(&self, t: usize) -> f64 {
        self.estimates[t].relative_error(self.floors[self.grid_of[t]])
    }

    /// The replicas vertex `t` needs by its current estimate: `K (r_v/E)²`
    /// per vertex, or its share of the bake's total ([`TargetAllocation`]).
    fn needed(&self, t: usize) -> f64 {
        let e = &self.estimates[t];
        match self.adaptive.allocation {
            TargetAllocation::PerVertex => {
                let r = self.relative_error(t);
                f64::from(e.replicas()) * (r / self.adaptive.target_error).powi(2)
            }
            TargetAllocation::EnergyWeighted => e.replica_spread() * self.replicas_per_spread,
        }
    }

    /// How many replicas vertex `t` should have after the next round.
    fn wanted(&self, t: usize) -> u32 {
        let e = &self.estimates[t];
        if e.replicas() == 0 {
            return self.adaptive.min_replicas;
        }
        let k = e.replicas();
        let needed = self.needed(t);
        if !self.valid(e) || needed <= f64::from(k) {
            return k;
        }
        let predicted = (GROWTH_MARGIN * needed).ceil();
        let grown = if predicted.is_finite() {
            predicted.min(f64::from(k * MAX_GROWTH)) as u32
        } else {
            k * MAX_GROWTH
        };
        grown.max(k + 1).min(self.max_replicas())
    }

    /// Whether no vertex would get more paths in another round.
    pub fn finished(&self) -> bool {
        (0..self.estimates.len()).all(|t| self.wanted(t) <= self.estimates[t].replicas())
    }

    /// Runs the next round (module doc); `on_vertex()` is called from
    /// worker threads as each vertex finishes, and when `stop()` turns true
    /// the round ends soon after with [`BakeError::Cancelled`] (the bake
    /// keeps the previous round).
    pub fn round(
        &mut self,
        on_vertex: &(dyn Fn() + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<RoundReport> {
        let start = Instant::now();
        let wanted: Vec<u32> = (0..self.estimates.len()).map(|t| self.wanted(t)).collect();
        let m = self.adaptive.replica_paths;
        let baker = self.baker;
        let streams = &self.streams;
        let updated: Vec<Option<(usize, VertexEstimate)>> = self
            .estimates
            .par_iter()
            .enumerate()
            .filter(|(t, e)| wanted[*t] > e.replicas())
            .map(|(t, e)| {
                if stop() {
                    return None;
                }
                let mut e = e.clone();
                while e.replicas() < wanted[t] {
                    baker.add_replica(&mut e, &streams[t], m);
                }
                on_vertex();
                Some((t, e))
            })
            .collect();
        if stop() {
            return Err(BakeError::Cancelled);
        }
        let mut paths = 0;
        let vertices = updated.len();
        for (t, e) in updated.into_iter().flatten() {
            paths += e.paths() - self.estimates[t].paths();
            self.estimates[t] = e;
        }
        self.update_sums();
        let errors = self.valid_errors();
        let report = RoundReport {
            allocation_bound: self.all_sums().allocation_bound(),
            round: self.rounds.len() as u32,
            vertices,
            paths,
            remaining: (0..self.estimates.len())
                .filter(|&t| self.wanted(t) > self.estimates[t].replicas())
                .count(),
            median_error: quantile(&errors, 0.5),
            max_error: errors.last().copied().unwrap_or(0.0),
            seconds: start.elapsed().as_secs_f64(),
        };
        self.rounds.push(report);
        Ok(report)
    }

    /// Each grid's floor from its valid vertices' mean magnitude, and the
    /// replicas per unit of spread of all grids, summed in index order.
    fn update_sums(&mut self) {
        let sums = self.grid_sums();
        let mut all = GridSums::default();
        for (g, s) in sums.iter().enumerate() {
            self.floors[g] = self.adaptive.floor * s.magnitude / (s.vertices.max(1) as f64);
            all.merge(s);
        }
        self.replicas_per_spread = all.replicas_per_spread(self.adaptive.target_error);
    }

    /// The sums over the valid vertices of all grids, in index order.
    fn all_sums(&self) -> GridSums {
        let mut all = GridSums::default();
        self.grid_sums().iter().for_each(|s| all.merge(s));
        all
    }

    /// Per grid, the sums over its valid vertices, in index order.
    fn grid_sums(&self) -> Vec<GridSums> {
        let mut sums = vec![GridSums::default(); self.layouts.len()];
        for (t, e) in self.estimates.iter().enumerate() {
            if e.replicas() > 0 && self.valid(e) {
                sums[self.grid_of[t]].add(e);
            }
        }
        sums
    }

    /// The energy-weighted relative noise `sqrt(Σ se² / Σ |I|²)` over the
    /// valid vertices of each grid and, last, of all grids together
    /// ([`TargetAllocation::EnergyWeighted`]'s measure).
    pub fn noise(&self) -> Vec<f64> {
        let sums = self.grid_sums();
        let mut all = GridSums::default();
        sums.iter().for_each(|s| all.merge(s));
        sums.iter().chain([&all]).map(GridSums::noise).collect()
    }

    /// Relative errors of the valid vertices, sorted.
    fn valid_errors(&self) -> Vec<f64> {
        let mut v: Vec<f64> = (0..self.estimates.len())
            .filter(|&t| self.valid(&self.estimates[t]))
            .map(|t| self.relative_error(t))
            .collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// Paths each vertex got, in [`VertexNumbering`] order.
    pub fn paths_per_vertex(&self) -> Vec<u64> {
        self.estimates.iter().map(VertexEstimate::paths).collect()
    }

    /// Every vertex's sample so far.
    pub fn samples(&self) -> Vec<VertexSample> {
        self.estimates
            .iter()
            .zip(&self.offsets)
            .map(|(e, &offset)| VertexSample {
                offset,
                ..e.sample()
            })
            .collect()
    }

    /// The grids of the rounds so far (invalid vertices filled).
    pub fn assemble(&self) -> Result<Assembly> {
        assemble_grids(self.layouts.clone(), self.samples(), self.baker.settings())
    }

    /// The report of the rounds so far.
    pub fn report(&self, decisions: &Decisions) -> AdaptiveReport {
        let mut paths = self.paths_per_vertex();
        paths.sort_unstable();
        let errors = self.valid_errors();
        let all = self.all_sums();
        AdaptiveReport {
            target_error: self.adaptive.target_error,
            allocation: self.adaptive.allocation,
            noise: all.noise(),
            allocation_bound: all.allocation_bound(),
            replica_paths: self.adaptive.replica_paths,
            cap: self.baker.settings().samples_per_vertex,
            min_paths: paths.first().copied().unwrap_or(0),
            median_paths: quantile_u64(&paths, 0.5),
            max_paths: paths.last().copied().unwrap_or(0),
            total_paths: paths.iter().sum(),
            histogram: histogram(&paths),
            at_cap: self
                .estimates
                .iter()
                .enumerate()
                .filter(|(t, e)| {
                    e.replicas() >= self.max_replicas()
                        && self.valid(e)
                        && self.needed(*t) > f64::from(e.replicas())
                })
                .count(),
            median_error: quantile(&errors, 0.5),
            p95_error: quantile(&errors, 0.95),
            rounds: self.rounds.clone(),
            decisions: decisions.clone(),
        }
    }
}

/// Position of vertex `v` of `layout` (as [`crate::bake::bake_vertices`] places it).
fn vertex_position(layout: &GridLayout, v: usize) -> Vec3 {
    let [nx, ny, _] = layout.resolution.map(|r| r as usize);
    let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
    layout.position(i as u32, j as u32, k as u32)
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn quantile_u64(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// `(lo, vertices)` per power-of-two bin `[lo, 2·lo)` of path counts,
/// ascending, empty bins left out.
fn histogram(sorted: &[u64]) -> Vec<(u64, usize)> {
    let mut h: Vec<(u64, usize)> = Vec::new();
    for &p in sorted {
        let lo = if p == 0 { 0 } else { 1u64 << p.ilog2() };
        match h.last_mut() {
            Some((q, n)) if *q == lo => *n += 1,
            _ => h.push((lo, 1)),
        }
    }
    h
}

/// What the pilot decided.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Decisions {
    /// Depth the paths stop at, and the estimated tail there.
    pub depth_cutoff: Option<(u32, f64)>,
    /// Light sources left out: label and largest share over the grids.
    pub skipped: Vec<(String, f64)>,
    /// Paths of the pilot.
    pub pilot_paths: u64,
    /// Seconds of the pilot.
    pub pilot_seconds: f64,
}

/// Paths per vertex and errors of an adaptive bake.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveReport {
    /// The target relative error.
    pub target_error: f64,
    /// Whose error the target bounds.
    pub allocation: TargetAllocation,
    /// The energy-weighted relative noise of all grids reached
    /// ([`AdaptiveBake::noise`]).
    pub noise: f64,
    /// The fewest paths any split of paths over the valid vertices needs
    /// for an energy-weighted noise, as a share of a fixed count's, from the
    /// vertices' replica spreads `s_v`: `(Σ s_v)² / (V Σ s_v²)` (Neyman
    /// allocation against the same count everywhere). Noise in the spreads
    /// makes it lower than the truth, so what adaptive sampling can save
    /// on the scene is at most `1 −` this.
    pub allocation_bound: f64,
    /// Paths per replica.
    pub replica_paths: u32,
    /// Paths per vertex at most.
    pub cap: u32,
    /// Fewest paths of a vertex.
    pub min_paths: u64,
    /// Median paths per vertex.
    pub median_paths: u64,
    /// Most paths of a vertex.
    pub max_paths: u64,
    /// Paths of all vertices (the pilot's not included).
    pub total_paths: u64,
    /// `(lo, vertices)` with `lo ≤ paths < 2·lo`, ascending.
    pub histogram: Vec<(u64, usize)>,
    /// Valid vertices that reached the cap above the target.
    pub at_cap: usize,
    /// Median relative error of the valid vertices.
    pub median_error: f64,
    /// 95th percentile of it.
    pub p95_error: f64,
    /// Per round.
    pub rounds: Vec<RoundReport>,
    /// What the pilot decided.
    pub decisions: Decisions,
}

impl std::fmt::Display for AdaptiveReport {
    /// Target, paths per vertex (min/median/max and a histogram), rounds.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "adaptive: target relative error {:.4} ({}), replicas of {} paths, cap {}; \
             reached energy-weighted {:.4}, per vertex median {:.4}, 95% {:.4}; \
             {} vertices at the cap above target",
            self.target_error,
            self.allocation,
            self.replica_paths,
            self.cap,
            self.noise,
            self.median_error,
            self.p95_error,
            self.at_cap
        )?;
        writeln!(
            f,
            "paths per vertex: min {}, median {}, max {}; {} in all (+{} pilot paths, {:.2} s)",
            self.min_paths,
            self.median_paths,
            self.max_paths,
            self.total_paths,
            self.decisions.pilot_paths,
            self.decisions.pilot_seconds
        )?;
        writeln!(
            f,
            "allocation bound: for an energy-weighted noise, any split of paths over these \
             vertices needs at least {:.2}× the paths of the same count everywhere",
            self.allocation_bound
        )?;
        let most = self.histogram.iter().map(|h| h.1).max().unwrap_or(1).max(1);
        for (lo, n) in &self.histogram {
            let bar = "#".repeat((40 * n).div_ceil(most));
            let range = format!("{lo}–{}", (2 * lo).saturating_sub(1));
            writeln!(f, "  {range:>13} paths: {n:>7} vertices {bar}")?;
        }
        for r in &self.rounds {
            writeln!(
                f,
                "  round {}: {} vertices, {} paths, {:.2} s; median error {:.4}, max {:.4}; {} still above target; allocation bound {:.2}",
                r.round,
                r.vertices,
                r.paths,
                r.seconds,
                r.median_error,
                r.max_error,
                r.remaining,
                r.allocation_bound
            )?;
        }
        Ok(())
    }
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

/// The depth cutoff (module doc) from per-grid accounts: `(D, t(D))`, or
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

/// Builds the baker, runs the pilot and applies its decisions (module doc):
/// the first step of [`bake_adaptive`], and of a progressive bake that
/// drives [`AdaptiveBake::round`] itself.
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

#[cfg(test)]
mod tests {
    use super::*;

    fn sums(spreads: &[f64]) -> GridSums {
        GridSums {
            vertices: spreads.len(),
            spread: spreads.iter().sum(),
            spread_sq: spreads.iter().map(|s| s * s).sum(),
            ..GridSums::default()
        }
    }

    #[test]
    fn the_allocation_bound_is_neyman_s_share_of_a_fixed_count() {
        assert_eq!(sums(&[2.0; 5]).allocation_bound(), 1.0);
        assert_eq!(sums(&[]).allocation_bound(), 1.0);
        // Spreads 1 and 3: a fixed count needs K·(1 + 9)/n² per vertex for
        // noise n, Neyman (1 + 3)²/n² in all: 16 / (2 · 10) of the paths.
        assert!((sums(&[1.0, 3.0]).allocation_bound() - 0.8).abs() < 1e-12);
        // One vertex of a thousand carries all the spread.
        let mut one = vec![0.0; 1000];
        one[0] = 1.0;
        assert!((sums(&one).allocation_bound() - 1e-3).abs() < 1e-12);
    }
}
