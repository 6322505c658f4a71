//! Renders the built-in default scene to a PNG (or EXR) without a window.
//!
//! ```text
//! cargo run -p ivg-render --example headless -- [out.png] [size] [statue triangles] [exposure] [point]
//! ```
//! Defaults: `default-scene.png`, 800 (×800), a 200K-triangle statue, exposure 0.1.
//! A fifth argument `point` adds a 40 cd point light above and in front of
//! the statue, to show its shadows (the scene's own spot misses the statue).

use std::path::PathBuf;
use std::time::Instant;

use glam::Vec3;
use ivg_render::{DEFAULT_CAPTURE_SIZE, GpuContext, RenderOptions, Renderer, RendererSettings};
use ivg_scene::default_scene::{DefaultSceneOptions, build};
use ivg_scene::{Light, LightKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "default-scene.png".into()));
    let size: u32 = args
        .next()
        .map_or(Ok(DEFAULT_CAPTURE_SIZE.0), |s| s.parse())?;
    let triangles: usize = args.next().map_or(Ok(200_000), |s| s.parse())?;
    let exposure: f32 = args.next().map_or(Ok(0.1), |s| s.parse())?;
    let add_point = args.next().is_some_and(|a| a == "point");

    let t = Instant::now();
    let mut scene = build(DefaultSceneOptions {
        statue_triangles: triangles,
        simplified_triangles: (triangles / 10) as u32,
    });
    if add_point {
        scene.lights.push(Light {
            name: "key".into(),
            kind: LightKind::Point,
            color: Vec3::ONE,
            intensity: 40.0,
            range: None,
            position: Vec3::new(-1.2, 2.6, 1.4),
            direction: Vec3::NEG_Y,
        });
    }
    println!(
        "scene: {} triangles in {:.2?}",
        scene.triangle_count(),
        t.elapsed()
    );
    let gpu = GpuContext::headless()?;
    println!("adapter: {}", gpu.adapter_name());
    let t = Instant::now();
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
    println!("upload: {:.2?}", t.elapsed());
    let camera = scene
        .cameras
        .first()
        .cloned()
        .ok_or("the scene has no camera")?;
    let options = RenderOptions {
        exposure,
        ..RenderOptions::default()
    };
    let t = Instant::now();
    renderer.capture_to_file(&out, &camera, &options, size, size)?;
    println!("first frame + capture: {:.2?}", t.elapsed());
    let report = renderer.report();
    println!("first frame's passes: {:?}", report.passes);
    let t = Instant::now();
    renderer.capture_srgb(&camera, &options, size, size)?;
    println!("second frame + readback: {:.2?}", t.elapsed());
    println!("second frame's passes: {:?}", renderer.report().passes);

    // Frame time without readback (the same measurement as `ivg bench render`).
    let frames = 10;
    let ms = ivg_render::timing::frame_milliseconds(
        &mut renderer,
        &ivg_render::timing::FrameRun {
            camera: &camera,
            options: &options,
            size: (size, size),
            warmup: 0,
            frames,
        },
    )?;
    println!("{frames} frames at {size}×{size}: {ms:.1} ms per frame");
    println!("variants: {:?}", report.variants);
    println!(
        "GPU memory: {:.1} MiB",
        report.gpu_bytes as f64 / (1 << 20) as f64
    );
    for w in report.warnings {
        println!("warning: {w}");
    }
    println!("wrote {}", out.display());
    Ok(())
}
