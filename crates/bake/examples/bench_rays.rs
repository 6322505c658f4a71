//! Benchmark (not a test): the whole baker against raw obvhs traversal on
//! the bake's own first-segment rays, measured side by side in one run
//! ([`ivg_bake::profile`]; `ivg bench bake SCENE` does the same for a scene
//! file).
//!
//! ```text
//! cargo run --release -p ivg-bake --example bench_rays -- [SAMPLES] [SUBDIVISIONS] [VERTICES] [--full]
//! cargo run --release -p ivg-bake --example bench_rays -- SCENE.toml [VERTICES] [SAMPLES] [--full]
//! ```
//!
//! With `--full` it times the whole bake instead (every vertex, as
//! `ivg bake` does, without writing files).
//!
//! Scene: a tessellated room (walls facing inward), an icosphere statue with
//! a 12³ grid, a ceiling lamp (emissive), a spot light and a dim sky; no
//! asset files, so it also serves for callgrind runs on a reduced scene
//! (`valgrind --tool=callgrind ... bench_rays 64 3 64`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::Vec3;
use ivg_bake::BakeSettings;
use ivg_bake::profile::BenchOptions;
use ivg_scene::{GridSize, GridSpec, LightKind};
use ivg_testdata::scenes::*;

fn main() {
    let all: Vec<String> = std::env::args().skip(1).collect();
    let full = all.iter().any(|a| a == "--full");
    let args: Vec<String> = all.into_iter().filter(|a| a != "--full").collect();
    let (s, settings, vertices) = match args.first() {
        Some(file) if std::path::Path::new(file).is_file() => scene_file(&args),
        _ => synthetic(&args),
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
        "CPU: {cpu}; {} rayon threads; {} samples/vertex",
        rayon::current_num_threads(),
        settings.samples_per_vertex
    );
    if full {
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let baked = ivg_bake::bake_with_progress(&s, &settings, &|_, _| {}, &cancel).unwrap();
        print!("{}", baked.report);
        return;
    }
    let options = BenchOptions {
        vertices,
        ..BenchOptions::default()
    };
    print!(
        "{}",
        ivg_bake::profile::run(&s, &settings, &options).unwrap()
    );
}

/// A scene file, simplified as `ivg bake` simplifies it, with its own bake
/// settings: FILE [VERTICES] [SAMPLES].
fn scene_file(args: &[String]) -> (ivg_scene::Scene, BakeSettings, usize) {
    let scene = ivg_scene::load(std::path::Path::new(&args[0])).unwrap();
    let (scene, _) = ivg_scene::simplify::simplify_scene(&scene);
    let mut settings = BakeSettings::from_config(&scene.bake);
    let vertices = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    if let Some(n) = args.get(2).and_then(|s| s.parse().ok()) {
        settings.samples_per_vertex = n;
    }
    (scene, settings, vertices)
}

/// The synthetic room of the module doc: [SAMPLES] [SUBDIVISIONS] [VERTICES].
fn synthetic(args: &[String]) -> (ivg_scene::Scene, BakeSettings, usize) {
    let mut args = args.iter();
    let samples: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(256);
    let subdivisions: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    let vertices: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1728);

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
        resolution: GridSize::Vertices([12, 12, 12]),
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
    (s, settings, vertices)
}
