//! Why a grid can miss a surface's light: how fast the irradiance at a
//! surface point changes along its normal, measured in the grid's cells.
//!
//! ```text
//! cargo run --release -p ivg-bake --example surface_falloff -- SCENE [PATHS] [PROBES] [REF]
//! ```
//!
//! Bakes `SCENE` with `PATHS` paths per vertex, places `PROBES` probes on
//! the gridded surfaces with the accuracy instrument (`REF` reference paths
//! per half) and sorts them by the grid lookup's ratio to the reference:
//! under-lit (below 0.85), within 15%, over-lit (above 1.15). Per group it
//! prints the median and the 10% and 90% quantiles of
//!
//! ```text
//! E(p + k·cell·n, n) / E(p, n)    k = 0.25, 0.5, 1   (cell: the grid's smallest edge)
//! E₀(p, n) / E(p, n)              E₀: light seen directly (no bounce), i.e. emitters
//! ```
//!
//! each path-traced from `REF` cosine-distributed directions with its own
//! stream. Grid vertices that light a surface lie up to a cell in front of
//! it; where `E` has fallen far within that distance (an emitter near the
//! surface's tangent plane), no lookup of those vertices can return `E(p)`.

use glam::Vec3;
use ivg_bake::accuracy::{Instrument, Probe, ProbeSettings, grid_estimates};
use ivg_bake::sampling::{Rng, SphereSequence, cosine_hemisphere};
use ivg_bake::{BakeSettings, PathParams, PathTracer, TraceStats, bake};
use ivg_grid::{Basis, Precision};
use ivg_testdata::example::ExampleArgs;
use rayon::prelude::*;

/// Offsets along the normal, in cells.
const STEPS: [f32; 3] = [0.25, 0.5, 1.0];

/// Mean RGB irradiance at `p` for normal `n` from `m` cosine-distributed paths.
fn irradiance(tracer: &PathTracer, params: &PathParams, p: Vec3, n: Vec3, m: u32, i: u64) -> f64 {
    let mut rng = Rng::for_item(17, 0, i);
    let seq = SphereSequence::new(&mut rng);
    let mut stats = TraceStats::default();
    let origin = p + n * 1e-4;
    let sum: f64 = (0..m)
        .map(|j| {
            let u = seq.point(j);
            let (l, _) = tracer.incoming(
                origin,
                cosine_hemisphere(n, u.x, u.y),
                params,
                &mut rng,
                &mut stats,
            );
            f64::from(l.element_sum()) / 3.0
        })
        .sum();
    sum * std::f64::consts::PI / f64::from(m)
}

/// `[E(p + k·cell·n)/E(p) for k in STEPS, E₀/E]` at one probe.
fn falloff(
    tracer: &PathTracer,
    params: &PathParams,
    probe: &Probe,
    cell: f32,
    m: u32,
    i: u64,
) -> [f64; 4] {
    let (p, n) = (probe.point, probe.normal);
    let here = irradiance(tracer, params, p, n, m, i).max(1e-12);
    let direct = PathParams {
        max_bounces: 0,
        ..*params
    };
    let mut out = [0.0; 4];
    for (o, k) in out.iter_mut().zip(STEPS) {
        *o = irradiance(tracer, params, p + n * (k * cell), n, m, i) / here;
    }
    out[3] = irradiance(tracer, &direct, p, n, m, i) / here;
    out
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = ExampleArgs::from_env();
    let scene =
        ivg_scene::load(args.scene("usage: surface_falloff SCENE [PATHS] [PROBES] [REF]")?)?;
    let settings = BakeSettings {
        samples_per_vertex: args.number(2, 1024),
        seed: 1,
        ..BakeSettings::from_config(&scene.bake)
    };
    let reference: u32 = args.number(4, 256);
    let baked = bake(&scene, &settings)?;
    let cell = baked
        .grids
        .iter()
        .map(|g| g.layout.min_cell())
        .fold(f32::INFINITY, f32::min);
    let probes = Instrument::new(&scene, &settings)?.probe_set(&ProbeSettings {
        count: args.number(3, 1024),
        paths_per_half: reference,
        ..ProbeSettings::standard()
    })?;
    let estimates = grid_estimates(
        &scene,
        &baked.grids,
        &probes.probes,
        Basis::DEFAULT,
        Precision::F32,
    )?;
    let truth = probes.reference.mean();
    let tracer = PathTracer::new(&scene)?;
    let params = PathParams {
        max_bounces: settings.max_bounces,
        rr_start_bounce: settings.rr_start_bounce,
        environment: settings.environment,
    };
    let rows: Vec<(f64, [f64; 4])> = probes
        .probes
        .par_iter()
        .enumerate()
        .map(|(i, probe)| {
            let ratio = f64::from(estimates[i].element_sum())
                / f64::from(truth[i].element_sum()).max(1e-12);
            (
                ratio,
                falloff(&tracer, &params, probe, cell, reference, i as u64),
            )
        })
        .collect();
    println!(
        "{}: smallest cell {cell:.3}, {} probes",
        scene.name,
        rows.len()
    );
    println!("median [10%, 90%] over each group's probes");
    println!(
        "{:<20} {:>6}  {:<18} {:<18} {:<18} E₀/E (light seen directly)",
        "lookup / reference",
        "probes",
        "E(p+¼cell·n)/E(p)",
        "E(p+½cell·n)/E(p)",
        "E(p+cell·n)/E(p)"
    );
    for (name, lo, hi) in [
        ("under-lit (< 0.85)", 0.0, 0.85),
        ("within 15%", 0.85, 1.15),
        ("over-lit (> 1.15)", 1.15, f64::INFINITY),
    ] {
        let group: Vec<&[f64; 4]> = rows
            .iter()
            .filter(|(r, _)| (lo..hi).contains(r))
            .map(|(_, f)| f)
            .collect();
        let quantile = |j: usize, q: f64| {
            let mut v: Vec<f64> = group.iter().map(|f| f[j]).collect();
            v.sort_by(f64::total_cmp);
            let i = ((v.len() as f64 - 1.0) * q).round() as usize;
            v.get(i).copied().unwrap_or(f64::NAN)
        };
        let spread = |j: usize| {
            format!(
                "{:.2} [{:.2}, {:.2}]",
                quantile(j, 0.5),
                quantile(j, 0.1),
                quantile(j, 0.9)
            )
        };
        println!(
            "{name:<20} {:>6}  {:<18} {:<18} {:<18} {}",
            group.len(),
            spread(0),
            spread(1),
            spread(2),
            spread(3)
        );
    }
    Ok(())
}
