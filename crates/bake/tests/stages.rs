//! The stage clocks of `ivg bench bake` ([`ivg_bake::profile`]): they add up
//! to the baker's wall time, count every ray, and change no result.
//!
//! The clocks are process-wide, so the tests of this file take a lock.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Mutex;
use std::time::{Duration, Instant};

use glam::Vec3;
use ivg_bake::profile::{Profile, Stage, enter, sample_vertices, time_baker};
use ivg_bake::{BakeSettings, Baker, VertexNumbering, bake_vertices, grid_layouts};
use ivg_scene::{GridSize, GridSpec, LightKind, Scene};
use ivg_testdata::scenes::*;

static CLOCKS: Mutex<()> = Mutex::new(());

/// A room lit by a spot and an emissive lamp, a sphere with a grid: every
/// stage has work (punctual and emissive NEE, bounces, accumulation).
fn lit_room() -> Scene {
    let room = box_mesh(Vec3::splat(-2.0), Vec3::splat(2.0), 4, true);
    let statue = icosphere(Vec3::ZERO, 0.6, 2, false);
    let lamp = box_mesh(
        Vec3::new(-0.3, 1.9, -0.3),
        Vec3::new(0.3, 1.95, 0.3),
        1,
        false,
    );
    let mut spot = point_light(Vec3::new(1.5, 1.5, 1.5), 30.0);
    spot.kind = LightKind::Spot {
        inner_cone_angle: 0.4,
        outer_cone_angle: 0.6,
    };
    spot.direction = (-spot.position).normalize();
    scene(
        vec![
            object("room", room, 0, None),
            object(
                "statue",
                statue,
                0,
                Some(GridSpec::Volume {
                    resolution: GridSize::Vertices([4, 4, 4]),
                    margin: 0.4,
                }),
            ),
            object("lamp", lamp, 1, None),
        ],
        vec![
            diffuse(Vec3::splat(0.7)),
            emissive(Vec3::splat(0.5), Vec3::splat(10.0)),
        ],
        vec![spot],
    )
}

/// Vertex relocation is off: its probe rays are traversals outside any
/// path, which the ray counts below do not include.
fn settings() -> BakeSettings {
    BakeSettings {
        samples_per_vertex: 128,
        environment: Vec3::splat(0.05),
        relocation: ivg_bake::Relocation::OFF,
        ..BakeSettings::preview()
    }
}

#[test]
fn nested_stages_are_exclusive_and_partition_the_time() {
    let _lock = CLOCKS.lock().unwrap_or_else(|e| e.into_inner());
    let profile = Profile::start();
    let start = Instant::now();
    {
        let _outer = enter(Stage::Shading);
        std::thread::sleep(Duration::from_millis(20));
        {
            let _inner = enter(Stage::Traversal);
            std::thread::sleep(Duration::from_millis(30));
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let t = profile.finish();
    // Sleeps last at least as long as asked; the inner one is not shading.
    assert!(t.of(Stage::Traversal) >= 0.030, "{t:?}");
    assert!(t.of(Stage::Shading) >= 0.020, "{t:?}");
    assert!(t.of(Stage::Shading) < wall - 0.030, "{t:?} vs {wall}");
    assert!(t.total() <= wall, "{t:?} vs {wall}");
    assert_eq!(t.entries[Stage::Traversal as usize], 1);
    assert_eq!(t.entries[Stage::Shading as usize], 1);
    // Off again: nothing more is counted.
    drop(enter(Stage::Nee));
    assert_eq!(Profile::start().finish().total_entries(), 0);
}

#[test]
fn stage_times_add_up_to_the_bakers_wall_time() {
    let _lock = CLOCKS.lock().unwrap_or_else(|e| e.into_inner());
    let scene = lit_room();
    let s = settings();
    let layouts = grid_layouts(&scene, &s).unwrap();
    let baker = Baker::new(&scene, s).unwrap();
    let numbers = sample_vertices(VertexNumbering::new(&layouts).total(), 16);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let plain = pool.install(|| bake_vertices(&baker, &layouts, &numbers, &|_, _| {}, &|| false));
    let profile = Profile::start();
    let run = pool
        .install(|| time_baker(&baker, &layouts, &numbers))
        .unwrap();
    let t = profile.finish();
    // One thread: the stages cover all of bake_point, so all but the pool's
    // scheduling and the collection of results. Tolerance: 10% of the wall
    // time below (what is not inside a vertex), nothing above.
    let sum = t.total();
    assert!(
        sum <= run.seconds && sum >= 0.9 * run.seconds,
        "stages sum to {sum:.4} s of {:.4} s wall: {t:?}",
        run.seconds
    );
    for stage in Stage::ALL {
        assert!(t.of(stage) > 0.0, "{} has no time: {t:?}", stage.name());
    }
    // Every ray is one traversal region; every path one shading region.
    assert_eq!(
        t.entries[Stage::Traversal as usize],
        run.closest_rays + run.shadow_rays
    );
    assert_eq!(t.entries[Stage::Shading as usize], run.paths);
    assert!(run.shadow_rays > 0 && run.closest_rays > run.paths);
    // The clocks change no result.
    let profile = Profile::start();
    let timed = pool.install(|| bake_vertices(&baker, &layouts, &numbers, &|_, _| {}, &|| false));
    profile.finish();
    assert_eq!(plain.unwrap(), timed.unwrap());
}
