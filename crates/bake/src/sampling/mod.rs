//! Random numbers, low-discrepancy sphere samples and the warps the path
//! tracer needs.
//!
//! - [`Rng`] is PCG32 (O'Neill 2014: 64-bit LCG state, XSH-RR output), seeded
//!   through SplitMix64 from `(seed, grid, vertex)` so every grid vertex owns
//!   an independent stream whatever thread runs it: bakes are bit-identical
//!   for any thread count.
//! - [`SphereSequence`] gives the vertex's sphere directions: the first two
//!   dimensions of the Sobol sequence (van der Corput and the Pascal-matrix
//!   dimension), randomised per vertex by a random digital shift (XOR), which
//!   keeps the (0,2)-sequence stratification and makes every sample uniform
//!   on the square, so the estimator stays unbiased. It is mapped to the unit
//!   sphere by the area-preserving `z = 1 − 2u, φ = 2πv` (pdf `1/4π`).
//! - Path continuation after the first segment uses the vertex's [`Rng`].
//! - [`EnvironmentSampler`] draws directions from an environment map by
//!   luminance, for next-event estimation at every surface.
//!
//! # Environment maps
//!
//! Importance sampling of an equirectangular environment map
//! ([`ivg_scene::EnvironmentMap`]) by luminance, for next-event estimation
//! at every surface a path reaches (combined with the BSDF sample by the
//! power heuristic by [`PathTracer`](crate::PathTracer)).
//!
//! The map's radiance is constant per texel, so the ideal density is
//! piecewise constant too. Texel `(x, y)` spans `Δφ = 2π/W` and
//! `θ ∈ [θ_y, θ_{y+1}]`, `θ_y = π y / H`, a solid angle
//! `Ω_y = Δφ (cos θ_y − cos θ_{y+1})`. With weights `w_xy = Y_xy Ω_y`
//! (`Y` the Rec. 709 luminance) a 2D table is built: a marginal
//! distribution over rows `p(y) = Σ_x w_xy / Σ w` and per row a conditional
//! `p(x | y) = w_xy / Σ_x w_xy` (CDFs inverted by binary search). A sample
//! draws the row, the column, then a direction uniform in the texel's solid
//! angle (`φ` uniform, `cos θ` uniform), so its solid-angle density is
//!
//! ```text
//! p(ω) = w_xy / (Σ w · Ω_y) = Y_xy / Σ w        (ω in texel (x, y))
//! ```
//!
//! — exactly proportional to the map's luminance: a map that is one colour
//! everywhere is sampled uniformly over the sphere. Texels of zero
//! luminance are never drawn and have density 0; the BSDF sample still
//! finds them (their radiance is then zero for every channel, since the
//! weights are positive for any positive channel). A map that is black
//! everywhere builds no table.
//!
//! Memory: `W·H + H` f64 CDF entries beside the map.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

mod environment;

pub use environment::{EnvironmentSample, EnvironmentSampler};

/// SplitMix64's finaliser: a bijective 64-bit mixer.
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// PCG32: small, fast and statistically sound for Monte Carlo.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    /// A generator whose stream is determined by `seed` alone.
    pub fn new(seed: u64) -> Rng {
        let s = mix64(seed);
        let mut r = Rng {
            state: 0,
            inc: (mix64(s ^ 0xDA3E_39CB_94B9_5BDB) << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(s);
        r.next_u32();
        r
    }

    /// The stream of one grid vertex (or pixel) for a bake seed.
    pub fn for_item(seed: u64, group: u64, index: u64) -> Rng {
        Rng::new(mix64(mix64(seed ^ mix64(group)) ^ index))
    }

    /// Next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f32(&mut self) -> f32 {
        u32_to_unit(self.next_u32())
    }
}

/// The top 24 bits of `x` as a float in `[0, 1)`.
fn u32_to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Sobol dimension 1 (the Pascal matrix over GF(2)) of index `i`, as bits.
fn sobol_dim1(mut i: u32) -> u32 {
    let mut v = 1u32 << 31;
    let mut x = 0;
    while i != 0 {
        if i & 1 != 0 {
            x ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    x
}

/// A digitally shifted 2D Sobol sequence mapped to the unit sphere.
#[derive(Clone, Copy, Debug)]
pub struct SphereSequence {
    shift: [u32; 2],
}

impl SphereSequence {
    /// A sequence whose random shift is drawn from `rng`.
    pub fn new(rng: &mut Rng) -> SphereSequence {
        SphereSequence {
            shift: [rng.next_u32(), rng.next_u32()],
        }
    }

    /// The sequence without a shift (a fixed, deterministic point set).
    pub(crate) const fn unshifted() -> SphereSequence {
        SphereSequence { shift: [0, 0] }
    }

    /// The `i`-th point in the unit square.
    pub fn point(&self, i: u32) -> Vec2 {
        Vec2::new(
            u32_to_unit(i.reverse_bits() ^ self.shift[0]),
            u32_to_unit(sobol_dim1(i) ^ self.shift[1]),
        )
    }

    /// The `i`-th direction, uniform on the sphere (pdf `1/4π`).
    pub fn direction(&self, i: u32) -> Vec3 {
        let p = self.point(i);
        uniform_sphere(p.x, p.y)
    }
}

/// Uniform direction on the unit sphere from two uniforms (pdf `1/4π`).
pub fn uniform_sphere(u: f32, v: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * v).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// An orthonormal basis `(t, b)` completing the unit `n` (Duff et al. 2017).
pub(crate) fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Cosine-weighted direction around the unit `n` (pdf `cos θ / π`).
pub fn cosine_hemisphere(n: Vec3, u: f32, v: f32) -> Vec3 {
    let r = u.sqrt();
    let (s, c) = (2.0 * PI * v).sin_cos();
    let z = (1.0 - u).max(0.0).sqrt();
    let (t, b) = orthonormal_basis(n);
    (t * (r * c) + b * (r * s) + n * z).normalize()
}

/// Uniform barycentrics `(b1, b2)` on a triangle (pdf `1/area`).
pub fn uniform_triangle(u: f32, v: f32) -> Vec2 {
    let su = u.sqrt();
    Vec2::new(1.0 - su, v * su)
}

/// A discrete distribution sampled by inverting its CDF.
#[derive(Clone, Debug)]
pub struct Distribution {
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution {
    /// A distribution proportional to `weights` (non-negative, finite);
    /// `None` when they sum to zero.
    pub fn new(weights: &[f64]) -> Option<Distribution> {
        let mut cdf = Vec::with_capacity(weights.len());
        let mut total = 0.0;
        for &w in weights {
            if w.is_finite() && w > 0.0 {
                total += w;
            }
            cdf.push(total);
        }
        (total > 0.0).then_some(Distribution { cdf, total })
    }

    /// An index drawn with probability `weight / total`.
    pub fn sample(&self, u: f32) -> usize {
        let target = f64::from(u) * self.total;
        let i = self.cdf.partition_point(|&c| c <= target);
        i.min(self.cdf.len() - 1)
    }

    /// The probability of index `i`.
    pub(crate) fn pmf(&self, i: usize) -> f64 {
        let hi = self.cdf.get(i).copied().unwrap_or(0.0);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        (hi - lo) / self.total
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.cdf.len() * std::mem::size_of::<f64>()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn sphere_sequence_is_uniform_by_octant_and_moment() {
        // Each octant holds 1/8 of the sphere; a (0,2)-sequence of 2^12 points
        // should fill them far more evenly than the iid bound 4σ = 4·sqrt(n·p(1−p)).
        let mut rng = Rng::new(3);
        let seq = SphereSequence::new(&mut rng);
        let n = 4096;
        let mut octants = [0usize; 8];
        let mut mean = Vec3::ZERO;
        let mut z2 = 0.0;
        for i in 0..n {
            let d = seq.direction(i);
            assert!((d.length() - 1.0).abs() < 1e-5);
            let o =
                usize::from(d.x > 0.0) | usize::from(d.y > 0.0) << 1 | usize::from(d.z > 0.0) << 2;
            octants[o] += 1;
            mean += d;
            z2 += d.z * d.z;
        }
        let expect = n as f64 / 8.0;
        let sigma = (n as f64 * (1.0 / 8.0) * (7.0 / 8.0)).sqrt();
        for c in octants {
            assert!((c as f64 - expect).abs() < 4.0 * sigma, "{octants:?}");
        }
        // E[d] = 0 with per-axis σ = sqrt(1/3); E[z²] = 1/3 with σ = sqrt(4/45).
        let tol = 4.0 * (1.0f32 / 3.0).sqrt() / (n as f32).sqrt();
        assert!((mean / n as f32).abs().max_element() < tol, "{mean}");
        let tol2 = 4.0 * (4.0f32 / 45.0).sqrt() / (n as f32).sqrt();
        assert!((z2 / n as f32 - 1.0 / 3.0).abs() < tol2);
    }

    #[test]
    fn cosine_hemisphere_has_the_right_mean_cosine() {
        // E[cos θ] = 2/3 under pdf cos θ/π; Var = 1/2 − 4/9 = 1/18.
        let mut rng = Rng::new(11);
        let n = Vec3::new(0.3, -0.8, 0.52).normalize();
        let count = 20_000;
        let mut sum = 0.0;
        for _ in 0..count {
            let d = cosine_hemisphere(n, rng.next_f32(), rng.next_f32());
            let c = d.dot(n);
            assert!(c >= -1e-6);
            sum += c;
        }
        let tol = 4.0 * (1.0f32 / 18.0).sqrt() / (count as f32).sqrt();
        assert!((sum / count as f32 - 2.0 / 3.0).abs() < tol);
    }

    #[test]
    fn distribution_matches_weights() {
        let d = Distribution::new(&[1.0, 0.0, 3.0]).unwrap();
        assert!((d.pmf(0) - 0.25).abs() < 1e-12 && d.pmf(1) == 0.0);
        assert_eq!(d.sample(0.1), 0);
        assert_eq!(d.sample(0.3), 2);
        assert_eq!(d.sample(0.999_999), 2);
        assert!(Distribution::new(&[0.0, 0.0]).is_none());
    }

    #[test]
    fn item_streams_differ_and_repeat() {
        let a: Vec<u32> = (0..4).map(|_| Rng::for_item(1, 0, 5).next_u32()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            Rng::for_item(1, 0, 5).next_u32(),
            Rng::for_item(1, 0, 6).next_u32()
        );
        assert_ne!(
            Rng::for_item(1, 0, 5).next_u32(),
            Rng::for_item(1, 1, 5).next_u32()
        );
    }
}
