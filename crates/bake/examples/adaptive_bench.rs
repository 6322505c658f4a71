//! Benchmark (not a test): a fixed-count bake against a bake to a target
//! error, side by side in one run — paths, time and the error measured by
//! the accuracy instrument at probe points (two-half reference, 95%
//! intervals), split into noise and bias with a second seed of each.
//!
//! ```text
//! cargo run --release -p ivg-bake --example adaptive_bench -- SCENE [--samples N]
//!     [--target E] [--cap-factor C] [--probes P] [--reference-paths R] [--no-split]
//! ```
//!
//! The target defaults to the fixed bake's own relative noise, measured
//! from its replica errors over all valid vertices and weighted as the
//! instrument weights (`sqrt(Σ se² / Σ |I|²)`); the adaptive cap is `C × N`
//! paths per vertex (default 4), so vertices noisier than the target may
//! get more than the fixed count and quieter ones fewer.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::Vec3;
use ivg_bake::accuracy::{Instrument, ProbeSet, ProbeSettings, grid_estimates};
use ivg_bake::adaptive::{AdaptiveSettings, bake_adaptive};
use ivg_bake::{Bake, BakeSettings, BakedGrid, Basis, Precision, VertexState, bake};
use ivg_scene::Scene;

struct Args {
    scene: PathBuf,
    samples: Option<u32>,
    target: Option<f64>,
    cap_factor: u32,
    probes: usize,
    reference_paths: u32,
    split: bool,
}

fn parse() -> Result<Args, Box<dyn std::error::Error>> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        scene: PathBuf::new(),
        samples: None,
        target: None,
        cap_factor: 4,
        probes: 4096,
        reference_paths: 256,
        split: true,
    };
    while let Some(arg) = it.next() {
        let mut value = || it.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--samples" => a.samples = Some(value()?.parse()?),
            "--target" => a.target = Some(value()?.parse()?),
            "--cap-factor" => a.cap_factor = value()?.parse()?,
            "--probes" => a.probes = value()?.parse()?,
            "--reference-paths" => a.reference_paths = value()?.parse()?,
            "--no-split" => a.split = false,
            _ if a.scene.as_os_str().is_empty() => a.scene = PathBuf::from(&arg),
            _ => return Err(format!("unexpected argument {arg}").into()),
        }
    }
    if a.scene.as_os_str().is_empty() {
        return Err("usage: adaptive_bench SCENE [--samples N] [--target E] [--cap-factor C] [--probes P] [--reference-paths R] [--no-split]".into());
    }
    Ok(a)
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
                    let dir = ivg_bake::grid::DIRECTIONS[d];
                    let along: f64 = (0..3)
                        .map(|c| {
                            let i = |e| g.irradiance[v][ivg_bake::grid::irradiance_index(d, c, e)];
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
    bakes: Vec<(Bake, f64)>,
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
) -> Result<(Bake, f64), Box<dyn std::error::Error>> {
    let start = Instant::now();
    let b = f()?;
    Ok((b, start.elapsed().as_secs_f64()))
}

fn print_row(
    row: &Row,
    scene: &Scene,
    probes: &ProbeSet,
) -> Result<f64, Box<dyn std::error::Error>> {
    let (first, seconds) = &row.bakes[0];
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
        "{:<22} {:>12} {:>20} {:>9.2} {:>9.4} {:>9.4}  {}",
        row.name,
        paths,
        spread,
        seconds,
        noise,
        median,
        probes.reference.error(&a)?
    );
    if let Some((second, _)) = row.bakes.get(1) {
        let b = estimates(scene, probes, second)?;
        let split = probes.reference.split(&a, &b)?;
        println!(
            "{:<22} instrument split (second seed): total {}, noise {}, bias {}",
            "", split.total, split.noise, split.bias
        );
    }
    Ok(*seconds)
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
        "{}: {} thread(s), {} samples/vertex fixed, ≤ {} bounces",
        args.scene.display(),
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
        fixed
            .bakes
            .push(timed(|| bake(&scene, &st, &|_, _| {}, &no_cancel))?);
    }
    let (fixed_noise, _) = replica_noise(&fixed.bakes[0].0.grids);
    let target = args.target.unwrap_or(fixed_noise);
    let capped = BakeSettings {
        samples_per_vertex: n.saturating_mul(args.cap_factor.max(1)),
        ..settings
    };
    let adaptive = AdaptiveSettings::new(target, n);
    let mut adapt = Row {
        name: format!("target {target:.4}"),
        bakes: Vec::new(),
    };
    for s in 0..seeds {
        let st = BakeSettings {
            seed: capped.seed + s,
            ..capped
        };
        adapt.bakes.push(timed(|| {
            bake_adaptive(&scene, &st, &adaptive, &|_, _| {}, &no_cancel)
        })?);
    }
    println!(
        "\n{:<22} {:>12} {:>20} {:>9} {:>9} {:>9}  error at the probes (instrument, 95%)",
        "bake", "paths", "paths/vertex min/med/max", "seconds", "noise", "median"
    );
    let tf = print_row(&fixed, &scene, &probes)?;
    let ta = print_row(&adapt, &scene, &probes)?;
    println!(
        "\ntime adaptive / fixed: {:.3}; paths adaptive / fixed: {:.3}",
        ta / tf,
        adapt.bakes[0].0.report.paths as f64 / fixed.bakes[0].0.report.paths as f64
    );
    println!("(noise: replica estimate over valid vertices, weighted by |I|²; median: per vertex)");
    print!("\nadaptive bake report:\n{}", adapt.bakes[0].0.report);
    Ok(())
}
