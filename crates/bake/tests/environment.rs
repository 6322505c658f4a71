//! Environment maps in the path tracer: a constant map is today's uniform
//! environment (within σ); a small bright sun region lights a floor to its
//! analytic irradiance, with far lower variance when the map is importance
//! sampled (MIS) than when it is found by BSDF sampling only; a scene
//! without a map builds nothing for it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;
use std::path::Path;
use std::sync::Arc;

use glam::Vec3;
use ivg_bake::effects::{Effect, EffectPlan, Status};
use ivg_bake::sampling::{Rng, cosine_hemisphere};
use ivg_bake::{BakeSettings, Baker, PathParams, PathTracer, TraceStats};
use ivg_grid::grid::DIRECTIONS;
use ivg_scene::{EnvironmentMap, Scene};
use ivg_testdata::scenes::*;

fn settings(samples: u32, environment: Vec3) -> BakeSettings {
    BakeSettings {
        samples_per_vertex: samples,
        max_bounces: 3,
        environment,
        seed: 77,
        ..BakeSettings::preview()
    }
}

fn with_map(mut scene: Scene, map: EnvironmentMap) -> Scene {
    scene.bake.environment_map = Some(Arc::new(map));
    scene
}

fn constant_map(l: Vec3, rotation: f32) -> EnvironmentMap {
    EnvironmentMap::new(
        Path::new("constant.hdr"),
        32,
        16,
        vec![l.to_array(); 32 * 16],
        rotation,
        1.0,
    )
    .unwrap()
}

/// A floor: the top face (y = 0, facing up) of a wide flat box.
fn floor_scene(albedo: f32) -> Scene {
    let floor = box_mesh(
        Vec3::new(-60.0, -1.0, -60.0),
        Vec3::new(60.0, 0.0, 60.0),
        1,
        false,
    );
    scene(
        vec![object("floor", floor, 0, None)],
        vec![diffuse(Vec3::splat(albedo))],
        Vec::new(),
    )
}

#[test]
fn a_constant_map_is_the_uniform_environment() {
    let l = Vec3::new(1.0, 0.5, 2.0);
    let n = 4096;
    // No geometry: πL·δ per hemisphere, as the uniform environment gives.
    let empty = with_map(
        scene(Vec::new(), Vec::new(), Vec::new()),
        constant_map(l, 25.0),
    );
    let baker = Baker::new(&empty, settings(n, Vec3::ZERO)).unwrap();
    let s = baker.bake_point(Vec3::ZERO, 0, 0);
    for (d, delta) in DIRECTIONS.iter().enumerate() {
        for c in 0..3 {
            let sigma = PI * l[c] * (16.0f32 / 6.0 - 1.0).sqrt();
            let e = d / 2;
            let got = comp(&s.irradiance, d, c, e);
            let expect = PI * l[c] * delta[e];
            assert!(
                (got - expect).abs() < 4.0 * sigma / (n as f32).sqrt(),
                "{d} {c}: {got} vs {expect}"
            );
        }
    }
    // Over a floor (the map is also light-sampled there): map and uniform
    // environment agree within 5 combined standard errors everywhere.
    let floor = floor_scene(0.5);
    let uniform = Baker::new(&floor, settings(n, l)).unwrap();
    let mapped_scene = with_map(floor_scene(0.5), constant_map(l, 0.0));
    let mapped = Baker::new(&mapped_scene, settings(n, Vec3::ZERO)).unwrap();
    assert!(mapped.path_tracer().environment_map().is_some());
    assert!(uniform.path_tracer().environment_map().is_none());
    for (k, p) in [Vec3::new(0.0, 0.3, 0.0), Vec3::new(2.0, 1.5, -1.0)]
        .into_iter()
        .enumerate()
    {
        let a = uniform.bake_point(p, 0, k as u64);
        let b = mapped.bake_point(p, 0, k as u64);
        for d in 0..6 {
            for c in 0..3 {
                let e = d / 2;
                let (x, y) = (comp(&a.irradiance, d, c, e), comp(&b.irradiance, d, c, e));
                let sigma = (a.std_error[d].powi(2) + b.std_error[d].powi(2)).sqrt() * l[c]
                    / (l.element_sum() / 3.0);
                assert!(
                    (x - y).abs() < 5.0 * sigma + 1e-4,
                    "point {k} δ {d} c {c}: uniform {x}, map {y} (σ {sigma})"
                );
            }
        }
    }
}

/// A 64×32 map, black but for a 2×2-texel sun of radiance S around θ ≈ 50°.
fn sun_map() -> (EnvironmentMap, f64) {
    let (w, h) = (64u32, 32u32);
    let s = 4000.0f32;
    let sun = |x: u32, y: u32| (10..12).contains(&x) && (9..11).contains(&y);
    let texels = (0..w * h)
        .map(|i| {
            if sun(i % w, i / w) {
                [s, s, s]
            } else {
                [0.0; 3]
            }
        })
        .collect();
    let map = EnvironmentMap::new(Path::new("sun.exr"), w, h, texels, 0.0, 1.0).unwrap();
    // E on a horizontal surface: Σ S ∫ cos θ dω = S·Δφ·(sin²θ1 − sin²θ0)/2 per column.
    let dphi = std::f64::consts::TAU / f64::from(w);
    let theta = |y: u32| std::f64::consts::PI * f64::from(y) / f64::from(h);
    let e = 2.0 * f64::from(s) * dphi * (theta(11).sin().powi(2) - theta(9).sin().powi(2)) / 2.0;
    (map, e)
}

/// The irradiance a point just above the floor receives from below, ρ·E:
/// estimated from N cosine-sampled directions (π·mean of the radiance).
fn floor_irradiance(tracer: &PathTracer<'_>, n: usize, seed: u64) -> (f64, f64) {
    let params = PathParams {
        max_bounces: 1,
        rr_start_bounce: 8,
        environment: Vec3::ZERO,
    };
    let mut rng = Rng::new(seed);
    let mut stats = TraceStats::default();
    let origin = Vec3::new(0.0, 0.05, 0.0);
    let values: Vec<f64> = (0..n)
        .map(|_| {
            let d = cosine_hemisphere(Vec3::NEG_Y, rng.next_f32(), rng.next_f32());
            let (l, _) = tracer.incoming(origin, d, &params, &mut rng, &mut stats);
            std::f64::consts::PI * f64::from(l.x)
        })
        .collect();
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    (mean, var.sqrt())
}

#[test]
fn a_small_sun_converges_to_its_analytic_irradiance_far_faster_with_importance_sampling() {
    let (map, e) = sun_map();
    let rho = 0.5;
    let scene = with_map(floor_scene(rho), map);
    let mut tracer = PathTracer::new(&scene).unwrap();
    let truth = f64::from(rho) * e;
    let n = 20_000;
    let (is_mean, is_sigma) = floor_irradiance(&tracer, n, 5);
    tracer.set_environment_importance(false);
    let (bsdf_mean, bsdf_sigma) = floor_irradiance(&tracer, n, 5);
    eprintln!(
        "sun on a floor, ρE = {truth:.3}: importance sampling {is_mean:.3} (σ per path {is_sigma:.3}), \
         BSDF only {bsdf_mean:.3} (σ {bsdf_sigma:.3}): variance ratio {:.0}×",
        (bsdf_sigma / is_sigma).powi(2)
    );
    let se = |s: f64| s / (n as f64).sqrt();
    // The floor ends 60 m away: it misses a cos-weighted fraction < 1e-6 of the view.
    assert!(
        (is_mean - truth).abs() < 4.0 * se(is_sigma) + 1e-3 * truth,
        "{is_mean} vs {truth}"
    );
    assert!(
        (bsdf_mean - truth).abs() < 4.0 * se(bsdf_sigma) + 1e-3 * truth,
        "{bsdf_mean} vs {truth}"
    );
    assert!(
        bsdf_sigma > 10.0 * is_sigma,
        "σ {bsdf_sigma} (BSDF) vs {is_sigma} (IS)"
    );
}

#[test]
fn a_scene_without_a_map_builds_nothing_for_it() {
    let scene = floor_scene(0.5);
    let baker = Baker::new(&scene, settings(64, Vec3::ONE)).unwrap();
    assert!(baker.path_tracer().environment_map().is_none());
    let black = with_map(
        floor_scene(0.5),
        EnvironmentMap::new(Path::new("black.hdr"), 4, 2, vec![[0.0; 3]; 8], 0.0, 1.0).unwrap(),
    );
    let b = Baker::new(&black, settings(64, Vec3::ONE)).unwrap();
    assert!(b.path_tracer().environment_map().is_none());
    // Same samples, same random numbers: bit-identical to the scene without.
    assert_eq!(
        baker.bake_point(Vec3::new(0.0, 0.5, 0.0), 0, 3),
        b.bake_point(Vec3::new(0.0, 0.5, 0.0), 0, 3)
    );
    // The renderer's sky is planned for the scene with a map only.
    let sky = |scene: &Scene| {
        let plan = EffectPlan::new(scene, &settings(64, Vec3::ONE));
        plan.entry(Effect::SkyBackground).map(|e| e.status)
    };
    assert_eq!(sky(&scene), Some(Status::Absent));
    assert_eq!(sky(&black), Some(Status::Simulated));
}

/// A grid vertex in the open sees the sun directly: the map is sampled at
/// the vertex too (MIS against the uniform sphere samples), so 256 samples
/// give the sun's irradiance `E` on the upward hemisphere and `ρE` (light
/// reflected by the floor) on the downward one, each within 4 standard
/// errors, with relative standard errors under 2% and 10% — sphere samples
/// alone hit the 0.03 sr sun about once in 400.
#[test]
fn a_grid_vertex_in_the_open_gets_the_sun_by_importance_sampling() {
    let (map, e) = sun_map();
    let rho = 0.5;
    let scene = with_map(floor_scene(rho), map);
    let s = BakeSettings {
        max_bounces: 1,
        ..settings(256, Vec3::ZERO)
    };
    let baker = Baker::new(&scene, s).unwrap();
    let v = baker.bake_point(Vec3::new(0.0, 0.05, 0.0), 0, 0);
    let up = f64::from(comp(&v.irradiance, 2, 0, 1));
    let down = -f64::from(comp(&v.irradiance, 3, 0, 1));
    let (se_up, se_down) = (f64::from(v.std_error[2]), f64::from(v.std_error[3]));
    eprintln!(
        "vertex: up {up:.2} ± {se_up:.2} (E = {e:.2}), down {down:.2} ± {se_down:.2} (ρE = {:.2})",
        0.5 * e
    );
    assert!((up - e).abs() < 4.0 * se_up + 1e-3 * e, "{up} vs {e}");
    assert!(
        (down - f64::from(rho) * e).abs() < 4.0 * se_down + 1e-3 * e,
        "{down}"
    );
    assert!(
        se_up < 0.02 * e && se_down < 0.1 * f64::from(rho) * e,
        "σ {se_up}, {se_down} of {e}"
    );
}
