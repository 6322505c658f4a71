//! How to bake to a target error: the target, how it is shared among the
//! vertices, the replicas and the bias budget.

use ivg_scene::TargetAllocation;

use crate::error::{BakeError, Result};

/// How to bake to a target error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// Target relative standard error `E` ([module doc](crate::adaptive)), in (0, 1]: of each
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
    /// Stop paths at the depth cutoff ([module doc](crate::adaptive)).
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
