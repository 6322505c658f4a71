//! A bake to a target error, one deterministic round at a time.

use std::time::Instant;

use glam::Vec3;
use ivg_scene::TargetAllocation;
use rayon::prelude::*;

use super::allocation::GridSums;
use super::report::{AdaptiveReport, Decisions, RoundReport, histogram, quantile, quantile_u64};
use super::settings::AdaptiveSettings;
use crate::bake::{Assembly, assemble_grids, baked_position};
use crate::baker::Baker;
use crate::error::{BakeError, Result};
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::replica::{VertexEstimate, VertexStream};
use crate::vertex::sample::VertexSample;
use ivg_grid::grid::GridLayout;

/// A round asks for `(r/E)²` times the replicas (the error falls as
/// `1/sqrt(paths)`), times this margin against stopping just short.
const GROWTH_MARGIN: f64 = 1.1;

/// At most this factor more replicas per round: the estimate `r` of a few
/// replicas is itself noisy.
const MAX_GROWTH: u32 = 4;

/// A bake to a target error, one round at a time ([module doc](crate::adaptive)).
pub struct AdaptiveBake<'b, 'a> {
    baker: &'b Baker<'a>,
    layouts: Vec<GridLayout>,
    adaptive: AdaptiveSettings,
    streams: Vec<VertexStream>,
    grid_of: Vec<usize>,
    /// Each vertex's relocation offset (baked position − lattice position).
    offsets: Vec<Vec3>,
    /// Per vertex, whether it is an uncovered 2D vertex, assembled invalid
    /// ([`crate::vertex::footprint`]).
    uncovered: Vec<bool>,
    pub(super) estimates: Vec<VertexEstimate>,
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
        let scene = baker.path_tracer().scene();
        let masks: Vec<Vec<bool>> = layouts
            .iter()
            .map(|l| crate::vertex::footprint::uncovered(scene, l))
            .collect();
        let mut uncovered = Vec::new();
        for t in 0..numbering.total() {
            let Some((g, v)) = numbering.locate(t) else {
                break;
            };
            uncovered.push(masks[g].get(v).copied().unwrap_or(false));
            let (point, lattice) = baked_position(baker, &layouts[g], v);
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
            uncovered,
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

    /// Vertex `t`'s relative error ([module doc](crate::adaptive)).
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
    pub(super) fn wanted(&self, t: usize) -> u32 {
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

    /// Runs the next round ([module doc](crate::adaptive)); `on_vertex()` is called from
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
            .zip(&self.uncovered)
            .map(|((e, &offset), &uncovered)| {
                if uncovered {
                    VertexSample::uncovered()
                } else {
                    VertexSample {
                        offset,
                        ..e.sample()
                    }
                }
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
