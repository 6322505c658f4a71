//! `ivg study`: what accuracy costs. From the scene's own settings, one knob
//! at a time is turned (paths per vertex, 3D and 2D grid resolution,
//! simplification, storage precision, bounce cap, reconstruction basis) and
//! each setting is
//! measured in this run: bake time, bytes, frame time, and the
//! noise-corrected error of its indirect light at probe points on the
//! surfaces ([`ivg_bake::accuracy`]), split into Monte Carlo noise and bias.
//!
//! Method, per setting: two bakes with different seeds (the noise part needs
//! two independent estimates); probes and their two-half reference on the
//! full geometry; the grid lookup the renderer uses
//! ([`ivg_bake::accuracy::grid_estimates`], values rounded to f16 as stored)
//! at each probe's point and normal. Knobs other than paths are baked at a
//! reduced path count (`--knob-paths`, spread over the vertices of finer
//! grids) because their bias does not depend on paths and the estimator
//! removes the extra noise; the table says which count each row used. Path
//! counts above the scene's are means of four independent bakes at the
//! scene's count. A subset (the scene's setting and each knob's extremes) is
//! also rendered and compared with a path-traced image in two halves.
//!
//! Output: `study.md`, `study.csv` (one row per setting), `study-objects.csv`
//! (one row per setting and object) and PNG plots in the output folder
//! ([`markdown`], [`objects`]).

mod knob;
mod markdown;
mod measure;
mod objects;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ivg_bake::BakeSettings;
use ivg_bake::accuracy::{Instrument, ProbeSet, ProbeSettings, ReferenceHalves, RelativeError};
use ivg_render::GpuContext;
use ivg_scene::{Camera, Scene};

use knob::{Baseline, Knob, Point};
use measure::{BakeCache, FrameTime, Measured};

#[derive(Args)]
pub struct StudyArgs {
    /// A scene file (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Folder for study.md, study.csv and the plots (created if missing).
    #[arg(short, long, default_value = "out/study")]
    pub output: PathBuf,
    /// Knobs to turn, comma-separated (default: all):
    /// paths, grid-3d, grid-2d, simplify, precision, bounces, basis.
    #[arg(long, value_delimiter = ',')]
    pub knobs: Vec<Knob>,
    /// Probe points on the gridded surfaces.
    #[arg(long, default_value_t = 4096)]
    pub probes: usize,
    /// Reference paths per probe in each of the two halves.
    #[arg(long, default_value_t = 256)]
    pub probe_paths: u32,
    /// Probes at least on every object that has or reads a grid (drawn per
    /// object; 0: by area over all gridded surfaces together).
    #[arg(long, default_value_t = 512)]
    pub min_probes: usize,
    /// Keep only probes the scene's camera sees.
    #[arg(long)]
    pub visible: bool,
    /// Paths per vertex of the non-path knobs at the scene's grid size
    /// (default: the scene's count / 8, or / 32 with --quick).
    #[arg(long)]
    pub knob_paths: Option<u32>,
    /// Size of the timed frames, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x800", value_parser = crate::parse_size)]
    pub size: (u32, u32),
    /// Frames timed per distinct GPU setting (after 2 warm-up frames).
    #[arg(long, default_value_t = 5)]
    pub frames: u32,
    /// Size of the compared images, WIDTHxHEIGHT.
    #[arg(long, default_value = "320x320", value_parser = crate::parse_size)]
    pub image_size: (u32, u32),
    /// Reference paths per pixel in each half of the compared images.
    #[arg(long, default_value_t = 64)]
    pub image_spp: u32,
    /// A fast, coarse study: 1024 probes of 64 paths per half, path counts
    /// up to the scene's, knob bakes at 1/32 of its paths, small images.
    #[arg(long)]
    pub quick: bool,
    /// Seed of the bakes (replica r uses seed + r) and of the probes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The study's resolved settings.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The scene file (None: built-in).
    pub scene_file: Option<PathBuf>,
    /// Knobs, in report order.
    pub knobs: Vec<Knob>,
    /// Probe settings.
    pub probes: ProbeSettings,
    /// Where the study starts.
    pub baseline: Baseline,
    /// Frame size and count.
    pub size: (u32, u32),
    /// Frames timed.
    pub frames: u32,
    /// Compared image size and spp per half.
    pub image: ((u32, u32), u32),
    /// Whether --quick was given.
    pub quick: bool,
}

/// Everything the study measured.
pub struct Study {
    /// Its settings.
    pub plan: Plan,
    /// Scene name.
    pub scene_name: String,
    /// The probes' reference cost.
    pub probe_seconds: f64,
    /// The reference's own noise, one half against the other.
    pub probe_noise: RelativeError,
    /// One row per point, knob by knob.
    pub rows: Vec<Row>,
    /// The GPU adapter frames ran on (None: no adapter).
    pub adapter: Option<String>,
    /// Seconds of the reference images.
    pub image_reference_seconds: f64,
    /// Wall-clock seconds of the whole study.
    pub seconds: f64,
}

/// One measured point with its GPU figures.
pub struct Row {
    /// Probe figures.
    pub measured: Measured,
    /// Frame time of its GPU data.
    pub frame: Option<FrameTime>,
    /// Noise-corrected image error against the reference, where rendered.
    pub image_error: Option<RelativeError>,
}

fn validate(args: &StudyArgs) -> Result<()> {
    if args.probes == 0 {
        bail!("--probes 0: the study needs at least one probe point");
    }
    if args.probe_paths == 0 || args.frames == 0 || args.image_spp == 0 {
        bail!("--probe-paths, --frames and --image-spp must be at least 1");
    }
    if args.knob_paths.is_some_and(|n| n < 2) {
        bail!("--knob-paths must be at least 2");
    }
    Ok(())
}

fn plan(args: &StudyArgs, scene: &Scene, settings: &BakeSettings) -> Result<Plan> {
    if scene.objects.iter().all(|o| o.grid.is_none()) {
        bail!(
            "the scene `{}` has no grids: there is no indirect light to study",
            scene.name
        );
    }
    let mut knobs = if args.knobs.is_empty() {
        Knob::ALL.to_vec()
    } else {
        args.knobs.clone()
    };
    knobs.sort_unstable();
    knobs.dedup();
    let paths = settings.samples_per_vertex;
    let divisor = if args.quick { 32 } else { 8 };
    let has = |planar: bool| {
        scene.objects.iter().any(|o| match o.grid {
            Some(ivg_scene::GridSpec::Planar { .. }) => planar,
            Some(ivg_scene::GridSpec::Volume { .. }) => !planar,
            None => false,
        })
    };
    let baseline = Baseline {
        paths,
        bounces: settings.max_bounces,
        knob_paths: args
            .knob_paths
            .unwrap_or((paths / divisor).max(64))
            .min(paths),
        min_paths: 64.min(paths),
        simplifies: scene.objects.iter().any(|o| o.simplify.is_some()),
        has_volume: has(false),
        has_planar: has(true),
    };
    let mut camera = None;
    if args.visible {
        let mut c = crate::pick_camera(scene, 0)?;
        c.aspect_ratio = Some(args.image_size.0 as f32 / args.image_size.1 as f32);
        camera = Some(c);
    }
    let (probes, probe_paths, min_probes) = if args.quick {
        (
            args.probes.min(1024),
            args.probe_paths.min(64),
            args.min_probes.min(128),
        )
    } else {
        (args.probes, args.probe_paths, args.min_probes)
    };
    Ok(Plan {
        scene_file: args.scene.clone(),
        knobs,
        probes: ProbeSettings {
            count: probes,
            seed: args.seed,
            paths_per_half: probe_paths,
            visible_from: camera,
            min_per_object: min_probes,
        },
        baseline,
        size: args.size,
        frames: if args.quick {
            args.frames.min(2)
        } else {
            args.frames
        },
        image: if args.quick {
            (
                (args.image_size.0.min(160), args.image_size.1.min(160)),
                args.image_spp.min(16),
            )
        } else {
            (args.image_size, args.image_spp)
        },
        quick: args.quick,
    })
}

/// The points of the plan; with --quick, no path counts beyond the scene's.
fn points(plan: &Plan) -> Vec<Point> {
    plan.knobs
        .iter()
        .flat_map(|&k| plan.baseline.points(k))
        .filter(|p| !(plan.quick && p.knob == Knob::Paths && p.paths() > plan.baseline.paths))
        .map(|mut p| {
            if plan.quick && p.knob == Knob::Paths && p.paths() == plan.baseline.paths {
                p.config.replicas = 2;
            }
            p
        })
        .collect()
}

pub fn run(args: StudyArgs) -> Result<()> {
    validate(&args)?;
    if let Some(n) = args.threads {
        crate::set_threads(n)?;
    }
    let started = Instant::now();
    let full = crate::load_scene(args.scene.as_deref())?;
    let mut settings = BakeSettings::from_config(&full.bake);
    settings.seed = args.seed;
    let plan = plan(&args, &full, &settings)?;
    let points = points(&plan);
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;

    println!(
        "placing {} probes and tracing their reference (2 × {} paths)",
        plan.probes.count, plan.probes.paths_per_half
    );
    let instrument = Instrument::new(&full, &settings)?;
    let probes = instrument.probe_set(&plan.probes)?;
    let probe_noise = probes.reference.self_noise()?;
    println!(
        "  {:.1} s; one half against the other: {probe_noise}",
        probes.seconds
    );
    drop(instrument);

    let gpu = GpuContext::headless()
        .map_err(|e| {
            eprintln!("warning: no GPU adapter ({e}): frame times and images are left out")
        })
        .ok();
    let camera = crate::pick_camera(&full, 0)?;
    let (image_reference, image_reference_seconds) = match &gpu {
        Some(_) => {
            let (r, s) = reference_image(&full, &camera, plan.image)?;
            (Some(r), s)
        }
        None => (None, 0.0),
    };

    let rows = measure_points(
        &plan,
        &full,
        settings,
        &points,
        &probes,
        gpu.as_ref(),
        &camera,
        image_reference.as_ref(),
    )?;
    let study = Study {
        scene_name: full.name.clone(),
        probe_seconds: probes.seconds,
        probe_noise,
        rows,
        adapter: gpu.as_ref().map(GpuContext::adapter_name),
        image_reference_seconds,
        seconds: started.elapsed().as_secs_f64(),
        plan,
    };
    markdown::write(&study, &args.output)?;
    println!("{}", markdown::recommendations_text(&study));
    println!(
        "wrote {} ({} settings, {:.0} s)",
        args.output.join("study.md").display(),
        study.rows.len(),
        study.seconds
    );
    Ok(())
}

/// The two-half path-traced image of the scene's camera, and its seconds.
fn reference_image(
    full: &Scene,
    camera: &Camera,
    ((w, h), spp): ((u32, u32), u32),
) -> Result<(ReferenceHalves, f64)> {
    println!("path tracing the compared image ({w}×{h}, 2 × {spp} spp)");
    let [a, b] = crate::reference::trace_halves(full, camera, (w, h), spp, [101, 102])?;
    Ok((
        ReferenceHalves::of_images(&a.image, &b.image),
        a.seconds + b.seconds,
    ))
}

/// A bar over all bakes' vertex-paths, with ETA.
fn progress_bar(points: &[Point], vertices: usize) -> ProgressBar {
    let mut seen = std::collections::HashSet::new();
    let total: f64 = points
        .iter()
        .filter(|p| seen.insert(p.config))
        .map(|p| {
            let (sv, sp) = p.config.vertex_scale();
            f64::from(p.config.paths) * f64::from(p.config.replicas) * vertices as f64 * sv.max(sp)
        })
        .sum();
    let bar = ProgressBar::new(total.max(1.0) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {percent:>3}%  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Measures every point, with frame times per distinct GPU setting and
/// images for the scene's setting and each knob's extremes.
#[allow(clippy::too_many_arguments)]
fn measure_points(
    plan: &Plan,
    full: &Scene,
    settings: BakeSettings,
    points: &[Point],
    probes: &ProbeSet,
    gpu: Option<&GpuContext>,
    camera: &Camera,
    image_reference: Option<&ReferenceHalves>,
) -> Result<Vec<Row>> {
    let vertices = grid_vertices(full, &settings)?;
    let bar = progress_bar(points, vertices);
    let mut cache = BakeCache::new(full, settings);
    let mut frames: std::collections::HashMap<GpuKey, FrameTime> = Default::default();
    let mut done_before = 0u64;
    let mut rows = Vec::new();
    for (i, point) in points.iter().enumerate() {
        bar.set_message(format!("{} = {}", point.knob, point.label));
        let progress = |done: u64, _total: u64| bar.set_position(done_before + done);
        let baked = cache.get(&point.config, &progress)?;
        done_before = bar.position();
        let measured = measure::measure(point, baked, probes)?;
        let key = gpu_key(point);
        let frame = match gpu {
            Some(gpu) if !frames.contains_key(&key) => {
                let f =
                    measure::frame_time(gpu, baked.drawn(point), camera, plan.size, plan.frames)?;
                frames.insert(key, f.clone());
                Some(f)
            }
            _ => frames.get(&key).cloned(),
        };
        let extreme = i == 0
            || points.get(i - 1).is_some_and(|p| p.knob != point.knob)
            || points.get(i + 1).is_none_or(|p| p.knob != point.knob);
        let image_error = match (gpu, image_reference) {
            (Some(gpu), Some(reference))
                if extreme || (point.is_scene_setting && point.knob == Knob::Paths) =>
            {
                let image = measure::render_image(gpu, baked.drawn(point), camera, plan.image.0)?;
                Some(reference.image_error(&image)?)
            }
            _ => None,
        };
        // suspend, not println: a hidden bar (output not a terminal) drops println's lines.
        bar.suspend(|| {
            println!(
                "{:>9} = {:<10} total {}  noise {}  bias {}  bake {:.1} s\n{:>22}{}",
                point.knob.name(),
                point.label,
                measured.split.total,
                measured.split.noise,
                measured.split.bias,
                measured.bake_seconds,
                "",
                objects::terminal_line(&measured)
            )
        });
        rows.push(Row {
            measured,
            frame,
            image_error,
        });
    }
    bar.finish_and_clear();
    Ok(rows)
}

/// What makes two points' GPU work differ: grid sizes, geometry, basis.
type GpuKey = (u32, u32, Option<u32>, ivg_grid::basis::Basis, bool);

fn gpu_key(p: &Point) -> GpuKey {
    let c = &p.config;
    (
        c.volume_quarters,
        c.planar_quarters,
        c.simplify_factor,
        p.basis,
        c.surface_scans,
    )
}

/// Grid vertices of the scene as it is (for the progress bar's length).
fn grid_vertices(scene: &Scene, settings: &BakeSettings) -> Result<usize> {
    let mut n = 0;
    for object in &scene.objects {
        if let Some(spec) = &object.grid {
            let layout = ivg_grid::GridLayout::for_object(
                object,
                spec,
                settings.planar_offset_fraction,
                settings.max_grid_vertices,
            )?;
            n += layout.vertex_count();
        }
    }
    Ok(n)
}
