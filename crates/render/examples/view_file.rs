//! Renders any scene file ivg loads (glTF, OBJ, PLY, TOML) to a PNG or EXR.
//!
//! ```text
//! cargo run -p ivg-render --example view_file -- SCENE OUT.png [size] [exposure]
//! ```
//! Uses the file's first camera, or frames its bounds from +Z; scenes without
//! lights get a directional light from the viewer's upper left (3 lux).
//! The renderer generates tangents for normal-mapped meshes that have none.

use std::path::PathBuf;

use glam::Vec3;
use ivg_render::{GpuContext, RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, Light, LightKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let scene_path = PathBuf::from(
        args.next()
            .ok_or("usage: view_file SCENE OUT.png [size] [exposure]")?,
    );
    let out = PathBuf::from(args.next().ok_or("missing OUT.png")?);
    let size: u32 = args.next().map_or(Ok(800), |s| s.parse())?;
    let exposure: f32 = args.next().map_or(Ok(1.0), |s| s.parse())?;

    let mut scene = ivg_scene::load(&scene_path)?;
    // Not Scene::generate_missing_tangents: the renderer generates glTF-handed tangents itself.
    let bounds = scene.bounds();
    let camera = scene.cameras.first().cloned().unwrap_or_else(|| {
        let radius = 0.5 * bounds.size().length().max(1e-3);
        let fov = 40f32.to_radians();
        let eye = bounds.center() + Vec3::Z * (radius / (0.5 * fov).tan());
        let mut c = Camera::look_at("framing", eye, bounds.center(), Vec3::Y, fov);
        c.znear = radius * 1e-3;
        c
    });
    if scene.lights.is_empty() {
        let up_left = camera.rotation * Vec3::new(-1.0, 1.0, 1.0).normalize();
        scene.lights.push(Light {
            name: "upper left".into(),
            kind: LightKind::Directional,
            color: Vec3::ONE,
            intensity: 3.0,
            range: None,
            position: Vec3::ZERO,
            direction: -up_left,
        });
    }
    let gpu = GpuContext::headless()?;
    println!("adapter: {}", gpu.adapter_name());
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
    let options = RenderOptions {
        exposure,
        ..RenderOptions::default()
    };
    renderer.capture_to_file(&out, &camera, &options, size, size)?;
    let report = renderer.report();
    println!("passes: {:?}", report.passes);
    println!("variants: {:?}", report.variants);
    for w in scene.warnings.iter().chain(&report.warnings) {
        println!("warning: {w}");
    }
    println!("wrote {}", out.display());
    Ok(())
}
