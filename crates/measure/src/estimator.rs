//! Error estimates that see below the reference's noise.
//!
//! Let `t_i` be the truth at probe (or pixel) `i`, `r1_i`, `r2_i` two
//! independent unbiased estimates of it (the reference's two halves) and
//! `a_i` an estimate under test, independent of both. Then
//!
//! ```text
//! E[(a − r1)(a − r2)] = E[(a − t)²]            (the halves' errors are independent, zero-mean)
//! E[r1 · r2]          = t²
//! ```
//!
//! so the relative mean squared error
//!
//! ```text
//! e² = Σ_i Σ_c (a − r1)(a − r2) / Σ_i Σ_c r1 · r2        (c over R, G, B)
//! ```
//!
//! has no noise floor: however noisy the halves, it estimates
//! `Σ (a − t)² / Σ t²` without bias (up to the ratio's O(1/N) term). The
//! naive `Σ (a − r̄)² / Σ r̄²` instead adds the reference's own variance
//! and can never show an error smaller than it. (`Σ r̄²` in the denominator
//! would also carry that variance; `Σ r1·r2` does not.)
//!
//! Splitting a bake's error: with two bakes `a`, `b` of different seeds
//! (independent Monte Carlo noise, the same bias),
//!
//! ```text
//! noise²  = Σ (a − b)² / 2 / Σ r1·r2            E[(a − b)²] = 2 Var(a)
//! bias²   = Σ ½[(a − r1)(b − r2) + (a − r2)(b − r1)] / Σ r1·r2      E[(a − t)(b − t)] = bias²
//! total²  = e²(a)  ≈  noise² + bias²
//! ```
//!
//! Comparing two estimates `a`, `b` on the same probes: their difference
//!
//! ```text
//! Δ = Σ [(a − r1)(a − r2) − (b − r1)(b − r2)] / Σ r1·r2      E: e²(a) − e²(b)
//! ```
//!
//! is one ratio of per-probe terms, so its interval carries only the part
//! of the probes' spread where the two differ: much narrower than the two
//! errors' own intervals, which share most of it. "`a` is worse" is said
//! only where the whole interval of `Δ` is above zero.
//!
//! Confidence interval: probes are drawn independently, so the per-probe
//! terms `d_i` (numerator) and `q_i` (denominator) are i.i.d. pairs and the
//! ratio `R = Σd/Σq` has the delta-method standard error
//! `s = sqrt(Σ (d_i − R q_i)² · n/(n − 1)) / Σ q_i`; the interval is
//! `R ± 1.96 s` (95%). The relative RMS error is `√max(R, 0)` with the
//! interval `[√max(lo, 0), √max(hi, 0)]`: never a negative square root; when
//! `lo ≤ 0` the error is within noise of zero and only its upper bound is
//! meaningful. Pixels of an image are not independent draws, so for images
//! the interval is indicative.
//!
//! Strata ([`Strata`]): probes may be drawn per object, each object's by
//! area within it, so that a statue with 2% of the area still gets enough
//! probes for its own interval. Stratum `h` stands for a share `W_h` of the
//! whole (its area share) and holds `n_h` probes; the whole's ratio weighs
//! each probe by `W_h / n_h`,
//!
//! ```text
//! R = Σ_h W_h d̄_h / Σ_h W_h q̄_h,   z_i = d_i − R q_i,
//! Var = Σ_h W_h² s²_h(z) / n_h,     s = √Var / Σ_h W_h q̄_h
//! ```
//!
//! (`d̄_h`, `q̄_h` the stratum's means, `s²_h` its sample variance), which is
//! the formula above when there is one stratum. A figure of one object is
//! the plain ratio over its own probes ([`ReferenceHalves::error_by`]).

use glam::{DVec3, Vec3};

use crate::error::{MeasureError, Result};

/// The 95% two-sided normal quantile.
const Z95: f64 = 1.959_963_984_540_054;

/// A relative mean squared error with its 95% confidence interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelativeError {
    /// The ratio estimate of the relative MSE (may be slightly negative when
    /// the true error is near zero).
    pub mse: f64,
    /// Its 95% confidence interval `[lo, hi]`.
    pub mse_ci: [f64; 2],
    /// How many probes (or pixels) it was measured on.
    pub count: usize,
}

impl RelativeError {
    /// Relative RMS error `√max(mse, 0)` (0.1 = 10%).
    pub fn rms(&self) -> f64 {
        self.mse.max(0.0).sqrt()
    }

    /// The 95% interval of [`RelativeError::rms`].
    pub fn rms_ci(&self) -> [f64; 2] {
        self.mse_ci.map(|m| m.max(0.0).sqrt())
    }

    /// Whether zero error lies inside the interval.
    pub fn within_noise(&self) -> bool {
        self.mse_ci[0] <= 0.0
    }

    /// Whether this error is larger than `other` beyond both intervals
    /// (`Some(true)`), smaller beyond them (`Some(false)`), or the two
    /// overlap (`None`: "within noise").
    pub fn exceeds(&self, other: &RelativeError) -> Option<bool> {
        if self.mse_ci[0] > other.mse_ci[1] {
            Some(true)
        } else if self.mse_ci[1] < other.mse_ci[0] {
            Some(false)
        } else {
            None
        }
    }
}

impl std::fmt::Display for RelativeError {
    /// `12.3% [11.8, 12.9]`, or `≤ 1.2% (within noise)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [lo, hi] = self.rms_ci();
        if self.within_noise() {
            write!(f, "≤ {:.2}% (within noise)", 100.0 * hi)
        } else {
            write!(
                f,
                "{:.2}% [{:.2}, {:.2}]",
                100.0 * self.rms(),
                100.0 * lo,
                100.0 * hi
            )
        }
    }
}

/// The paired difference of two estimates' relative MSE on the same probes
/// (module doc, `Δ`), with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorDifference {
    /// `e²(a) − e²(b)`.
    pub mse: f64,
    /// Its 95% interval `[lo, hi]`.
    pub mse_ci: [f64; 2],
    /// How many probes it was measured on.
    pub count: usize,
}

impl ErrorDifference {
    /// Whether `a`'s error is larger beyond the interval (`Some(true)`),
    /// smaller beyond it (`Some(false)`), or the two are within noise (`None`).
    pub fn a_is_larger(&self) -> Option<bool> {
        if self.mse_ci[0] > 0.0 {
            Some(true)
        } else if self.mse_ci[1] < 0.0 {
            Some(false)
        } else {
            None
        }
    }
}

impl std::fmt::Display for ErrorDifference {
    /// `Δe² +1.23e-3 [+0.98e-3, +1.48e-3]: larger` (or `smaller`, `within noise`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let verdict = match self.a_is_larger() {
            Some(true) => "larger",
            Some(false) => "smaller",
            None => "within noise",
        };
        write!(
            f,
            "Δe² {:+.2e} [{:+.2e}, {:+.2e}]: {verdict}",
            self.mse, self.mse_ci[0], self.mse_ci[1]
        )
    }
}

/// A bake's error split into its Monte Carlo noise and its bias.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorSplit {
    /// Error of the first bake against the truth.
    pub total: RelativeError,
    /// Monte Carlo part (one bake's standard deviation, relative).
    pub noise: RelativeError,
    /// Bias part (what more paths cannot remove).
    pub bias: RelativeError,
}

/// How the probes were drawn: in strata (module doc), each standing for a
/// share of the whole; the default is one stratum, every probe alike.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Strata {
    /// The stratum of each probe; empty for one stratum.
    pub of_probe: Vec<usize>,
    /// Each stratum's share of the whole (they sum to 1).
    pub shares: Vec<f64>,
}

impl Strata {
    /// Stratum of probe `i` (0 with one stratum).
    fn of(&self, i: usize) -> usize {
        self.of_probe.get(i).copied().unwrap_or(0)
    }

    /// Share of stratum `h` (1 with one stratum).
    fn share(&self, h: usize) -> f64 {
        if self.of_probe.is_empty() {
            1.0
        } else {
            self.shares.get(h).copied().unwrap_or(0.0)
        }
    }

    /// Checks that every probe of `n` has a stratum with a share.
    fn check(&self, n: usize) -> Result<()> {
        let bad = !self.of_probe.is_empty()
            && (self.of_probe.len() != n || self.of_probe.iter().any(|&h| h >= self.shares.len()));
        if bad || self.shares.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(MeasureError::InvalidSetting {
                setting: "strata",
                message: format!(
                    "{} probes in strata of {} probes and {} shares: every probe needs a \
                     stratum with a finite share ≥ 0",
                    n,
                    self.of_probe.len(),
                    self.shares.len()
                ),
            });
        }
        Ok(())
    }
}

/// The two independent halves of a reference, per probe or pixel, and how
/// the probes were drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceHalves {
    /// First half.
    pub first: Vec<Vec3>,
    /// Second half (another seed).
    pub second: Vec<Vec3>,
    /// The probes' strata (module doc; default: one).
    pub strata: Strata,
}

impl ReferenceHalves {
    /// Two halves of probes drawn alike (one stratum).
    pub fn new(first: Vec<Vec3>, second: Vec<Vec3>) -> ReferenceHalves {
        ReferenceHalves {
            first,
            second,
            strata: Strata::default(),
        }
    }

    /// The same halves with probes drawn in `strata`.
    pub fn with_strata(self, strata: Strata) -> ReferenceHalves {
        ReferenceHalves { strata, ..self }
    }
    /// Checks that both halves and `estimates` have the same, non-zero length.
    fn check(&self, estimates: &[&[Vec3]]) -> Result<usize> {
        let n = self.first.len();
        let lengths_match = self.second.len() == n && estimates.iter().all(|e| e.len() == n);
        if !lengths_match {
            return Err(MeasureError::InvalidSetting {
                setting: "estimates",
                message: format!(
                    "{} and {} reference values, estimates of lengths {:?}: all must be equal",
                    n,
                    self.second.len(),
                    estimates.iter().map(|e| e.len()).collect::<Vec<_>>()
                ),
            });
        }
        if n == 0 {
            return Err(MeasureError::InvalidSetting {
                setting: "probes",
                message: "no probe or pixel to measure on".into(),
            });
        }
        self.strata.check(n)?;
        Ok(n)
    }

    /// The mean of the two halves (the reference with all its paths).
    pub fn mean(&self) -> Vec<Vec3> {
        self.first
            .iter()
            .zip(&self.second)
            .map(|(a, b)| 0.5 * (*a + *b))
            .collect()
    }

    /// Noise-corrected relative error of `estimate` (module doc, `e²`).
    pub fn error(&self, estimate: &[Vec3]) -> Result<RelativeError> {
        self.error_where(estimate, |_| true)
    }

    /// [`ReferenceHalves::error`] over the probes `keep` accepts.
    pub fn error_where(
        &self,
        estimate: &[Vec3],
        keep: impl Fn(usize) -> bool,
    ) -> Result<RelativeError> {
        self.check(&[estimate])?;
        ratio_in(
            &self.strata,
            self.terms(keep, |i, r1, r2| {
                let a = estimate[i].as_dvec3();
                (a - r1).dot(a - r2)
            }),
        )
    }

    /// The error of `estimate` within each group: `group[i]` is probe `i`'s
    /// group (an object), `None` for a group with no probe or a zero
    /// reference. Within a group probes count alike (drawn by area within
    /// it), so this is the plain ratio over the group's probes.
    pub fn error_by(
        &self,
        estimate: &[Vec3],
        group: &[usize],
        groups: usize,
    ) -> Result<Vec<Option<RelativeError>>> {
        self.check(&[estimate])?;
        if group.len() != estimate.len() {
            return Err(MeasureError::InvalidSetting {
                setting: "probes",
                message: format!("{} group labels for {} probes", group.len(), estimate.len()),
            });
        }
        let alike = Strata::default();
        Ok((0..groups)
            .map(|g| {
                let terms = self.terms(
                    |i| group[i] == g,
                    |i, r1, r2| {
                        let a = estimate[i].as_dvec3();
                        (a - r1).dot(a - r2)
                    },
                );
                ratio(terms, &alike).ok()
            })
            .collect())
    }

    /// The naive error `Σ (a − r̄)² / Σ r̄²` against the mean of the halves,
    /// which carries the reference's noise (for comparison only).
    pub fn naive_error(&self, estimate: &[Vec3]) -> Result<RelativeError> {
        self.check(&[estimate])?;
        let terms = (0..estimate.len()).map(|i| {
            let m = 0.5 * (self.first[i] + self.second[i]).as_dvec3();
            let a = estimate[i].as_dvec3();
            (i, (a - m).length_squared(), m.length_squared())
        });
        ratio(terms, &self.strata)
    }

    /// The reference's own relative noise: one half against the other,
    /// `Σ (r1 − r2)² / 2 / Σ r1·r2` (the variance of one half).
    pub fn self_noise(&self) -> Result<RelativeError> {
        self.check(&[])?;
        ratio_in(
            &self.strata,
            self.terms(|_| true, |_, r1, r2| 0.5 * (r1 - r2).length_squared()),
        )
    }

    /// The paired difference `e²(a) − e²(b)` of two estimates on the same
    /// probes (module doc, `Δ`).
    pub fn difference(&self, a: &[Vec3], b: &[Vec3]) -> Result<ErrorDifference> {
        self.check(&[a, b])?;
        let e = ratio_in(
            &self.strata,
            self.terms(
                |_| true,
                |i, r1, r2| {
                    let (ai, bi) = (a[i].as_dvec3(), b[i].as_dvec3());
                    (ai - r1).dot(ai - r2) - (bi - r1).dot(bi - r2)
                },
            ),
        )?;
        Ok(ErrorDifference {
            mse: e.mse,
            mse_ci: e.mse_ci,
            count: e.count,
        })
    }

    /// Total, noise and bias of bake `a`, given a second bake `b` of the same
    /// settings and another seed (module doc).
    pub fn split(&self, a: &[Vec3], b: &[Vec3]) -> Result<ErrorSplit> {
        self.check(&[a, b])?;
        let noise = ratio_in(
            &self.strata,
            self.terms(
                |_| true,
                |i, _, _| 0.5 * (a[i] - b[i]).as_dvec3().length_squared(),
            ),
        )?;
        let bias = ratio_in(
            &self.strata,
            self.terms(
                |_| true,
                |i, r1, r2| {
                    let (ai, bi) = (a[i].as_dvec3(), b[i].as_dvec3());
                    0.5 * ((ai - r1).dot(bi - r2) + (ai - r2).dot(bi - r1))
                },
            ),
        )?;
        Ok(ErrorSplit {
            total: self.error(a)?,
            noise,
            bias,
        })
    }

    /// `(i, d_i, r1_i · r2_i)` for the kept indices, `d_i = numerator(i, r1, r2)`.
    fn terms<'s>(
        &'s self,
        keep: impl Fn(usize) -> bool + 's,
        numerator: impl Fn(usize, DVec3, DVec3) -> f64 + 's,
    ) -> impl Iterator<Item = (usize, f64, f64)> + 's {
        (0..self.first.len())
            .filter(move |&i| keep(i))
            .map(move |i| {
                let (r1, r2) = (self.first[i].as_dvec3(), self.second[i].as_dvec3());
                (i, numerator(i, r1, r2), r1.dot(r2))
            })
    }
}

/// [`ratio`] with its arguments in the order the methods read best.
fn ratio_in(
    strata: &Strata,
    terms: impl Iterator<Item = (usize, f64, f64)>,
) -> Result<RelativeError> {
    ratio(terms, strata)
}

/// One stratum's sums: probes, `Σd`, `Σq`.
#[derive(Clone, Copy, Default)]
struct Sums {
    n: f64,
    d: f64,
    q: f64,
}

/// The weighted ratio `Σ_h W_h d̄_h / Σ_h W_h q̄_h` of the terms
/// `(probe, d, q)` with its delta-method 95% interval (module doc).
fn ratio(terms: impl Iterator<Item = (usize, f64, f64)>, strata: &Strata) -> Result<RelativeError> {
    let terms: Vec<(usize, f64, f64)> = terms.map(|(i, d, q)| (strata.of(i), d, q)).collect();
    let n = terms.len();
    let mut sums = vec![Sums::default(); strata.shares.len().max(1)];
    for &(h, d, q) in &terms {
        let s = &mut sums[h];
        (s.n, s.d, s.q) = (s.n + 1.0, s.d + d, s.q + q);
    }
    let weight = |h: usize| {
        let s = sums[h];
        if s.n > 0.0 {
            strata.share(h) / s.n
        } else {
            0.0
        }
    };
    let (sd, sq) = (0..sums.len()).fold((0.0, 0.0), |(sd, sq), h| {
        (sd + weight(h) * sums[h].d, sq + weight(h) * sums[h].q)
    });
    if n == 0 || sq.is_nan() || sq <= 0.0 || !sd.is_finite() {
        return Err(MeasureError::InvalidSetting {
            setting: "reference",
            message: format!(
                "the reference is zero or not finite on the {n} probe(s) measured \
                 (Σ r1·r2 = {sq}): no relative error can be formed"
            ),
        });
    }
    let r = sd / sq;
    // Within-stratum spread of z = d − R q around its stratum mean.
    let mean_z: Vec<f64> = sums
        .iter()
        .map(|s| {
            if s.n > 0.0 {
                (s.d - r * s.q) / s.n
            } else {
                0.0
            }
        })
        .collect();
    let mut spread = vec![0.0f64; sums.len()];
    for &(h, d, q) in &terms {
        spread[h] += (d - r * q - mean_z[h]).powi(2);
    }
    let var: f64 = (0..sums.len())
        .map(|h| {
            let nh = sums[h].n;
            let bessel = if nh > 1.0 { nh / (nh - 1.0) } else { 1.0 };
            weight(h).powi(2) * spread[h] * bessel
        })
        .sum();
    let s = var.sqrt() / sq;
    Ok(RelativeError {
        mse: r,
        mse_ci: [r - Z95 * s, r + Z95 * s],
        count: n,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// SplitMix64: a small deterministic stream, enough for test data.
    struct Rng(u64);

    impl Rng {
        fn new(seed: u64) -> Rng {
            Rng(seed)
        }

        fn next_f32(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            // The top 24 bits as a float in [0, 1).
            (z >> 40) as f32 * (1.0 / 16_777_216.0)
        }
    }

    fn gaussian(rng: &mut Rng) -> f32 {
        // Box–Muller from two uniforms in (0, 1].
        let u = 1.0 - rng.next_f32();
        let v = rng.next_f32();
        (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * v).cos()
    }

    fn noisy(truth: &[Vec3], sigma: f32, seed: u64) -> Vec<Vec3> {
        let mut rng = Rng::new(seed);
        truth
            .iter()
            .map(|t| {
                *t + Vec3::splat(sigma)
                    * Vec3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng))
            })
            .collect()
    }

    fn truth(n: usize) -> Vec<Vec3> {
        let mut rng = Rng::new(7);
        (0..n)
            .map(|_| {
                Vec3::new(
                    1.0 + rng.next_f32(),
                    0.5 + rng.next_f32(),
                    2.0 * rng.next_f32(),
                )
            })
            .collect()
    }

    #[test]
    fn a_scaled_estimate_measures_its_scale_through_heavy_noise() {
        let t = truth(20_000);
        // Each half's noise (σ = 0.5 on values of ~1) is far above the 5% error.
        let halves = ReferenceHalves::new(noisy(&t, 0.5, 1), noisy(&t, 0.5, 2));
        let scaled: Vec<Vec3> = t.iter().map(|v| *v * 1.05).collect();
        let e = halves.error(&scaled).unwrap();
        let [lo, hi] = e.rms_ci();
        assert!(lo <= 0.05 && 0.05 <= hi, "{e}");
        assert!((e.rms() - 0.05).abs() < 0.01, "{e}");
        let naive = halves.naive_error(&scaled).unwrap();
        assert!(naive.rms() > 4.0 * e.rms(), "naive {naive} vs {e}");
        let exact = halves.error(&t).unwrap();
        assert!(exact.within_noise(), "{exact}");
    }

    /// Two strata: a wall (90% of the area, 1% error) and a statue (10%,
    /// 10% error), each given 1,000 probes. Weighted by area the whole's
    /// error is `√(0.9·0.01² + 0.1·0.1²)` = 3.3% (equal signal in both), not
    /// the 7.1% an unweighted mean of the probes would give; each stratum's
    /// own figure is its error; one stratum gives the plain ratio.
    #[test]
    fn strata_weigh_their_probes_by_their_share() {
        let n = 1000;
        let t: Vec<Vec3> = truth(2 * n);
        let estimate: Vec<Vec3> = t
            .iter()
            .enumerate()
            .map(|(i, v)| *v * if i < n { 1.01 } else { 1.10 })
            .collect();
        let group: Vec<usize> = (0..2 * n).map(|i| usize::from(i >= n)).collect();
        let plain = ReferenceHalves::new(noisy(&t, 0.05, 1), noisy(&t, 0.05, 2));
        let strata = Strata {
            of_probe: group.clone(),
            shares: vec![0.9, 0.1],
        };
        let weighted = plain.clone().with_strata(strata);
        let whole = weighted.error(&estimate).unwrap();
        let want = (0.9f64 * 1e-4 + 0.1 * 1e-2).sqrt();
        let [lo, hi] = whole.rms_ci();
        assert!(
            lo <= want && want <= hi && (whole.rms() - want).abs() < 0.004,
            "{whole}"
        );
        let unweighted = plain.error(&estimate).unwrap();
        assert!(unweighted.rms() > 0.065, "{unweighted}");
        let by = weighted.error_by(&estimate, &group, 3).unwrap();
        assert!((by[0].unwrap().rms() - 0.01).abs() < 0.002, "{:?}", by[0]);
        assert!((by[1].unwrap().rms() - 0.10).abs() < 0.004, "{:?}", by[1]);
        assert!(by[2].is_none(), "a group with no probe has no figure");
        // One stratum through the stratified path is the plain ratio.
        let one = plain.clone().with_strata(Strata {
            of_probe: vec![0; 2 * n],
            shares: vec![1.0],
        });
        let (a, b) = (one.error(&estimate).unwrap(), unweighted);
        assert!((a.mse - b.mse).abs() < 1e-12 && (a.mse_ci[1] - b.mse_ci[1]).abs() < 1e-12);
        // Strata that do not cover the probes are refused.
        let bad = plain.with_strata(Strata {
            of_probe: vec![0, 1],
            shares: vec![1.0],
        });
        assert!(
            bad.error(&estimate)
                .unwrap_err()
                .to_string()
                .contains("strata")
        );
    }

    #[test]
    fn the_paired_difference_tells_apart_errors_whose_intervals_overlap() {
        let t = truth(2_000);
        let halves = ReferenceHalves::new(noisy(&t, 0.5, 21), noisy(&t, 0.5, 22));
        // Errors of 5% and 4.5%, each with its own 1% noise per probe.
        let a: Vec<Vec3> = noisy(&t, 0.01, 23).iter().map(|v| *v * 1.05).collect();
        let b: Vec<Vec3> = noisy(&t, 0.01, 24).iter().map(|v| *v * 1.045).collect();
        let (ea, eb) = (halves.error(&a).unwrap(), halves.error(&b).unwrap());
        assert_eq!(ea.exceeds(&eb), None, "{ea} vs {eb}: intervals overlap");
        let d = halves.difference(&a, &b).unwrap();
        assert_eq!(d.a_is_larger(), Some(true), "{d}");
        let truth_difference = ea.mse - eb.mse;
        assert!((d.mse - truth_difference).abs() < 1e-9, "{d}");
        assert_eq!(
            halves.difference(&b, &a).unwrap().a_is_larger(),
            Some(false)
        );
        assert_eq!(halves.difference(&a, &a).unwrap().a_is_larger(), None);
    }

    #[test]
    fn split_separates_noise_from_bias() {
        let t = truth(20_000);
        let halves = ReferenceHalves::new(noisy(&t, 0.3, 11), noisy(&t, 0.3, 12));
        // Two "bakes": 10% low (bias) plus independent noise σ = 0.1.
        let biased: Vec<Vec3> = t.iter().map(|v| *v * 0.9).collect();
        let (a, b) = (noisy(&biased, 0.1, 21), noisy(&biased, 0.1, 22));
        let s = halves.split(&a, &b).unwrap();
        let mean_sq = t.iter().map(|v| v.length_squared() as f64).sum::<f64>() / t.len() as f64;
        let expect_noise = (3.0 * 0.01 / mean_sq).sqrt();
        for (what, e, expect) in [("bias", s.bias, 0.1), ("noise", s.noise, expect_noise)] {
            let [lo, hi] = e.rms_ci();
            assert!(
                lo <= expect && expect <= hi,
                "{what}: {e}, expected {expect}"
            );
        }
        let sum = s.noise.mse + s.bias.mse;
        assert!(
            (s.total.mse - sum).abs() < 3.0 * (s.total.mse_ci[1] - s.total.mse),
            "{s:?}"
        );
    }

    #[test]
    fn self_noise_measures_the_halves_variance() {
        let t = vec![Vec3::ONE; 10_000];
        let halves = ReferenceHalves::new(noisy(&t, 0.2, 3), noisy(&t, 0.2, 4));
        let e = halves.self_noise().unwrap();
        let [lo, hi] = e.rms_ci();
        assert!(lo <= 0.2 && 0.2 <= hi, "{e}");
    }

    #[test]
    fn mismatched_or_empty_input_is_an_error() {
        let halves = ReferenceHalves::new(vec![Vec3::ONE; 3], vec![Vec3::ONE; 3]);
        assert!(halves.error(&[Vec3::ONE; 2]).is_err());
        let empty = ReferenceHalves::new(vec![], vec![]);
        assert!(empty.error(&[]).is_err());
        let zero = ReferenceHalves::new(vec![Vec3::ZERO; 3], vec![Vec3::ZERO; 3]);
        assert!(zero.error(&[Vec3::ONE; 3]).is_err());
    }

    #[test]
    fn display_never_shows_a_negative_root() {
        let e = RelativeError {
            mse: -0.0001,
            mse_ci: [-0.0004, 0.0002],
            count: 10,
        };
        assert_eq!(e.rms(), 0.0);
        assert!(e.to_string().starts_with('≤'), "{e}");
    }
}
