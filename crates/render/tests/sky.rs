//! The environment map as the renderer's background (`sky.wgsl`) against
//! its CPU twin [`ivg_scene::EnvironmentMap::radiance`]: every pixel that
//! sees no geometry shows the map's radiance in its view direction
//! (rotation and intensity included), and geometry covers it.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::sync::Arc;

use glam::Vec3;
use ivg_render::{LightMode, RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, EnvironmentMap};
use ivg_testdata::gpu::*;

const W: u32 = 96;
const H: u32 = 64;

/// A 16 × 8 map whose texels all differ, turned 30° and doubled.
fn map() -> EnvironmentMap {
    let texels = (0..16 * 8)
        .map(|i| [(i % 16) as f32 + 1.0, (i / 16) as f32 + 0.5, 0.25])
        .collect();
    EnvironmentMap::new(std::path::Path::new("sky.exr"), 16, 8, texels, 30.0, 2.0).unwrap()
}

#[test]
fn the_sky_shows_the_map_where_no_geometry_is() {
    let Some(gpu) = gpu() else { return };
    // A 4 m floor 1 m below a camera looking out and a little down: the
    // floor fills the bottom of the view, the sky the rest.
    let mut floor = floor(4.0);
    for p in &mut floor.mesh.positions {
        *p += Vec3::new(0.0, -1.0, -2.0);
    }
    let mut scene = scene(vec![floor], vec![grey("grey", 0.5)], Vec::new(), Vec::new());
    scene.bake.environment_map = Some(Arc::new(map()));
    let camera = Camera::look_at("c", Vec3::ZERO, Vec3::new(1.0, -0.3, -2.0), Vec3::Y, 1.2);
    let image = no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        let options = RenderOptions {
            light: LightMode::Direct,
            ..RenderOptions::linear()
        };
        r.capture_linear(&camera, &options, W, H).unwrap()
    });
    let map = map();
    let (mut sky, mut matched, mut ground, mut dark) = (0, 0, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let d = pixel_ray(&camera, x, y, W, H);
            let p = image.pixels[(y * W + x) as usize];
            let got = Vec3::new(p[0], p[1], p[2]);
            // Where the ray meets the floor's plane inside the quad (away
            // from its edge): geometry, unlit here (no lights, no grids).
            let t = -1.0 / d.y;
            let hit = d * t - Vec3::new(0.0, -1.0, -2.0);
            if d.y < 0.0 && hit.x.abs() < 1.9 && hit.z.abs() < 1.9 {
                ground += 1;
                dark += usize::from(got.max_element() < 1e-3);
            } else if d.y >= 0.0 || hit.x.abs() > 2.1 || hit.z.abs() > 2.1 {
                sky += 1;
                let want = map.radiance(d);
                matched +=
                    usize::from((got - want).abs().max_element() <= 0.01 * want.max_element());
            }
        }
    }
    assert!(sky > 1000 && ground > 500, "sky {sky}, ground {ground}");
    // Texel borders may fall either side of a pixel centre.
    assert!(
        matched as f64 >= 0.97 * sky as f64,
        "{matched} of {sky} sky pixels match"
    );
    assert_eq!(dark, ground, "geometry covers the sky");
}

#[test]
fn without_a_map_the_background_is_the_clear_colour() {
    let Some(gpu) = gpu() else { return };
    let scene = scene(
        vec![floor(1.0)],
        vec![grey("grey", 0.5)],
        Vec::new(),
        Vec::new(),
    );
    let camera = Camera::look_at(
        "c",
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 2.0, -1.0),
        Vec3::Y,
        1.0,
    );
    let background = Vec3::new(0.25, 0.5, 1.0);
    let image = no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        let options = RenderOptions {
            light: LightMode::Direct,
            background,
            ..RenderOptions::linear()
        };
        r.capture_linear(&camera, &options, 32, 32).unwrap()
    });
    for p in &image.pixels {
        assert!(
            (Vec3::new(p[0], p[1], p[2]) - background)
                .abs()
                .max_element()
                < 1e-3,
            "{p:?}"
        );
    }
}
