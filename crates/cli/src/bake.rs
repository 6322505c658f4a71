//! `ivg bake`: simplify, bake every grid a scene asks for, write one OpenEXR
//! file per grid, and print the report.
//!
//! With `--shard K/N` it bakes only shard K's vertices and writes
//! `DIR/shard-K-of-N.ivgshard` for `ivg merge` ([`ivg_bake::distributed`]). Either
//! way it checkpoints beside its output (`DIR/bake.checkpoint` or
//! `DIR/shard-K-of-N.checkpoint`, [`ivg_bake::distributed::bake_part`]) and `--resume`
//! continues from there; the checkpoint is removed once the output is written.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ivg_bake::distributed::{
    CheckpointPolicy, PartHeader, PartKind, PartOutcome, ShardSpec, bake_part, read_part,
    write_part,
};
use ivg_bake::{BakeSettings, Baker};
use ivg_grid::{BakedGrid, Precision, SceneStamp, SurfaceBake};
use ivg_scene::BakePreset;

/// The checkpoint of a bake that is not sharded, in its output folder.
pub const BAKE_CHECKPOINT: &str = "bake.checkpoint";

#[derive(Args)]
pub struct BakeArgs {
    /// Scene file or model (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Folder for the grid files (created if missing).
    #[arg(short, long, default_value = "out/grids")]
    pub output: PathBuf,
    /// Quality preset; overrides the scene file's. `balanced` takes
    /// production's light paths and the path count at which the noise is at
    /// most half the bias given by --bias, from a pilot bake
    /// ([`ivg_bake::balanced`]); it prints what it chose and why.
    #[arg(long, value_parser = ["preview", "production", "balanced"])]
    pub preset: Option<String>,
    /// The bake's relative bias for `--preset balanced` (0.0358 for 3.58%,
    /// energy-weighted, as `ivg study` measures it against a reference: a
    /// bake cannot measure its own bias).
    #[arg(long, value_name = "B")]
    pub bias: Option<f64>,
    /// Sphere sample paths per grid vertex (overrides preset and scene file).
    #[arg(long)]
    pub samples: Option<u32>,
    /// Maximum bounces per path.
    #[arg(long)]
    pub bounces: Option<u32>,
    /// Random seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Store irradiance as f16 (half the size) instead of f32.
    #[arg(long)]
    pub f16: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Bake only shard K of N (1-based) into DIR/shard-K-of-N.ivgshard, for
    /// `ivg merge`; `auto/N` takes K from SLURM_ARRAY_TASK_ID (less
    /// SLURM_ARRAY_TASK_MIN, plus 1) or JOB_COMPLETION_INDEX (plus 1).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Continue from the checkpoint in the output folder if there is one
    /// (and, for a shard, do nothing if its shard file is already there).
    #[arg(long)]
    pub resume: bool,
    /// Seconds between checkpoints (0: none by time).
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    pub checkpoint_every: f64,
    /// Also checkpoint every M finished vertices (0: off).
    #[arg(long, default_value_t = 0, value_name = "M")]
    pub checkpoint_vertices: u64,
    /// Sample adaptively until the relative standard error is at most E
    /// (the samples become each vertex's cap; overrides the scene file's
    /// `[bake] target_error`); also stops paths and leaves out light sources
    /// whose measured share is below E.
    #[arg(long, value_name = "E")]
    pub target_error: Option<f64>,
    /// Whose error --target-error bounds: energy-weighted (the bake's
    /// noise weighted by energy, as the accuracy instrument weighs it; the
    /// default) or per-vertex (every vertex's, dearer); overrides the scene
    /// file's `[bake] target_allocation`.
    #[arg(long, value_name = "ALLOCATION")]
    pub target_allocation: Option<ivg_scene::TargetAllocation>,
    /// How the renderer reads the grids between vertices, written in each
    /// grid file: geometry-aware (the default) or trilinear (the paper's
    /// plain lookup); overrides the scene file's `[bake] grid_filter`.
    #[arg(long, value_name = "FILTER")]
    pub grid_filter: Option<ivg_scene::GridFilter>,
    /// Whether vertices inside or against geometry are baked from a nearby
    /// free position; overrides the scene file's `[bake] relocation`.
    #[arg(long, value_parser = ["on", "off"])]
    pub relocation: Option<String>,
    /// Where emitters' direct light comes from, written in each grid file:
    /// per-frame (the default: the renderer draws it where the emitters are
    /// few, flat and compact, the grids keep their light after a bounce) or
    /// baked (in full, the paper's model); overrides the scene file's
    /// `[bake] emissive_direct`.
    #[arg(long, value_name = "SOURCE")]
    pub emissive_direct: Option<ivg_scene::EmissiveDirect>,
}

pub fn run(args: BakeArgs) -> Result<()> {
    if let Some(n) = args.threads {
        crate::set_threads(n)?;
    }
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every >= 0.0) {
        bail!("--checkpoint-every must be a number of seconds ≥ 0");
    }
    let shard = parse_shard(&args)?;
    println!("memory budget: {}", ivg_scene::budget::budget());
    let (scene, settings) = prepare(&args)?;
    print!("{}", ivg_bake::effects::EffectPlan::new(&scene, &settings));
    let target = args.target_error.or(scene.bake.target_error.map(f64::from));
    if let Some(e) = target {
        if shard.is_some() || args.resume {
            bail!(
                "a bake to a target error runs in rounds over all vertices: it cannot be sharded or resumed"
            );
        }
        return bake_to_target(&args, &scene, &settings, e);
    }
    println!(
        "baking `{}`{}: {} samples/vertex, ≤ {} bounces, seed {}, {} thread(s)",
        scene.name,
        shard.map_or_else(String::new, |s| format!(" shard {s}")),
        settings.samples_per_vertex,
        settings.max_bounces,
        settings.seed,
        rayon::current_num_threads()
    );
    bake_in_parts(&args, &scene, settings, shard)
}

/// `--shard`, with the environment variables it may name read.
fn parse_shard(args: &BakeArgs) -> Result<Option<ShardSpec>> {
    match &args.shard {
        Some(text) => Ok(Some(
            ShardSpec::parse(text, &|name| std::env::var(name).ok())
                .map_err(|e| anyhow::anyhow!("--shard {e}"))?,
        )),
        None => Ok(None),
    }
}

/// Bakes the whole scene or one shard of it with checkpoints (resuming
/// from one with `--resume`), writes the grids or the shard file, and
/// removes the checkpoint.
fn bake_in_parts(
    args: &BakeArgs,
    scene: &ivg_scene::Scene,
    settings: BakeSettings,
    shard: Option<ShardSpec>,
) -> Result<()> {
    let precision = if args.f16 {
        Precision::F16
    } else {
        Precision::F32
    };
    let start = Instant::now();
    if let Some(s) = shard
        && let Some(&(o, _)) = ivg_bake::surface::surface_objects(scene).first()
    {
        bail!(
            "--shard {s}: object `{}` asks for a surface bake, which is baked whole: \
             bake the scene without --shard (or give the object a grid)",
            scene.objects[o].name
        );
    }
    let layouts = ivg_bake::grid_layouts(scene, &settings)?;
    let baker = Baker::new(scene, settings)?;
    let header = PartHeader::new(
        PartKind::Shard,
        scene,
        &settings,
        precision,
        shard.unwrap_or(ShardSpec::WHOLE),
        layouts,
    );
    crate::create_output_dir(&args.output, "-o")?;
    let _lock = crate::lock::OutputLock::take(
        &args.output,
        &shard.map_or_else(
            || "bake".to_string(),
            |s| format!("shard-{}-of-{}", s.index, s.count),
        ),
    )?;
    let ckpt = args.output.join(match shard {
        Some(s) => s.checkpoint_name(),
        None => BAKE_CHECKPOINT.to_string(),
    });
    let shard_file = shard.map(|s| args.output.join(s.file_name()));
    if let Some(file) = &shard_file
        && args.resume
        && shard_already_done(file, &header)?
    {
        println!("shard {} is already done: {}", header.shard, file.display());
        return Ok(());
    }
    if !args.resume && ckpt.exists() {
        println!(
            "note: starting over; {} exists (pass --resume to continue from it)",
            ckpt.display()
        );
    }
    let policy = checkpoint_policy(args, &ckpt);
    // From here on SIGTERM/SIGINT stop the bake with its checkpoint kept
    // (before it, nothing is lost by ending at once).
    let stop = crate::signals::Stop::install()?;
    let finished = AtomicU64::new(0);
    let outcome = with_progress_bar("vertices", |progress| {
        let counted = |done: u64, total: u64| {
            finished.store(done, Ordering::Relaxed);
            progress(done, total);
        };
        bake_part(&baker, &header, &policy, &counted, &stop.flag)
    });
    let outcome = match (outcome, stop.signal()) {
        (Err(e), Some(signal)) if is_cancelled(&e) => {
            return Err(interrupted(signal, &ckpt, &finished, &header).into());
        }
        (other, _) => other?,
    };
    if outcome.resumed > 0 {
        println!(
            "resumed {} of {} vertices from {}",
            outcome.resumed,
            outcome.records.len(),
            ckpt.display()
        );
    }
    match &shard_file {
        Some(file) => write_shard(file, &header, &outcome, start)?,
        None => finish_whole(
            &args.output,
            scene,
            &baker,
            (header, outcome),
            start,
            &stop.flag,
        )?,
    }
    match std::fs::remove_file(&ckpt) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e).with_context(|| format!("cannot remove {}", ckpt.display())),
    }
}

/// Whether `e` is the bake's cancellation.
fn is_cancelled(e: &anyhow::Error) -> bool {
    matches!(
        e.downcast_ref::<ivg_bake::BakeError>(),
        Some(ivg_bake::BakeError::Cancelled)
    )
}

/// What a bake stopped by `signal` kept: the checkpoint and how many of
/// the shard's vertices it holds, and how to continue.
fn interrupted(
    signal: i32,
    ckpt: &Path,
    finished: &AtomicU64,
    header: &PartHeader,
) -> crate::signals::Interrupted {
    let name = crate::signals::name(signal);
    let done = finished.load(Ordering::Relaxed);
    let message = if ckpt.exists() {
        format!(
            "stopped by {name}: checkpoint {} holds {done} of {} vertices; \
             run the same command with --resume to continue from it",
            ckpt.display(),
            header.shard_vertices()
        )
    } else {
        format!("stopped by {name} before any vertex was finished: nothing to keep")
    };
    crate::signals::Interrupted { signal, message }
}

/// When and where the bake writes its checkpoints (`--checkpoint-every`,
/// `--checkpoint-vertices`, `--resume`).
fn checkpoint_policy(args: &BakeArgs, ckpt: &std::path::Path) -> CheckpointPolicy {
    CheckpointPolicy {
        path: ckpt.to_path_buf(),
        interval: (args.checkpoint_every > 0.0)
            .then(|| Duration::from_secs_f64(args.checkpoint_every)),
        every_vertices: (args.checkpoint_vertices > 0).then_some(args.checkpoint_vertices),
        resume: args.resume,
    }
}

/// Bakes every vertex adaptively to the relative error `target`
/// ([`ivg_bake::adaptive`]), prints the report and writes the grids.
fn bake_to_target(
    args: &BakeArgs,
    scene: &ivg_scene::Scene,
    settings: &BakeSettings,
    target: f64,
) -> Result<()> {
    let adaptive = ivg_bake::adaptive::AdaptiveSettings {
        allocation: args
            .target_allocation
            .or(scene.bake.target_allocation)
            .unwrap_or_default(),
        ..ivg_bake::adaptive::AdaptiveSettings::new(target, settings.samples_per_vertex)
    };
    println!(
        "baking `{}` to relative error {target} ({}): ≤ {} samples/vertex in replicas of {}, ≤ {} bounces, seed {}, {} thread(s)",
        scene.name,
        adaptive.allocation,
        settings.samples_per_vertex,
        adaptive.replica_paths,
        settings.max_bounces,
        settings.seed,
        rayon::current_num_threads()
    );
    let baked = with_progress_bar("vertices", |progress| {
        ivg_bake::adaptive::bake_adaptive(
            scene,
            settings,
            &adaptive,
            progress,
            &AtomicBool::new(false),
        )
    })?;
    let mut bake = ivg_bake::Bake {
        grids: baked.grids,
        surfaces: Vec::new(),
        report: baked.report,
    };
    let baker = Baker::new(scene, *settings)?;
    add_surfaces(&mut bake, &baker, scene, &AtomicBool::new(false))?;
    print!("{}", bake.report);
    let precision = if args.f16 {
        Precision::F16
    } else {
        Precision::F32
    };
    write_grids(
        &args.output,
        &bake.grids,
        &bake.surfaces,
        precision,
        &SceneStamp::of(scene),
    )
}

/// Bakes the surfaces `scene` asks for ([`ivg_bake::surface`]) with a
/// progress bar of sample points, into `bake`.
fn add_surfaces(
    bake: &mut ivg_bake::Bake,
    baker: &Baker<'_>,
    scene: &ivg_scene::Scene,
    stop: &AtomicBool,
) -> Result<()> {
    if ivg_bake::surface::surface_objects(scene).is_empty() {
        return Ok(());
    }
    let start = Instant::now();
    let surfaces = with_progress_bar("surface points", |progress| {
        ivg_bake::surface::bake_surfaces(baker, scene, progress, &|| stop.load(Ordering::Relaxed))
    })?;
    bake.add_surfaces(surfaces, start.elapsed().as_secs_f64());
    Ok(())
}

/// The preset `--preset` names (`preview`, `production` or `balanced`, as
/// clap checks); `balanced` bakes production's light paths, with its own
/// path count ([`balanced_paths`]).
pub fn preset_named(name: &str) -> BakePreset {
    if name == "production" || name == "balanced" {
        BakePreset::Production
    } else {
        BakePreset::Preview
    }
}

/// The simplified scene and the settings the arguments and scene ask for.
fn prepare(args: &BakeArgs) -> Result<(ivg_scene::Scene, BakeSettings)> {
    let balanced = args.preset.as_deref() == Some("balanced");
    match (balanced, args.bias) {
        (false, Some(_)) => {
            bail!(
                "--bias is what --preset balanced chooses the path count from: give --preset balanced too"
            )
        }
        (true, None) => bail!(
            "--preset balanced needs --bias B, the bake's relative bias (0.0358 for 3.58%) as `ivg study` \
             measures it: a bake cannot measure its own bias"
        ),
        (true, Some(_)) if args.samples.is_some() => {
            bail!("--preset balanced chooses the path count itself: drop --samples or the preset")
        }
        _ => {}
    }
    let mut scene = crate::load_scene(args.scene.as_deref())?;
    if let Some(p) = &args.preset {
        scene.bake.preset = preset_named(p);
    }
    if let Some(f) = args.grid_filter {
        scene.bake.grid_filter = Some(f);
    }
    if let Some(r) = &args.relocation {
        scene.bake.relocation = Some(r == "on");
    }
    if let Some(e) = args.emissive_direct {
        scene.bake.emissive_direct = Some(e);
    }
    let (scene, simplified) = ivg_scene::simplify::simplify_scene(&scene);
    for s in &simplified {
        println!(
            "simplified `{}`: {} → {} triangles in {:.2} s (error {:.5})",
            s.object, s.source_triangles, s.triangles, s.seconds, s.error
        );
    }
    let mut settings = BakeSettings::from_config(&scene.bake);
    if let Some(n) = args.samples {
        settings.samples_per_vertex = n;
    }
    if let Some(b) = args.bounces {
        settings.max_bounces = b;
    }
    if let Some(s) = args.seed {
        settings.seed = s;
    }
    if let (true, Some(bias)) = (balanced, args.bias) {
        settings.samples_per_vertex = balanced_paths(&scene, &settings, bias)?;
    }
    Ok((scene, settings))
}

/// `--preset balanced`: the pilot bake, what it chose and why.
fn balanced_paths(scene: &ivg_scene::Scene, settings: &BakeSettings, bias: f64) -> Result<u32> {
    let start = Instant::now();
    let choice = ivg_bake::balanced::choose_balanced(scene, settings, bias)?;
    println!("{choice} (pilot {:.2} s)", start.elapsed().as_secs_f64());
    Ok(choice.paths)
}

/// Whether `file` is this shard, finished; a shard file of another bake is an error.
fn shard_already_done(file: &Path, header: &PartHeader) -> Result<bool> {
    if !file.exists() {
        return Ok(false);
    }
    let part = read_part(file)?;
    if let Some(m) = part.header.mismatch(header) {
        bail!(
            "{}: a shard of another bake ({m}, file vs this bake); delete it to bake again",
            file.display()
        );
    }
    Ok(part.header.shard == header.shard)
}

/// Writes the finished shard and says what it cost.
fn write_shard(
    file: &Path,
    header: &PartHeader,
    outcome: &PartOutcome,
    start: Instant,
) -> Result<()> {
    write_part(file, header, outcome.records.iter().map(|(t, s)| (*t, s)))?;
    let bytes = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
    println!(
        "shard {}: {} of {} vertices ({} resumed) in {:.2} s, {:.2} Mrays/s; wrote {} ({:.1} KiB)",
        header.shard,
        outcome.records.len(),
        header.total_vertices(),
        outcome.resumed,
        start.elapsed().as_secs_f64(),
        outcome.traced_rays as f64 / outcome.trace_seconds.max(1e-9) / 1e6,
        file.display(),
        bytes as f64 / 1024.0
    );
    Ok(())
}

/// Assembles the grids of a whole bake, prints the report and writes them.
fn finish_whole(
    output: &Path,
    scene: &ivg_scene::Scene,
    baker: &Baker<'_>,
    (header, outcome): (PartHeader, PartOutcome),
    start: Instant,
    stop: &AtomicBool,
) -> Result<()> {
    let samples = outcome.records.into_iter().map(|(_, s)| s).collect();
    let assembly = ivg_bake::assemble_grids(header.layouts, samples, &header.settings)?;
    let mut baked = ivg_bake::finish_bake(
        scene,
        baker,
        assembly,
        start.elapsed().as_secs_f64(),
        outcome.trace_seconds,
        outcome.traced_rays,
    );
    add_surfaces(&mut baked, baker, scene, stop)?;
    print!("{}", baked.report);
    let stamp = SceneStamp {
        origin: header.scene_origin,
        content_hash: Some(header.scene_hash),
    };
    write_grids(
        output,
        &baked.grids,
        &baked.surfaces,
        header.precision,
        &stamp,
    )
}

/// Writes the grid folder of `ivg bake` and `ivg merge`
/// ([`ivg_grid::write_bake_folder`]: one OpenEXR file per grid and per
/// surface bake) and lists it.
pub fn write_grids(
    output: &Path,
    grids: &[BakedGrid],
    surfaces: &[SurfaceBake],
    precision: Precision,
    scene: &SceneStamp,
) -> Result<()> {
    if grids.is_empty() && surfaces.is_empty() {
        println!("no object asks for a grid or a surface bake: nothing written");
        return Ok(());
    }
    for (path, bytes) in ivg_grid::write_bake_folder(output, grids, surfaces, precision, scene)? {
        println!(
            "wrote {} ({:.1} KiB)",
            path.display(),
            bytes as f64 / 1024.0
        );
    }
    Ok(())
}

/// Runs `work` with an indicatif bar (`unit`s done, elapsed, ETA) that it
/// drives through the progress callback it is given.
pub fn with_progress_bar<T>(
    unit: &str,
    work: impl FnOnce(&(dyn Fn(u64, u64) + Sync)) -> ivg_bake::Result<T>,
) -> Result<T> {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {unit}  {{elapsed_precise}} elapsed, ETA {{eta_precise}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let result = work(&progress);
    bar.finish_and_clear();
    Ok(result?)
}

/// Bakes `scene` with an indicatif bar (vertices done, elapsed, ETA); the one
/// progress display of `ivg bake` and `ivg report`.
pub fn bake_with_progress_bar(
    scene: &ivg_scene::Scene,
    settings: &BakeSettings,
) -> Result<ivg_bake::Bake> {
    with_progress_bar("vertices", |progress| {
        ivg_bake::bake_with_progress(scene, settings, progress, &AtomicBool::new(false))
    })
}
