//! A grid vertex's estimate from independent randomised replicas, and a
//! standard error that stays valid under stratification.
//!
//! Why: the first segment of a vertex's paths is a digitally shifted Sobol
//! set ([`crate::sampling::SphereSequence`]). Its samples are not
//! independent, so the i.i.d. formula `sqrt(Var(X)/N)` misstates the error
//! of their mean (measured: 6× too high with an area light). Randomised
//! quasi-Monte Carlo gives an honest estimate instead (Owen 1997; L'Ecuyer &
//! Lemieux 2002): the vertex's `N` paths are `K` replicas, replica `k` being
//! `m_k` paths (`Σ m_k = N`, sizes within one of each other) along its own
//! independently shifted Sobol set, with its own path-continuation stream.
//! Replicas are therefore independent and identically distributed, each
//! still stratified, and
//!
//! ```text
//! estimate      Î = (1/N) Σ_k Σ_{i ∈ k} X_i          (all paths, as before)
//! replica mean  Y_k = (1/m_k) Σ_{i ∈ k} X_i
//! std error     se = sqrt( Σ_k (Y_k − Ȳ)² / (K (K − 1)) )
//! ```
//!
//! is an unbiased variance estimate of the mean of the replicas, with `K − 1`
//! degrees of freedom (so its own relative spread is about `1/sqrt(2(K−1))`).
//! `X` is, per direction `δ` and colour `c`, `4π L_c (ω·δ)⁺` (the stored
//! `I_δ · δ`); the stored error is the mean over colours.
//!
//! Streams: replica `k` of vertex `v` of grid `g` uses
//! [`replica_rng`]`(seed, g, v, k)`, so a vertex's result depends only on how
//! many replicas it has — the property adaptive sampling
//! ([`crate::adaptive`]) needs to stay bit-identical for any thread count.

use std::f64::consts::PI;

use glam::Vec3;

use crate::path::account::PathAccount;
use crate::path::{FirstHit, PathParams, PathTracer, TraceStats};
use crate::profile::stages::{self, Stage};
use crate::sampling::{Rng, SphereSequence, mix64};
use crate::vertex::sample::{VertexSample, along_of};
use ivg_grid::basis::{SH_FLOATS, accumulate_sh};
use ivg_grid::grid::{FLOATS_PER_VERTEX, irradiance_index};

/// Replicas of a fixed-count bake (fewer when it has fewer paths).
pub const FIXED_REPLICAS: u32 = 8;

/// The stream of replica `replica` of vertex `index` of grid `group`.
pub(crate) fn replica_rng(seed: u64, group: u64, index: u64, replica: u32) -> Rng {
    Rng::new(mix64(
        mix64(mix64(seed ^ mix64(group)) ^ index) ^ mix64(u64::from(replica) + 1),
    ))
}

/// The replica sizes of a fixed count of `paths`: `min(FIXED_REPLICAS, paths)`
/// replicas within one path of each other.
pub(crate) fn fixed_replica_sizes(paths: u32) -> Vec<u32> {
    let k = FIXED_REPLICAS.min(paths.max(1));
    (0..k)
        .map(|i| paths / k + u32::from(i < paths % k))
        .collect()
}

/// A vertex's sums over the replicas traced so far (module doc).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct VertexEstimate {
    sum: [f64; FLOATS_PER_VERTEX],
    sh_sum: [f64; SH_FLOATS],
    /// Σ_k Y_k and Σ_k Y_k² per `(δ, c)` at `3δ + c`.
    rep_sum: [f64; 18],
    rep_sq: [f64; 18],
    replicas: u32,
    paths: u64,
    back: u64,
    nan: u64,
    stats: TraceStats,
}

impl Default for VertexEstimate {
    fn default() -> Self {
        VertexEstimate {
            sum: [0.0; FLOATS_PER_VERTEX],
            sh_sum: [0.0; SH_FLOATS],
            rep_sum: [0.0; 18],
            rep_sq: [0.0; 18],
            replicas: 0,
            paths: 0,
            back: 0,
            nan: 0,
            stats: TraceStats::default(),
        }
    }
}

/// Where a vertex is and which streams it owns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct VertexStream {
    /// Its position.
    pub point: Vec3,
    /// The bake seed.
    pub seed: u64,
    /// Its grid (RNG group).
    pub group: u64,
    /// Its index in the grid.
    pub index: u64,
}

impl VertexEstimate {
    /// Replicas traced.
    pub fn replicas(&self) -> u32 {
        self.replicas
    }

    /// Paths traced.
    pub fn paths(&self) -> u64 {
        self.paths
    }

    /// Traces replica number `self.replicas()` of `m` paths and adds it;
    /// Adds one weighted sample `x` (radiance × 1/pdf) from direction `wd`
    /// to the sums, and `x·|wd_axis|` to this replica's `along` sums.
    fn add_sample(&mut self, along: &mut [f64; 18], x: glam::DVec3, wd: glam::DVec3) {
        accumulate_sh(&mut self.sh_sum, x, wd);
        for axis in 0..3 {
            let d = 2 * axis + usize::from(wd[axis] < 0.0);
            let a = wd[axis].abs();
            for c in 0..3 {
                for e in 0..3 {
                    self.sum[irradiance_index(d, c, e)] += x[c] * wd[e];
                }
                along[d * 3 + c] += x[c] * a;
            }
        }
    }

    /// `account` sees every path of it.
    pub(crate) fn add_replica<A: PathAccount>(
        &mut self,
        tracer: &PathTracer<'_>,
        params: &PathParams,
        at: &VertexStream,
        m: u32,
        account: &mut A,
    ) {
        let mut rng = replica_rng(at.seed, at.group, at.index, self.replicas);
        let seq = SphereSequence::new(&mut rng);
        let mut along = [0.0f64; 18];
        // An importance-sampled environment map is also sampled at the
        // vertex, MIS against the sphere's uniform density
        // ([`PathTracer::incoming_accounted`]).
        let env = tracer
            .environment_map()
            .is_some_and(|e| e.importance)
            .then_some((4.0 * std::f32::consts::PI).recip());
        for i in 0..m {
            let w = {
                let _s = stages::enter(Stage::Sampling);
                seq.direction(i)
            };
            account.begin_path();
            let (l, first) = {
                let _s = stages::enter(Stage::Shading);
                tracer.incoming_accounted(
                    at.point,
                    w,
                    env,
                    params,
                    &mut rng,
                    &mut self.stats,
                    account,
                )
            };
            account.end_path();
            if first == FirstHit::Back {
                self.back += 1;
            }
            if !l.is_finite() {
                self.nan += 1;
                continue;
            }
            self.add_sample(&mut along, l.as_dvec3() * (4.0 * PI), w.as_dvec3());
            if let Some(pdf) = env
                && let Some((we, le)) =
                    tracer.sample_environment_at(at.point, pdf, &mut rng, &mut self.stats)
                && le.is_finite()
            {
                self.add_sample(&mut along, le.as_dvec3(), we.as_dvec3());
            }
        }
        let mf = f64::from(m.max(1));
        for (j, s) in along.iter().enumerate() {
            let y = s / mf;
            self.rep_sum[j] += y;
            self.rep_sq[j] += y * y;
        }
        self.replicas += 1;
        self.paths += u64::from(m);
    }

    /// Standard error of `I_δ · δ` per direction, mean over colours (module
    /// doc); zero with fewer than two replicas.
    pub fn std_error(&self) -> [f32; 6] {
        let k = f64::from(self.replicas);
        std::array::from_fn(|d| {
            if self.replicas < 2 {
                return 0.0;
            }
            let mut acc = 0.0;
            for c in 0..3 {
                let mean = self.rep_sum[d * 3 + c] / k;
                let var = (self.rep_sq[d * 3 + c] / k - mean * mean).max(0.0) * k / (k - 1.0);
                acc += (var / k).sqrt();
            }
            (acc / 3.0) as f32
        })
    }

    /// `I_δ · δ` per direction, mean over colours.
    pub fn along(&self) -> [f64; 6] {
        let n = self.paths.max(1) as f64;
        along_of(|i| self.sum[i] / n)
    }

    /// `sqrt(Σ_δ (I_δ·δ)²)`: the vertex's irradiance magnitude.
    pub fn magnitude(&self) -> f64 {
        self.along().iter().map(|a| a * a).sum::<f64>().sqrt()
    }

    /// `sqrt(Σ_δ se_δ²)`: the standard error of the vertex's estimate.
    pub fn standard_error(&self) -> f64 {
        self.std_error()
            .iter()
            .map(|&e| f64::from(e).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// `standard_error · sqrt(replicas)`: the spread of one replica, which
    /// more replicas do not shrink (what [`crate::adaptive::TargetAllocation::EnergyWeighted`]
    /// allocates by).
    pub fn replica_spread(&self) -> f64 {
        self.standard_error() * f64::from(self.replicas).sqrt()
    }

    /// `sqrt(Σ_δ se_δ²) / max(magnitude, floor)`: the relative standard
    /// error adaptive sampling drives down (∞ with fewer than two replicas;
    /// 0 when the vertex saw nothing and the floor is 0).
    pub(crate) fn relative_error(&self, floor: f64) -> f64 {
        if self.replicas < 2 {
            return f64::INFINITY;
        }
        let se = self.standard_error();
        let denominator = self.magnitude().max(floor);
        if se == 0.0 {
            0.0
        } else if denominator > 0.0 {
            se / denominator
        } else {
            f64::INFINITY
        }
    }

    /// Fraction of paths whose first hit was a back face.
    pub fn backface_ratio(&self) -> f32 {
        (self.back as f64 / self.paths.max(1) as f64) as f32
    }

    /// The vertex sample of everything traced so far.
    pub fn sample(&self) -> VertexSample {
        let n = self.paths.max(1) as f64;
        VertexSample {
            irradiance: self.sum.map(|s| (s / n) as f32),
            sh: self.sh_sum.map(|s| (s / n) as f32),
            std_error: self.std_error(),
            backface_ratio: self.backface_ratio(),
            nan_samples: self.nan,
            stats: self.stats,
            offset: Vec3::ZERO,
        }
    }
}
