//! Low-discrepancy points for every dimension of a path after its first
//! direction: padded, Owen-scrambled Sobol points (Burley 2020, "Practical
//! Hash-based Owen Scrambling", JCGT 9(4)), with the scrambles of one
//! vertex's replica.
//!
//! Why: a grid vertex's first direction comes from a stratified sphere set
//! ([`SphereSequence`](super::SphereSequence)), but the rest of a path
//! (which light to sample and where on it, each bounce's direction, Russian
//! roulette) used plain random numbers, so the noise those dimensions carry
//! fell as `1/√N` with no help from stratification.
//!
//! # The points
//!
//! Each random decision of a path is a *dimension group* with a fixed id
//! ([`Dim`]): one or two uniforms that mean the same thing in every path of
//! the vertex (say "the emitter point at bounce 2"). Group `g` of path `i`
//! of a replica whose seed is `s` is
//!
//! ```text
//! j       = owen(i, h(s, g, 0))                      (the index, shuffled)
//! 1D      u = owen(vdc(j), h(s, g, 1))
//! 2D      (u, v) = (owen(vdc(j), h(s, g, 1)), owen(sobol₁(j), h(s, g, 2)))
//! ```
//!
//! with `vdc` the van der Corput radical inverse (Sobol dimension 0),
//! `sobol₁` Sobol dimension 1, `owen(x, seed)` a nested uniform scramble in
//! base 2 (each bit flipped by a hash of the bits above it: Vegdahl's
//! variant of the Laine–Karras hash on the reversed bits) and `h` a hash
//! of the replica seed and the group id. So:
//!
//! - each group's points over the replica's paths are a (0,2)-sequence
//!   (a (0,1)-sequence in 1D), Owen-scrambled: every power-of-two block of
//!   `2^k` paths is stratified into `2^k` elementary intervals of any shape;
//! - groups are *padded*: their index shuffles are independent, so two groups
//!   are not jointly stratified but are not correlated either — the cost of
//!   a scheme that needs no table of direction numbers for hundreds of
//!   dimensions;
//! - every single point is uniform on `[0,1)^d` (an Owen scramble makes each
//!   point uniform, up to the hash's quality and the 24-bit float), so every
//!   estimator stays unbiased;
//! - the seed is drawn per replica from the replica's stream, so replicas
//!   stay independent and the replica standard error
//!   ([`crate::vertex::replica`]) stays honest, and a vertex's result depends
//!   only on `(seed, grid, vertex, replica, path)`: bit-identical for any
//!   thread count, shard or resume.
//!
//! # Group ids
//!
//! The environment-map sample at the vertex takes groups 0 and 1; bounce `b`
//! (0 at the first surface a path reaches) takes `2 + 6b + slot` for the
//! slots of [`Dim`]. A path that skips a decision (no emitters, say) leaves
//! its groups unused, so the others keep their meaning.
//!
//! Other callers (reference images, probes) pass a [`Rng`], which ignores
//! the ids and draws its numbers in the order the path asks for them.

use glam::Vec2;

use super::{Rng, mix64, u32_to_unit};

/// A random decision of a path ([module doc](self)): which dimension group
/// a uniform belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// The environment-map sample at the vertex: row and column.
    VertexEnvironmentTexel,
    /// The environment-map sample at the vertex: within the texel.
    VertexEnvironmentWithin,
    /// Which emissive triangle, at bounce `b`.
    EmitterChoice(u32),
    /// Where on it, at bounce `b`.
    EmitterPoint(u32),
    /// The environment-map sample at bounce `b`: row and column.
    EnvironmentTexel(u32),
    /// The environment-map sample at bounce `b`: within the texel.
    EnvironmentWithin(u32),
    /// The cosine-weighted direction leaving bounce `b`.
    Bsdf(u32),
    /// Russian roulette after bounce `b`.
    Roulette(u32),
}

impl Dim {
    /// Groups per bounce.
    const PER_BOUNCE: u64 = 6;

    /// The group id ([module doc](self)).
    pub fn id(self) -> u64 {
        let at = |b: u32, slot: u64| 2 + Self::PER_BOUNCE * u64::from(b) + slot;
        match self {
            Dim::VertexEnvironmentTexel => 0,
            Dim::VertexEnvironmentWithin => 1,
            Dim::EmitterChoice(b) => at(b, 0),
            Dim::EmitterPoint(b) => at(b, 1),
            Dim::EnvironmentTexel(b) => at(b, 2),
            Dim::EnvironmentWithin(b) => at(b, 3),
            Dim::Bsdf(b) => at(b, 4),
            Dim::Roulette(b) => at(b, 5),
        }
    }
}

/// Where a path's uniforms come from: padded Sobol points
/// ([`PaddedSobol`]) or a plain stream ([`Rng`], which ignores the group).
pub trait PathSampler {
    /// One uniform in `[0, 1)` for `dim`.
    fn get_1d(&mut self, dim: Dim) -> f32;
    /// Two uniforms in `[0, 1)` for `dim`.
    fn get_2d(&mut self, dim: Dim) -> Vec2;
}

impl PathSampler for Rng {
    #[inline]
    fn get_1d(&mut self, _: Dim) -> f32 {
        self.next_f32()
    }

    #[inline]
    fn get_2d(&mut self, _: Dim) -> Vec2 {
        let u = self.next_f32();
        Vec2::new(u, self.next_f32())
    }
}

/// Vegdahl's improved Laine–Karras hash: each output bit depends only on
/// the input bits at or below it, and for a fixed seed it is a bijection.
#[inline]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Sobol dimension 1, bit-reversed, of each byte value at each of the four
/// byte positions of an index. The dimension is linear over GF(2) in the
/// index bits, so `reverse(sobol₁(j)) = ⊕_b T[b][byte b of j]`: four loads
/// for the full 32-bit shuffled indices, where the bit loop would take up
/// to 32 steps, and already in the reversed order the scramble works in.
const SOBOL1_REVERSED_BYTES: [[u32; 256]; 4] = sobol1_reversed_tables();

const fn sobol1_reversed_tables() -> [[u32; 256]; 4] {
    // Direction numbers of the Pascal matrix: v₀ = 2³¹, v_{k+1} = v_k ⊕ (v_k ≫ 1).
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    let mut t = [[0u32; 256]; 4];
    let mut b = 0;
    while b < 4 {
        let mut byte = 0;
        while byte < 256 {
            let mut x = 0;
            let mut bit = 0;
            while bit < 8 {
                if (byte >> bit) & 1 == 1 {
                    x ^= v[8 * b + bit];
                }
                bit += 1;
            }
            t[b][byte] = x.reverse_bits();
            byte += 1;
        }
        b += 1;
    }
    t
}

/// `reverse(sobol₁(j))` (by [`SOBOL1_REVERSED_BYTES`]).
#[inline]
fn sobol1_reversed(j: u32) -> u32 {
    let [a, b, c, d] = j.to_le_bytes();
    SOBOL1_REVERSED_BYTES[0][a as usize]
        ^ SOBOL1_REVERSED_BYTES[1][b as usize]
        ^ SOBOL1_REVERSED_BYTES[2][c as usize]
        ^ SOBOL1_REVERSED_BYTES[3][d as usize]
}

/// The padded, Owen-scrambled Sobol points of one replica of a vertex
/// ([module doc](self)); [`PaddedSobol::set_path`] picks the path.
///
/// The scrambles work on reversed bits (`owen(x) = reverse(LK(reverse(x)))`),
/// so the arithmetic keeps values reversed where it can: the path's
/// reversed index is computed once per path, Sobol dimension 1 is tabled
/// reversed, and a 2D point costs three bit reversals, not five (x86 has no
/// instruction for them, and this runs at every bounce of every path).
#[derive(Clone, Copy, Debug)]
pub struct PaddedSobol {
    seed: u64,
    /// `reverse(i)` of the current path `i`.
    reversed_path: u32,
}

impl PaddedSobol {
    /// Points whose scrambles are drawn from `rng` (the replica's stream).
    pub fn new(rng: &mut Rng) -> PaddedSobol {
        let hi = u64::from(rng.next_u32());
        PaddedSobol {
            seed: mix64((hi << 32) | u64::from(rng.next_u32())),
            reversed_path: 0,
        }
    }

    /// The points of path `i` from now on.
    pub fn set_path(&mut self, i: u32) {
        self.reversed_path = i.reverse_bits();
    }

    /// The shuffled index `j = owen(i)` of group `dim` and its two value
    /// scramble seeds. One multiply–xorshift round per group, not a full
    /// mixer: the replica seed is already random and the Laine–Karras hash
    /// mixes each seed into every bit above it.
    #[inline]
    fn group(&self, dim: Dim) -> (u32, u64) {
        let mut h = self.seed ^ dim.id().wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h = (h ^ (h >> 32)).wrapping_mul(0xD6E8_FEB8_6659_FD93);
        h ^= h >> 32;
        let j = laine_karras(self.reversed_path, h as u32).reverse_bits();
        (j, h.wrapping_mul(0xBF58_476D_1CE4_E5B9) ^ (h >> 29))
    }
}

impl PathSampler for PaddedSobol {
    #[inline]
    fn get_1d(&mut self, dim: Dim) -> f32 {
        let (j, s) = self.group(dim);
        // owen(vdc(j)) = reverse(LK(j)): the radical inverse is a reversal.
        u32_to_unit(laine_karras(j, s as u32).reverse_bits())
    }

    #[inline]
    fn get_2d(&mut self, dim: Dim) -> Vec2 {
        let (j, s) = self.group(dim);
        Vec2::new(
            u32_to_unit(laine_karras(j, s as u32).reverse_bits()),
            u32_to_unit(laine_karras(sobol1_reversed(j), (s >> 32) as u32).reverse_bits()),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_byte_tables_are_sobol_dimension_one() {
        let mut rng = Rng::new(4);
        for j in (0..4096).chain((0..4096).map(|_| rng.next_u32())) {
            assert_eq!(
                sobol1_reversed(j),
                crate::sampling::sobol_dim1(j).reverse_bits(),
                "{j}"
            );
        }
    }

    /// Every group's first `2^k` points fall one in each of the `2^k`
    /// elementary intervals of every shape `2^a × 2^(k−a)` (a (0,k,2)-net),
    /// 1D groups one in each `1/2^k` interval, and groups differ.
    #[test]
    fn every_group_is_a_scrambled_net() {
        let mut rng = Rng::new(9);
        let mut points = PaddedSobol::new(&mut rng);
        let k = 8u32;
        let n = 1u32 << k;
        for dim in [Dim::Bsdf(0), Dim::EmitterPoint(3), Dim::EnvironmentTexel(1)] {
            let pts: Vec<Vec2> = (0..n)
                .map(|i| {
                    points.set_path(i);
                    points.get_2d(dim)
                })
                .collect();
            for a in 0..=k {
                let (cx, cy) = (1u32 << a, 1u32 << (k - a));
                let mut seen = vec![false; n as usize];
                for p in &pts {
                    let cell = (p.x * cx as f32) as u32 * cy + (p.y * cy as f32) as u32;
                    assert!(!seen[cell as usize], "{dim:?}: shape {cx}×{cy}");
                    seen[cell as usize] = true;
                }
            }
        }
        for dim in [Dim::Roulette(0), Dim::EmitterChoice(5)] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                points.set_path(i);
                let cell = (points.get_1d(dim) * n as f32) as usize;
                assert!(!seen[cell], "{dim:?}");
                seen[cell] = true;
            }
        }
        points.set_path(3);
        assert_ne!(points.get_2d(Dim::Bsdf(0)), points.get_2d(Dim::Bsdf(1)));
        assert_ne!(
            points.get_1d(Dim::Roulette(0)),
            points.get_1d(Dim::Roulette(1))
        );
    }

    /// Over many replicas (fresh scrambles), a fixed path's point is
    /// uniform: mean 1/2 and variance 1/12 per coordinate, within 4σ, and
    /// two groups of the same path are uncorrelated.
    #[test]
    fn each_point_is_uniform_over_scrambles() {
        let mut rng = Rng::new(21);
        let count = 20_000;
        let (mut sum, mut sq, mut cross) = (Vec2::ZERO, Vec2::ZERO, 0.0f64);
        for _ in 0..count {
            let mut p = PaddedSobol::new(&mut rng);
            p.set_path(5);
            let a = p.get_2d(Dim::Bsdf(2));
            let b = p.get_1d(Dim::Roulette(2));
            sum += a;
            sq += a * a;
            cross += f64::from((a.x - 0.5) * (b - 0.5));
        }
        let n = count as f32;
        let mean = sum / n;
        let var = sq / n - mean * mean;
        // σ of a uniform's mean: sqrt(1/12/n); of its sample variance:
        // sqrt((1/80 − 1/144)/n).
        let tol_mean = 4.0 * (1.0f32 / 12.0 / n).sqrt();
        let tol_var = 4.0 * ((1.0f32 / 80.0 - 1.0 / 144.0) / n).sqrt();
        assert!((mean - 0.5).abs().max_element() < tol_mean, "{mean}");
        assert!((var - 1.0 / 12.0).abs().max_element() < tol_var, "{var}");
        // Cov of two independent uniforms is 0 with σ 1/12/√n.
        assert!((cross / f64::from(n)).abs() < 4.0 / 12.0 / f64::from(n).sqrt());
    }
}
