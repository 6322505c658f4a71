//! `ivg bench`: measurements printed, never asserted. Each names the CPU
//! and thread count it ran on, since timings on shared machines are noisy.

use std::path::{Path, PathBuf};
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
    /// The baker against raw obvhs traversal on the bake's own first-segment
    /// rays, its efficiency 1/(noise² × CPU s), thread scaling and where the
    /// baker's time goes, in one run.
    Bake {
        /// Scene file or model (default: the built-in scene), simplified as
        /// `ivg bake` simplifies it.
        scene: Option<PathBuf>,
        /// Paths per vertex (default: the scene's bake settings).
        #[arg(long)]
        samples: Option<u32>,
        /// Grid vertices sampled, evenly spread over all grids.
        #[arg(long, default_value_t = 64)]
        vertices: usize,
        /// Runs per figure (the best is kept).
        #[arg(long, default_value_t = 2)]
        repeats: usize,
    },
    /// Milliseconds per frame of the renderer in each light mode or, with
    /// --detail-dir, in each geometry mode (full, simplified, APO, atlas).
    Render {
        /// Scene file or model (default: the built-in scene).
        scene: Option<PathBuf>,
        /// Folder of grid files from `ivg bake` (adds the indirect and both modes).
        #[arg(long)]
        grids: Option<PathBuf>,
        /// Folder of .apo/.atlas files from `ivg detail`: time the four
        /// geometry modes side by side instead of the light modes.
        #[arg(long)]
        detail_dir: Option<PathBuf>,
        /// Frame size, WIDTHxHEIGHT (the paper measured 800×800).
        #[arg(long, default_value = "800x800", value_parser = crate::parse_size)]
        size: (u32, u32),
        /// Timed frames per mode (after 2 warm-up frames).
        #[arg(long, default_value_t = 20)]
        frames: u32,
        /// Also time each light mode without the depth pre-pass (on by
        /// default), side by side.
        #[arg(long)]
        prepass: bool,
    },
}

pub fn run(what: BenchCommand) -> Result<()> {
    println!(
        "cpu: {}, {} thread(s)",
        crate::machine::Machine::current().cpu,
        rayon_threads()
    );
    match what {
        BenchCommand::Load { file, runs } => load(&file, runs)?,
        BenchCommand::Simplify { file, triangles } => simplify(file.as_deref(), triangles)?,
        BenchCommand::Bake {
            scene,
            samples,
            vertices,
            repeats,
        } => bake(scene.as_deref(), samples, vertices, repeats)?,
        BenchCommand::Render {
            scene,
            grids,
            detail_dir: Some(detail_dir),
            size,
            frames,
            prepass: _,
        } => {
            let rows = detail_modes(&DetailBench {
                scene: scene.as_deref(),
                grids: grids.as_deref(),
                detail_dir: &detail_dir,
                size,
                frames,
            })?;
            print_detail_table(&rows, size, frames);
        }
        BenchCommand::Render {
            scene,
            grids,
            detail_dir: None,
            size,
            frames,
            prepass,
        } => render(scene, grids, size, frames, prepass)?,
    }
    Ok(())
}

/// `ivg bench load`: the fastest and median load time of `runs` loads.
fn load(file: &Path, runs: usize) -> Result<()> {
    if runs == 0 {
        bail!("--runs must be at least 1");
    }
    let mut times = Vec::with_capacity(runs);
    let mut triangles = 0;
    for _ in 0..runs {
        let start = Instant::now();
        let scene = ivg_scene::load(file)?;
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
    Ok(())
}

/// `ivg bench simplify`: time and error of simplifying each object of
/// more than `triangles` triangles.
fn simplify(file: Option<&Path>, triangles: u32) -> Result<()> {
    let scene = match file {
        Some(f) => ivg_scene::load(f)?,
        None => ivg_scene::default_scene(),
    };
    for o in scene
        .objects
        .iter()
        .filter(|o| o.mesh.triangle_count() > triangles as usize)
    {
        let start = Instant::now();
        let s = ivg_scene::simplify::simplify(&o.mesh, SimplifyTarget::Triangles(triangles));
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
    Ok(())
}

/// `ivg bench bake`: [`ivg_bake::profile::run`] on the scene `ivg bake` would bake.
fn bake(scene: Option<&Path>, samples: Option<u32>, vertices: usize, repeats: usize) -> Result<()> {
    if vertices == 0 || repeats == 0 {
        bail!("--vertices and --repeats must be at least 1");
    }
    let scene = crate::load_scene(scene)?;
    let (scene, _) = ivg_scene::simplify::simplify_scene(&scene);
    let mut settings = ivg_bake::BakeSettings::from_config(&scene.bake);
    if let Some(n) = samples {
        settings.samples_per_vertex = n;
    }
    println!(
        "`{}`: {} samples/vertex, ≤ {} bounces, seed {}",
        scene.name, settings.samples_per_vertex, settings.max_bounces, settings.seed
    );
    let options = ivg_bake::profile::BenchOptions {
        vertices,
        repeats,
        ..ivg_bake::profile::BenchOptions::default()
    };
    print!("{}", ivg_bake::profile::run(&scene, &settings, &options)?);
    Ok(())
}

/// Times each light mode side by side in one run on one adapter (GPU
/// timestamps where the adapter has them, else the wall clock; each line
/// says which).
fn render(
    scene: Option<PathBuf>,
    grids: Option<PathBuf>,
    size: (u32, u32),
    frames: u32,
    prepass: bool,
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
        crate::render::attach_grid_folder(&mut renderer, dir)?;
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
        let run = ivg_render::timing::FrameRun {
            camera: &camera,
            options: &options,
            size,
            warmup: 2,
            frames,
        };
        let times = ivg_render::timing::frame_times(&mut renderer, &run)?;
        let ms = times.median();
        println!(
            "{name:>9}: {ms:8.2} ms/frame median ({:.2}..{:.2}, {:.1} fps; {}; wall clock {:.2})",
            times.quantile(0.0),
            times.quantile(1.0),
            1e3 / ms,
            times.method.label(),
            times.wall_median()
        );
        print_passes(&times, size);
        if prepass {
            renderer.set_depth_prepass(false);
            let without = ivg_render::timing::frame_times(&mut renderer, &run)?;
            renderer.set_depth_prepass(true);
            println!(
                "{:>9}: {:8.2} ms/frame median without the depth pre-pass ({:.2}× with; wall clock {:.2})",
                "",
                without.median(),
                without.median() / ms,
                without.wall_median()
            );
            print_passes(&without, size);
        }
    }
    if let Some(dir) = &grids {
        bases(&mut renderer, dir, &camera, size, frames)?;
    }
    Ok(())
}

/// The per-pass split and overdraw of a light mode's frames, where the
/// device measured them.
fn print_passes(times: &ivg_render::timing::FrameTimes, size: (u32, u32)) {
    let mut parts = Vec::new();
    if let Some(p) = times.prepass_median() {
        parts.push(format!("depth pre-pass {p:.2} ms"));
    }
    if let Some((direct, tonemap)) = times.pass_medians() {
        parts.push(format!(
            "direct pass {direct:.2} ms, tone-map pass {tonemap:.2} ms (GPU medians)"
        ));
    }
    if let Some(f) = times.fragments_per_pixel(size) {
        parts.push(format!(
            "{f:.2} fragments shaded per pixel in the direct pass"
        ));
    }
    if !parts.is_empty() {
        println!("{:>11}{}", "", parts.join("; "));
    }
}

/// Times indirect light in every basis all the grids hold, side by side
/// (the same renderer and adapter; the grids are uploaded again per basis).
fn bases(
    renderer: &mut ivg_render::Renderer,
    dir: &Path,
    camera: &ivg_scene::Camera,
    size: (u32, u32),
    frames: u32,
) -> Result<()> {
    use ivg_render::{LightMode, RenderOptions};
    let grids =
        ivg_grid::read_grid_folder(dir, &ivg_grid::SceneStamp::at(renderer.scene_origin()))?;
    let options = RenderOptions {
        light: LightMode::Indirect,
        ..RenderOptions::default()
    };
    for basis in ivg_grid::Basis::ALL {
        if grids.iter().any(|g| !g.bases().contains(&basis)) {
            println!(
                "{:>24}: not in every grid file",
                format!("indirect, {basis}")
            );
            continue;
        }
        renderer.set_grid_basis(Some(basis));
        renderer.set_grids(&grids)?;
        let times = ivg_render::timing::frame_times(
            renderer,
            &ivg_render::timing::FrameRun {
                camera,
                options: &options,
                size,
                warmup: 2,
                frames,
            },
        )?;
        println!(
            "{:>24}: {:8.2} ms/frame median ({}; {} B per vertex at f16)",
            format!("indirect, {basis}"),
            times.median(),
            times.method.label(),
            2 * basis.coefficients_per_vertex()
        );
    }
    renderer.set_grid_basis(None);
    Ok(())
}

/// What [`detail_modes`] measures.
pub(crate) struct DetailBench<'a> {
    /// Scene file or model (`None`: the built-in scene).
    pub scene: Option<&'a Path>,
    /// Grid files (all four modes then draw direct + indirect light).
    pub grids: Option<&'a Path>,
    /// `ivg detail`'s output folder.
    pub detail_dir: &'a Path,
    /// Frame size in pixels.
    pub size: (u32, u32),
    /// Timed frames per mode (after 2 warm-up frames).
    pub frames: u32,
}

/// Milliseconds per frame of one geometry mode.
#[derive(Clone, Debug)]
pub(crate) struct ModeTiming {
    /// `full`, `simplified`, `apo` or `atlas`.
    pub mode: &'static str,
    /// Median milliseconds per frame.
    pub median_ms: f64,
    /// Fastest and slowest frame, milliseconds.
    pub spread_ms: (f64, f64),
    /// Median milliseconds per frame by the wall clock, submit to idle
    /// (equal to `median_ms` when `method` is the wall clock).
    pub wall_median_ms: f64,
    /// Triangles drawn per frame.
    pub triangles: usize,
    /// The adapter, e.g. `llvmpipe (LLVM 15.0.7, 256 bits) (Vulkan)`.
    pub adapter: String,
    /// How frames were timed.
    pub method: &'static str,
}

/// Times the four geometry modes of the paper's Table 2 side by side on one
/// adapter, from the default camera: the full scene, then the simplified
/// one with interpolated, APO and atlas normals (`detail_dir` must hold
/// both structures for some object). One renderer per mode, each dropped
/// before the next is built.
pub(crate) fn detail_modes(bench: &DetailBench<'_>) -> Result<Vec<ModeTiming>> {
    use crate::render::detail_renderer;
    use ivg_render::GeometryMode;
    use ivg_render::{GpuContext, LightMode, RenderOptions};
    if bench.frames == 0 {
        bail!("--frames must be at least 1");
    }
    if !bench.detail_dir.is_dir() {
        bail!(
            "--detail-dir {}: no such folder (write one with `ivg detail SCENE -o DIR`)",
            bench.detail_dir.display()
        );
    }
    let scene = crate::load_scene(bench.scene)?;
    let (simplified, _) = ivg_scene::simplify::simplify_scene(&scene);
    let camera = crate::pick_camera(&simplified, 0)?;
    let gpu = GpuContext::headless()?;
    let adapter = gpu.adapter_name();
    let mut rows = Vec::new();
    for detail in GeometryMode::ALL {
        let mut renderer = detail_renderer(
            &gpu,
            &scene,
            &simplified,
            detail,
            bench.grids,
            Some(bench.detail_dir),
            None,
        )?;
        let options = RenderOptions {
            light: if bench.grids.is_some() {
                LightMode::Both
            } else {
                LightMode::Direct
            },
            detail: detail.detail_mode(),
            ..RenderOptions::default()
        };
        let times = ivg_render::timing::frame_times(
            &mut renderer,
            &ivg_render::timing::FrameRun {
                camera: &camera,
                options: &options,
                size: bench.size,
                warmup: 2,
                frames: bench.frames,
            },
        )?;
        rows.push(ModeTiming {
            mode: detail.name(),
            median_ms: times.median(),
            spread_ms: (times.quantile(0.0), times.quantile(1.0)),
            wall_median_ms: times.wall_median(),
            triangles: renderer.triangle_count(),
            adapter: adapter.clone(),
            method: times.method.label(),
        });
    }
    Ok(rows)
}

fn print_detail_table(rows: &[ModeTiming], size: (u32, u32), frames: u32) {
    let Some(first) = rows.first() else { return };
    println!(
        "adapter: {}; {}×{}, {frames} frames per mode, timed by {}",
        first.adapter, size.0, size.1, first.method
    );
    println!(
        "{:>10}  {:>10}  {:>9}  {:>19}  {:>7}  {:>13}",
        "mode", "triangles", "ms/frame", "fastest..slowest", "fps", "wall ms/frame"
    );
    for r in rows {
        println!(
            "{:>10}  {:>10}  {:>9.2}  {:>8.2}..{:<8.2}  {:>7.1}  {:>13.2}",
            r.mode,
            r.triangles,
            r.median_ms,
            r.spread_ms.0,
            r.spread_ms.1,
            1e3 / r.median_ms,
            r.wall_median_ms
        );
    }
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

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
