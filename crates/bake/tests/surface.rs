//! Surface bakes against a 3D grid where the answer is known: two black
//! parallel plates under a uniform sky.
//!
//! The lower plate's upper face at `x` sees the sky except where the upper
//! plate hides it: `E(x) = πL (1 − F(x))` with `F` the view factor from a
//! differential area to the parallel square above it (Howell's catalogue,
//! B-3: corner form summed over four rectangles). A grid whose cells are
//! wider than the gap between the plates has no vertex between them, so
//! its lookup reports light that never gets there; the surface bake
//! samples the face itself.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;

use glam::Vec3;
use ivg_bake::surface::lookup::surface_estimates;
use ivg_bake::{BakeSettings, bake};
use ivg_grid::{Basis, Precision, Probe};
use ivg_scene::{GridSize, GridSpec, Scene, SurfaceSpec, SurfaceStore};
use ivg_testdata::scenes::*;

/// Plate edge (m) and the grid's cell (m).
const SIZE: f32 = 1.0;
const CELL: f32 = 0.2;

/// View factor from a differential area at the origin, facing +y, to the
/// rectangle `[0, a] × [0, b]` parallel to it at height `h` (signed `a`, `b`).
fn corner(a: f32, b: f32, h: f32) -> f32 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// `πL(1 − F)` at `(x, z)` on the lower plate, the upper one at height `d`.
fn truth(x: f32, z: f32, d: f32) -> f32 {
    let (lo, hi) = (-SIZE / 2.0, SIZE / 2.0);
    let f = corner(hi - x, hi - z, d) - corner(lo - x, hi - z, d) - corner(hi - x, lo - z, d)
        + corner(lo - x, lo - z, d);
    PI * (1.0 - f)
}

/// The two plates `d` apart; the lower one gets `grid` or, without, a
/// surface bake storing `store`.
fn plates(d: f32, grid: Option<GridSpec>, store: SurfaceStore) -> Scene {
    let black = diffuse(Vec3::ZERO);
    let mut lower = object("lower", plate(0.0, SIZE, 8, true), 0, grid.clone());
    if grid.is_none() {
        lower.surface = Some(SurfaceSpec {
            store,
            ..SurfaceSpec::DEFAULT
        });
    }
    let upper = object("upper", plate(d, SIZE, 8, false), 0, None);
    scene(vec![lower, upper], vec![black], Vec::new())
}

/// Probes on a 16 × 16 lattice of cell centres of the lower plate's face.
fn probes() -> Vec<Probe> {
    let n = 16;
    (0..n * n)
        .map(|i| {
            let at = |k: usize| SIZE * ((k as f32 + 0.5) / n as f32 - 0.5);
            Probe {
                point: Vec3::new(at(i % n), 0.0, at(i / n)),
                normal: Vec3::Y,
                geometric_normal: Vec3::Y,
                object: 0,
            }
        })
        .collect()
}

/// Relative RMS error of `estimate` against the truth at the probes.
fn error(estimate: &[Vec3], probes: &[Probe], d: f32) -> f32 {
    let (mut e2, mut t2) = (0.0, 0.0);
    for (e, p) in estimate.iter().zip(probes) {
        let t = truth(p.point.x, p.point.z, d);
        e2 += (e.x - t).powi(2);
        t2 += t * t;
    }
    (e2 / t2).sqrt()
}

fn settings() -> BakeSettings {
    settings_with_seed(1024, 1, Vec3::ONE, 77)
}

/// The grid's error and the surface bakes' (hemisphere vectors, SH) with
/// the plates `d` apart.
fn errors(d: f32) -> (f32, f32, f32) {
    let probes = probes();
    let volume = GridSpec::Volume {
        resolution: GridSize::Cell(CELL),
        margin: CELL,
    };
    let with_grid = plates(d, Some(volume), SurfaceStore::HemisphereVector);
    let grid = bake(&with_grid, &settings()).unwrap().grids.remove(0);
    let by_grid: Vec<Vec3> = probes
        .iter()
        .map(|p| {
            grid.irradiance_at(p.point, p.normal, Basis::DEFAULT)
                .unwrap()
        })
        .collect();
    let surface = |store| {
        let with_surface = plates(d, None, store);
        let baked = bake(&with_surface, &settings()).unwrap();
        assert!(baked.grids.is_empty());
        let mut by_surface = vec![Vec3::ZERO; probes.len()];
        surface_estimates(
            &with_surface,
            &baked.surfaces,
            &probes,
            Precision::F32,
            &mut by_surface,
        )
        .unwrap();
        error(&by_surface, &probes, d)
    };
    (
        error(&by_grid, &probes, d),
        surface(SurfaceStore::HemisphereVector),
        surface(SurfaceStore::PaperFit),
    )
}

#[test]
fn between_close_plates_the_surface_bake_beats_the_grid() {
    println!("d/cell  grid error  surface (hemisphere vector)  surface (SH)");
    for ratio in [0.25, 0.5, 1.0, 2.0] {
        let (grid, surface, sh) = errors(ratio * CELL);
        println!(
            "{ratio:6.2}  {:9.2}%  {:26.2}%  {:11.2}%",
            100.0 * grid,
            100.0 * surface,
            100.0 * sh
        );
        if ratio == 0.5 {
            assert!(surface < grid / 3.0, "grid {grid}, surface {surface}");
            assert!(sh < grid / 3.0, "grid {grid}, surface (SH) {sh}");
        }
        if ratio >= 1.0 {
            assert!(
                surface < 0.04 && sh < 0.04,
                "d/cell {ratio}: {surface}, {sh}"
            );
        }
    }
}

#[test]
fn a_surface_bake_is_bit_identical_for_any_thread_count() {
    let scene = plates(0.1, None, SurfaceStore::HemisphereVector);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| bake(&scene, &settings()).unwrap().surfaces)
    };
    let one = run(1);
    assert_eq!(one.len(), 1);
    assert_eq!(one, run(3));
    let report = bake(&scene, &settings()).unwrap().report;
    let s = &report.surfaces[0];
    assert_eq!(s.vertices, 81);
    assert!(s.points >= 81 * 1024 / 16, "{s}");
    assert!(s.relative_noise() > 0.0 && s.relative_noise() < 0.05, "{s}");
    assert!(report.to_string().contains("surface `lower`"), "{report}");
}

/// Width and depth (m) of a slot along z through the middle of a 1 m black
/// plate, which its simplified mesh (a flat 8 × 8 plate) bridges.
const SLOT: (f32, f32) = (0.08, 0.06);

/// Adds the quad `o + s·u + t·v` (`nu × nv` cells) facing `u × v`.
fn quad(mesh: &mut (Vec<Vec3>, Vec<[u32; 3]>), o: Vec3, u: Vec3, v: Vec3, n: (u32, u32)) {
    let first = mesh.0.len() as u32;
    for j in 0..=n.1 {
        for i in 0..=n.0 {
            mesh.0
                .push(o + u * (i as f32 / n.0 as f32) + v * (j as f32 / n.1 as f32));
        }
    }
    let at = |i: u32, j: u32| first + j * (n.0 + 1) + i;
    for j in 0..n.1 {
        for i in 0..n.0 {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            mesh.1.extend([[a, b, c], [a, c, d]]);
        }
    }
}

/// The scan: the plate's top on either side of the slot, the slot's walls
/// and its floor, each face with vertices of its own.
fn slotted_plate() -> ivg_scene::Mesh {
    let (w, h) = SLOT;
    let (z, side) = (Vec3::Z, 0.5 - w / 2.0);
    let mut m = (Vec::new(), Vec::new());
    quad(
        &mut m,
        Vec3::new(-0.5, 0.0, -0.5),
        z,
        Vec3::X * side,
        (16, 8),
    );
    quad(
        &mut m,
        Vec3::new(w / 2.0, 0.0, -0.5),
        z,
        Vec3::X * side,
        (16, 8),
    );
    quad(
        &mut m,
        Vec3::new(-w / 2.0, -h, -0.5),
        z,
        Vec3::X * w,
        (16, 2),
    );
    quad(
        &mut m,
        Vec3::new(-w / 2.0, -h, -0.5),
        Vec3::Y * h,
        z,
        (2, 16),
    );
    quad(
        &mut m,
        Vec3::new(w / 2.0, -h, -0.5),
        z,
        Vec3::Y * h,
        (16, 2),
    );
    let mesh = ivg_scene::Mesh {
        name: "slotted".into(),
        material_ids: vec![0; m.1.len()],
        positions: m.0,
        triangles: m.1,
        ..ivg_scene::Mesh::default()
    };
    mesh.finish(std::path::Path::new("<slotted>")).unwrap().0
}

/// `πL` on the top; on the slot's floor at `x`, `πL (sin φ₂ − sin φ₁) / 2`
/// with `φ` the angles from the normal to the slot's edges (a long slot's
/// view factor to its opening); on a wall at depth `d`, the same with the
/// near edge straight up the wall and the far one `atan(d / w)` above the
/// normal. The slot's faces are black, so that is all they get.
fn slot_truth(p: &Probe) -> f32 {
    let (w, h) = SLOT;
    if p.point.y >= 0.0 {
        return PI;
    }
    if p.normal.y > 0.5 {
        let (a, b) = (
            ((-w / 2.0 - p.point.x) / h).atan(),
            ((w / 2.0 - p.point.x) / h).atan(),
        );
        return PI * (b.sin() - a.sin()) / 2.0;
    }
    let d = -p.point.y;
    PI * (1.0 - d / (w * w + d * d).sqrt()) / 2.0
}

/// Probes every 5 mm across the scan within 0.2 m of the slot (its walls
/// unfolded into the row), so drawn by area: the top at `y = 0`, the walls,
/// the slot's floor at `y = −h`.
fn slot_probes() -> Vec<Probe> {
    let (w, h) = SLOT;
    let mut out = Vec::new();
    let row = |out: &mut Vec<Probe>, point: Vec3, normal: Vec3| {
        for k in 0..40 {
            out.push(Probe {
                point: point + Vec3::Z * (-0.2 + 0.01 * (k as f32 + 0.5)),
                normal,
                geometric_normal: normal,
                object: 0,
            });
        }
    };
    for i in 0..80 {
        let x = -0.2 + 0.005 * (i as f32 + 0.5);
        let y = if x.abs() < w / 2.0 { -h } else { 0.0 };
        row(&mut out, Vec3::new(x, y, 0.0), Vec3::Y);
    }
    for i in 0..(h / 0.005).round() as u32 {
        let y = -0.005 * (i as f32 + 0.5);
        row(&mut out, Vec3::new(-w / 2.0, y, 0.0), Vec3::X);
        row(&mut out, Vec3::new(w / 2.0, y, 0.0), -Vec3::X);
    }
    out
}

/// The relative RMS error at the slot's probes of a surface bake whose
/// points lie where `points` says.
fn slot_error(points: ivg_scene::SurfacePoints) -> f32 {
    let mut slotted = object("slotted", plate(0.0, SIZE, 8, true), 0, None);
    slotted.scan = Some(std::sync::Arc::new(slotted_plate()));
    slotted.surface = Some(SurfaceSpec {
        points,
        ..SurfaceSpec::DEFAULT
    });
    let scene = scene(vec![slotted], vec![diffuse(Vec3::ZERO)], Vec::new());
    let baked = bake(&scene, &settings()).unwrap();
    let probes = slot_probes();
    let mut estimate = vec![Vec3::ZERO; probes.len()];
    surface_estimates(
        &scene,
        &baked.surfaces,
        &probes,
        Precision::F32,
        &mut estimate,
    )
    .unwrap();
    let (mut e2, mut t2) = (0.0, 0.0);
    for (e, p) in estimate.iter().zip(&probes) {
        let t = slot_truth(p);
        e2 += (e.x - t).powi(2);
        t2 += t * t;
    }
    (e2 / t2).sqrt()
}

#[test]
fn points_on_the_scan_see_into_a_slot_the_simplified_mesh_bridges() {
    let on_scan = slot_error(ivg_scene::SurfacePoints::Scan);
    let on_simplified = slot_error(ivg_scene::SurfacePoints::Simplified);
    println!(
        "slot {:?} m under a uniform sky: error {:.2}% with points on the scan, \
         {:.2}% on the simplified mesh",
        SLOT,
        100.0 * on_scan,
        100.0 * on_simplified
    );
    assert!(
        on_scan < 0.85 * on_simplified,
        "{on_scan} vs {on_simplified}"
    );
}
