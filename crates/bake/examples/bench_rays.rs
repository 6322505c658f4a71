//! Benchmark (not a test): rays per second of the whole baker against raw
//! obvhs traversal of comparable rays, measured side by side in one run.
//!
//! ```text
//! cargo run --release -p ivg-bake --example bench_rays -- [SAMPLES] [SUBDIVISIONS]
//! ```
//!
//! Scene: a tessellated room (walls facing inward), an icosphere statue with
//! a 3D grid, a ceiling lamp (emissive), a spot light and a dim sky. Rays of
//! the raw runs are the bake's own first segments (grid vertices × uniform
//! sphere directions), traced (1) by obvhs's `ray_traverse` with its own
//! Möller–Trumbore test, (2) by [`Tracer::closest_hit`] (same traversal,
//! watertight test, barycentrics) and (3) as occlusion queries.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use common::*;
use glam::Vec3;
use ivg_bake::sampling::{Rng, SphereSequence};
use ivg_bake::trace::Tracer;
use ivg_bake::{BakeSettings, bake};
use ivg_scene::{GridSpec, LightKind};
use rayon::prelude::*;

fn main() {
    let mut args = std::env::args().skip(1);
    let samples: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(256);
    let subdivisions: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);

    let room = box_mesh(
        Vec3::new(-3.0, 0.0, -3.0),
        Vec3::new(3.0, 3.0, 3.0),
        16,
        true,
    );
    let statue = icosphere(Vec3::new(0.0, 1.0, 0.0), 0.8, subdivisions, false);
    let lamp = box_mesh(
        Vec3::new(-0.4, 2.9, -0.4),
        Vec3::new(0.4, 2.95, 0.4),
        1,
        false,
    );
    let mut spot = point_light(Vec3::new(2.0, 2.5, 2.0), 60.0);
    spot.kind = LightKind::Spot {
        inner_cone_angle: 0.3,
        outer_cone_angle: 0.5,
    };
    spot.direction = (Vec3::new(0.0, 1.0, 0.0) - spot.position).normalize();
    let grid = GridSpec::Volume {
        resolution: [12, 12, 12],
        margin: 0.4,
    };
    let s = scene(
        vec![
            object("room", room, 0, None),
            object("statue", statue, 0, Some(grid)),
            object("lamp", lamp, 1, None),
        ],
        vec![
            diffuse(Vec3::splat(0.7)),
            emissive(Vec3::splat(0.5), Vec3::splat(20.0)),
        ],
        vec![spot],
    );
    let settings = BakeSettings {
        samples_per_vertex: samples,
        environment: Vec3::splat(0.05),
        ..BakeSettings::preview()
    };
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    println!(
        "CPU: {cpu}; {} rayon threads; {} triangles; {} samples/vertex",
        rayon::current_num_threads(),
        s.triangle_count(),
        samples
    );

    let out = bake(&s, &settings, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let r = &out.report;
    println!(
        "baker:        {:>8.2} Mrays/s  ({} rays, {} paths, {:.2} s, {:.1} rays/path)",
        r.rays_per_second / 1e6,
        r.rays,
        r.paths,
        r.seconds,
        r.rays as f64 / r.paths as f64
    );

    let tracer = Tracer::new(&s).unwrap();
    let points = out.grids[0].layout.positions();
    let rays: Vec<(Vec3, Vec3)> = points
        .iter()
        .enumerate()
        .flat_map(|(v, &p)| {
            let mut rng = Rng::for_item(7, 0, v as u64);
            let seq = SphereSequence::new(&mut rng);
            (0..samples)
                .map(move |i| (p, seq.direction(i)))
                .collect::<Vec<_>>()
        })
        .collect();
    let time = |f: &(dyn Fn(&(Vec3, Vec3)) -> bool + Sync)| {
        let t = Instant::now();
        let hits = rays.par_iter().filter(|r| f(r)).count();
        (rays.len() as f64 / t.elapsed().as_secs_f64(), hits)
    };
    let (raw, raw_hits) = time(&|&(o, d)| tracer.raw_obvhs_hit(o, d, f32::INFINITY).is_some());
    let (ours, our_hits) = time(&|&(o, d)| tracer.closest_hit(o, d, f32::INFINITY).is_some());
    let (occ, occ_hits) = time(&|&(o, d)| tracer.occluded(o, d, f32::INFINITY));
    println!(
        "raw obvhs:    {:>8.2} Mrays/s  (closest hit, obvhs Möller–Trumbore, {} of {} hit)",
        raw / 1e6,
        raw_hits,
        rays.len()
    );
    println!(
        "Tracer hit:   {:>8.2} Mrays/s  (closest hit, watertight + barycentrics, {our_hits} hit)",
        ours / 1e6
    );
    println!(
        "Tracer occl.: {:>8.2} Mrays/s  (any hit, {occ_hits} hit)",
        occ / 1e6
    );
    println!(
        "ratios: baker / raw obvhs = {:.2}, watertight / raw obvhs = {:.2}",
        r.rays_per_second / raw,
        ours / raw
    );
}
