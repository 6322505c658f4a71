//! Frame time of the grid lookup, plain trilinear against geometry-aware
//! ([`ivg_bake::interpolation`]), side by side on one adapter.
//!
//! ```text
//! cargo run -p ivg-render --example grid_filters -- SCENE [PATHS] [SIZE] [FRAMES] [RES]
//! ```
//!
//! Bakes `SCENE` (objects get a `RES³` 3D grid when none has a grid) with
//! `PATHS` paths per vertex, then times `FRAMES` frames of `SIZE`² pixels
//! of indirect light only and of direct + indirect, alternating the two
//! filters twice (ABAB) so drift on a shared machine shows.

use ivg_bake::{BakeSettings, BakedGrid, Interpolation, bake};
use ivg_render::{GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};

fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T) -> T {
    args.get(i).and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn with(grids: &[BakedGrid], i: Interpolation) -> Vec<BakedGrid> {
    grids
        .iter()
        .cloned()
        .map(|mut g| {
            g.interpolation = i;
            g
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: grid_filters SCENE [PATHS] [SIZE] [FRAMES] [RES]")?;
    let paths: u32 = arg(&args, 2, 64);
    let size: u32 = arg(&args, 3, 400);
    let frames: u32 = arg(&args, 4, 10);
    let res: u32 = arg(&args, 5, 8);
    let mut scene = ivg_scene::load(std::path::Path::new(path))?;
    scene.give_grids_if_none(res, 0.05);
    let settings = BakeSettings {
        samples_per_vertex: paths,
        ..BakeSettings::from_config(&scene.bake)
    };
    let baked = bake(&scene, &settings)?;
    // The scene's first camera, else the Cornell box's front view.
    let camera = scene.cameras.first().cloned().unwrap_or_else(|| {
        ivg_scene::Camera::look_at(
            "front",
            glam::Vec3::new(0.0, 1.0, 3.4),
            glam::Vec3::new(0.0, 1.0, 0.0),
            glam::Vec3::Y,
            0.8,
        )
    });
    let gpu = GpuContext::headless()?;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
    println!(
        "adapter: {}; {path}: {} grids, {size}×{size}, {frames} frames per run",
        gpu.adapter_name(),
        baked.grids.len()
    );
    for light in [LightMode::Indirect, LightMode::Both] {
        let options = RenderOptions {
            light,
            ..RenderOptions::default()
        };
        let mut line = format!("{light:?}:");
        for round in 0..2 {
            for (name, i) in [
                ("trilinear", Interpolation::TRILINEAR),
                ("geometry-aware", Interpolation::DEFAULT),
            ] {
                renderer.set_grids(&with(&baked.grids, i))?;
                let t = ivg_render::timing::frame_times(
                    &mut renderer,
                    &camera,
                    &options,
                    (size, size),
                    2,
                    frames,
                )?;
                line += &format!(
                    "  {name} #{}: {:.2} ms ({})",
                    round + 1,
                    t.median(),
                    t.method.label()
                );
            }
        }
        println!("{line}");
    }
    Ok(())
}
