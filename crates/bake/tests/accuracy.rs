//! The accuracy instrument on scenes with known answers: its error estimate
//! is unbiased whatever the reference's noise, and it places probes where it
//! says it does.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;

use glam::Vec3;
use ivg_bake::BakeSettings;
use ivg_bake::accuracy::{Instrument, ProbeSettings};
use ivg_scene::{Camera, GridSize, GridSpec, Scene};
use ivg_testdata::scenes::*;

/// A closed unit box, walls of albedo ½ emitting 1 inwards, with a 3D grid:
/// radiance is `Le/(1 − ρ) = 2` everywhere inside, so every inward-facing
/// probe has irradiance `2π` exactly.
fn furnace() -> Scene {
    let mut walls = object(
        "furnace",
        box_mesh(Vec3::ZERO, Vec3::ONE, 2, true),
        0,
        Some(GridSpec::Volume {
            resolution: GridSize::Vertices([3, 3, 3]),
            margin: 0.0,
        }),
    );
    // Flat walls: without vertex normals a probe's shading normal is the
    // geometric one (box_mesh shares corner vertices, whose normals are smoothed).
    walls.mesh.normals.clear();
    scene(
        vec![walls],
        vec![emissive(Vec3::splat(0.5), Vec3::ONE)],
        Vec::new(),
    )
}

fn settings() -> BakeSettings {
    BakeSettings {
        max_bounces: 32,
        seed: 3,
        ..BakeSettings::production()
    }
}

#[test]
fn furnace_error_is_measured_through_a_noisy_reference() {
    let scene = furnace();
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    let probes = ProbeSettings {
        count: 4096,
        paths_per_half: 4,
        ..ProbeSettings::standard()
    };
    let set = instrument.probe_set(&probes).unwrap();
    let exact = vec![Vec3::splat(2.0 * PI); set.probes.len()];
    let high: Vec<Vec3> = exact.iter().map(|e| *e * 1.05).collect();

    // The reference halves really are noisy: each half alone is far off.
    let own = set.reference.self_noise().unwrap();
    assert!(own.rms() > 0.1, "reference noise {own}");

    let e = set.reference.error(&high).unwrap();
    let [lo, hi] = e.rms_ci();
    assert!(lo <= 0.05 && 0.05 <= hi, "1.05× truth measured {e}");
    assert!(hi - lo < 0.03, "interval too wide to mean anything: {e}");
    let zero = set.reference.error(&exact).unwrap();
    assert!(zero.within_noise(), "the truth measured {zero}");
    let naive = set.reference.naive_error(&high).unwrap();
    println!("reference noise {own}; 1.05×: {e}; exact: {zero}; naive for 1.05×: {naive}");
    assert!(
        naive.rms() > 3.0 * e.rms(),
        "naive {naive} should drown the 5% in the reference's noise"
    );
}

#[test]
fn probes_lie_on_gridded_surfaces_with_their_normals() {
    // The furnace has a grid; a second box without one must get no probe.
    let mut scene = furnace();
    let mut other = object(
        "no grid",
        box_mesh(Vec3::splat(3.0), Vec3::splat(4.0), 1, false),
        0,
        None,
    );
    other.grid = None;
    scene.objects.push(other);
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    let probes = ProbeSettings {
        count: 512,
        paths_per_half: 1,
        ..ProbeSettings::standard()
    };
    let set = instrument.probe_set(&probes).unwrap();
    assert_eq!(set.probes.len(), 512);
    for p in &set.probes {
        assert_eq!(p.object, 0);
        // On a wall of the unit box, normal pointing inwards.
        let inside = p.point + p.normal * 0.01;
        assert!(
            inside.min_element() > 0.0 && inside.max_element() < 1.0,
            "{p:?}"
        );
        assert!((p.normal.length() - 1.0).abs() < 1e-4);
    }
    // Same seed, same probes and reference.
    let again = instrument.probe_set(&probes).unwrap();
    assert_eq!((again.probes, again.reference), (set.probes, set.reference));
}

#[test]
fn camera_visibility_keeps_only_what_the_camera_sees() {
    let scene = furnace();
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    // Inside the box looking down −Z at the back wall (z = 0).
    let mut camera = Camera::look_at(
        "cam",
        Vec3::new(0.5, 0.5, 0.9),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::Y,
        0.5,
    );
    camera.aspect_ratio = Some(1.0);
    let probes = ProbeSettings {
        count: 256,
        paths_per_half: 1,
        visible_from: Some(camera),
        ..ProbeSettings::standard()
    };
    let set = instrument.probe_set(&probes).unwrap();
    for p in &set.probes {
        // A narrow view straight at the back wall sees only it.
        assert!(p.point.z < 1e-4, "{p:?}");
    }
}

#[test]
fn probes_are_never_placed_where_another_object_covers_them() {
    let mut scene = furnace();
    // A plate 3 mm above the floor (a statue's base resting on it): the
    // floor under it sees no back face, only the plate's underside, at once.
    let (lo, hi) = (Vec3::new(0.25, 0.003, 0.25), Vec3::new(0.75, 0.003, 0.75));
    let mut plate = box_mesh(lo, hi + Vec3::new(0.0, 1e-4, 0.0), 1, false);
    plate.triangles.retain(|t| {
        let y: f32 = t.iter().map(|&v| plate.positions[v as usize].y).sum();
        y < 3.0 * 0.003 + 1e-5
    });
    scene.objects.push(object("base", plate, 0, None));
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    let probes = ProbeSettings {
        count: 1024,
        paths_per_half: 1,
        min_per_object: 0,
        ..ProbeSettings::standard()
    };
    let set = instrument.probe_set(&probes).unwrap();
    let under = |p: &Vec3| {
        p.y < 1e-3
            && p.x > lo.x + 0.02
            && p.x < hi.x - 0.02
            && p.z > lo.z + 0.02
            && p.z < hi.z - 0.02
    };
    assert!(!set.probes.iter().any(|p| under(&p.point)));
    assert!(set.buried > 10, "{} covered draws", set.buried);
    // The open floor beside it keeps its probes.
    let floor = set.probes.iter().filter(|p| p.point.y < 1e-3).count();
    assert!(floor > 100, "{floor} floor probes");
}

#[test]
fn probes_are_never_placed_inside_closed_geometry() {
    let mut scene = furnace();
    // A closed block standing on the floor: the floor under it sees only
    // the block's back faces.
    let (lo, hi) = (Vec3::new(0.25, -0.01, 0.25), Vec3::new(0.75, 0.5, 0.75));
    scene
        .objects
        .push(object("block", box_mesh(lo, hi, 1, false), 0, None));
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    // By area over the gridded furnace only (the block reads its grid, and
    // per-object probes would put some on the block too).
    let probes = ProbeSettings {
        count: 1024,
        paths_per_half: 1,
        min_per_object: 0,
        ..ProbeSettings::standard()
    };
    let set = instrument.probe_set(&probes).unwrap();
    assert_eq!(set.probes.len(), 1024);
    let under = |p: &Vec3| p.y < 1e-3 && p.x > lo.x && p.x < hi.x && p.z > lo.z && p.z < hi.z;
    assert!(!set.probes.iter().any(|p| under(&p.point)));
    // The floor under the block is 1/24 of the walls' area: about 43 draws.
    assert!(
        (20..80).contains(&set.buried),
        "{} buried draws",
        set.buried
    );
    // Probes on the open floor beside the block stay.
    let floor = set.probes.iter().filter(|p| p.point.y < 1e-3).count();
    assert!(floor > 100, "{floor} floor probes");
    let empty = furnace();
    let open = Instrument::new(&empty, &settings()).unwrap();
    assert_eq!(open.probe_set(&probes).unwrap().buried, 0);
}

/// Per-object probes in the furnace with a block standing in it (the
/// block reads the furnace's grid): every surface has irradiance 2π, the
/// estimate is 1% high on the walls and 10% high on the block. The
/// overall, area-weighted figure agrees with probes drawn by area alone;
/// the block gets its own probes and its own figure, whose interval
/// narrows as the minimum grows.
#[test]
fn per_object_probes_keep_the_whole_area_weighted_and_give_each_object_its_figure() {
    let mut scene = furnace();
    // Floating above the floor, so every face of it sees the furnace.
    let (lo, hi) = (Vec3::new(0.4, 0.1, 0.4), Vec3::new(0.6, 0.3, 0.6));
    let mut block = object("block", box_mesh(lo, hi, 1, false), 0, None);
    block.mesh.normals.clear();
    scene.objects.push(block);
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    let exact = |o: usize| Vec3::splat(2.0 * PI) * if o == 0 { 1.01 } else { 1.10 };
    let measure = |min_per_object: usize| {
        let set = instrument
            .probe_set(&ProbeSettings {
                count: 2048,
                paths_per_half: 16,
                min_per_object,
                ..ProbeSettings::standard()
            })
            .unwrap();
        let estimate: Vec<Vec3> = set.probes.iter().map(|p| exact(p.object)).collect();
        let objects: Vec<usize> = set.probes.iter().map(|p| p.object).collect();
        let whole = set.reference.error(&estimate).unwrap();
        let by = set.reference.error_by(&estimate, &objects, 2).unwrap();
        (set, whole, by)
    };
    let (area_only, whole_area, by_area) = measure(0);
    assert!(
        area_only.probes.iter().all(|p| p.object == 0),
        "area only: the furnace alone"
    );
    assert!(by_area[1].is_none());
    let (coarse, whole_64, by_64) = measure(16);
    let (fine, whole_512, by_512) = measure(512);
    let on_block =
        |s: &ivg_bake::accuracy::ProbeSet| s.probes.iter().filter(|p| p.object == 1).count();
    // By area the block (0.24 of 6.24 m²) would get 79 of 2048 probes.
    assert_eq!((on_block(&coarse), on_block(&fine)), (79, 512));
    // The whole is mostly the walls' 1%.
    let share = 0.24 / 6.24;
    let want = ((1.0 - share) * 0.01f64.powi(2) + share * 0.1f64.powi(2)).sqrt();
    for whole in [whole_64, whole_512] {
        let [lo, hi] = whole.rms_ci();
        assert!(lo <= want && want <= hi, "{whole} vs {want}");
    }
    // Area-only probes never see the block; per object the walls read as
    // they do there, within the intervals.
    assert!(
        whole_area.exceeds(&by_512[0].unwrap()).is_none(),
        "{whole_area} vs {:?}",
        by_512[0]
    );
    let (block_64, block_512) = (by_64[1].unwrap(), by_512[1].unwrap());
    let width = |e: ivg_bake::accuracy::RelativeError| e.rms_ci()[1] - e.rms_ci()[0];
    println!(
        "whole {whole_512}; walls {}; block {block_64} at 79 probes, {block_512} at 512",
        by_512[0].unwrap()
    );
    assert!((block_512.rms() - 0.10).abs() < 0.01, "{block_512}");
    assert!(
        width(block_512) < 0.6 * width(block_64),
        "{block_64} → {block_512}"
    );
}

#[test]
fn bad_probe_settings_are_clear_errors() {
    let scene = furnace();
    let instrument = Instrument::new(&scene, &settings()).unwrap();
    let zero = ProbeSettings {
        count: 0,
        ..ProbeSettings::standard()
    };
    let err = instrument.probe_set(&zero).unwrap_err().to_string();
    assert!(err.contains("probes"), "{err}");
    let mut no_grid = furnace();
    no_grid.objects[0].grid = None;
    let instrument = Instrument::new(&no_grid, &settings()).unwrap();
    let err = instrument
        .probe_set(&ProbeSettings::standard())
        .unwrap_err()
        .to_string();
    assert!(err.contains("no object with a grid"), "{err}");
}
