//! The noise every bake reports (`BakeReport::relative_noise`, the
//! energy-weighted relative standard error from the replica spread) against
//! what two bakes of different seeds actually differ by: their relative
//! squared difference is twice the noise², within its sampling spread.
#![allow(clippy::unwrap_used)]

use glam::Vec3;
use ivg_bake::bake;
use ivg_scene::{GridSize, GridSpec};
use ivg_testdata::scenes::*;

/// A box room lit by a point light, with a 3D grid inside.
fn room() -> ivg_scene::Scene {
    let walls = object(
        "walls",
        box_mesh(Vec3::ZERO, Vec3::new(2.0, 1.5, 2.0), 2, true),
        0,
        Some(GridSpec::Volume {
            resolution: GridSize::Vertices([6, 5, 6]),
            margin: 0.0,
        }),
    );
    scene(
        vec![walls],
        vec![diffuse(Vec3::splat(0.7))],
        vec![point_light(Vec3::new(0.6, 1.2, 0.7), 2.0)],
    )
}

/// `Σ|a − b|² / Σ|a|²` of two bakes' per-direction values.
fn relative_squared_difference(a: &ivg_bake::Bake, b: &ivg_bake::Bake) -> f64 {
    let along = |v: &[f32; 54], d: usize| {
        (0..3).map(|c| f64::from(comp(v, d, c, d / 2))).sum::<f64>() / 3.0
    };
    let (mut diff, mut energy) = (0.0, 0.0);
    for (va, vb) in a.grids[0].irradiance.iter().zip(&b.grids[0].irradiance) {
        for d in 0..6 {
            let (x, y) = (along(va, d), along(vb, d));
            diff += (x - y).powi(2);
            energy += x * x;
        }
    }
    diff / energy
}

#[test]
fn the_reported_noise_is_what_two_seeds_differ_by_and_falls_as_one_over_root_n() {
    let scene = room();
    let at =
        |samples, seed| bake(&scene, &settings_with_seed(samples, 3, Vec3::ZERO, seed)).unwrap();
    let (a, b) = (at(256, 1), at(256, 2));
    let reported = a.report.relative_noise();
    let measured = (relative_squared_difference(&a, &b) / 2.0).sqrt();
    // 180 vertices × 6 directions: the measured spread is good to ~10%.
    assert!(
        (measured / reported - 1.0).abs() < 0.3,
        "reported {reported:.4}, two seeds differ by {measured:.4}"
    );
    let four = at(1024, 1).report.relative_noise();
    let ratio = reported / four;
    assert!(
        (1.6..2.5).contains(&ratio),
        "noise 256 / 1024 paths: {ratio:.3}"
    );
    assert!(a.report.to_string().contains("noise reached: "));
}

#[test]
fn the_balanced_preset_chooses_the_paths_at_which_noise_is_half_the_bias() {
    // The pilot of this 180-vertex room bakes every vertex at 256 paths:
    // its noise is that bake's. Given a bias just above it, noise ≤ bias/2
    // needs 4× the paths (1/√N), 1024; a bake at that count lands there.
    use ivg_bake::balanced::{BalancedChoice, PILOT_PATHS, choose_balanced};
    let scene = room();
    let s = settings_with_seed(4096, 3, Vec3::ZERO, 1);
    let pilot = bake(
        &scene,
        &ivg_bake::BakeSettings {
            samples_per_vertex: PILOT_PATHS,
            ..s
        },
    )
    .unwrap()
    .report
    .relative_noise();
    let bias = 1.01 * pilot;
    let choice = choose_balanced(&scene, &s, bias).unwrap();
    assert_eq!(choice.pilot_vertices, 180);
    assert!(
        (choice.pilot_noise / pilot - 1.0).abs() < 1e-9,
        "{choice:?}"
    );
    assert_eq!(choice.paths, 1024, "{choice}");
    let reached = bake(
        &scene,
        &ivg_bake::BakeSettings {
            samples_per_vertex: choice.paths,
            ..s
        },
    )
    .unwrap()
    .report
    .relative_noise();
    assert!(
        reached <= 1.15 * bias / 2.0,
        "{choice}: reached {:.3}%",
        100.0 * reached
    );
    // The same rule from the figures alone, and a bias that asks for fewer
    // paths than the pilot's takes the pilot's count.
    assert_eq!(
        BalancedChoice::from_pilot(bias, pilot, 256).unwrap().paths,
        1024
    );
    assert_eq!(choose_balanced(&scene, &s, 4.0 * pilot).unwrap().paths, 256);
    assert!(choose_balanced(&scene, &s, -1.0).is_err());
}
