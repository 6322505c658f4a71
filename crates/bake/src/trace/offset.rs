//! Robust ray-origin offsets for rays leaving a surface.

use glam::Vec3;

/// Wächter & Binder's robust offset of a surface point `p` along its unit
/// geometric normal `n` (pointing to the side the new ray leaves from).
pub(crate) fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let (p, n) = (p.to_array(), n.to_array());
    Vec3::from_array(std::array::from_fn(|i| {
        let of_i = (INT_SCALE * n[i]) as i32;
        let bits = p[i].to_bits() as i32;
        let moved = if p[i] < 0.0 {
            bits.wrapping_sub(of_i)
        } else {
            bits.wrapping_add(of_i)
        };
        if p[i].abs() < ORIGIN {
            p[i] + FLOAT_SCALE * n[i]
        } else {
            f32::from_bits(moved as u32)
        }
    }))
}
