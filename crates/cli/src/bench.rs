//! `ivg bench`: measurements printed, never asserted. Each names the CPU
//! and thread count it ran on, since timings on shared machines are noisy.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Subcommand;
use ivg_scene::SimplifyTarget;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Time to load a file and the process's peak resident memory.
    Load {
        /// The file to load.
        file: PathBuf,
        /// Repetitions (the fastest and the median are reported).
        #[arg(long, default_value_t = 3)]
        runs: usize,
    },
    /// Time and geometric error of simplifying every object of a file.
    Simplify {
        /// The file to load (default: the built-in scene).
        file: Option<PathBuf>,
        /// Target triangle count per object.
        #[arg(short, long, default_value_t = 100_000)]
        triangles: u32,
    },
    /// Milliseconds per frame of the renderer in each light mode.
    Render {
        /// Scene file or model (default: the built-in scene).
        scene: Option<PathBuf>,
        /// Folder of grid files from `ivg bake` (adds the indirect and both modes).
        #[arg(long)]
        grids: Option<PathBuf>,
        /// Frame size, WIDTHxHEIGHT (the paper measured 800×800).
        #[arg(long, default_value = "800x800", value_parser = crate::parse_size)]
        size: (u32, u32),
        /// Timed frames per mode (after 2 warm-up frames).
        #[arg(long, default_value_t = 20)]
        frames: u32,
    },
}

pub fn run(what: BenchCommand) -> Result<()> {
    println!("cpu: {}, {} thread(s)", cpu_name(), rayon_threads());
    match what {
        BenchCommand::Load { file, runs } => {
            if runs == 0 {
                bail!("--runs must be at least 1");
            }
            let mut times = Vec::with_capacity(runs);
            let mut triangles = 0;
            for _ in 0..runs {
                let start = Instant::now();
                let scene = ivg_scene::load(&file)?;
                times.push(start.elapsed().as_secs_f64());
                triangles = scene.triangle_count();
            }
            times.sort_by(f64::total_cmp);
            println!(
                "{}: {} triangles; load {:.3} s fastest, {:.3} s median of {runs}; {:.1} Mtri/s",
                file.display(),
                triangles,
                times[0],
                times[times.len() / 2],
                triangles as f64 / times[0] / 1e6
            );
            print_peak_memory();
        }
        BenchCommand::Simplify { file, triangles } => {
            let scene = match &file {
                Some(f) => ivg_scene::load(f)?,
                None => ivg_scene::default_scene(),
            };
            for o in scene
                .objects
                .iter()
                .filter(|o| o.mesh.triangle_count() > triangles as usize)
            {
                let start = Instant::now();
                let s =
                    ivg_scene::simplify::simplify(&o.mesh, SimplifyTarget::Triangles(triangles));
                let t = start.elapsed().as_secs_f64();
                let size = o.mesh.bounds().size().max_element();
                println!(
                    "{}: {} → {} triangles (target {}) in {:.2} s; error {:.5} scene units ({:.4}% of the largest extent)",
                    o.name,
                    s.source_triangles,
                    s.mesh.triangle_count(),
                    s.target_triangles,
                    t,
                    s.error,
                    100.0 * s.error / size.max(f32::MIN_POSITIVE)
                );
            }
            print_peak_memory();
        }
        BenchCommand::Render {
            scene,
            grids,
            size,
            frames,
        } => render(scene, grids, size, frames)?,
    }
    Ok(())
}

/// Times each light mode side by side in one run on one adapter.
fn render(
    scene: Option<PathBuf>,
    grids: Option<PathBuf>,
    size: (u32, u32),
    frames: u32,
) -> Result<()> {
    use ivg_render::{GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};
    if frames == 0 {
        bail!("--frames must be at least 1");
    }
    let scene = crate::load_scene(scene.as_deref())?;
    let (scene, _) = ivg_scene::simplify::simplify_scene(&scene);
    let camera = crate::pick_camera(&scene, 0)?;
    let gpu = GpuContext::headless()?;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
    let mut modes = vec![("direct", LightMode::Direct)];
    if let Some(dir) = &grids {
        renderer.load_grids(dir)?;
        modes.push(("indirect", LightMode::Indirect));
        modes.push(("both", LightMode::Both));
    }
    println!(
        "adapter: {}; `{}`, {} triangles drawn (simplified), {}×{}, {frames} frames per mode",
        gpu.adapter_name(),
        scene.name,
        scene.triangle_count(),
        size.0,
        size.1
    );
    for (name, light) in modes {
        let options = RenderOptions {
            light,
            ..RenderOptions::default()
        };
        let ms = ivg_render::timing::frame_milliseconds(
            &mut renderer,
            &camera,
            &options,
            size,
            2,
            frames,
        )?;
        println!("{name:>9}: {ms:8.2} ms/frame ({:.1} fps)", 1e3 / ms);
    }
    Ok(())
}

fn print_peak_memory() {
    match peak_rss_bytes() {
        Some(b) => println!(
            "peak resident memory: {:.1} MiB",
            b as f64 / (1 << 20) as f64
        ),
        None => println!("peak resident memory: not available on this system"),
    }
}

/// Peak resident set size (Linux `VmHWM`).
fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
