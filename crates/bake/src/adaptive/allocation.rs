//! How paths are shared among vertices for an energy-weighted target:
//! Neyman's rule from the sums over a grid's valid vertices, and the bound
//! on what any split of paths can save.

use crate::vertex::replica::VertexEstimate;

/// A grid's sums over its valid vertices (see [`TargetAllocation`]).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct GridSums {
    pub(super) vertices: usize,
    /// `Σ |I_v|`.
    pub(super) magnitude: f64,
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
    pub(super) fn add(&mut self, e: &VertexEstimate) {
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

    pub(super) fn merge(&mut self, o: &GridSums) {
        self.vertices += o.vertices;
        self.magnitude += o.magnitude;
        self.energy += o.energy;
        self.spread += o.spread;
        self.spread_sq += o.spread_sq;
        self.variance += o.variance;
    }

    /// [`paths_per_spread`] of these vertices, in replicas.
    pub(super) fn replicas_per_spread(&self, target: f64) -> f64 {
        paths_per_spread(self.spread, self.energy, target)
    }

    /// The fewest paths any split over these vertices needs for a given
    /// energy-weighted noise, as a share of a fixed count's:
    /// `(Σ s)² / (V · Σ s²)` (Neyman allocation `K_v ∝ s_v` against
    /// `K_v = K`; 1 when the spreads are all equal or unknown).
    pub(super) fn allocation_bound(&self) -> f64 {
        if self.spread_sq > 0.0 {
            self.spread * self.spread / (self.vertices as f64 * self.spread_sq)
        } else {
            1.0
        }
    }

    pub(super) fn noise(&self) -> f64 {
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
