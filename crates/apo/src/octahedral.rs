//! Octahedral unit-vector encoding (Meyer et al. 2010; Cigolle et al. 2014,
//! "A Survey of Efficient Representations for Independent Unit Vectors").
//!
//! A unit vector n is projected onto the octahedron |x|+|y|+|z| = 1, whose
//! lower half is folded over the upper one, giving a point (u, v) in the
//! square [−1, 1]². Each coordinate is quantised to `b` bits as
//!
//! ```text
//! q = round((u + 1) / 2 · (2^b − 1))        (0 ≤ q < 2^b)
//! ```
//!
//! and the word is `q_u | q_v << b`. With b = 15 (the APO's leaves) the
//! largest angular error is about 0.006°, far below anything the transfer
//! resolves; the round trip is covered by a test over the whole sphere.
//! The octahedral map spreads its codes almost uniformly over the sphere,
//! unlike (θ, φ) angles, and decoding is a few adds — cheap in a shader.

use glam::{Vec2, Vec3};

fn sign_not_zero(v: Vec2) -> Vec2 {
    Vec2::new(
        if v.x >= 0.0 { 1.0 } else { -1.0 },
        if v.y >= 0.0 { 1.0 } else { -1.0 },
    )
}

/// Maps a unit vector to the octahedral square [−1, 1]².
pub(crate) fn to_octahedral(n: Vec3) -> Vec2 {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    if l1.is_nan() || l1 <= 0.0 {
        return Vec2::new(0.0, 0.0);
    }
    let p = Vec2::new(n.x, n.y) / l1;
    if n.z >= 0.0 {
        p
    } else {
        (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * sign_not_zero(p)
    }
}

/// Maps a point of the octahedral square back to a unit vector.
pub(crate) fn from_octahedral(e: Vec2) -> Vec3 {
    let z = 1.0 - e.x.abs() - e.y.abs();
    let mut xy = e;
    if z < 0.0 {
        xy = (Vec2::ONE - Vec2::new(e.y.abs(), e.x.abs())) * sign_not_zero(e);
    }
    Vec3::new(xy.x, xy.y, z).normalize_or(Vec3::Z)
}

/// Encodes a unit vector in `2·bits` bits (`bits` ≤ 16).
pub fn encode(n: Vec3, bits: u32) -> u32 {
    debug_assert!((1..=16).contains(&bits));
    let max = ((1u32 << bits) - 1) as f32;
    let e = to_octahedral(n);
    let q = |c: f32| ((c.clamp(-1.0, 1.0) + 1.0) * 0.5 * max).round() as u32;
    q(e.x) | (q(e.y) << bits)
}

/// Decodes a word written by [`encode`] with the same `bits`.
pub fn decode(word: u32, bits: u32) -> Vec3 {
    let mask = (1u32 << bits) - 1;
    let max = mask as f32;
    let u = (word & mask) as f32 / max * 2.0 - 1.0;
    let v = ((word >> bits) & mask) as f32 / max * 2.0 - 1.0;
    from_octahedral(Vec2::new(u, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_over_the_sphere() {
        // A Fibonacci sphere plus the axes and octant diagonals (the folds).
        let mut dirs: Vec<Vec3> = (0..20_000)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 20_000.0;
                let phi = i as f32 * 2.399_963;
                let r = (1.0 - z * z).sqrt();
                Vec3::new(r * phi.cos(), r * phi.sin(), z)
            })
            .collect();
        for s in [-1.0f32, 1.0] {
            dirs.extend([Vec3::X * s, Vec3::Y * s, Vec3::Z * s]);
            dirs.push(Vec3::new(s, 1.0, -1.0).normalize());
            dirs.push(Vec3::new(1.0, s, 0.0).normalize());
        }
        let mut worst15 = 0.0f32;
        let mut worst8 = 0.0f32;
        for d in dirs {
            let a15 = crate::measure::angle_deg(d, decode(encode(d, 15), 15));
            let a8 = crate::measure::angle_deg(d, decode(encode(d, 8), 8));
            worst15 = worst15.max(a15);
            worst8 = worst8.max(a8);
        }
        // Cell size 2/(2^b − 1) on the square; near the folds one step is up
        // to ~√2·π/2 / 2^(b−1) rad: 0.0078° at 15 bits, 1.0° at 8 bits.
        assert!(worst15 < 0.01, "15 bits: {worst15}°");
        assert!(worst8 < 1.1, "8 bits: {worst8}°");
        assert!(encode(Vec3::Z, 15) < 1 << 30);
    }
}
