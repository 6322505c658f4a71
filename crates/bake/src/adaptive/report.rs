//! What an adaptive bake did: each round, the pilot's decisions, and the
//! paths per vertex and errors reached.

use ivg_scene::TargetAllocation;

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

pub(super) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

pub(super) fn quantile_u64(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// `(lo, vertices)` per power-of-two bin `[lo, 2·lo)` of path counts,
/// ascending, empty bins left out.
pub(super) fn histogram(sorted: &[u64]) -> Vec<(u64, usize)> {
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
    /// ([`AdaptiveBake::noise`](super::AdaptiveBake::noise)).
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
