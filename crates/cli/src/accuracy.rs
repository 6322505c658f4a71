//! `ivg accuracy`: how right a folder of baked grids and surface bakes is,
//! per object and overall, by the noise-free instrument
//! ([`ivg_bake::accuracy`]).
//!
//! The reference is traced with the light paths of the bake (the scene's
//! preset and bounce cap, or `--preset` / `--bounces` as given to `ivg
//! bake`): grids of 16 bounces against a reference of 4 would count the
//! missing bounces as the grids' error.
//!
//! Probes lie on the full geometry (the truth), at least `--min-probes` on
//! every object that has or reads a grid, drawn by area within it; the
//! reference irradiance at each is path-traced in two independent halves,
//! and each probe reads the folder as the renderer does (its object's
//! surface bake where it has one, at the point of the simplified mesh it
//! lies on, [`ivg_bake::surface::lookup`]; else its own grid, or the 3D
//! grid that encloses it, in the grids' default basis). The
//! overall figure weighs each object by its area share; each object's figure
//! is the relative RMS error over its own probes; both with 95% intervals.
//!
//! JSON (`--json FILE`), errors as fractions, `error` the relative RMS,
//! `low`/`high` its 95% interval:
//!
//! ```text
//! {"scene": "...", "overall": {"error", "low", "high", "probes"},
//!  "scans": {...} or null, "room": {...} or null,
//!  "objects": [{"name", "scan", "probes", "error", "low", "high"}, ...]}
//! ```
//!
//! `--probes-csv FILE`: one row per probe, `object, x, y, z, nx, ny, nz,
//! reference_1, reference_2, estimate, surface_offset` (position and
//! shading normal in the scene frame; the two reference halves and the
//! estimate as the mean over RGB; for a probe on a surface-baked object the
//! signed distance along its normal to the simplified mesh it reads, empty
//! otherwise), so that where an object's error sits can be plotted.
//!
//! `scans` are the objects lit by a 3D grid or a surface bake (statues,
//! props), `room` those
//! lit by their own 2D grid (walls, floors), each area-weighted
//! ([`ivg_bake::accuracy::errors_by_object`]). [`object_table`] is the same
//! table for `ivg study` and `ivg report`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use ivg_bake::BakeSettings;
use ivg_bake::accuracy::{
    ErrorsByObject, Instrument, ProbeSettings, RelativeError, errors_by_object,
};
use ivg_bake::surface::lookup::{surface_estimates, surface_offsets};
use ivg_grid::{Basis, Precision, SceneStamp};
use serde::Serialize;

/// `ivg accuracy` arguments.
#[derive(Args, Debug)]
pub struct AccuracyArgs {
    /// The scene the grids were baked for (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// The folder of grid files (`ivg bake`, `ivg merge` or the viewer's cache).
    #[arg(long)]
    pub grids: PathBuf,
    /// Probes drawn by area over everything the grids light.
    #[arg(long, default_value_t = 4096)]
    pub probes: usize,
    /// Probes at least on every object that has or reads a grid.
    #[arg(long, default_value_t = 512)]
    pub min_probes: usize,
    /// Reference paths per probe in each of the two halves.
    #[arg(long, default_value_t = 256)]
    pub probe_paths: u32,
    /// Seed of the probes and their reference.
    #[arg(long, default_value_t = ProbeSettings::standard().seed)]
    pub seed: u64,
    /// The preset the grids were baked with, when not the scene's (`ivg bake
    /// --preset`): the reference follows its light paths (bounces).
    #[arg(long, value_parser = ["preview", "production"])]
    pub preset: Option<String>,
    /// The bounce cap the grids were baked with, when not the preset's
    /// (`ivg bake --bounces`).
    #[arg(long)]
    pub bounces: Option<u32>,
    /// Reconstruction basis (default: each grid's own, as the renderer draws it).
    #[arg(long)]
    pub basis: Option<Basis>,
    /// Also write the figures as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also write every probe as a CSV row to this file (module doc): where
    /// an object's error sits.
    #[arg(long, value_name = "FILE")]
    pub probes_csv: Option<PathBuf>,
}

/// One figure in the JSON file.
#[derive(Serialize)]
struct Figure {
    error: f64,
    low: f64,
    high: f64,
    probes: usize,
}

/// One object's figure in the JSON file.
#[derive(Serialize)]
struct ObjectFigure {
    name: String,
    /// Lit by a 3D grid (a scan or prop) rather than its own 2D grid.
    scan: bool,
    probes: usize,
    error: f64,
    low: f64,
    high: f64,
}

/// The JSON file (module doc).
#[derive(Serialize)]
struct Report {
    scene: String,
    overall: Figure,
    /// Over the objects lit by 3D grids (null without one).
    scans: Option<Figure>,
    /// Over the objects lit by their own 2D grid (null without one).
    room: Option<Figure>,
    objects: Vec<ObjectFigure>,
}

fn figure(e: &RelativeError) -> Figure {
    let [low, high] = e.rms_ci();
    Figure {
        error: e.rms(),
        low,
        high,
        probes: e.count,
    }
}

/// Measures the grids in `args.grids` against the scene (module doc).
pub fn run(args: AccuracyArgs) -> Result<()> {
    if args.probes == 0 {
        bail!("--probes 0: the instrument needs at least one probe point");
    }
    if args.probe_paths == 0 {
        bail!("--probe-paths 0: each probe needs at least one reference path per half");
    }
    let full = crate::load_scene(args.scene.as_deref())?;
    let (simplified, _) = ivg_scene::simplify::simplify_scene(&full);
    let stamp = SceneStamp::of(&simplified);
    let grids = ivg_grid::read_grid_folder(&args.grids, &stamp)
        .with_context(|| format!("reading the grids in {}", args.grids.display()))?;
    let surfaces = ivg_grid::read_surface_folder(&args.grids, &stamp)
        .with_context(|| format!("reading the surface bakes in {}", args.grids.display()))?;
    let basis = args
        .basis
        .unwrap_or_else(|| grids.first().map_or(Basis::DEFAULT, Basis::default_for));
    // The reference follows the light paths the grids were baked with.
    let mut config = full.bake.clone();
    if let Some(p) = &args.preset {
        config.preset = crate::bake::preset_named(p);
    }
    let mut settings = BakeSettings::from_config(&config);
    if let Some(b) = args.bounces {
        settings.max_bounces = b;
    }
    let instrument = Instrument::new(&full, &settings)?;
    let probe_settings = ProbeSettings {
        count: args.probes,
        seed: args.seed,
        paths_per_half: args.probe_paths,
        visible_from: None,
        min_per_object: args.min_probes,
    };
    let set = crate::bake::with_progress_bar("probe halves", |progress| {
        instrument.probe_set_with_progress(&probe_settings, progress)
    })?;
    let mut estimates =
        ivg_grid::grid_estimates(&full, &grids, &set.probes, basis, Precision::F32)?;
    surface_estimates(
        &simplified,
        &surfaces,
        &set.probes,
        Precision::F32,
        &mut estimates,
    )?;
    let errors = errors_by_object(&full, &set, &estimates)?;
    let report = Report {
        scene: full.name.clone(),
        overall: figure(&errors.overall),
        scans: errors.scans.as_ref().map(figure),
        room: errors.room.as_ref().map(figure),
        objects: errors
            .objects
            .iter()
            .map(|o| {
                let f = figure(&o.error);
                ObjectFigure {
                    name: o.name.clone(),
                    scan: o.scan,
                    probes: f.probes,
                    error: f.error,
                    low: f.low,
                    high: f.high,
                }
            })
            .collect(),
    };
    print_table(&report.scene, &errors, basis, set.seconds);
    println!(
        "reference: up to {} bounces, as the grids were baked (give --preset or --bounces \
         when the bake overrode the scene's)",
        settings.max_bounces
    );
    if let Some(path) = &args.probes_csv {
        let offsets = surface_offsets(&simplified, &surfaces, &set.probes)?;
        let text = probes_csv(&full, &set, &estimates, &offsets);
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// One CSV row per probe (module doc), irradiance as the mean over RGB.
fn probes_csv(
    scene: &ivg_scene::Scene,
    set: &ivg_bake::accuracy::ProbeSet,
    estimates: &[glam::Vec3],
    offsets: &[Option<f32>],
) -> String {
    let mut out =
        String::from("object,x,y,z,nx,ny,nz,reference_1,reference_2,estimate,surface_offset\n");
    let r = &set.reference;
    for (i, p) in set.probes.iter().enumerate() {
        let mean = |v: glam::Vec3| v.element_sum() / 3.0;
        out += &format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            scene.objects[p.object].name.replace([',', '\n'], " "),
            p.point.x,
            p.point.y,
            p.point.z,
            p.normal.x,
            p.normal.y,
            p.normal.z,
            mean(r.first[i]),
            mean(r.second[i]),
            mean(estimates[i]),
            offsets[i].map_or(String::new(), |d| d.to_string())
        );
    }
    out
}

/// The per-object table, the two groups, the overall figure and the worst
/// object.
fn print_table(scene: &str, errors: &ErrorsByObject, basis: Basis, seconds: f64) {
    println!(
        "accuracy of the grids of `{scene}` (basis {basis}; noise-corrected relative RMS error of \
         the indirect irradiance, 95% intervals; reference traced in {seconds:.1} s):"
    );
    print!("{}", object_table(errors, "  "));
    if let Some(worst) = errors.worst() {
        println!("worst object: `{}`, {}", worst.name, worst.error);
    }
}

/// The per-object rows, then the scans, the room and the overall figure,
/// each line starting with `indent`.
pub fn object_table(errors: &ErrorsByObject, indent: &str) -> String {
    let names = errors.objects.iter().map(|o| o.name.as_str());
    let groups = errors.groups().map(|(name, _)| name);
    let w = names
        .chain(groups)
        .map(|n| n.chars().count())
        .fold(28, usize::max);
    let mut s = format!("{indent}{:<w$} {:>7}  error\n", "object", "probes");
    let mut row = |name: &str, e: &RelativeError| {
        s += &format!("{indent}{name:<w$} {:>7}  {e}\n", e.count);
    };
    for o in &errors.objects {
        row(&o.name, &o.error);
    }
    for (name, e) in errors.groups() {
        if let Some(e) = e {
            row(name, e);
        }
    }
    s
}

/// A Markdown table: one row per `(label, errors)`, one column per object
/// (those of the first row: every row measures the same probes), then the
/// scans, the room and overall where any row has them. Empty without rows.
pub fn markdown_table(label: &str, rows: &[(String, &ErrorsByObject)]) -> String {
    let Some((_, first)) = rows.first() else {
        return String::new();
    };
    let names: Vec<&str> = first.objects.iter().map(|o| o.name.as_str()).collect();
    // The groups (by position in `groups()`) that any row has.
    let groups: Vec<(usize, &str)> = (0..3)
        .filter(|&g| rows.iter().any(|(_, e)| e.groups()[g].1.is_some()))
        .map(|g| (g, first.groups()[g].0))
        .collect();
    let mut s = format!("| {label} |");
    for name in names.iter().copied().chain(groups.iter().map(|g| g.1)) {
        s += &format!(" {name} |");
    }
    s += &format!("\n|---|{}\n", "---|".repeat(names.len() + groups.len()));
    for (row, errors) in rows {
        s += &format!("| {row} |");
        for name in &names {
            let e = errors.objects.iter().find(|o| o.name == *name);
            s += &format!(
                " {} |",
                e.map_or("no probe".into(), |o| o.error.to_string())
            );
        }
        for &(g, _) in &groups {
            let e = errors.groups()[g].1;
            s += &format!(" {} |", e.map_or("–".into(), ToString::to_string));
        }
        s.push('\n');
    }
    s
}
