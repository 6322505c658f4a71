//! Watertightness, light leaks, invalid vertices, determinism and bad input.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use glam::Vec3;
use ivg_bake::sampling::Rng;
use ivg_bake::{BakeError, BakeSettings, Baker, Tracer, bake};
use ivg_grid::VertexState;
use ivg_scene::{GridSize, GridSpec, LightKind, PlaneFacing};
use ivg_testdata::scenes::*;

fn settings(samples: u32, bounces: u32, environment: Vec3) -> BakeSettings {
    settings_with_seed(samples, bounces, environment, 99)
}

fn no_cancel() -> AtomicBool {
    AtomicBool::new(false)
}

#[test]
fn rays_at_shared_edges_and_vertices_never_miss() {
    // Every lattice vertex and every edge midpoint of a tessellated box (face
    // diagonals, edges between coplanar quads, the box's own edges and
    // corners), aimed at from random points inside and outside. From outside,
    // only rays that enter the solid at the target count: one aimed at a
    // silhouette edge or corner may pass a rounding error outside the box,
    // which is a miss but not a leak.
    let n = 6;
    let (lo, hi) = (Vec3::new(-1.0, -0.5, -2.0), Vec3::new(1.5, 0.7, 0.3));
    let mesh = box_mesh(lo, hi, n, false);
    let scene = scene(
        vec![object("box", mesh.clone(), 0, None)],
        vec![diffuse(Vec3::ONE)],
        Vec::new(),
    );
    let tracer = Tracer::new(&scene).unwrap();
    let mut targets: Vec<Vec3> = mesh.positions.clone();
    for t in &mesh.triangles {
        for e in 0..3 {
            let (a, b) = (
                mesh.positions[t[e] as usize],
                mesh.positions[t[(e + 1) % 3] as usize],
            );
            targets.push((a + b) * 0.5);
        }
    }
    let mut rng = Rng::new(5);
    let (mut inside_rays, mut outside_rays, mut misses) = (0, 0, 0);
    for &target in &targets {
        for _ in 0..8 {
            let r = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let inside = lo + (hi - lo) * (r * 0.8 + 0.1);
            let outside = (lo + hi) * 0.5 + (r - 0.5).normalize_or(Vec3::X) * 6.0;
            for (from_inside, o) in [(true, inside), (false, outside)] {
                let d = (target - o).normalize();
                if from_inside {
                    inside_rays += 1;
                } else {
                    let q = target + d * 1e-3;
                    if !(q.cmpgt(lo + 1e-4).all() && q.cmplt(hi - 1e-4).all()) {
                        continue;
                    }
                    outside_rays += 1;
                }
                match tracer.closest_hit(o, d, f32::INFINITY) {
                    Some(h) => assert!(h.t <= (target - o).length() * (1.0 + 1e-5) + 1e-5),
                    None => misses += 1,
                }
            }
        }
    }
    assert!(
        inside_rays > 10_000 && outside_rays > 3_000,
        "{inside_rays} {outside_rays}"
    );
    assert_eq!(
        misses,
        0,
        "{misses} of {} rays slipped through",
        inside_rays + outside_rays
    );
}

#[test]
fn closed_room_lit_from_outside_bakes_exactly_zero() {
    // A tessellated room whose walls face inward, an outside ground, a point
    // light and a sun outside and a bright environment: no path from inside
    // can reach any of them except through a crack.
    let room = box_mesh(Vec3::splat(-2.0), Vec3::splat(2.0), 8, true);
    let ground = box_mesh(
        Vec3::new(-20.0, -3.0, -20.0),
        Vec3::new(20.0, -2.5, 20.0),
        4,
        false,
    );
    let cube = box_mesh(Vec3::splat(-0.5), Vec3::splat(0.5), 2, false);
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([5, 5, 5]),
        margin: 1.0,
    };
    let mut sun = point_light(Vec3::ZERO, 3.0);
    sun.kind = LightKind::Directional;
    sun.direction = Vec3::new(0.3, -1.0, 0.2).normalize();
    let scene = scene(
        vec![
            object("room", room, 0, None),
            object("ground", ground, 0, None),
            object("cube", cube, 0, Some(grid)),
        ],
        vec![diffuse(Vec3::splat(0.8))],
        vec![point_light(Vec3::new(3.0, 3.5, 2.5), 500.0), sun],
    );
    let out = bake(&scene, &settings(512, 8, Vec3::splat(5.0))).unwrap();
    let g = &out.grids[0];
    assert_eq!(g.irradiance.len(), 125);
    for (v, values) in g.irradiance.iter().enumerate() {
        assert!(
            values.iter().all(|&x| x == 0.0),
            "vertex {v} leaked: {values:?}"
        );
    }
    // The cube's centre vertex is inside it.
    assert_eq!(g.state[62], VertexState::Filled);
    assert!(out.report.rays > 125 * 512);
}

#[test]
fn vertices_inside_a_solid_are_invalid_and_filled_from_neighbours() {
    let cube = box_mesh(Vec3::splat(-1.0), Vec3::splat(1.0), 2, false);
    // Vertices at −2, −4/3, −2/3, 0, 2/3, 4/3, 2: the inner 3³ lie inside the cube.
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([7, 7, 7]),
        margin: 1.0,
    };
    let solid = scene(
        vec![object("cube", cube, 0, Some(grid))],
        vec![diffuse(Vec3::splat(0.5))],
        Vec::new(),
    );
    // The fill itself, with every vertex baked where it lies.
    let s = BakeSettings {
        relocation: ivg_bake::Relocation::OFF,
        ..settings(64, 2, Vec3::ONE)
    };
    let out = bake(&solid, &s).unwrap();
    let g = &out.grids[0];
    let r = &out.report.grids[0];
    assert_eq!((r.invalid, r.filled, r.unassigned), (27, 27, 0));
    // With relocation (the default) the inside vertices within half a cell
    // of a face are baked just outside it: fewer stay invalid.
    let moved = bake(&solid, &settings(64, 2, Vec3::ONE)).unwrap();
    let m = &moved.report.grids[0];
    assert!(
        m.relocated > 0 && m.invalid < 27 && m.unassigned == 0,
        "{}",
        moved.report
    );
    let idx = |i: usize, j: usize, k: usize| i + 7 * (j + 7 * k);
    for k in 0..7 {
        for j in 0..7 {
            for i in 0..7 {
                let inside = (2..=4).contains(&i) && (2..=4).contains(&j) && (2..=4).contains(&k);
                let v = idx(i, j, k);
                if inside {
                    assert_eq!(g.state[v], VertexState::Filled);
                    assert!(g.backface_ratio[v] > 0.99);
                } else {
                    assert_eq!(g.state[v], VertexState::Valid, "{i} {j} {k}");
                }
            }
        }
    }
    // A face-centre vertex inside (2,3,3) touches exactly one valid vertex, (1,3,3).
    assert_eq!(g.irradiance[idx(2, 3, 3)], g.irradiance[idx(1, 3, 3)]);
    // The centre is the mean of its six (filled) neighbours.
    let c = idx(3, 3, 3);
    let nbrs = [
        idx(2, 3, 3),
        idx(4, 3, 3),
        idx(3, 2, 3),
        idx(3, 4, 3),
        idx(3, 3, 2),
        idx(3, 3, 4),
    ];
    for f in 0..54 {
        let mean = nbrs
            .iter()
            .map(|&n| f64::from(g.irradiance[n][f]))
            .sum::<f64>()
            / 6.0;
        assert!((f64::from(g.irradiance[c][f]) - mean).abs() < 1e-5 * mean.abs().max(1.0));
    }

    // Inside a solid that encloses the whole grid: nothing valid reaches it.
    let small = box_mesh(Vec3::splat(-0.2), Vec3::splat(0.2), 1, false);
    let shell = box_mesh(Vec3::splat(-5.0), Vec3::splat(5.0), 2, false);
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([3, 3, 3]),
        margin: 0.5,
    };
    let enclosed = scene(
        vec![
            object("small", small, 0, Some(grid)),
            object("shell", shell, 0, None),
        ],
        vec![diffuse(Vec3::splat(0.5))],
        Vec::new(),
    );
    let out = bake(&enclosed, &s).unwrap();
    assert_eq!(out.report.grids[0].unassigned, 27);
    assert!(
        out.grids[0]
            .irradiance
            .iter()
            .all(|v| v.iter().all(|&x| x == 0.0))
    );
}

fn lit_room() -> ivg_scene::Scene {
    let room = box_mesh(Vec3::splat(-2.0), Vec3::splat(2.0), 2, true);
    let floor = box_mesh(
        Vec3::new(-1.0, -2.0, -1.0),
        Vec3::new(1.0, -1.9, 1.0),
        1,
        false,
    );
    let mut spot = point_light(Vec3::new(0.0, 1.5, 0.0), 40.0);
    spot.kind = LightKind::Spot {
        inner_cone_angle: 0.3,
        outer_cone_angle: 0.6,
    };
    let lamp = icosphere(Vec3::new(1.2, 1.2, -1.2), 0.2, 1, false);
    scene(
        vec![
            object(
                "room",
                room,
                0,
                Some(GridSpec::Volume {
                    resolution: GridSize::Vertices([4, 3, 3]),
                    margin: 0.0,
                }),
            ),
            object(
                "floor",
                floor,
                0,
                Some(GridSpec::Planar {
                    resolution: GridSize::Vertices([3, 4]),
                    facing: PlaneFacing::PosY,
                    offset: None,
                }),
            ),
            object("lamp", lamp, 1, None),
        ],
        vec![
            diffuse(Vec3::splat(0.6)),
            emissive(Vec3::ZERO, Vec3::splat(4.0)),
        ],
        vec![spot],
    )
}

#[test]
fn same_seed_is_bit_identical_with_one_and_two_threads() {
    let scene = lit_room();
    let s = settings(64, 4, Vec3::splat(0.1));
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| bake(&scene, &s).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.grids, b.grids);
    assert_eq!(a.report.rays, b.report.rays);
    assert!(a.report.effects.contains("1 spot"), "{}", a.report.effects);
    assert!(
        a.report.effects.contains("emissive triangles: 80"),
        "{}",
        a.report.effects
    );
    let c = bake(&scene, &BakeSettings { seed: 100, ..s }).unwrap();
    assert_ne!(a.grids[0].irradiance, c.grids[0].irradiance);
}

#[test]
fn standard_error_shrinks_as_one_over_sqrt_n() {
    // A diffuse cube under a uniform sky: a bounded integrand.
    let cube = box_mesh(Vec3::splat(-1.0), Vec3::splat(1.0), 2, false);
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([3, 3, 3]),
        margin: 1.0,
    };
    let scene = scene(
        vec![object("cube", cube, 0, Some(grid))],
        vec![diffuse(Vec3::splat(0.5))],
        Vec::new(),
    );
    let mean_se = |n| {
        let out = bake(&scene, &settings(n, 4, Vec3::ONE)).unwrap();
        out.report.grids[0].mean_std_error
    };
    let (a, b) = (mean_se(64), mean_se(1024));
    // 16× the samples: at most a quarter of the error (plain Monte Carlo);
    // the replicas' stratified first segments integrate this smooth sky
    // faster than that (`tests/adaptive.rs` checks the estimate itself
    // against independent bakes).
    let ratio = b / a;
    assert!(
        ratio > 0.0 && ratio < 0.25 * 1.15,
        "{a} → {b}: ratio {ratio}"
    );
}

#[test]
fn progress_reaches_the_total_and_cancel_stops() {
    let scene = lit_room();
    let s = settings(16, 2, Vec3::ZERO);
    let last = AtomicU64::new(0);
    let total = AtomicU64::new(0);
    ivg_bake::bake_with_progress(
        &scene,
        &s,
        &|d, t| {
            last.fetch_max(d, Ordering::Relaxed);
            total.store(t, Ordering::Relaxed);
        },
        &no_cancel(),
    )
    .unwrap();
    assert_eq!(total.load(Ordering::Relaxed), 36 + 12);
    assert_eq!(last.load(Ordering::Relaxed), 48);
    let cancel = AtomicBool::new(true);
    assert!(matches!(
        ivg_bake::bake_with_progress(&scene, &s, &|_, _| {}, &cancel),
        Err(BakeError::Cancelled)
    ));
}

#[test]
fn bad_input_gives_clear_errors_or_documented_results() {
    let cube = || box_mesh(Vec3::splat(-1.0), Vec3::splat(1.0), 1, false);
    let with_grid = |grid| {
        scene(
            vec![object("statue", cube(), 0, Some(grid))],
            vec![diffuse(Vec3::ONE)],
            Vec::new(),
        )
    };
    let s = settings(8, 2, Vec3::ONE);
    for resolution in [[0, 4, 4], [4, 1, 4], [3000, 4, 4], [2048, 2048, 2048]] {
        let e = bake(
            &with_grid(GridSpec::Volume {
                resolution: GridSize::Vertices(resolution),
                margin: 0.1,
            }),
            &s,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("statue") && e.contains("resolution"), "{e}");
    }
    let mut empty = with_grid(GridSpec::Volume {
        resolution: GridSize::Vertices([2, 2, 2]),
        margin: 0.1,
    });
    empty.objects[0].mesh.triangles.clear();
    empty.objects[0].mesh.material_ids.clear();
    let e = bake(&empty, &s).unwrap_err();
    assert!(matches!(e, BakeError::SceneGrid { .. }), "{e}");
    let message = e.to_string();
    assert!(
        message.contains("object `statue`") && message.contains("mesh is empty"),
        "{message}"
    );
    assert_eq!(message.matches("statue").count(), 1, "{message}");

    let e = bake(
        &with_grid(GridSpec::Volume {
            resolution: GridSize::Vertices([2, 2, 2]),
            margin: 0.1,
        }),
        &BakeSettings {
            samples_per_vertex: 1,
            ..s
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("samples_per_vertex"), "{e}");

    // Cells far from cubes: baked, with a warning naming the object.
    let streaky = bake(
        &with_grid(GridSpec::Volume {
            resolution: GridSize::Vertices([2, 2, 24]),
            margin: 0.5,
        }),
        &settings(8, 2, Vec3::ONE),
    )
    .unwrap();
    assert!(
        streaky
            .report
            .warnings
            .iter()
            .any(|w| w.contains("`statue`") && w.contains("elongated")),
        "{:?}",
        streaky.report.warnings
    );

    // No light at all: zero grids and a warning, not an error.
    let dark = bake(
        &with_grid(GridSpec::Volume {
            resolution: GridSize::Vertices([2, 2, 2]),
            margin: 0.5,
        }),
        &settings(8, 2, Vec3::ZERO),
    )
    .unwrap();
    assert!(
        dark.report.warnings.iter().any(|w| w.contains("no light")),
        "{:?}",
        dark.report.warnings
    );
    assert!(
        dark.grids[0]
            .irradiance
            .iter()
            .all(|v| v.iter().all(|&x| x == 0.0))
    );

    // A grid vertex exactly on a point light: the direct term is not baked, so
    // nothing diverges; hit points next to the light stay finite too.
    let mut lit = with_grid(GridSpec::Volume {
        resolution: GridSize::Vertices([3, 3, 3]),
        margin: 0.5,
    });
    lit.objects[0].mesh = box_mesh(Vec3::splat(-1.0), Vec3::splat(1.0), 1, true);
    lit.lights.push(point_light(Vec3::ZERO, 10.0));
    lit.lights.push(point_light(Vec3::new(1.0, 1.0, 1.0), 10.0)); // on a corner of the walls
    let out = bake(&lit, &settings(64, 3, Vec3::ZERO)).unwrap();
    assert_eq!(out.report.nan_samples, 0);
    assert!(
        out.grids[0]
            .irradiance
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    );
    assert!(out.grids[0].irradiance[13].iter().any(|&x| x != 0.0));
    // A material naming a texture that does not exist.
    let mut broken = with_grid(GridSpec::Volume {
        resolution: GridSize::Vertices([2, 2, 2]),
        margin: 0.1,
    });
    broken.materials[0].base_color_texture = Some(3);
    let e = bake(&broken, &s).unwrap_err().to_string();
    assert!(e.contains("texture 3"), "{e}");
    // No object asks for a grid: nothing to bake, said in the report.
    let none = scene(
        vec![object("statue", cube(), 0, None)],
        vec![diffuse(Vec3::ONE)],
        Vec::new(),
    );
    let out = Baker::new(&none, s)
        .map(|_| ())
        .and_then(|_| bake(&none, &s).map(|b| b.grids.len()));
    assert_eq!(out.unwrap(), 0);
}

#[test]
fn nan_samples_are_counted_and_never_reach_a_grid_or_file() {
    // A NaN albedo (a broken material) poisons every path that meets it.
    let floor = box_mesh(
        Vec3::new(-1.0, -0.1, -1.0),
        Vec3::new(1.0, 0.0, 1.0),
        1,
        false,
    );
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([2, 2, 2]),
        margin: 0.3,
    };
    let s = scene(
        vec![object("floor", floor, 0, Some(grid))],
        vec![diffuse(Vec3::new(f32::NAN, 0.5, 0.5))],
        Vec::new(),
    );
    let out = bake(&s, &settings(64, 2, Vec3::ONE)).unwrap();
    assert!(out.report.nan_samples > 0);
    assert!(out.report.warnings.iter().any(|w| w.contains("NaN")));
    assert!(
        out.grids[0]
            .irradiance
            .iter()
            .flatten()
            .all(|x| x.is_finite())
    );
    assert!(
        out.grids[0]
            .std_error
            .iter()
            .flatten()
            .all(|x| x.is_finite())
    );
    let path = std::env::temp_dir().join(format!("ivg-nan-{}.exr", std::process::id()));
    ivg_grid::write_grid(&path, &out.grids[0], ivg_grid::Precision::F16).unwrap();
    assert_eq!(
        ivg_grid::read_grid(&path).unwrap().state,
        out.grids[0].state
    );
}
