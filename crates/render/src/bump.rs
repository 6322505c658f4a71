//! Bump maps (OBJ `bump`, scene-file `bump_texture`): height fields turned
//! into tangent-space normal maps once, on upload, so they draw through the
//! normal-map path (`HAS_NORMAL_MAP`, generated tangents) at no extra cost
//! per frame and filter through the same mip chain.
//!
//! Heights: a texel's height is `scale · (r + g + b) / (3 · 255)` scene
//! units, `scale` being [`ivg_scene::NormalMap::scale`] (the OBJ `-bm`
//! multiplier, 1 without; the scene file's `bump_scale`). Slopes need the
//! texel's size on the surface, which the texture alone does not know: it
//! is `m / width` along u and `m / height` along v, where `m` is the
//! material's scene units per UV unit, `sqrt(Σ world area / Σ UV area)`
//! over the triangles drawn with it (`units_per_uv`) — exact for a
//! uniformly mapped surface such as a floor quad, an average otherwise.
//!
//! With central differences (wrapping, as the sampler repeats) along the
//! row (+u) and down the column (+v, glTF's v runs down the image):
//!
//! ```text
//! ∂H/∂u = (H[x+1, y] − H[x−1, y]) / (2 · m / width)
//! ∂H/∂v = (H[x, y+1] − H[x, y−1]) / (2 · m / height)
//! n = normalize(−∂H/∂u, +∂H/∂v, 1)      (tangent space: +y up the image)
//! RGB = n · 0.5 + 0.5, alpha 255, linear (Rgba8Unorm)
//! ```
//!
//! References: Blinn 1978, "Simulation of wrinkled surfaces"; the glTF 2.0
//! normal-texture convention.

use glam::Vec3;
use ivg_scene::{Scene, Texture};

/// Scene units per UV unit of material `material`: `sqrt(Σ world area /
/// Σ UV area)` over every triangle drawn with it that has UVs; `None`
/// when no such triangle has a non-zero UV area.
pub(crate) fn units_per_uv(scene: &Scene, material: usize) -> Option<f32> {
    let (mut world, mut uv) = (0.0f64, 0.0f64);
    for object in &scene.objects {
        let mesh = &object.mesh;
        let Some(uvs) = &mesh.uvs else { continue };
        for (tri, &m) in mesh.triangles.iter().zip(&mesh.material_ids) {
            if m as usize != material {
                continue;
            }
            let [a, b, c] = tri.map(|i| i as usize);
            let (Some(pa), Some(pb), Some(pc)) = (
                mesh.positions.get(a),
                mesh.positions.get(b),
                mesh.positions.get(c),
            ) else {
                continue;
            };
            let (Some(ta), Some(tb), Some(tc)) = (uvs.get(a), uvs.get(b), uvs.get(c)) else {
                continue;
            };
            world += f64::from(0.5 * (*pb - *pa).cross(*pc - *pa).length());
            uv += f64::from(0.5 * (*tb - *ta).perp_dot(*tc - *ta).abs());
        }
    }
    (uv > 0.0 && world > 0.0).then(|| (world / uv).sqrt() as f32)
}

/// The tangent-space normal map (linear RGBA8, same size) of height map
/// `heights` for heights `scale` scene units per unit texel value and
/// `units_per_uv` scene units per UV unit (module doc).
pub(crate) fn normal_map_from_heights(heights: &Texture, scale: f32, units_per_uv: f32) -> Texture {
    let (w, h) = (heights.width as usize, heights.height as usize);
    let height_at = |x: usize, y: usize| -> f32 {
        let i = 4 * (y * w + x);
        let p = &heights.rgba8[i..i + 3];
        scale * (f32::from(p[0]) + f32::from(p[1]) + f32::from(p[2])) / (3.0 * 255.0)
    };
    let du = units_per_uv / w as f32;
    let dv = units_per_uv / h as f32;
    let mut rgba8 = Vec::with_capacity(4 * w * h);
    for y in 0..h {
        for x in 0..w {
            let (xl, xr) = ((x + w - 1) % w, (x + 1) % w);
            let (yu, yd) = ((y + h - 1) % h, (y + 1) % h);
            let dhdu = (height_at(xr, y) - height_at(xl, y)) / (2.0 * du);
            let dhdv = (height_at(x, yd) - height_at(x, yu)) / (2.0 * dv);
            let n = Vec3::new(-dhdu, dhdv, 1.0).normalize();
            rgba8.extend_from_slice(&normal_texel(n));
        }
    }
    Texture {
        name: format!("{} (bump → normal map)", heights.name),
        source: heights.source.clone(),
        width: heights.width,
        height: heights.height,
        rgba8,
        color_space: ivg_scene::ColorSpace::Linear,
    }
}

/// The texel of a glTF tangent-space normal map holding the unit normal
/// `n`: RGB = round(255 · (n · 0.5 + 0.5)), A = 255.
pub fn normal_texel(n: Vec3) -> [u8; 4] {
    let e = n * 0.5 + Vec3::splat(0.5);
    [
        (e.x * 255.0).round() as u8,
        (e.y * 255.0).round() as u8,
        (e.z * 255.0).round() as u8,
        255,
    ]
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn decode(t: &Texture, x: usize, y: usize) -> Vec3 {
        let i = 4 * (y * t.width as usize + x);
        Vec3::new(
            f32::from(t.rgba8[i]),
            f32::from(t.rgba8[i + 1]),
            f32::from(t.rgba8[i + 2]),
        ) / 255.0
            * 2.0
            - Vec3::ONE
    }

    fn ramp(n: u32, along_rows: bool) -> Texture {
        let mut rgba8 = Vec::new();
        for y in 0..n {
            for x in 0..n {
                let v = if along_rows { y } else { x } as u8;
                rgba8.extend_from_slice(&[v, v, v, 255]);
            }
        }
        Texture {
            name: "ramp".into(),
            source: Default::default(),
            width: n,
            height: n,
            rgba8,
            color_space: ivg_scene::ColorSpace::Linear,
        }
    }

    /// A ramp of one value per texel over 256 texels rises `scale · 255/255`
    /// per 255 texels: slope `scale / units_per_uv` (·256/255), leaning the
    /// normal against it; flat texels stay +z.
    #[test]
    fn ramps_lean_the_normal_by_their_slope() {
        let t = ramp(256, false);
        let n = normal_map_from_heights(&t, 1.0, 2.0);
        let slope = 1.0 / 255.0 / (2.0 / 256.0);
        let expected = Vec3::new(-slope, 0.0, 1.0).normalize();
        let got = decode(&n, 100, 40);
        assert!((got - expected).length() < 0.01, "{got} vs {expected}");
        // Down the image (+v): the tangent-space y (up the image) leans up-slope... against it.
        let t = ramp(256, true);
        let n = normal_map_from_heights(&t, 1.0, 2.0);
        let expected = Vec3::new(0.0, slope, 1.0).normalize();
        let got = decode(&n, 40, 100);
        assert!((got - expected).length() < 0.01, "{got} vs {expected}");
        // Flat: straight up.
        let flat = Texture {
            rgba8: vec![90; 4 * 16],
            ..ramp(4, false)
        };
        let n = normal_map_from_heights(&flat, 3.0, 1.0);
        assert!((decode(&n, 1, 2) - Vec3::Z).length() < 0.01);
    }

    #[test]
    fn units_per_uv_of_a_quad_is_its_side() {
        let mut scene = Scene::default();
        scene.materials.push(Default::default());
        scene.objects.push(ivg_scene::Object {
            name: "floor".into(),
            source: None,
            mesh: ivg_scene::shapes::quad("floor", 5.0, 5.0),
            grid: None,
            detail: Default::default(),
            simplify: None,
            surface: None,
            scan: None,
        });
        assert!((units_per_uv(&scene, 0).unwrap() - 5.0).abs() < 1e-4);
        assert!(units_per_uv(&scene, 1).is_none());
    }
}
