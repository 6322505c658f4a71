//! `ivg render`: one frame of the interactive renderer, headless — the
//! simplified scene (what the bake and the viewer draw) with interpolated
//! normals or, with `--detail apo|atlas --detail-dir DIR`, detail normals
//! from `ivg detail`'s files, or the full scene (`--detail full`); direct
//! light per frame and, with `--grids`, indirect light from baked grid files
//! and from the surface bakes (`*.surface.exr`) beside them, which replace
//! their objects' grids on the simplified geometry.
//! `.png` is tone-mapped sRGB, `.exr` linear radiance (exposure applied).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use ivg_grid::Basis;
use ivg_render::{GeometryMode, GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};
use ivg_scene::Scene;

/// A renderer of `scene` for `detail`: of the full scene for `full`, else of
/// the simplified one with the files of `detail_dir` attached (required for
/// `apo` and `atlas`, and at least one object must have that structure).
/// Grids from `grids` load into either, matched by object name, drawn in
/// `basis`.
pub fn detail_renderer(
    gpu: &GpuContext,
    scene: &Scene,
    simplified: &Scene,
    detail: GeometryMode,
    grids: Option<&Path>,
    detail_dir: Option<&Path>,
    basis: Option<Basis>,
) -> Result<Renderer> {
    let drawn = if detail == GeometryMode::Full {
        scene
    } else {
        simplified
    };
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, drawn, RendererSettings::default())?;
    renderer.set_grid_basis(basis);
    if let Some(dir) = grids {
        attach_grid_folder(&mut renderer, dir)?;
        // Surface bakes are per vertex of the simplified meshes: the full
        // geometry draws its grids.
        if detail != GeometryMode::Full {
            attach_surface_folder(&mut renderer, dir)?;
        }
    }
    if detail.needs_structures() {
        let Some(dir) = detail_dir else {
            bail!(
                "--detail {} needs --detail-dir DIR (the folder `ivg detail` wrote)",
                detail.name()
            );
        };
        attach_detail_folder(&mut renderer, dir)?;
        if renderer.detail_objects(detail.detail_mode()).is_empty() {
            bail!(
                "{}: no object of `{}` has a .{} file there (run `ivg detail` on a scene whose objects ask for `{}`)",
                dir.display(),
                scene.name,
                detail.name(),
                detail.name()
            );
        }
    }
    Ok(renderer)
}

/// Reads the grid folder `dir` ([`ivg_grid::read_grid_folder`]) into the
/// frame of the renderer's scene and attaches its grids.
pub fn attach_grid_folder(renderer: &mut Renderer, dir: &Path) -> Result<()> {
    let grids =
        ivg_grid::read_grid_folder(dir, &ivg_grid::SceneStamp::at(renderer.scene_origin()))?;
    renderer.set_grids(&grids)?;
    Ok(())
}

/// Reads the surface bakes of `dir` ([`ivg_grid::read_surface_folder`])
/// into the frame of the renderer's scene and attaches them (none: nothing
/// changes).
pub fn attach_surface_folder(renderer: &mut Renderer, dir: &Path) -> Result<()> {
    let stamp = ivg_grid::SceneStamp::at(renderer.scene_origin());
    let surfaces = ivg_grid::read_surface_folder(dir, &stamp)?;
    if !surfaces.is_empty() {
        renderer.set_surfaces(&surfaces)?;
    }
    Ok(())
}

/// Reads the renderer's objects' structures from the detail folder `dir`
/// ([`ivg_apo::read_detail_folder`]) and attaches them; a folder with none
/// for any object is an error naming the objects.
pub fn attach_detail_folder(renderer: &mut Renderer, dir: &Path) -> Result<()> {
    let names: Vec<String> = renderer
        .object_names()
        .into_iter()
        .map(String::from)
        .collect();
    let found = ivg_apo::read_detail_folder(dir, names.iter().map(String::as_str))?;
    let mut attached = 0;
    for f in found
        .iter()
        .filter(|f| f.apo.is_some() || f.atlas.is_some())
    {
        renderer.set_detail(&f.object, f.apo.as_ref(), f.atlas.as_ref())?;
        attached += 1;
    }
    if attached == 0 {
        bail!(
            "{}: no .apo or .atlas file for any object of the scene (objects: {})",
            dir.display(),
            names.join(", ")
        );
    }
    Ok(())
}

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
    /// Folder of grid files written by `ivg bake` (one .exr per object, and
    /// `<object>.surface.exr` surface bakes, drawn instead of those objects' grids).
    #[arg(long)]
    pub grids: Option<PathBuf>,
    /// Light to draw (indirect needs --grids).
    #[arg(long, value_enum, default_value_t = Mode::Both)]
    pub mode: Mode,
    /// Linear exposure multiplier (with --auto-exposure, on the measured one).
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// Measure the exposure from this frame (log-average luminance to
    /// middle grey); the same frame always gets the same exposure.
    #[arg(long)]
    pub auto_exposure: bool,
    /// Geometry and normals: simplified mesh with interpolated, APO or atlas
    /// normals, or the full mesh.
    #[arg(long, default_value = "simplified")]
    pub detail: GeometryMode,
    /// Folder of .apo/.atlas files written by `ivg detail` (for --detail apo|atlas).
    #[arg(long)]
    pub detail_dir: Option<PathBuf>,
    /// Largest tile edge in pixels: a larger image is drawn and read back
    /// tile by tile, with the same pixels but for a few on triangle edges (default 2048).
    #[arg(long, value_name = "PIXELS")]
    pub tile: Option<u32>,
    /// Reconstruction basis of the grids: paper, ambient-cube, sh-l1, sh-l2,
    /// sh-l2-windowed or paper-fit (the sh-* bases need grids baked with SH;
    /// default: paper-fit for grids baked as version 2, paper for version-1 files).
    #[arg(long)]
    pub basis: Option<Basis>,
}

pub fn run(args: RenderArgs) -> Result<()> {
    if !(args.exposure.is_finite() && args.exposure > 0.0) {
        bail!("--exposure {}: expected a finite value > 0", args.exposure);
    }
    if matches!(args.mode, Mode::Indirect) && args.grids.is_none() {
        bail!("--mode indirect draws the grids: give --grids DIR");
    }
    let scene = crate::load_scene(args.scene.as_deref())?;
    let (simplified, _) = ivg_scene::simplify::simplify_scene(&scene);
    let camera = crate::pick_camera(&simplified, args.camera)?;
    let gpu = GpuContext::headless()?;
    let mut renderer = detail_renderer(
        &gpu,
        &scene,
        &simplified,
        args.detail,
        args.grids.as_deref(),
        args.detail_dir.as_deref(),
        args.basis,
    )?;
    let options = RenderOptions {
        detail: args.detail.detail_mode(),
        exposure: args.exposure,
        auto_exposure: args
            .auto_exposure
            .then(ivg_render::tonemap::AutoExposure::snap),
        light: match args.mode {
            Mode::Direct => LightMode::Direct,
            Mode::Indirect => LightMode::Indirect,
            Mode::Both => LightMode::Both,
        },
        ..RenderOptions::default()
    };
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::create_output_dir(dir, "-o")?;
    }
    let (w, h) = args.size;
    if args.tile == Some(0) {
        bail!("--tile 0: expected a tile edge of at least 1 pixel");
    }
    renderer.set_capture_tile(args.tile);
    let start = std::time::Instant::now();
    renderer
        .capture_to_file(&args.output, &camera, &options, w, h)
        .with_context(|| format!("--size {w}x{h}"))?;
    let seconds = start.elapsed().as_secs_f64();
    let report = renderer.report();
    let tile = args.tile.unwrap_or(ivg_render::DEFAULT_TILE);
    let tiles = if w > tile || h > tile {
        format!(
            ", {} tiles of ≤ {tile}²",
            w.div_ceil(tile) * h.div_ceil(tile)
        )
    } else {
        String::new()
    };
    println!(
        "wrote {} ({w}×{h}{tiles}, {} geometry, {} triangles) in {seconds:.2} s on {}: {}",
        args.output.display(),
        args.detail.name(),
        renderer.triangle_count(),
        gpu.adapter_name(),
        report.passes.join(", ")
    );
    if args.auto_exposure {
        let m = renderer.measured_exposure()?;
        println!(
            "auto exposure: {:.4} (log2 average luminance {:.2}, 98th percentile {:.3}, over {} lit samples)",
            m.exposure, m.log_average, m.highlight, m.samples
        );
    }
    let bases: Vec<String> = renderer
        .grid_bases()
        .iter()
        .map(|(object, basis)| format!("{object} {basis}"))
        .collect();
    if !bases.is_empty() {
        println!("grid bases: {}", bases.join(", "));
    }
    let surfaces: Vec<String> = renderer
        .surface_objects()
        .iter()
        .map(|(object, basis)| format!("{object} ({basis})"))
        .collect();
    if !surfaces.is_empty() {
        println!("drawn from surface bakes: {}", surfaces.join(", "));
    }
    for w in &report.warnings {
        println!("warning: {w}");
    }
    Ok(())
}
