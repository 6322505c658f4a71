//! `ivg report`: the whole pipeline on one or more scenes, measured in this
//! run, written as a Markdown report with PNG images and plots, each result
//! beside the paper's figure ([`paper`]).
//!
//! Per scene, in order (each step timed here, never taken from elsewhere):
//! 1. load the full scene; simplify the objects that ask for it;
//! 2. build the APO and atlas objects ask for ([`crate::detail`]);
//! 3. place probe points on the full geometry and trace their reference in
//!    two halves; bake the grids twice (two seeds) on the simplified geometry
//!    (what ivg renders with) and twice on the full geometry (Figure 4), so
//!    every error below can be stated with the Monte Carlo noise removed
//!    ([`accuracy`]);
//! 4. path-trace a reference image of the scene's first camera on the full
//!    geometry ([`ivg_bake::render_reference`]);
//! 5. on the GPU at hand: render each mode with the same lights and grids,
//!    time it (Table 2), and compare it with the reference (FLIP, ΔE and the
//!    noise-corrected relative error); render indirect light with the four
//!    grid sets (Figure 4).
//!
//! Output: `<out>/report.md`, and per scene `<out>/<scene>/` with the images
//! and plots the report links. See [`write`] for the report's layout.

mod accuracy;
mod markdown;
mod paper;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use ivg_apo::{ApoParams, AtlasParams};
use ivg_bake::accuracy::{Instrument, ProbeSettings, ReferenceHalves, RelativeError};
use ivg_bake::{BakeReport, BakeSettings};
use ivg_grid::basis::Basis;
use ivg_grid::grid::with_interpolation;
use ivg_grid::{GridKind, Interpolation};
use ivg_measure::LinearImage;
use ivg_measure::metrics::{self, Comparison};
use ivg_render::{
    DetailMode, GpuContext, LightMode, RenderOptions, Renderer, RendererSettings, ToneMap,
};
use ivg_scene::simplify::ObjectSimplification;

use crate::machine::Machine;
use paper::PaperScene;

#[derive(Args)]
pub struct ReportArgs {
    /// Scene files (default: assets/scenes/lucy-room.toml and
    /// assets/scenes/mediterranean-room.toml, the paper's two scenes).
    pub scenes: Vec<PathBuf>,
    /// Folder for report.md and its images (created if missing).
    #[arg(short, long, default_value = "out/report")]
    pub output: PathBuf,
    /// Paths per grid vertex (default: each scene file's bake settings).
    #[arg(long)]
    pub paths: Option<u32>,
    /// Paths per pixel of the path-traced reference images. Indirect-lit
    /// rooms are noisy: below ~256 the reference's own noise (reported)
    /// dominates the render errors.
    #[arg(long, default_value_t = 256)]
    pub spp: u32,
    /// Size of renders, references and timed frames, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x800", value_parser = crate::parse_size)]
    pub size: (u32, u32),
    /// Linear exposure of every image shown (renders and references alike).
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// Frames timed per render mode (after 3 warm-up frames).
    #[arg(long, default_value_t = 20)]
    pub frames: u32,
    /// Deepest APO level.
    #[arg(long, default_value_t = ApoParams::standard().max_depth)]
    pub apo_depth: u32,
    /// Atlas memory budget in MiB.
    #[arg(long, default_value_t = (AtlasParams::default().budget_bytes >> 20) as u32)]
    pub atlas_mib: u32,
    /// Atlas page side in texels.
    #[arg(long, default_value_t = AtlasParams::default().page_size)]
    pub atlas_page: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Paths per vertex of the scans' surface bakes (the surface row; every
    /// vertex of the simplified mesh is baked, so far fewer than a grid's);
    /// 0 leaves the row out.
    #[arg(long, default_value_t = 1024)]
    pub surface_paths: u32,
}

/// The settings a report ran with (printed in it).
#[derive(Clone, Debug)]
struct Settings {
    paths: Option<u32>,
    spp: u32,
    exposure: f32,
    size: (u32, u32),
    frames: u32,
    apo: ApoParams,
    atlas: AtlasParams,
    threads: usize,
    surface_paths: u32,
}

/// What the report shows for one scene.
struct SceneResults {
    /// Scene name (from the file).
    name: String,
    /// Folder name of its images under the output folder.
    slug: String,
    file: PathBuf,
    paper: Option<&'static PaperScene>,
    load_seconds: f64,
    geometry: Geometry,
    simplified: Vec<ObjectSimplification>,
    details: Vec<DetailRow>,
    grids: GridSizes,
    samples_per_vertex: u32,
    bake: BakeReport,
    bake_full: BakeReport,
    reference: ReferenceRun,
    figure4: Comparison,
    /// Figure 4's noise-free relative difference at the probes and per pixel.
    figure4_noise_free: (RelativeError, RelativeError),
    /// One half of the reference against the other.
    noise_floor: Comparison,
    /// The same as a relative RMS difference (one half's noise).
    noise_floor_relative: RelativeError,
    /// Probe points and their reference.
    probes: ProbeSummary,
    /// Each basis's error at the probes.
    bases: Vec<accuracy::BasisRow>,
    /// Plain trilinear and geometry-aware lookups at the probes.
    interpolations: Vec<accuracy::InterpolationRow>,
    /// The scans' surface bakes at the probes.
    surface: Option<accuracy::SurfaceRow>,
    modes: Vec<ModeRow>,
    adapter: String,
    warnings: Vec<String>,
}

/// Triangles and mesh bytes, full and simplified.
#[derive(Clone, Copy, Debug, Default)]
struct Geometry {
    full_triangles: usize,
    full_bytes: usize,
    simplified_triangles: usize,
    simplified_bytes: usize,
}

/// Detail structures of one object.
struct DetailRow {
    object: String,
    triangles: (usize, usize),
    transfer_setup_seconds: f64,
    apo: Option<ApoRow>,
    atlas: Option<AtlasRow>,
}

struct ApoRow {
    nodes: usize,
    leaves: usize,
    bytes: usize,
    seconds: f64,
}

struct AtlasRow {
    pages: u32,
    page_size: u32,
    bytes: usize,
    occupancy: f64,
    seconds: f64,
}

/// Grid counts and GPU bytes (f16, as uploaded).
#[derive(Clone, Copy, Debug, Default)]
struct GridSizes {
    volume: usize,
    volume_vertices: usize,
    volume_bytes: u64,
    planar: usize,
    planar_vertices: usize,
    planar_bytes: u64,
}

/// The probe set the grid errors are measured on.
struct ProbeSummary {
    count: usize,
    paths_per_half: u32,
    seconds: f64,
    /// One half against the other.
    self_noise: RelativeError,
}

struct ReferenceRun {
    spp: u32,
    seconds: f64,
    rays: u64,
    nan_samples: u64,
}

/// One render mode: its frame time and its error against the reference.
struct ModeRow {
    name: &'static str,
    triangles: usize,
    /// Median milliseconds per frame.
    ms_per_frame: f64,
    /// Fastest and slowest frame.
    spread_ms: (f64, f64),
    /// How frames were timed.
    method: &'static str,
    comparison: Comparison,
    /// Noise-corrected relative RMS error of the linear image.
    relative: RelativeError,
    image: String,
}

/// The mode row of the simplified geometry drawn in the default basis (the
/// paper's modes use the paper's formula).
pub(crate) const DEFAULT_BASIS_MODE: &str = "simplified, default basis";

/// The same mode read with the paper's plain trilinear lookup instead of
/// the default geometry-aware one.
pub(crate) const TRILINEAR_MODE: &str = "simplified, default basis, trilinear";

const DEFAULT_SCENES: [&str; 2] = ["lucy-room.toml", "mediterranean-room.toml"];

/// The paper's two scenes from assets/scenes, found from the current folder
/// (a checkout's root) or else from where this binary was built.
fn default_scenes() -> Vec<PathBuf> {
    let here = Path::new("assets/scenes");
    let dir = if here.is_dir() {
        here.to_path_buf()
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes")
    };
    DEFAULT_SCENES.iter().map(|f| dir.join(f)).collect()
}

pub fn run(args: ReportArgs) -> Result<()> {
    if let Some(n) = args.threads {
        crate::set_threads(n)?;
    }
    if args.spp == 0 || args.frames == 0 || args.paths == Some(0) {
        bail!("--spp, --frames and --paths must be at least 1");
    }
    if !(args.exposure.is_finite() && args.exposure > 0.0) {
        bail!("--exposure {}: expected a finite value > 0", args.exposure);
    }
    let settings = Settings {
        paths: args.paths,
        spp: args.spp,
        exposure: args.exposure,
        size: args.size,
        frames: args.frames,
        apo: ApoParams {
            max_depth: args.apo_depth,
            ..ApoParams::standard()
        },
        atlas: AtlasParams {
            budget_bytes: u64::from(args.atlas_mib) << 20,
            page_size: args.atlas_page,
            ..AtlasParams::default()
        },
        threads: rayon::current_num_threads(),
        surface_paths: args.surface_paths,
    };
    let scenes = if args.scenes.is_empty() {
        default_scenes()
    } else {
        args.scenes.clone()
    };
    // Check every file before hours of work start on the first one.
    for file in &scenes {
        if !file.is_file() {
            bail!(
                "{}: scene file not found{}",
                file.display(),
                if args.scenes.is_empty() {
                    " (the default scenes live in assets/scenes of an ivg checkout)"
                } else {
                    ""
                }
            );
        }
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let started = Instant::now();
    let gpu = GpuContext::headless()?;
    let mut results = Vec::new();
    for (i, file) in scenes.iter().enumerate() {
        println!("== scene {} of {}: {}", i + 1, scenes.len(), file.display());
        let result = run_scene(file, &args.output, &settings, &gpu)
            .with_context(|| format!("report on {}", file.display()))?;
        results.push(result);
    }
    let machine = Machine::current();
    let path = args.output.join("report.md");
    let text = markdown::write(
        &results,
        &settings,
        &machine,
        started.elapsed().as_secs_f64(),
    );
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    println!(
        "wrote {} ({} scene(s), {:.0} s)",
        path.display(),
        results.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// A file-name-safe folder name for a scene file.
fn slug(file: &Path) -> String {
    let stem = file
        .file_name()
        .map(|s| s.to_string_lossy().trim_end_matches(".toml").to_string())
        .unwrap_or_else(|| "scene".into());
    stem.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn run_scene(
    file: &Path,
    out: &Path,
    settings: &Settings,
    gpu: &GpuContext,
) -> Result<SceneResults> {
    let slug = slug(file);
    let dir = out.join(&slug);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let paper = paper::scene_for(&slug);

    let loaded = load_geometry(file)?;
    let full = &loaded.full;
    let (details, structures) = build_details(&loaded, settings)?;

    let measured = measure_accuracy(&loaded, settings)?;
    let bakes = &measured.bakes;
    let (bake, bake_full) = (&bakes.simplified[0], &bakes.full[0]);
    let grids = grid_sizes(&bake.grids)?;

    let camera = crate::pick_camera(full, 0)?;
    let reference = reference_halves(full, &camera, settings, &dir)?;

    let mut frames = FrameContext {
        camera: &camera,
        settings,
        reference: &reference,
        dir: &dir,
        modes: Vec::new(),
    };
    let (figure4, figure4_image, warnings) = frames.render_all(gpu, &loaded, bakes, &structures)?;
    let modes = frames.modes;

    let results = SceneResults {
        name: full.name.clone(),
        slug,
        file: file.to_path_buf(),
        paper,
        load_seconds: loaded.seconds,
        geometry: loaded.geometry,
        simplified: loaded.simplifications,
        details,
        grids,
        samples_per_vertex: measured.samples_per_vertex,
        bake: bake.report.clone(),
        bake_full: bake_full.report.clone(),
        reference: reference.run,
        figure4,
        figure4_noise_free: (measured.figure4_probes, figure4_image),
        noise_floor: reference.noise_floor,
        noise_floor_relative: reference.noise_floor_relative,
        probes: measured.probes,
        bases: measured.bases,
        interpolations: measured.interpolations,
        surface: measured.surface,
        modes,
        adapter: gpu.adapter_name(),
        warnings,
    };
    markdown::plots(&results, &dir)?;
    Ok(results)
}

/// What is measured at the probes (step 3).
struct Accuracy {
    /// Paths per vertex of the bakes.
    samples_per_vertex: u32,
    probes: ProbeSummary,
    bakes: accuracy::Bakes,
    bases: Vec<accuracy::BasisRow>,
    interpolations: Vec<accuracy::InterpolationRow>,
    surface: Option<accuracy::SurfaceRow>,
    figure4_probes: RelativeError,
}

/// Step 3: the probes and their reference; the bakes, two seeds on each
/// geometry; each basis's and Figure 4's error at the probes.
fn measure_accuracy(loaded: &Loaded, settings: &Settings) -> Result<Accuracy> {
    let full = &loaded.full;
    let mut bake_settings = BakeSettings::from_config(&full.bake);
    if let Some(n) = settings.paths {
        bake_settings.samples_per_vertex = n;
    }
    let probe_settings = ProbeSettings::standard();
    println!(
        "placing {} probes and tracing their reference (2 × {} paths)",
        probe_settings.count, probe_settings.paths_per_half
    );
    let probes = Instrument::new(full, &bake_settings)?.probe_set(&probe_settings)?;
    let bakes = accuracy::Bakes::run(&loaded.simplified, full, &bake_settings)?;
    let bases = accuracy::basis_rows(&loaded.simplified, &bakes, &probes)?;
    let interpolations = accuracy::interpolation_rows(&loaded.simplified, &bakes, &probes)?;
    let figure4_probes = accuracy::figure4_at_probes(&loaded.simplified, full, &bakes, &probes)?;
    let surface = if settings.surface_paths > 0 {
        let surface_settings = BakeSettings {
            samples_per_vertex: settings.surface_paths,
            ..bake_settings
        };
        accuracy::surface_row(&loaded.simplified, &bakes, &probes, &surface_settings)?
    } else {
        None
    };
    for b in &bases {
        println!(
            "  basis {}: error per object (first bake)\n{}",
            b.basis,
            crate::accuracy::object_table(&b.by_object, "    ")
        );
    }
    Ok(Accuracy {
        samples_per_vertex: bake_settings.samples_per_vertex,
        probes: ProbeSummary {
            count: probes.probes.len(),
            paths_per_half: probe_settings.paths_per_half,
            seconds: probes.seconds,
            self_noise: probes.reference.self_noise()?,
        },
        bakes,
        bases,
        interpolations,
        surface,
        figure4_probes,
    })
}

/// A scene as loaded and as simplified for the bake.
struct Loaded {
    full: ivg_scene::Scene,
    simplified: ivg_scene::Scene,
    simplifications: Vec<ObjectSimplification>,
    geometry: Geometry,
    /// Seconds to load the file.
    seconds: f64,
}

/// Step 1: load the scene and simplify the objects that ask for it.
fn load_geometry(file: &Path) -> Result<Loaded> {
    let start = Instant::now();
    let full = ivg_scene::load(file)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let (simplified, simplifications) = ivg_scene::simplify::simplify_scene(&full);
    let geometry = Geometry {
        full_triangles: full.objects.iter().map(|o| o.mesh.triangle_count()).sum(),
        full_bytes: full.objects.iter().map(|o| o.mesh.memory_bytes()).sum(),
        simplified_triangles: simplified
            .objects
            .iter()
            .map(|o| o.mesh.triangle_count())
            .sum(),
        simplified_bytes: simplified
            .objects
            .iter()
            .map(|o| o.mesh.memory_bytes())
            .sum(),
    };
    println!(
        "loaded `{}` in {load_seconds:.2} s: {} → {} triangles",
        full.name, geometry.full_triangles, geometry.simplified_triangles
    );
    Ok(Loaded {
        full,
        simplified,
        simplifications,
        geometry,
        seconds: load_seconds,
    })
}

/// An object's detail structures, kept for the render modes.
type Structures = (String, Option<ivg_apo::Apo>, Option<ivg_apo::Atlas>);

/// Step 2: the detail structures (every object checked before the first is built).
fn build_details(
    loaded: &Loaded,
    settings: &Settings,
) -> Result<(Vec<DetailRow>, Vec<Structures>)> {
    let (full, simplified, simplifications) =
        (&loaded.full, &loaded.simplified, &loaded.simplifications);
    for object in full
        .objects
        .iter()
        .filter(|o| o.detail.apo || o.detail.atlas)
    {
        crate::detail::detail_target(object)?;
    }
    let mut details = Vec::new();
    // (object, APO, atlas), kept for the render modes.
    let mut structures = Vec::new();
    for (object, simple) in full.objects.iter().zip(&simplified.objects) {
        if !(object.detail.apo || object.detail.atlas) {
            continue;
        }
        let error = simplifications
            .iter()
            .find(|s| s.object == object.name)
            .map_or(0.0, |s| s.error);
        println!("building detail structures of `{}`", object.name);
        let built = crate::detail::build_object_detail(
            object,
            &simple.mesh,
            error,
            &settings.apo,
            &settings.atlas,
        )?;
        details.push(DetailRow {
            object: object.name.clone(),
            triangles: (object.mesh.triangle_count(), simple.mesh.triangle_count()),
            transfer_setup_seconds: built.transfer_setup_seconds,
            apo: built.apo.as_ref().map(|(_, s)| ApoRow {
                nodes: s.nodes,
                leaves: s.leaves,
                bytes: s.bytes,
                seconds: built.transfer_setup_seconds + s.build_seconds,
            }),
            atlas: built.atlas.as_ref().map(|(_, s, seconds)| AtlasRow {
                pages: s.layers,
                page_size: s.page_size,
                bytes: s.bytes,
                occupancy: s.occupancy,
                seconds: built.transfer_setup_seconds + seconds,
            }),
        });
        structures.push((
            object.name.clone(),
            built.apo.map(|(a, _)| a),
            built.atlas.map(|(a, ..)| a),
        ));
    }
    Ok((details, structures))
}

/// The path-traced reference as two independent halves: their mean is the
/// reference, their difference the noise floor that no render can beat.
struct Reference {
    run: ReferenceRun,
    halves: ReferenceHalves,
    noise_floor_relative: RelativeError,
    /// The halves' mean through the display transform.
    png: image::RgbImage,
    noise_floor: Comparison,
}

/// A linear image through the report's display transform.
fn display(image: &LinearImage, settings: &Settings) -> image::RgbImage {
    image.display(|p| ToneMap::AcesFitted.display_srgb(p, settings.exposure))
}

/// Step 3: trace the reference's two halves and save their mean.
fn reference_halves(
    full: &ivg_scene::Scene,
    camera: &ivg_scene::Camera,
    settings: &Settings,
    dir: &Path,
) -> Result<Reference> {
    let (w, h) = settings.size;
    let half_spp = settings.spp.div_ceil(2);
    println!("path tracing the reference ({w}×{h}, 2 × {half_spp} spp)");
    let [a, b] = crate::reference::trace_halves(full, camera, (w, h), half_spp, [1, 2])?;
    let reference_run = ReferenceRun {
        spp: 2 * half_spp,
        seconds: a.seconds + b.seconds,
        rays: a.rays + b.rays,
        nan_samples: a.nan_samples + b.nan_samples,
    };
    let halves = ReferenceHalves::of_images(&a.image, &b.image);
    let noise_floor_relative = halves.self_noise()?;
    let reference_png = display(&a.image.mean(&b.image), settings);
    let noise_floor = metrics::compare(&display(&a.image, settings), &display(&b.image, settings))?;
    save_png(&dir.join("reference.png"), &reference_png)?;
    Ok(Reference {
        run: reference_run,
        halves,
        noise_floor_relative,
        png: reference_png,
        noise_floor,
    })
}

/// Step 4: Figure 4, indirect light only from grids baked on the full and
/// on the simplified geometry (the bias part, with the full bakes as halves).
fn figure4_images(
    renderer: &mut Renderer,
    bakes: &accuracy::Bakes,
    camera: &ivg_scene::Camera,
    settings: &Settings,
    dir: &Path,
) -> Result<(Comparison, RelativeError)> {
    let (w, h) = settings.size;
    let indirect = RenderOptions {
        light: LightMode::Indirect,
        ..RenderOptions::linear()
    };
    let mut indirect_of = |grids: &[ivg_grid::BakedGrid]| -> Result<LinearImage> {
        renderer.set_grids(grids)?;
        Ok(renderer.capture_linear(camera, &indirect, w, h)?)
    };
    let full_images = [
        indirect_of(&bakes.full[0].grids)?,
        indirect_of(&bakes.full[1].grids)?,
    ];
    let simple_images = [
        indirect_of(&bakes.simplified[1].grids)?,
        indirect_of(&bakes.simplified[0].grids)?,
    ];
    let full_halves = ReferenceHalves::of_images(&full_images[0], &full_images[1]);
    let noise_free = full_halves
        .split(&simple_images[1].vectors(), &simple_images[0].vectors())?
        .bias;
    let [full_image, _] = full_images;
    let [_, simple_image] = simple_images;
    let on_full = display(&full_image, settings);
    let on_simplified = display(&simple_image, settings);
    let figure4 = metrics::compare(&on_full, &on_simplified)?;
    save_png(&dir.join("fig4-full.png"), &on_full)?;
    save_png(&dir.join("fig4-simplified.png"), &on_simplified)?;
    save_png(&dir.join("fig4-delta-e.png"), &figure4.delta_e_heat)?;
    Ok((figure4, noise_free))
}

/// What every render mode is measured against, and the rows measured so far.
struct FrameContext<'a> {
    camera: &'a ivg_scene::Camera,
    settings: &'a Settings,
    reference: &'a Reference,
    dir: &'a Path,
    modes: Vec<ModeRow>,
}

impl FrameContext<'_> {
    /// Steps 4 and 5 on the GPU: Figure 4's renders in the paper's basis,
    /// then every mode ([`FrameContext::render_modes`]) with the detail
    /// structures attached. Returns Figure 4's comparison and noise-free
    /// error, and the renderer's warnings.
    fn render_all(
        &mut self,
        gpu: &GpuContext,
        loaded: &Loaded,
        bakes: &accuracy::Bakes,
        structures: &[Structures],
    ) -> Result<(Comparison, RelativeError, Vec<String>)> {
        println!("rendering on {}", gpu.adapter_name());
        let mut renderer = Renderer::new(
            &gpu.device,
            &gpu.queue,
            &loaded.simplified,
            RendererSettings::default(),
        )?;
        // The paper's figures are reproduced with the paper's reconstruction;
        // the default basis gets its own row.
        renderer.set_grid_basis(Some(Basis::Paper));
        let (figure4, figure4_image) =
            figure4_images(&mut renderer, bakes, self.camera, self.settings, self.dir)?;
        for (object, apo, atlas) in structures {
            renderer.set_detail(object, apo.as_ref(), atlas.as_ref())?;
        }
        let warnings =
            self.render_modes(gpu, &loaded.full, renderer, &bakes.simplified[0].grids)?;
        Ok((figure4, figure4_image, warnings))
    }

    /// Step 5: the paper's Table 2 modes — the full meshes, then the
    /// simplified ones with interpolated, APO and atlas normals (the last two
    /// where some object has the structure) — and the simplified geometry in
    /// the default basis, read geometry-aware (the default) and plain
    /// trilinear. Same lights, grids and camera in all. Returns the
    /// renderer's warnings.
    fn render_modes(
        &mut self,
        gpu: &GpuContext,
        full: &ivg_scene::Scene,
        mut renderer: Renderer,
        grids: &[ivg_grid::BakedGrid],
    ) -> Result<Vec<String>> {
        let mut full_renderer =
            Renderer::new(&gpu.device, &gpu.queue, full, RendererSettings::default())?;
        full_renderer.set_grid_basis(Some(Basis::Paper));
        full_renderer.set_grids(grids)?;
        self.measure("full geometry", &mut full_renderer, DetailMode::Simplified)?;
        drop(full_renderer);
        renderer.set_grids(grids)?;
        self.measure("simplified", &mut renderer, DetailMode::Simplified)?;
        if !renderer.detail_objects(DetailMode::Apo).is_empty() {
            self.measure("simplified + APO", &mut renderer, DetailMode::Apo)?;
        }
        if !renderer.detail_objects(DetailMode::Atlas).is_empty() {
            self.measure("simplified + atlas", &mut renderer, DetailMode::Atlas)?;
        }
        renderer.set_grid_basis(None);
        renderer.set_grids(grids)?;
        self.measure(DEFAULT_BASIS_MODE, &mut renderer, DetailMode::Simplified)?;
        renderer.set_grids(&with_interpolation(grids, Interpolation::TRILINEAR))?;
        self.measure(TRILINEAR_MODE, &mut renderer, DetailMode::Simplified)?;
        Ok(renderer.report().warnings)
    }

    /// One mode: its linear image's error against the reference, its frame
    /// times, and its display image with FLIP and ΔE heat maps.
    fn measure(
        &mut self,
        name: &'static str,
        renderer: &mut Renderer,
        detail: DetailMode,
    ) -> Result<()> {
        println!("  mode `{name}`");
        let (w, h) = self.settings.size;
        let linear = RenderOptions {
            detail,
            ..RenderOptions::linear()
        };
        let captured = renderer.capture_linear(self.camera, &linear, w, h)?;
        let relative = self.reference.halves.image_error(&captured)?;
        let shown = display(&captured, self.settings);
        let shaded = RenderOptions {
            detail,
            ..RenderOptions::default()
        };
        let times = ivg_render::timing::frame_times(
            renderer,
            &ivg_render::timing::FrameRun {
                camera: self.camera,
                options: &shaded,
                size: self.settings.size,
                warmup: 3,
                frames: self.settings.frames,
            },
        )?;
        let comparison = metrics::compare(&self.reference.png, &shown)?;
        let file = name.replace([' ', '+'], "-").replace("---", "-");
        let image = format!("render-{file}.png");
        save_png(&self.dir.join(&image), &shown)?;
        save_png(
            &self.dir.join(format!("flip-{file}.png")),
            &comparison.flip_heat,
        )?;
        save_png(
            &self.dir.join(format!("delta-e-{file}.png")),
            &comparison.delta_e_heat,
        )?;
        self.modes.push(ModeRow {
            name,
            triangles: renderer.triangle_count(),
            ms_per_frame: times.median(),
            spread_ms: (times.quantile(0.0), times.quantile(1.0)),
            method: times.method.label(),
            comparison,
            relative,
            image,
        });
        Ok(())
    }
}

/// Counts and GPU bytes of 3D and 2D grids.
fn grid_sizes(grids: &[ivg_grid::BakedGrid]) -> Result<GridSizes> {
    let mut sizes = GridSizes::default();
    for grid in grids {
        let bytes = ivg_render::grid::CpuGrid::new(grid)?.bytes();
        let vertices = grid.layout.vertex_count();
        match grid.layout.kind {
            GridKind::Volume => {
                sizes.volume += 1;
                sizes.volume_vertices += vertices;
                sizes.volume_bytes += bytes;
            }
            GridKind::Planar => {
                sizes.planar += 1;
                sizes.planar_vertices += vertices;
                sizes.planar_bytes += bytes;
            }
        }
    }
    Ok(sizes)
}

fn save_png(path: &Path, image: &image::RgbImage) -> Result<()> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("cannot write {}", path.display()))
}
