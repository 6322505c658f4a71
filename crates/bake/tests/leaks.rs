//! Light leaks on analytic scenes: geometry-aware interpolation
//! ([`ivg_grid::interpolation`]) against plain trilinear, and vertex
//! relocation ([`ivg_bake::Relocation`]) on a grid whose vertices lie on and
//! inside a box.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::Vec3;
use ivg_bake::Refinement;
use ivg_bake::accuracy::{Instrument, ProbeSettings, grid_estimates};
use ivg_bake::effects::{Effect, EffectPlan};
use ivg_bake::{BakeSettings, Baker, assemble_grids, bake, bake_vertices};
use ivg_grid::{BakedGrid, Basis, GridKind, GridLayout, Interpolation, Precision, VertexState};
use ivg_scene::{BakeConfig, GridFilter, GridSize, GridSpec, Mesh, Scene};
use ivg_testdata::scenes::*;

/// A rectangle at height `y` over `[x0, x1] × [z0, z1]`, facing down.
fn ceiling_quad(y: f32, x0: f32, x1: f32, z0: f32, z1: f32) -> Mesh {
    let mut m = box_mesh(Vec3::new(x0, y, z0), Vec3::new(x1, y + 1e-3, z1), 1, false);
    // Keep the downward-facing face only (the box's −y side).
    let keep: Vec<[u32; 3]> = m
        .triangles
        .iter()
        .copied()
        .filter(|t| t.iter().all(|&v| m.positions[v as usize].y == y))
        .collect();
    m.material_ids.truncate(keep.len());
    m.triangles = keep;
    m.normals.clear();
    m
}

/// Two rooms `[−1, 0] × [0, 1]²` and `[0, 1] × [0, 1]²` inside one closed
/// box, split by a wall 2 cm thick at x = 0; a lamp on the left room's
/// ceiling. Nothing can carry light into the right room.
fn two_rooms() -> Scene {
    let mut room = object(
        "room",
        box_mesh(Vec3::new(-1.0, 0.0, 0.0), Vec3::ONE, 2, true),
        0,
        None,
    );
    room.mesh.normals.clear();
    let mut wall = object(
        "wall",
        box_mesh(
            Vec3::new(-0.01, 0.0, 0.0),
            Vec3::new(0.01, 1.0, 1.0),
            1,
            false,
        ),
        0,
        None,
    );
    wall.mesh.normals.clear();
    let lamp = object("lamp", ceiling_quad(0.98, -0.8, -0.3, 0.3, 0.7), 1, None);
    scene(
        vec![room, wall, lamp],
        vec![
            diffuse(Vec3::splat(0.5)),
            emissive(Vec3::ZERO, Vec3::splat(5.0)),
        ],
        Vec::new(),
    )
}

/// One 4 × 3 × 3 grid spanning both rooms (5 cm inside the walls), baked
/// through the public steps; its cell between x = ±1/3 straddles the wall.
fn spanning_grid(scene: &Scene) -> BakedGrid {
    let settings = BakeSettings {
        samples_per_vertex: 256,
        seed: 11,
        ..BakeSettings::preview()
    };
    let layout = GridLayout {
        object: "wall".into(),
        kind: GridKind::Volume,
        resolution: [4, 3, 3],
        origin: Vec3::new(-0.95, 0.05, 0.05),
        basis: [Vec3::X, Vec3::Y, Vec3::Z],
        extent: Vec3::new(1.9, 0.9, 0.9),
        offset: 0.0,
    };
    let baker = Baker::new(scene, settings).unwrap();
    let layouts = vec![layout];
    let all: Vec<u64> = (0..36).collect();
    let samples = bake_vertices(&baker, &layouts, &all, &|_, _| {}, &|| false).unwrap();
    let mut assembly = assemble_grids(layouts, samples, &settings).unwrap();
    assembly.grids.remove(0)
}

/// Irradiance (mean over RGB) at 4 × 4 points of the wall's face at
/// `x`, facing `normal`.
fn face_irradiance(grid: &BakedGrid, x: f32, normal: Vec3, i: &Interpolation) -> Vec<f32> {
    let mut out = Vec::new();
    for a in 0..4 {
        for b in 0..4 {
            let p = Vec3::new(x, 0.2 + 0.2 * a as f32, 0.2 + 0.2 * b as f32);
            let e = grid.irradiance_with(p, normal, Basis::Paper, i).unwrap();
            out.push(e.element_sum() / 3.0);
        }
    }
    out
}

#[test]
fn a_thin_wall_stops_the_light_with_geometry_aware_weights_only() {
    let scene = two_rooms();
    let grid = spanning_grid(&scene);
    // The dark room's vertices hold no light at all (no path reaches it).
    for v in 0..grid.irradiance.len() {
        let x = grid.baked_position(v).x;
        let sum: f32 = grid.irradiance[v].iter().map(|f| f.abs()).sum();
        if x > 0.0 {
            assert_eq!(sum, 0.0, "vertex {v} at x = {x}");
        }
    }
    let aware = Interpolation::DEFAULT;
    let plain = Interpolation::TRILINEAR;
    let lit: Vec<f32> = face_irradiance(&grid, -0.01, Vec3::NEG_X, &aware);
    let lit_mean = lit.iter().sum::<f32>() / lit.len() as f32;
    assert!(lit_mean > 0.1, "the lit side is lit: {lit_mean}");
    let dark_aware = face_irradiance(&grid, 0.01, Vec3::X, &aware);
    let dark_plain = face_irradiance(&grid, 0.01, Vec3::X, &plain);
    let max_aware = dark_aware.iter().fold(0.0f32, |a, &b| a.max(b));
    let mean_plain = dark_plain.iter().sum::<f32>() / dark_plain.len() as f32;
    // The dark vertices are exactly zero, so "within noise" is zero here.
    assert_eq!(max_aware, 0.0, "geometry-aware leaks {max_aware}");
    // Measured: 15% of the lit side's irradiance (0.265 vs 1.73 at 256 paths).
    assert!(
        mean_plain > 0.05 * lit_mean,
        "plain trilinear should leak the lit room's light: {mean_plain} vs {lit_mean}"
    );
}

/// A 0.5 m box standing on a floor under a uniform sky of radiance 1, the
/// box with a 3 × 3 × 3 grid of margin 0: every vertex lies on or inside it.
fn box_on_floor() -> Scene {
    let mut floor = object(
        "floor",
        box_mesh(
            Vec3::new(-3.0, -0.1, -3.0),
            Vec3::new(3.0, 0.0, 3.0),
            1,
            false,
        ),
        0,
        None,
    );
    floor.mesh.normals.clear();
    let mut cube = object(
        "box",
        box_mesh(
            Vec3::new(-0.25, 0.0, -0.25),
            Vec3::new(0.25, 0.5, 0.25),
            1,
            false,
        ),
        0,
        Some(GridSpec::Volume {
            resolution: GridSize::Vertices([3, 3, 3]),
            margin: 0.0,
        }),
    );
    cube.mesh.normals.clear();
    scene(
        vec![floor, cube],
        vec![diffuse(Vec3::splat(0.5))],
        Vec::new(),
    )
}

#[test]
fn box_side_faces_match_the_reference_with_relocation_and_geometry_aware_weights() {
    let scene = box_on_floor();
    let settings = BakeSettings {
        samples_per_vertex: 1024,
        max_bounces: 8,
        environment: Vec3::ONE,
        seed: 5,
        ..BakeSettings::preview()
    };
    let new = bake(&scene, &settings).unwrap();
    let old_settings = BakeSettings {
        relocation: ivg_bake::Relocation::OFF,
        interpolation: Interpolation::TRILINEAR,
        emissive_direct: ivg_scene::EmissiveDirect::Baked,
        ..settings
    };
    let old = bake(&scene, &old_settings).unwrap();
    assert!(new.report.grids[0].relocated > 0, "{}", new.report);
    // Every vertex on the box's surface was baked just outside it (27 less
    // the centre, inside, and the 9 on the floor, which must not move up
    // into the box).
    // Every vertex on the box's surface or the floor was baked just outside
    // both (27 less the centre, inside the box, and the bottom face's
    // centre, which has no free side: it stays, never read by the sides).
    assert_eq!(new.report.grids[0].relocated, 25, "{}", new.report);
    let instrument = Instrument::new(&scene, &settings).unwrap();
    let probes = instrument
        .probe_set(&ProbeSettings {
            count: 1024,
            paths_per_half: 128,
            ..ProbeSettings::standard()
        })
        .unwrap();
    let side = |i: usize| probes.probes[i].normal.y.abs() < 0.5;
    let error = |grids: &[BakedGrid]| {
        let e = grid_estimates(&scene, grids, &probes.probes, Basis::ShL2, Precision::F32).unwrap();
        probes.reference.error_where(&e, side).unwrap()
    };
    let e_new = error(&new.grids);
    let e_old = error(&old.grids);
    println!(
        "box side faces, relative RMS error: new {:.3} [{:.3}, {:.3}], old {:.3} [{:.3}, {:.3}]",
        e_new.rms(),
        e_new.rms_ci()[0],
        e_new.rms_ci()[1],
        e_old.rms(),
        e_old.rms_ci()[0],
        e_old.rms_ci()[1]
    );
    // Stated bound: within 5% RMS of the path-traced reference (measured
    // 1.1% [0.9, 1.3]; without relocation and with plain trilinear 35.6%
    // [33.8, 37.3], the bottom tenth of the faces at 0.32× the reference).
    assert!(e_new.rms_ci()[1] < 0.05, "new {:.3}", e_new.rms());
    assert!(
        e_old.rms_ci()[0] > e_new.rms_ci()[1],
        "old {:.3} vs new {:.3}",
        e_old.rms(),
        e_new.rms()
    );
}

#[test]
fn an_all_invalid_neighbourhood_reads_the_stored_values_as_documented() {
    // The box grid with every vertex marked unassigned: no corner passes.
    let scene = box_on_floor();
    let settings = BakeSettings {
        samples_per_vertex: 16,
        environment: Vec3::ONE,
        ..BakeSettings::preview()
    };
    let mut g = bake(&scene, &settings).unwrap().grids.remove(0);
    g.state.fill(VertexState::Unassigned);
    let p = Vec3::new(0.25, 0.2, 0.0);
    let aware = g
        .irradiance_with(p, Vec3::X, Basis::Paper, &Interpolation::DEFAULT)
        .unwrap();
    // All rejected: plain trilinear weights over the stored values, at the offset point.
    let shifted = p + Vec3::X * (Interpolation::DEFAULT.normal_offset * g.layout.min_cell());
    let plain = g
        .irradiance_with(shifted, Vec3::X, Basis::Paper, &Interpolation::TRILINEAR)
        .unwrap();
    assert!(
        (aware - plain).abs().max_element() < 1e-5,
        "{aware} vs {plain}"
    );
}

#[test]
fn the_scene_file_switches_pick_the_lookup_and_relocation_the_bake_records() {
    let default = BakeSettings::from_config(&BakeConfig::default());
    assert_eq!(default.interpolation, Interpolation::DEFAULT);
    assert!(default.relocation.enabled);
    let mut scene = box_on_floor();
    scene.bake.grid_filter = Some(GridFilter::Trilinear);
    scene.bake.relocation = Some(false);
    let settings = BakeSettings {
        samples_per_vertex: 16,
        ..BakeSettings::from_config(&scene.bake)
    };
    assert_eq!(settings.interpolation, Interpolation::TRILINEAR);
    assert!(!settings.relocation.enabled);
    let plain = bake(&scene, &settings).unwrap();
    assert_eq!(plain.grids[0].interpolation, Interpolation::TRILINEAR);
    assert_eq!(plain.report.grids[0].relocated, 0, "{}", plain.report);
    let lookup = plain.report.plan.entry(Effect::GridLookup).unwrap();
    assert!(
        lookup.why.contains("trilinear lookup, relocation off"),
        "{}",
        lookup.why
    );
    // Settings set in code, not in the scene, are what the plan reports.
    let coded = EffectPlan::new(&box_on_floor(), &settings);
    let why = &coded.entry(Effect::GridLookup).unwrap().why;
    assert!(why.contains("trilinear lookup, relocation off"), "{why}");
    // Extrapolation from the scene file reaches the grids and the plan.
    scene.bake.grid_filter = None;
    scene.bake.grid_extrapolation = Some(0.5);
    let extrapolated = BakeSettings {
        samples_per_vertex: 16,
        ..BakeSettings::from_config(&scene.bake)
    };
    assert_eq!(extrapolated.interpolation, Interpolation::EXTRAPOLATED);
    let why = &EffectPlan::new(&scene, &extrapolated)
        .entry(Effect::GridLookup)
        .unwrap()
        .why
        .clone();
    assert!(
        why.contains("geometry-aware (extrapolation 0.5) lookup"),
        "{why}"
    );
    let baked = bake(&scene, &extrapolated).unwrap();
    assert_eq!(baked.grids[0].interpolation.extrapolation, 0.5);
    scene.bake.grid_extrapolation = None;
    // The same scene with the defaults relocates vertices (the test above).
    scene.bake.relocation = None;
    let moved = bake(&scene, &BakeSettings::from_config(&scene.bake)).unwrap();
    assert!(moved.report.grids[0].relocated > 0, "{}", moved.report);
}

/// A 0.4 × 1 × 0.4 pillar standing 0.2 from the −x wall of a 2 m room, with
/// a 3D grid of `n³` vertices over the pillar grown by 0.3 (cells 1/(n−1)
/// across x and z).
fn pillar_by_a_wall(n: u32) -> Scene {
    let room = object(
        "room",
        box_mesh(
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 2.0, 1.0),
            1,
            true,
        ),
        0,
        None,
    );
    let pillar = object(
        "pillar",
        box_mesh(
            Vec3::new(-0.8, 0.0, -0.2),
            Vec3::new(-0.4, 1.0, 0.2),
            1,
            false,
        ),
        0,
        Some(GridSpec::Volume {
            resolution: GridSize::Vertices([n; 3]),
            margin: 0.3,
        }),
    );
    scene(
        vec![room, pillar],
        vec![diffuse(Vec3::splat(0.5))],
        vec![point_light(Vec3::new(0.0, 1.8, 0.0), 5.0)],
    )
}

#[test]
fn a_bake_reports_gaps_narrower_than_a_cell_and_the_resolution_that_closes_them() {
    let settings = BakeSettings {
        samples_per_vertex: 8,
        ..BakeSettings::preview()
    };
    // 3³: cells of 0.5 across x; the face towards the wall (0.4 of the
    // pillar's 1.92 m²) faces it 0.2 away, every other face has more room
    // than a cell (the top 1.0 to the ceiling, cells 0.8 high).
    let coarse = bake(&pillar_by_a_wall(3), &settings).unwrap().report;
    let [gaps] = coarse.gaps.as_slice() else {
        panic!("one 3D grid, one gap report: {coarse}");
    };
    let expected = 0.4 / 1.92;
    assert!(
        gaps.interval[0] <= expected && expected <= gaps.interval[1],
        "{gaps}"
    );
    // Half-size cells (0.25) are still wider than the gap.
    assert_eq!(gaps.halved, gaps.share, "{gaps}");
    assert!(
        coarse
            .to_string()
            .contains("narrow gaps: grid `pillar` (3×3×3)"),
        "{coarse}"
    );
    let Refinement::Resolution(finer) = gaps.finer else {
        panic!("a finer grid within 4× must be named: {gaps}");
    };
    // The resolution it names does close the gap.
    let fine = bake(&pillar_by_a_wall(finer[0]), &settings).unwrap().report;
    assert!(
        fine.gaps[0].share < 0.01 && fine.gaps[0].finer == Refinement::None,
        "{}",
        fine.gaps[0]
    );
}
