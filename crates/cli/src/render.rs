//! `ivg render`: one frame of the interactive renderer, headless — the
//! simplified scene (what the bake and the viewer draw), direct light per
//! frame and, with `--grids`, indirect light from baked grid files.
//! `.png` is tone-mapped sRGB, `.exr` linear radiance (exposure applied).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use ivg_render::{GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};

/// Which light to draw.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Mode {
    /// Emission and punctual lights.
    Direct,
    /// Grids only.
    Indirect,
    /// Both.
    Both,
}

#[derive(Args)]
pub struct RenderArgs {
    /// Scene file or model (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Output image (.png or .exr).
    #[arg(short, long, default_value = "out/frame.png")]
    pub output: PathBuf,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x800", value_parser = crate::parse_size)]
    pub size: (u32, u32),
    /// Which of the scene's cameras (0 = the default view).
    #[arg(long, default_value_t = 0)]
    pub camera: usize,
    /// Folder of grid files written by `ivg bake` (one .exr per object).
    #[arg(long)]
    pub grids: Option<PathBuf>,
    /// Light to draw (indirect needs --grids).
    #[arg(long, value_enum, default_value_t = Mode::Both)]
    pub mode: Mode,
    /// Linear exposure multiplier.
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
}

pub fn run(args: RenderArgs) -> Result<()> {
    if !(args.exposure.is_finite() && args.exposure > 0.0) {
        bail!("--exposure {}: expected a finite value > 0", args.exposure);
    }
    if matches!(args.mode, Mode::Indirect) && args.grids.is_none() {
        bail!("--mode indirect draws the grids: give --grids DIR");
    }
    let scene = crate::load_scene(args.scene.as_deref())?;
    let (scene, _) = ivg_scene::simplify::simplify_scene(&scene);
    let camera = crate::pick_camera(&scene, args.camera)?;
    let gpu = GpuContext::headless()?;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default())?;
    if let Some(dir) = &args.grids {
        renderer.load_grids(dir)?;
    }
    let options = RenderOptions {
        exposure: args.exposure,
        light: match args.mode {
            Mode::Direct => LightMode::Direct,
            Mode::Indirect => LightMode::Indirect,
            Mode::Both => LightMode::Both,
        },
        ..RenderOptions::default()
    };
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let (w, h) = args.size;
    renderer.capture_to_file(&args.output, &camera, &options, w, h)?;
    let report = renderer.report();
    println!(
        "wrote {} ({w}×{h}) on {}: {}",
        args.output.display(),
        gpu.adapter_name(),
        report.passes.join(", ")
    );
    for w in &report.warnings {
        println!("warning: {w}");
    }
    Ok(())
}
