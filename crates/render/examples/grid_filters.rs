//! Frame time of the grid lookup, plain trilinear against geometry-aware
//! ([`ivg_grid::interpolation`]), side by side on one adapter.
//!
//! ```text
//! cargo run -p ivg-render --example grid_filters -- SCENE [PATHS] [SIZE] [FRAMES] [RES] [ROUNDS]
//! ```
//!
//! Bakes `SCENE` (objects get a `RES³` 3D grid when none has a grid) with
//! `PATHS` paths per vertex, then times `FRAMES` frames of `SIZE`² pixels
//! of direct light only, indirect light only with each filter, and direct +
//! indirect, interleaved over `ROUNDS` rounds so drift on a shared machine
//! hits all alike; prints the median of the rounds and its ratio to direct.

use ivg_bake::{BakeSettings, bake};
use ivg_grid::Interpolation;
use ivg_grid::grid::with_interpolation;
use ivg_render::timing::frame_times;
use ivg_render::{GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};
use ivg_testdata::example::ExampleArgs;

/// The middle value (the upper one of an even count).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// CPU seconds this process has used, all threads (Linux: /proc/self/stat):
/// a software GPU's work, steadier than wall time on a shared machine.
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised name; utime and stime are 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = ExampleArgs::from_env();
    let path = args.scene("usage: grid_filters SCENE [PATHS] [SIZE] [FRAMES] [RES] [ROUNDS]")?;
    let paths: u32 = args.number(2, 64);
    let size: u32 = args.number(3, 400);
    let frames: u32 = args.number(4, 10);
    let res: u32 = args.number(5, 8);
    let rounds: usize = args.number(6, 3);
    let mut scene = ivg_scene::load(path)?;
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
        "adapter: {}; {}: {} grids, {size}×{size}, {frames} frames per run",
        gpu.adapter_name(),
        path.display(),
        baked.grids.len()
    );
    let configs = [
        ("direct", LightMode::Direct, Interpolation::DEFAULT),
        (
            "indirect trilinear",
            LightMode::Indirect,
            Interpolation::TRILINEAR,
        ),
        (
            "indirect geometry-aware",
            LightMode::Indirect,
            Interpolation::DEFAULT,
        ),
        (
            "indirect geometry-aware, extrapolated",
            LightMode::Indirect,
            Interpolation::EXTRAPOLATED,
        ),
        (
            "both geometry-aware",
            LightMode::Both,
            Interpolation::DEFAULT,
        ),
    ];
    let mut medians = vec![Vec::new(); configs.len()];
    let mut cpu = vec![Vec::new(); configs.len()];
    for _ in 0..rounds {
        for (k, (_, light, i)) in configs.iter().enumerate() {
            renderer.set_grids(&with_interpolation(&baked.grids, *i))?;
            let options = RenderOptions {
                light: *light,
                ..RenderOptions::default()
            };
            let cpu_before = process_cpu_seconds();
            let t = frame_times(
                &mut renderer,
                &ivg_render::timing::FrameRun {
                    camera: &camera,
                    options: &options,
                    size: (size, size),
                    warmup: 2,
                    frames,
                },
            )?;
            medians[k].push(t.median());
            if let (Some(a), Some(b)) = (cpu_before, process_cpu_seconds()) {
                cpu[k].push((b - a) * 1e3 / f64::from(frames + 2));
            }
        }
    }
    let direct = median(&mut medians[0].clone());
    let direct_cpu = median(&mut cpu[0].clone());
    for (((name, _, _), runs), cpu) in configs.iter().zip(&mut medians).zip(&mut cpu) {
        let runs_text: Vec<String> = runs.iter().map(|ms| format!("{ms:.1}")).collect();
        let ms = median(runs);
        let cpu_text = if cpu.is_empty() {
            String::new()
        } else {
            let c = median(cpu);
            format!(
                "; process CPU {c:.1} ms per frame, {:.2}× direct",
                c / direct_cpu
            )
        };
        println!(
            "{name:>42}: {ms:8.2} ms ({:.2}× direct; rounds {}{cpu_text})",
            ms / direct,
            runs_text.join(" ")
        );
    }
    Ok(())
}
