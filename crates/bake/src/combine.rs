//! Combining independent bakes of the same vertices: rounds of a
//! progressive refinement (the viewer's), each with its own seed, so each
//! is an independent estimate of the same integrals.
//!
//! Per vertex, round `r` contributes `n_r` paths and an estimate `x_r`;
//! the rounds combine as a sample-weighted mean,
//!
//! ```text
//! N = Σ n_r,   x̄ = Σ n_r x_r / N,   M2 = Σ n_r (x_r − x̄)²   (Welford, per round)
//! ```
//!
//! for every one of the 54 irradiance floats and 27 SH floats and the
//! back-face ratio; invalid vertices are then tagged and filled as in any
//! bake ([`crate::assemble_grids`]). The error of the mean comes from the
//! rounds' spread: with `Var x_r = c / n_r`, `E[M2] = (k − 1) c`, so
//! `σ̂²(x̄) = M2 / ((k − 1) N)` — valid under the stratified first segment,
//! where the per-sample i.i.d. formula of a single bake overstates the
//! error. It is tracked for the projections `y_δ,c = I_δ,c · δ` and stored
//! as each vertex's `std_error` (mean over RGB, the field's meaning); with
//! one round only, the i.i.d. estimate is all there is and
//! [`ErrorEstimate::from_spread`] says so.
//!
//! With a target error (the energy-weighted relative noise of
//! [`crate::adaptive`]) a round after the second names only the valid
//! vertices whose Neyman share of the target,
//! [`crate::adaptive::paths_per_spread`] times their spread
//! `s_v = σ̂_v sqrt(N_v)`, exceeds the paths `N_v` they have
//! ([`Accumulator::needing`]); each vertex counts its own rounds `k_v`.
//!
//! A combination rebuilt from grid files ([`Accumulator::from_grids`])
//! takes the means and back-face ratios as stored and `M2` from the stored
//! error; the invalid vertices hold their filled values, which the fill
//! replaces again unless a later round makes such a vertex valid.

use ivg_grid::grid::{FLOATS_PER_VERTEX, SH_FLOATS, irradiance_index};
use ivg_grid::{BakedGrid, GridLayout};

use crate::error::{BakeError, Result};
use crate::settings::BakeSettings;
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::sample::VertexSample;

/// One round's output: the samples of the vertices it baked (numbers in
/// [`crate::VertexNumbering`] order) and the paths each took.
#[derive(Clone, Debug)]
pub struct RoundSamples {
    /// The vertices baked.
    pub vertices: Vec<u64>,
    /// Per vertex baked.
    pub samples: Vec<VertexSample>,
    /// Paths traced per vertex baked.
    pub paths: Vec<u32>,
}

impl RoundSamples {
    /// Paths traced in all.
    pub fn total_paths(&self) -> u64 {
        self.paths.iter().map(|&p| u64::from(p)).sum()
    }
}

/// Index of `y_δ,c = I_δ,c · δ` in the 54 floats and its sign.
pub fn projection(d: usize, c: usize) -> (usize, f64) {
    let sign = if d.is_multiple_of(2) { 1.0 } else { -1.0 };
    (irradiance_index(d, c, d / 2), sign)
}

/// One vertex's running combination.
#[derive(Clone, Debug)]
struct VertexSum {
    paths: f64,
    /// Rounds that baked this vertex.
    rounds: u32,
    irradiance: [f64; FLOATS_PER_VERTEX],
    sh: [f64; SH_FLOATS],
    backface: f64,
    /// Σ n_r (y_r − ȳ)² per projection `d·3 + c`.
    m2: [f64; 18],
    /// i.i.d. variance of the mean per direction (one round only).
    iid_var: [f64; 6],
    /// Where the vertex is baked from, relative to its lattice position
    /// (the same in every round: relocation is deterministic).
    offset: glam::Vec3,
}

impl VertexSum {
    fn empty() -> Self {
        VertexSum {
            paths: 0.0,
            rounds: 0,
            irradiance: [0.0; FLOATS_PER_VERTEX],
            sh: [0.0; SH_FLOATS],
            backface: 0.0,
            m2: [0.0; 18],
            iid_var: [0.0; 6],
            offset: glam::Vec3::ZERO,
        }
    }

    /// Adds an estimate from `n` paths (Welford's weighted update).
    fn add(&mut self, n: f64, s: &VertexSample) {
        if n <= 0.0 {
            return;
        }
        self.offset = s.offset;
        let total = self.paths + n;
        let w = n / total;
        for d in 0..6 {
            for c in 0..3 {
                let (i, sign) = projection(d, c);
                let delta = sign * (f64::from(s.irradiance[i]) - self.irradiance[i]);
                self.m2[d * 3 + c] += n * self.paths / total * delta * delta;
            }
            let e = f64::from(s.std_error[d]);
            self.iid_var[d] = self.iid_var[d] * (1.0 - w).powi(2) + (w * e).powi(2);
        }
        for (m, &x) in self.irradiance.iter_mut().zip(&s.irradiance) {
            *m += (f64::from(x) - *m) * w;
        }
        for (m, &x) in self.sh.iter_mut().zip(&s.sh) {
            *m += (f64::from(x) - *m) * w;
        }
        self.backface += (f64::from(s.backface_ratio) - self.backface) * w;
        self.paths = total;
        self.rounds += 1;
    }

    /// Standard error of the mean of `y_δ` per direction (mean over RGB):
    /// from the spread of its rounds when it has two or more, the i.i.d.
    /// one otherwise.
    fn std_error(&self) -> [f32; 6] {
        std::array::from_fn(|d| {
            if self.rounds >= 2 && self.paths > 0.0 {
                let k = f64::from(self.rounds - 1) * self.paths;
                ((0..3).map(|c| (self.m2[d * 3 + c] / k).sqrt()).sum::<f64>() / 3.0) as f32
            } else {
                self.iid_var[d].sqrt() as f32
            }
        })
    }

    /// `y_δ = I_δ · δ` per direction (mean over RGB).
    fn projections(&self) -> [f64; 6] {
        std::array::from_fn(|d| {
            (0..3)
                .map(|c| {
                    let (i, sign) = projection(d, c);
                    sign * self.irradiance[i]
                })
                .sum::<f64>()
                / 3.0
        })
    }

    /// `Σ_δ σ̂²_δ`: the variance of its estimate.
    fn variance(&self) -> f64 {
        self.std_error().iter().map(|&e| f64::from(e).powi(2)).sum()
    }

    fn sample(&self) -> VertexSample {
        VertexSample {
            irradiance: self.irradiance.map(|x| x as f32),
            sh: self.sh.map(|x| x as f32),
            std_error: self.std_error(),
            backface_ratio: self.backface as f32,
            nan_samples: 0,
            stats: Default::default(),
            offset: self.offset,
        }
    }
}

/// The estimated error of the combined grids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// `sqrt(Σ σ̂²_δ) / sqrt(Σ ȳ²_δ)` over the valid vertices of all
    /// grids and the six directions: a relative RMS standard error.
    pub relative: f64,
    /// Whether it comes from the spread of rounds (else: the i.i.d.
    /// estimate of one bake, which overstates it under stratification).
    pub from_spread: bool,
}

/// Every vertex's combination of the rounds so far.
#[derive(Clone, Debug)]
pub struct Accumulator {
    layouts: Vec<GridLayout>,
    vertices: Vec<VertexSum>,
    rounds: u32,
}

impl Accumulator {
    /// Nothing yet, for `layouts`.
    pub fn new(layouts: Vec<GridLayout>) -> Self {
        let n = VertexNumbering::new(&layouts).total() as usize;
        Accumulator {
            layouts,
            vertices: vec![VertexSum::empty(); n],
            rounds: 0,
        }
    }

    /// The state after `rounds` rounds, from their combined grids (a cache
    /// entry or a finished preview bake; see the module doc).
    pub fn from_grids(grids: &[BakedGrid], rounds: u32) -> Self {
        let mut acc = Accumulator::new(grids.iter().map(|g| g.layout.clone()).collect());
        let mut t = 0;
        for g in grids {
            let n = f64::from(g.samples_per_vertex);
            for v in 0..g.irradiance.len() {
                let s = &mut acc.vertices[t];
                s.paths = n;
                s.rounds = rounds;
                s.irradiance = g.irradiance[v].map(f64::from);
                if let Some(sh) = g.sh.get(v) {
                    s.sh = sh.map(f64::from);
                }
                s.backface = g.backface_ratio.get(v).copied().map_or(0.0, f64::from);
                s.offset = g.relocation.get(v).copied().unwrap_or_default();
                let e = g.std_error.get(v).copied().unwrap_or_default();
                for (d, e) in e.iter().enumerate() {
                    let var = f64::from(*e).powi(2);
                    s.iid_var[d] = var;
                    for c in 0..3 {
                        s.m2[d * 3 + c] = var * n * f64::from(rounds.saturating_sub(1));
                    }
                }
                t += 1;
            }
        }
        acc.rounds = rounds;
        acc
    }

    /// Rounds combined.
    pub fn rounds(&self) -> u32 {
        self.rounds
    }

    /// The grids' layouts.
    pub fn layouts(&self) -> &[GridLayout] {
        &self.layouts
    }

    /// Vertices of all grids.
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// The combined 54 irradiance floats of vertex `t` (in
    /// [`VertexNumbering`] order), before any fill.
    pub fn irradiance(&self, t: usize) -> Option<&[f64; FLOATS_PER_VERTEX]> {
        self.vertices.get(t).map(|v| &v.irradiance)
    }

    /// Fewest paths any vertex has.
    pub fn min_paths(&self) -> u64 {
        self.vertices
            .iter()
            .map(|v| v.paths as u64)
            .min()
            .unwrap_or(0)
    }

    /// Adds one round.
    pub fn add(&mut self, round: &RoundSamples) -> Result<()> {
        let n = self.vertices.len();
        let listed = round.vertices.len();
        if round.samples.len() != listed
            || round.paths.len() != listed
            || round.vertices.iter().any(|&t| t >= n as u64)
        {
            return Err(BakeError::RoundSize {
                samples: round.samples.len(),
                paths: round.paths.len(),
                vertices: n,
            });
        }
        for ((&t, s), &p) in round.vertices.iter().zip(&round.samples).zip(&round.paths) {
            self.vertices[t as usize].add(f64::from(p), s);
        }
        self.rounds += 1;
        Ok(())
    }

    /// The vertices the next round bakes: all of them without a target or
    /// before two rounds; else the valid ones (back-face ratio at most
    /// `threshold`) whose Neyman share of the energy-weighted `target`
    /// exceeds the paths they have (module doc).
    pub fn needing(&self, target: Option<f64>, threshold: f32) -> Vec<u64> {
        let all = || (0..self.vertices.len() as u64).collect();
        let Some(target) = target.filter(|_| self.rounds >= 2) else {
            return all();
        };
        let valid = |v: &VertexSum| v.backface <= f64::from(threshold) && v.paths > 0.0;
        let spread = |v: &VertexSum| (v.variance() * v.paths).sqrt();
        let (mut spreads, mut energy) = (0.0, 0.0);
        for v in self.vertices.iter().filter(|v| valid(v)) {
            spreads += spread(v);
            energy += v.projections().iter().map(|y| y * y).sum::<f64>();
        }
        let per_spread = crate::adaptive::paths_per_spread(spreads, energy, target);
        (0..self.vertices.len())
            .filter(|&t| {
                let v = &self.vertices[t];
                valid(v) && spread(v) * per_spread > v.paths
            })
            .map(|t| t as u64)
            .collect()
    }

    /// The combined grids (invalid vertices tagged by
    /// `settings.backface_threshold` and filled), `samples_per_vertex` the
    /// fewest paths of any vertex.
    pub fn grids(&self, settings: &BakeSettings) -> Result<Vec<BakedGrid>> {
        let samples = self.vertices.iter().map(VertexSum::sample).collect();
        let assembly = crate::assemble_grids(self.layouts.clone(), samples, settings)?;
        let paths = self.min_paths().min(u64::from(u32::MAX)) as u32;
        Ok(assembly
            .grids
            .into_iter()
            .map(|g| BakedGrid {
                samples_per_vertex: paths,
                ..g
            })
            .collect())
    }

    /// The relative error of the combination (see [`ErrorEstimate`]),
    /// over the vertices whose back-face ratio is at most `threshold`.
    pub fn error(&self, threshold: f32) -> ErrorEstimate {
        let (mut var, mut signal) = (0.0f64, 0.0f64);
        for v in &self.vertices {
            if v.backface > f64::from(threshold) || v.paths <= 0.0 {
                continue;
            }
            var += v.variance();
            signal += v.projections().iter().map(|y| y * y).sum::<f64>();
        }
        ErrorEstimate {
            relative: if signal > 0.0 {
                (var / signal).sqrt()
            } else {
                0.0
            },
            from_spread: self.rounds >= 2,
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use glam::Vec3;
    use ivg_grid::GridKind;

    use super::*;

    fn layout() -> GridLayout {
        GridLayout {
            object: "box".into(),
            kind: GridKind::Volume,
            resolution: [2, 2, 2],
            origin: Vec3::ZERO,
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent: Vec3::ONE,
            offset: 0.0,
        }
    }

    /// Every vertex's 54 floats equal to `value`, its i.i.d. error `error`.
    fn round(value: f32, error: f32, paths: u32) -> RoundSamples {
        let sample = VertexSample {
            irradiance: [value; FLOATS_PER_VERTEX],
            sh: [value; SH_FLOATS],
            std_error: [error; 6],
            backface_ratio: 0.0,
            nan_samples: 0,
            stats: Default::default(),
            offset: Vec3::ZERO,
        };
        RoundSamples {
            vertices: (0..8).collect(),
            samples: vec![sample; 8],
            paths: vec![paths; 8],
        }
    }

    /// Two rounds of 16 and 48 paths: the mean weighs them 1:3, and the
    /// error comes from their spread, `σ̂² = M2 / ((k − 1) N)` with
    /// `M2 = n₁n₂/N (x₂ − x₁)²`.
    #[test]
    fn rounds_combine_as_a_weighted_mean_with_the_spread_as_error() {
        let mut acc = Accumulator::new(vec![layout()]);
        acc.add(&round(1.0, 0.3, 16)).unwrap();
        let one = acc.error(0.5);
        assert!(!one.from_spread);
        acc.add(&round(2.0, 0.3, 48)).unwrap();
        assert_eq!(
            (acc.rounds(), acc.min_paths(), acc.vertex_count()),
            (2, 64, 8)
        );
        let mean = acc.irradiance(3).unwrap();
        assert!(mean.iter().all(|&x| (x - 1.75).abs() < 1e-12), "{mean:?}");
        let grids = acc.grids(&BakeSettings::preview()).unwrap();
        let want = (16.0 * 48.0 / 64.0 / 64.0f64).sqrt();
        for e in grids[0].std_error[0] {
            assert!((f64::from(e) - want).abs() < 1e-6, "{e} vs {want}");
        }
        assert_eq!(grids[0].samples_per_vertex, 64);
        let two = acc.error(0.5);
        assert!(two.from_spread && two.relative > 0.0);
        // A round of the wrong size is refused, naming the counts.
        let mut short = round(1.0, 0.3, 16);
        short.paths.pop();
        let e = acc.add(&short).unwrap_err().to_string();
        assert!(
            e.contains("8 samples and 7 path counts for 8 vertices"),
            "{e}"
        );
    }
}
