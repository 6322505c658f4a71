//! Benchmark (not a test): a fixed-count bake against a bake to a target
//! error, side by side in one run — paths, time and the error measured by
//! the accuracy instrument at probe points (two-half reference, 95%
//! intervals), split into noise and bias with a second seed of each.
//!
//! ```text
//! cargo run --release -p ivg-bake --example adaptive_bench -- SCENE [--samples N]
//!     [--targets E1,E2,..] [--multipliers K1,K2,..] [--cap-factor C] [--probes P]
//!     [--reference-paths R] [--floors F1,F2,..] [--energy-weighted] [--replica-paths M] [--min-replicas K] [--bias B] [--no-split] [--no-controls]
//! ```
//!
//! `--floors` (each target is baked once per floor, per-vertex allocation),
//! `--energy-weighted` (once more with [`TargetAllocation::EnergyWeighted`]; only
//! that without `--floors`), `--replica-paths`, `--min-replicas` and `--bias` set
//! [`AdaptiveSettings::floor`], [`AdaptiveSettings::allocation`],
//! [`AdaptiveSettings::replica_paths`], [`AdaptiveSettings::min_replicas`] and
//! [`AdaptiveSettings::bias_fraction`]. After each adaptive bake comes a
//! control: a fixed-count bake with the same paths in all (its mean per
//! vertex), to tell the adaptive allocation apart from merely fewer paths.
//!
//! The targets default to multiples `K` (default 1, 2, 4) of the fixed
//! bake's own relative noise, measured from its replica errors over all
//! valid vertices and weighted as the instrument weights
//! (`sqrt(Σ se² / Σ |I|²)`): `K = 1` asks for the same noise, larger `K`
//! for more noise where the instrument's total error (mostly the basis's
//! bias) may still not tell the bakes apart. The adaptive cap is `C × N`
//! paths per vertex (default 4), so vertices noisier than the target may
//! get more than the fixed count and quieter ones fewer.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::Vec3;
use ivg_bake::accuracy::{Instrument, ProbeSet, ProbeSettings, grid_estimates};
use ivg_bake::adaptive::{AdaptiveSettings, TargetAllocation, bake_adaptive};
use ivg_bake::{Bake, BakeSettings};
use ivg_grid::{BakedGrid, Basis, Precision, VertexState};
use ivg_scene::Scene;

struct Args {
    scene: PathBuf,
    samples: Option<u32>,
    targets: Vec<f64>,
    multipliers: Vec<f64>,
    cap_factor: u32,
    probes: usize,
    reference_paths: u32,
    split: bool,
    controls: bool,
    floors: Vec<f64>,
    energy_weighted: bool,
    replica_paths: Option<u32>,
    min_replicas: Option<u32>,
    bias: Option<f64>,
}

fn parse() -> Result<Args, Box<dyn std::error::Error>> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        scene: PathBuf::new(),
        samples: None,
        targets: Vec::new(),
        multipliers: vec![1.0, 2.0, 4.0],
        cap_factor: 4,
        probes: 4096,
        reference_paths: 256,
        split: true,
        controls: true,
        floors: Vec::new(),
        energy_weighted: false,
        replica_paths: None,
        min_replicas: None,
        bias: None,
    };
    while let Some(arg) = it.next() {
        let mut value = || it.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--samples" => a.samples = Some(value()?.parse()?),
            "--targets" => a.targets = list(&value()?)?,
            "--multipliers" => a.multipliers = list(&value()?)?,
            "--cap-factor" => a.cap_factor = value()?.parse()?,
            "--probes" => a.probes = value()?.parse()?,
            "--reference-paths" => a.reference_paths = value()?.parse()?,
            "--no-split" => a.split = false,
            "--no-controls" => a.controls = false,
            "--floors" => a.floors = list(&value()?)?,
            "--energy-weighted" => a.energy_weighted = true,
            "--replica-paths" => a.replica_paths = Some(value()?.parse()?),
            "--min-replicas" => a.min_replicas = Some(value()?.parse()?),
            "--bias" => a.bias = Some(value()?.parse()?),
            _ if a.scene.as_os_str().is_empty() => a.scene = PathBuf::from(&arg),
            _ => return Err(format!("unexpected argument {arg}").into()),
        }
    }
    if a.scene.as_os_str().is_empty() {
        return Err("usage: adaptive_bench SCENE [--samples N] [--targets E,..] [--multipliers K,..] [--cap-factor C] [--probes P] [--reference-paths R] [--no-split]".into());
    }
    Ok(a)
}

fn list(text: &str) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    Ok(text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()?)
}

/// `sqrt(Σ se² / Σ |I|²)` over valid vertices and directions, and the median
/// per-vertex `sqrt(Σ_δ se²) / |I|`.
fn replica_noise(grids: &[BakedGrid]) -> (f64, f64) {
    let (mut se2, mut i2) = (0.0, 0.0);
    let mut per_vertex = Vec::new();
    for g in grids {
        for v in 0..g.irradiance.len() {
            if g.state[v] != VertexState::Valid {
                continue;
            }
            let s: f64 = g.std_error[v].iter().map(|&e| f64::from(e).powi(2)).sum();
            let m: f64 = (0..6)
                .map(|d| {
                    let dir = ivg_grid::grid::DIRECTIONS[d];
                    let along: f64 = (0..3)
                        .map(|c| {
                            let i = |e| g.irradiance[v][ivg_grid::grid::irradiance_index(d, c, e)];
                            f64::from(Vec3::new(i(0), i(1), i(2)).dot(dir))
                        })
                        .sum::<f64>()
                        / 3.0;
                    along * along
                })
                .sum();
            se2 += s;
            i2 += m;
            if m > 0.0 {
                per_vertex.push((s / m).sqrt());
            }
        }
    }
    per_vertex.sort_by(f64::total_cmp);
    let median = per_vertex.get(per_vertex.len() / 2).copied().unwrap_or(0.0);
    ((se2 / i2.max(f64::MIN_POSITIVE)).sqrt(), median)
}

struct Row {
    name: String,
    /// Each seed's bake, wall seconds and CPU seconds.
    bakes: Vec<(Bake, f64, f64)>,
}

/// The CPU model, from `/proc/cpuinfo` where there is one.
fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// CPU seconds (user + system) of this process so far, from
/// `/proc/self/stat` (0 where there is none): on a shared machine a fairer
/// clock than the wall.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised name: state is field 3, utime 14, stime 15.
    let Some(rest) = stat.rsplit(')').next() else {
        return 0.0;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn estimates(
    scene: &Scene,
    probes: &ProbeSet,
    b: &Bake,
) -> Result<Vec<Vec3>, Box<dyn std::error::Error>> {
    Ok(grid_estimates(
        scene,
        &b.grids,
        &probes.probes,
        Basis::DEFAULT,
        Precision::F32,
    )?)
}

fn timed(
    f: impl FnOnce() -> ivg_bake::Result<Bake>,
) -> Result<(Bake, f64, f64), Box<dyn std::error::Error>> {
    let (start, cpu) = (Instant::now(), cpu_seconds());
    let b = f()?;
    Ok((b, start.elapsed().as_secs_f64(), cpu_seconds() - cpu))
}

fn print_row(
    row: &Row,
    scene: &Scene,
    probes: &ProbeSet,
) -> Result<f64, Box<dyn std::error::Error>> {
    let (first, seconds, cpu) = &row.bakes[0];
    let a = estimates(scene, probes, first)?;
    let (noise, median) = replica_noise(&first.grids);
    let paths = first.report.paths;
    let vertices: usize = first.grids.iter().map(|g| g.irradiance.len()).sum();
    let spread = match &first.report.adaptive {
        Some(r) => format!("{}/{}/{}", r.min_paths, r.median_paths, r.max_paths),
        None => {
            let n = paths / vertices.max(1) as u64;
            format!("{n}/{n}/{n}")
        }
    };
    println!(
        "{:<22} {:>12} {:>12} {:>20} {:>8.2} {:>8.2} {:>8.4} {:>8.4}  {}",
        row.name,
        paths,
        first.report.rays,
        spread,
        seconds,
        cpu,
        noise,
        median,
        probes.reference.error(&a)?
    );
    if let Some((second, _, _)) = row.bakes.get(1) {
        let b = estimates(scene, probes, second)?;
        let split = probes.reference.split(&a, &b)?;
        println!(
            "{:<22} instrument split (second seed): total {}, noise {}, bias {}",
            "", split.total, split.noise, split.bias
        );
    }
    Ok(*cpu)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse()?;
    let full = ivg_scene::load(&args.scene)?;
    let (scene, _) = ivg_scene::simplify::simplify_scene(&full);
    let mut settings = BakeSettings::from_config(&scene.bake);
    if let Some(n) = args.samples {
        settings.samples_per_vertex = n;
    }
    let n = settings.samples_per_vertex;
    println!(
        "{}: {}, {} thread(s), {} samples/vertex fixed, ≤ {} bounces",
        args.scene.display(),
        cpu_name(),
        rayon::current_num_threads(),
        n,
        settings.max_bounces
    );
    let start = Instant::now();
    let probes = Instrument::new(&full, &settings)?.probe_set(&ProbeSettings {
        count: args.probes,
        paths_per_half: args.reference_paths,
        ..ProbeSettings::standard()
    })?;
    println!(
        "reference: {} probes × 2 × {} paths on the full geometry in {:.1} s; its own noise {}",
        args.probes,
        args.reference_paths,
        start.elapsed().as_secs_f64(),
        probes.reference.self_noise()?
    );
    let seeds = if args.split { 2 } else { 1 };
    let no_cancel = AtomicBool::new(false);
    let mut fixed = Row {
        name: format!("fixed {n}"),
        bakes: Vec::new(),
    };
    for s in 0..seeds {
        let st = BakeSettings {
            seed: settings.seed + s,
            ..settings
        };
        fixed.bakes.push(timed(|| {
            ivg_bake::bake_with_progress(&scene, &st, &|_, _| {}, &no_cancel)
        })?);
    }
    let (fixed_noise, _) = replica_noise(&fixed.bakes[0].0.grids);
    let targets: Vec<f64> = if args.targets.is_empty() {
        args.multipliers.iter().map(|k| k * fixed_noise).collect()
    } else {
        args.targets.clone()
    };
    let capped = BakeSettings {
        samples_per_vertex: n.saturating_mul(args.cap_factor.max(1)),
        ..settings
    };
    let mut rows = Vec::new();
    let floors = if args.floors.is_empty() && !args.energy_weighted {
        vec![AdaptiveSettings::new(1.0, n).floor]
    } else {
        args.floors.clone()
    };
    let mut variants: Vec<(TargetAllocation, f64)> = floors
        .iter()
        .map(|&f| (TargetAllocation::PerVertex, f))
        .collect();
    if args.energy_weighted {
        variants.push((TargetAllocation::EnergyWeighted, 0.0));
    }
    let runs = targets
        .iter()
        .flat_map(|&t| variants.iter().map(move |&(a, f)| (t, a, f)));
    for (target, allocation, floor) in runs {
        let mut adaptive = AdaptiveSettings::new(target, n);
        adaptive.allocation = allocation;
        adaptive.floor = floor;
        adaptive.bias_fraction = args.bias.unwrap_or(adaptive.bias_fraction);
        adaptive.replica_paths = args.replica_paths.unwrap_or(adaptive.replica_paths);
        adaptive.min_replicas = args.min_replicas.unwrap_or(adaptive.min_replicas);
        let name = match allocation {
            TargetAllocation::PerVertex => format!("target {target:.4} floor {floor}"),
            TargetAllocation::EnergyWeighted => format!("target {target:.4} energy"),
        };
        let mut row = Row {
            name,
            bakes: Vec::new(),
        };
        for s in 0..seeds {
            let st = BakeSettings {
                seed: capped.seed + s,
                ..capped
            };
            row.bakes.push(timed(|| {
                bake_adaptive(&scene, &st, &adaptive, &|_, _| {}, &no_cancel)
            })?);
        }
        let vertices: u64 = row.bakes[0]
            .0
            .grids
            .iter()
            .map(|g| g.irradiance.len() as u64)
            .sum();
        let same = (row.bakes[0].0.report.paths / vertices.max(1)).max(2) as u32;
        rows.push(row);
        if args.controls {
            let mut control = Row {
                name: format!("fixed {same} (control)"),
                bakes: Vec::new(),
            };
            for s in 0..seeds {
                let st = BakeSettings {
                    samples_per_vertex: same,
                    seed: settings.seed + s,
                    ..settings
                };
                control.bakes.push(timed(|| {
                    ivg_bake::bake_with_progress(&scene, &st, &|_, _| {}, &no_cancel)
                })?);
            }
            rows.push(control);
        }
    }
    println!(
        "\n{:<22} {:>12} {:>12} {:>20} {:>8} {:>8} {:>8} {:>8}  error at the probes (instrument, 95%)",
        "bake", "paths", "rays", "paths/vertex min/med/max", "wall s", "cpu s", "noise", "median"
    );
    let tf = print_row(&fixed, &scene, &probes)?;
    for row in &rows {
        let ta = print_row(row, &scene, &probes)?;
        println!(
            "{:<22} cpu time / fixed {:.3}, paths / fixed {:.3}",
            "",
            ta / tf,
            row.bakes[0].0.report.paths as f64 / fixed.bakes[0].0.report.paths as f64
        );
    }
    println!(
        "(noise: replica estimate over valid vertices, weighted by |I|²; median: per vertex; the fixed bake's noise is {fixed_noise:.4})"
    );
    for row in rows
        .iter()
        .filter(|r| r.bakes[0].0.report.adaptive.is_some())
    {
        print!("\n{} bake report:\n{}", row.name, row.bakes[0].0.report);
    }
    Ok(())
}
