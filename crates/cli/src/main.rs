//! `ivg`: the command-line front end of ivg.
//!
//! ```text
//! ivg [SCENE]                     the viewer (also `ivg view [SCENE]`; --screenshot F.png --frames N)
//! ivg info [FILE]                 what a scene or model file holds (default: the built-in scene)
//! ivg init MODEL -o F.toml        a model as an editable scene file (automatic grids, default light)
//! ivg bake [SCENE] -o DIR         bake the scene's irradiance grids to OpenEXR files
//! ivg accuracy [SCENE] --grids DIR how right baked grids are, per object and overall (--json F)
//!   --shard K/N | auto/N          ... or one shard of them, for `ivg merge`; --resume continues
//! ivg merge DIR... -o DIR         shard files to the grid files of one bake (--status: progress)
//! ivg reference [SCENE] -o F.exr  a path-traced ground-truth image
//! ivg detail [SCENE] -o DIR       APO and atlas normal-detail files
//! ivg render [SCENE] -o F.png     one frame of the renderer (--grids DIR for indirect light)
//! ivg report [SCENES] -o DIR      the paper's tables and figures, measured, as Markdown
//! ivg study [SCENE] -o DIR        what accuracy costs: one knob at a time, error with its interval
//! ivg publish [SCENE] -o SITE     a static web site: WebGPU viewer, tour, baked light (--serve)
//! ivg bench load FILE             load time and peak memory of a file
//! ivg bench simplify FILE -t N    simplification time and error
//! ivg bench render [SCENE]        milliseconds per frame of each light mode
//! ivg bench bake [SCENE]          the baker against raw BVH traversal, thread scaling, stages
//! ```

mod accuracy;
mod bake;
mod bench;
mod detail;
mod info;
mod init;
mod lock;
mod machine;
mod merge;
mod publish;
mod reference;
mod render;
mod report;
mod signals;
mod study;
mod view;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Interactive global illumination for large scanned objects.
#[derive(Parser)]
#[command(name = "ivg", version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: open the viewer.
    #[command(flatten)]
    view: view::ViewArgs,
    /// Memory budget for what input files declare (e.g. 4G, 512M; default:
    /// half of physical memory): larger meshes, images, grids and EXR files
    /// are refused before they are allocated.
    #[arg(long, global = true, value_parser = parse_memory_limit)]
    memory_limit: Option<u64>,
}

/// Parses `--memory-limit`.
fn parse_memory_limit(s: &str) -> Result<u64, String> {
    ivg_scene::budget::parse_size(s)
        .ok_or_else(|| format!("`{s}` is not a size (expected e.g. 4G, 512M or bytes)"))
}

#[derive(Subcommand)]
enum Command {
    /// Open the interactive viewer (the default without a subcommand).
    View(view::ViewArgs),
    /// Print what a scene or model file holds: objects, triangles, bounds,
    /// materials, lights, cameras, grids and warnings.
    Info {
        /// A .toml scene file or a .gltf/.glb/.obj/.ply/.ply.gz model
        /// (default: the built-in scene).
        file: Option<PathBuf>,
    },
    /// Write a model file as an editable, commented scene file: automatic
    /// grids, the default light where it names none.
    Init(init::InitArgs),
    /// Bake the irradiance grids a scene asks for and write them as OpenEXR.
    Bake(bake::BakeArgs),
    /// Measure how right a folder of baked grids is, per object and
    /// overall, with the noise-free instrument (probes, two-half reference).
    Accuracy(accuracy::AccuracyArgs),
    /// Merge the shard files of `ivg bake --shard K/N` into grid files.
    Merge(merge::MergeArgs),
    /// Build the APO and atlas normal-detail structures objects ask for.
    Detail(detail::DetailArgs),
    /// Path-trace a reference image (full global illumination) to OpenEXR.
    Reference(reference::ReferenceArgs),
    /// Render one frame headless (direct light, and indirect from --grids).
    Render(render::RenderArgs),
    /// Run the whole pipeline and write a Markdown report with images and
    /// plots, each result beside the paper's (default: the two heritage scenes).
    Report(report::ReportArgs),
    /// Turn one setting at a time (paths, grid resolution, simplification,
    /// precision, bounces) and measure bake time, bytes, frame time and the
    /// noise-corrected error of the indirect light, as Markdown with plots.
    Study(study::StudyArgs),
    /// Write a static web site of the scene (WebGPU viewer, tour, baked light).
    Publish(publish::PublishArgs),
    /// Benchmarks (measurements, not tests).
    Bench {
        #[command(subcommand)]
        what: bench::BenchCommand,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    ivg_scene::budget::set_memory_limit(cli.memory_limit);
    let result = match cli.command {
        None => view::run(cli.view),
        Some(Command::View(args)) => view::run(args),
        Some(Command::Info { file }) => info::run(file.as_deref()),
        Some(Command::Init(args)) => init::run(args),
        Some(Command::Bake(args)) => bake::run(args),
        Some(Command::Accuracy(args)) => accuracy::run(args),
        Some(Command::Merge(args)) => merge::run(args),
        Some(Command::Reference(args)) => reference::run(args),
        Some(Command::Detail(args)) => detail::run(args),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Report(args)) => report::run(args),
        Some(Command::Study(args)) => study::run(args),
        Some(Command::Publish(args)) => publish::run(args),
        Some(Command::Bench { what }) => bench::run(what),
    };
    if std::env::var_os(PEAK_ENV).is_some() {
        eprintln!("{}", peak_memory());
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(stopped) = e.downcast_ref::<signals::Interrupted>() {
                eprintln!("{stopped}");
                return ExitCode::from(stopped.status());
            }
            // The error names the file and the element; a backtrace would only bury it.
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Set (to anything): print the process's peak memory on stderr at exit,
/// the figures `docs/robustness.md` quotes.
const PEAK_ENV: &str = "IVG_PEAK_MEMORY";

/// `peak memory: resident N MiB (VmHWM), address space N MiB (VmPeak)`.
fn peak_memory() -> String {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.split_whitespace().next()?.parse::<u64>().ok())
            .map_or_else(|| "?".into(), |kib| ivg_scene::budget::mib(kib * 1024))
    };
    format!(
        "peak memory: resident {} (VmHWM), address space {} (VmPeak)",
        field("VmHWM:"),
        field("VmPeak:")
    )
}

/// Loads a scene file or model, or builds the default scene for `None`.
fn load_scene(file: Option<&std::path::Path>) -> anyhow::Result<ivg_scene::Scene> {
    Ok(match file {
        Some(path) => ivg_scene::load(path)?,
        None => ivg_scene::default_scene(),
    })
}

/// Refuses an output folder `dir` (given by `flag`) that cannot be made: a
/// path under a regular file.
fn check_output_dir(dir: &std::path::Path, flag: &str) -> anyhow::Result<()> {
    if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
        anyhow::bail!(
            "{flag} {}: cannot create this folder: {} is a regular file, not a folder",
            dir.display(),
            file.display()
        );
    }
    Ok(())
}

/// Creates the output folder `dir` (given by `flag`), naming it and the
/// flag when that fails: a path under a regular file, a read-only folder.
fn create_output_dir(dir: &std::path::Path, flag: &str) -> anyhow::Result<()> {
    check_output_dir(dir, flag)?;
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{flag} {}: cannot create this folder: {e}", dir.display()))
}

/// Sizes the global rayon pool (once, before any parallel work).
fn set_threads(n: usize) -> anyhow::Result<()> {
    if n == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| anyhow::anyhow!("cannot size the thread pool: {e}"))
}

/// Parses `WIDTHxHEIGHT`.
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT, e.g. 800x800"))?;
    let parse = |v: &str| v.trim().parse::<u32>().ok().filter(|&n| n > 0);
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!(
            "`{s}`: width and height must be positive whole numbers"
        )),
    }
}

/// The scene's camera `index`; for index 0 in a scene without cameras, one
/// that frames the scene's bounds.
fn pick_camera(scene: &ivg_scene::Scene, index: usize) -> anyhow::Result<ivg_scene::Camera> {
    match scene.cameras.get(index) {
        Some(c) => Ok(c.clone()),
        None if index == 0 => Ok(ivg_scene::Camera::framing(&scene.bounds())),
        None => anyhow::bail!(
            "camera {index} does not exist (the scene has {})",
            scene.cameras.len()
        ),
    }
}
