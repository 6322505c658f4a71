//! The replica error estimate, adaptive sampling to a target error, the
//! depth cutoff, negligible sources and the effect plan, on scenes with
//! known answers. Tolerances come from the numbers of replicas and seeds.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::f32::consts::PI;
use std::sync::atomic::AtomicBool;

use common::*;
use glam::Vec3;
use ivg_bake::adaptive::{AdaptiveSettings, bake_adaptive};
use ivg_bake::effects::{Effect, EffectPlan, Status};
use ivg_bake::grid::DIRECTIONS;
use ivg_bake::replica::FIXED_REPLICAS;
use ivg_bake::{BakeSettings, Baker, VertexState, bake};
use ivg_scene::{GridSpec, Light, LightKind, Mesh, Scene};

/// A quad at height `y` over `[x0, x1] × [z0, z1]`, facing down.
fn ceiling_quad(x0: f32, x1: f32, z0: f32, z1: f32, y: f32) -> Mesh {
    Mesh {
        name: "light".into(),
        positions: vec![
            Vec3::new(x0, y, z0),
            Vec3::new(x1, y, z0),
            Vec3::new(x1, y, z1),
            Vec3::new(x0, y, z1),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material_ids: vec![0, 0],
        ..Mesh::default()
    }
}

/// A closed grey box (2 × 2 × 2) lit by a small area light under its
/// ceiling, or by a point light at the same place.
fn cornell(area: bool) -> Scene {
    let room = box_mesh(
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(1.0, 2.0, 1.0),
        2,
        true,
    );
    let grid = GridSpec::Volume {
        resolution: [3, 3, 3],
        margin: -0.3,
    };
    let mut objects = vec![object("room", room, 0, Some(grid))];
    let mut materials = vec![diffuse(Vec3::splat(0.6))];
    let mut lights = Vec::new();
    if area {
        objects.push(object(
            "light",
            ceiling_quad(-0.25, 0.25, -0.25, 0.25, 1.99),
            1,
            None,
        ));
        materials.push(emissive(Vec3::ZERO, Vec3::splat(20.0)));
    } else {
        lights.push(point_light(Vec3::new(0.0, 1.6, 0.0), 4.0));
    }
    scene(objects, materials, lights)
}

fn settings(samples: u32, seed: u64) -> BakeSettings {
    BakeSettings {
        samples_per_vertex: samples,
        max_bounces: 8,
        seed,
        ..BakeSettings::preview()
    }
}

/// `I_δ,c · δ` of a sample.
fn along(s: &ivg_bake::VertexSample, d: usize, c: usize) -> f64 {
    let v = &s.irradiance;
    f64::from(Vec3::new(comp(v, d, c, 0), comp(v, d, c, 1), comp(v, d, c, 2)).dot(DIRECTIONS[d]))
}

/// `sqrt(Σ stored variance / Σ seed-to-seed variance)` over points and
/// directions, and the tolerance of that ratio: 4σ of the two variance
/// estimates' noise (`2/(dof)` each, normal theory), halved for the root.
/// Variances, not standard deviations, because both are unbiased whatever
/// the tails; the scenes are grey, so every colour follows the same walk and
/// the stored colour-mean error is that of red.
fn error_ratio(scene: &Scene, seeds: u64, samples: u32) -> (f64, f64) {
    let points: Vec<Vec3> = [-0.5f32, 0.5]
        .iter()
        .flat_map(|&x| {
            [0.5f32, 1.4]
                .iter()
                .flat_map(move |&y| [-0.5f32, 0.5].map(|z| Vec3::new(x, y, z)))
        })
        .collect();
    let bakes: Vec<Vec<ivg_bake::VertexSample>> = (0..seeds)
        .map(|seed| {
            Baker::new(scene, settings(samples, 100 + seed))
                .unwrap()
                .bake_points(&points, 0)
        })
        .collect();
    let (mut stored, mut spread) = (0.0, 0.0);
    for p in 0..points.len() {
        for d in 0..6 {
            let x: Vec<f64> = bakes.iter().map(|b| along(&b[p], d, 0)).collect();
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            spread += x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
            stored += bakes
                .iter()
                .map(|b| f64::from(b[p].std_error[d]).powi(2))
                .sum::<f64>()
                / seeds as f64;
        }
    }
    let s = seeds as f64;
    let k = f64::from(FIXED_REPLICAS);
    let items = (points.len() * 6) as f64;
    let tol = 0.5 * 4.0 * (2.0 / (s - 1.0) + 2.0 / ((k - 1.0) * s)).sqrt() / items.sqrt();
    ((stored / spread).sqrt(), tol)
}

#[test]
fn replica_error_matches_seed_to_seed_spread_with_an_area_light() {
    let (ratio, tol) = error_ratio(&cornell(true), 12, 512);
    eprintln!("stored/spread {ratio:.3} ± {tol:.3}");
    assert!(
        (ratio - 1.0).abs() < tol,
        "stored/spread {ratio:.3} ± {tol:.3}"
    );
}

#[test]
fn replica_error_matches_seed_to_seed_spread_with_a_point_light() {
    let (ratio, tol) = error_ratio(&cornell(false), 12, 256);
    eprintln!("stored/spread {ratio:.3} ± {tol:.3}");
    assert!(
        (ratio - 1.0).abs() < tol,
        "stored/spread {ratio:.3} ± {tol:.3}"
    );
}
