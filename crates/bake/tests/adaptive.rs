//! The replica error estimate, adaptive sampling to a target error, the
//! depth cutoff, negligible sources and the effect plan, on scenes with
//! known answers. Tolerances come from the numbers of replicas and seeds.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;
use std::sync::atomic::AtomicBool;

use glam::Vec3;
use ivg_bake::FIXED_REPLICAS;
use ivg_bake::adaptive::{
    AdaptiveBake, AdaptiveSettings, Decisions, TargetAllocation, bake_adaptive,
};
use ivg_bake::effects::{Effect, EffectPlan, Status};
use ivg_bake::{Bake, BakeSettings, Baker, bake, grid_layouts};
use ivg_grid::grid::DIRECTIONS;
use ivg_scene::{DetailSpec, GridSize, GridSpec, LightKind, Mesh, PlaneFacing, Scene};
use ivg_testdata::scenes::*;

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

/// A 2 cm box of material `material` at `c` carrying a 3D grid `margin`
/// around it: grids inside rooms without vertices on the walls.
fn probe(c: Vec3, margin: f32, resolution: [u32; 3], material: u32) -> ivg_scene::Object {
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices(resolution),
        margin,
    };
    let mesh = box_mesh(c - 0.01, c + 0.01, 1, false);
    object("probe", mesh, material, Some(grid))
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
    let mut objects = vec![
        object("room", room, 0, None),
        probe(Vec3::new(0.0, 1.0, 0.0), 0.6, [4, 4, 4], 0),
    ];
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

fn no_cancel() -> AtomicBool {
    AtomicBool::new(false)
}

fn adaptive_bake(scene: &Scene, s: &BakeSettings, a: &AdaptiveSettings) -> Bake {
    bake_adaptive(scene, s, a, &|_, _| {}, &no_cancel()).unwrap()
}

/// The closed emissive enclosure: `L = Le/(1−ρ)` everywhere.
fn furnace(rho: f32) -> Scene {
    let room = box_mesh(Vec3::splat(-1.0), Vec3::new(1.0, 2.0, 1.5), 2, true);
    scene(
        vec![
            object("room", room, 0, None),
            probe(Vec3::new(0.0, 0.5, 0.25), 0.7, [4, 4, 4], 0),
        ],
        vec![emissive(Vec3::splat(rho), Vec3::splat(1.0))],
        Vec::new(),
    )
}

/// Relative error of every vertex of `bake`'s grid against `I_δ·δ = truth`.
fn actual_errors(bake: &Bake, truth: f64) -> Vec<f64> {
    let g = &bake.grids[0];
    (0..g.irradiance.len())
        .map(|v| {
            let s = ivg_bake::VertexSample {
                irradiance: g.irradiance[v],
                sh: g.sh[v],
                std_error: g.std_error[v],
                backface_ratio: 0.0,
                nan_samples: 0,
                stats: Default::default(),
                offset: Default::default(),
            };
            let e2: f64 = (0..6)
                .map(|d| ((0..3).map(|c| along(&s, d, c)).sum::<f64>() / 3.0 - truth).powi(2))
                .sum();
            e2.sqrt() / (6.0 * truth * truth).sqrt()
        })
        .collect()
}

#[test]
fn adaptive_sampling_reaches_the_target_in_a_furnace() {
    let (rho, target) = (0.5f32, 0.01);
    let s = BakeSettings {
        samples_per_vertex: 16384,
        max_bounces: 1000,
        seed: 7,
        ..BakeSettings::preview()
    };
    let a = AdaptiveSettings {
        depth_cutoff: false,
        ..AdaptiveSettings::new(target, s.samples_per_vertex)
    };
    let out = adaptive_bake(&furnace(rho), &s, &a);
    let report = out.report.adaptive.as_ref().unwrap();
    assert_eq!(report.at_cap, 0, "{report}");
    assert!(report.median_paths < 16384, "{report}");
    let truth = f64::from(PI / (1.0 - rho));
    let errors = actual_errors(&out, truth);
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    // The bake stops once its estimated (energy-weighted) error is ≤ E; in
    // a furnace every vertex weighs the same, so that is the RMS over the
    // vertices. The estimate's own noise (8+ replicas) lets the true error
    // sit a little above it.
    assert!(
        rms < 1.5 * target && rms > 0.0,
        "rms {rms} vs target {target}\n{report}"
    );
}

#[test]
fn adaptive_bakes_are_bit_identical_for_one_and_two_threads() {
    let s = settings(4096, 3);
    // The lamp's direct light is the renderer's, so the grid holds light
    // after a bounce only: 0.035 takes a few rounds.
    let a = AdaptiveSettings::new(0.035, s.samples_per_vertex);
    let scene = cornell(true);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| adaptive_bake(&scene, &s, &a))
    };
    let (one, two) = (run(1), run(2));
    let (r1, r2) = (one.report.adaptive.unwrap(), two.report.adaptive.unwrap());
    assert!(r1.rounds.len() >= 2, "{r1}");
    assert_eq!(r1.histogram, r2.histogram);
    assert!(r1.histogram.len() >= 2, "not adaptive: {r1}");
    assert_eq!(one.grids[0].irradiance, two.grids[0].irradiance);
    assert_eq!(one.grids[0].std_error, two.grids[0].std_error);
    assert_eq!(one.grids[0].sh, two.grids[0].sh);
}

#[test]
fn depth_cutoff_bias_stays_within_its_estimated_tail() {
    // Bounce k carries ρ^k(1−ρ) of the energy: the tail past D is ρ^(D+1).
    let (rho, target) = (0.5f32, 0.02);
    let s = BakeSettings {
        samples_per_vertex: 8192,
        max_bounces: 1000,
        seed: 11,
        ..BakeSettings::preview()
    };
    let out = adaptive_bake(
        &furnace(rho),
        &s,
        &AdaptiveSettings::new(target, s.samples_per_vertex),
    );
    let report = out.report.adaptive.as_ref().unwrap();
    let (d, tail) = report.decisions.depth_cutoff.expect("a cutoff");
    // Budget b·E = 0.005: ρ^(D+1) ≤ 0.005 at D = 7, give or take the pilot's noise.
    let budget = target * AdaptiveSettings::new(target, 8192).bias_fraction;
    assert!((6..=9).contains(&d), "cutoff {d}");
    assert!(tail <= budget);
    let exact_tail = f64::from(rho).powi(d as i32 + 1);
    assert!(exact_tail <= 2.0 * budget, "{d}: {exact_tail}");
    // The bake converges to the truncated sum: ∞-bounce truth × (1 − ρ^(D+1)).
    let truth = f64::from(PI / (1.0 - rho)) * (1.0 - exact_tail);
    let errors = actual_errors(&out, truth);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(
        mean < 1.5 * target,
        "mean error {mean} against the truncated truth"
    );
    assert_eq!(
        out.report.plan.entry(Effect::DeepBounces).unwrap().status,
        Status::Negligible
    );
}

#[test]
fn a_negligible_light_is_skipped_and_a_significant_one_never() {
    let target = 0.02;
    let mut scene = cornell(false);
    let mut dim = point_light(Vec3::new(0.5, 0.3, 0.5), 4e-4);
    dim.name = "dim".into();
    scene.lights.push(dim);
    let mut side = point_light(Vec3::new(-0.6, 1.0, 0.0), 1.0);
    side.name = "side".into();
    scene.lights.push(side);
    let s = settings(2048, 5);
    let a = AdaptiveSettings {
        depth_cutoff: false,
        ..AdaptiveSettings::new(target, s.samples_per_vertex)
    };
    let skipped = adaptive_bake(&scene, &s, &a);
    let status = |b: &Bake, i| b.report.plan.entry(Effect::Light(i)).unwrap().status;
    assert_eq!(status(&skipped, 0), Status::Simulated);
    assert_eq!(status(&skipped, 1), Status::Negligible);
    assert_eq!(status(&skipped, 2), Status::Simulated);
    assert!(
        skipped
            .report
            .warnings
            .iter()
            .any(|w| w.contains("`dim` left out")),
        "{:?}",
        skipped.report.warnings
    );
    let kept = adaptive_bake(
        &scene,
        &s,
        &AdaptiveSettings {
            skip_negligible: false,
            ..a
        },
    );
    assert_eq!(status(&kept, 1), Status::Simulated);
    let mean = |b: &Bake| -> f64 {
        let g = &b.grids[0];
        g.irradiance
            .iter()
            .flatten()
            .map(|&x| f64::from(x).abs())
            .sum::<f64>()
    };
    let moved = (mean(&skipped) / mean(&kept) - 1.0).abs();
    assert!(moved < target, "moved by {moved}");
}

/// An adaptive bake of `layouts` run round by round until it is finished.
fn finished<'b, 'a>(
    baker: &'b Baker<'a>,
    layouts: Vec<ivg_grid::GridLayout>,
    a: AdaptiveSettings,
) -> AdaptiveBake<'b, 'a> {
    let mut ab = AdaptiveBake::new(baker, layouts, a).unwrap();
    while !ab.finished() {
        ab.round(&|| {}, &|| false).unwrap();
    }
    ab
}

/// A floor and a wall under a uniform sky, with a 5×5×2 grid from the
/// corner out: far from both, a vertex sees mostly sky (smooth,
/// stratification integrates it); in the corner it sees mostly bounced
/// light (noisy).
fn corner_under_sky() -> Scene {
    let floor = Mesh {
        name: "floor".into(),
        positions: vec![
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(4.0, 0.0, 2.0),
            Vec3::new(4.0, 0.0, -2.0),
            Vec3::new(0.0, 0.0, -2.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material_ids: vec![0, 0],
        ..Mesh::default()
    };
    let wall = Mesh {
        name: "wall".into(),
        positions: vec![
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(0.0, 0.0, -2.0),
            Vec3::new(0.0, 4.0, -2.0),
            Vec3::new(0.0, 4.0, 2.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material_ids: vec![0, 0],
        ..Mesh::default()
    };
    scene(
        vec![
            object("floor", floor, 0, None),
            object("wall", wall, 0, None),
            probe(Vec3::new(1.0, 1.0, 0.0), 0.9, [5, 5, 2], 0),
        ],
        vec![diffuse(Vec3::splat(0.7))],
        Vec::new(),
    )
}

#[test]
fn adaptive_sampling_spends_fewer_paths_in_the_open_than_in_a_corner() {
    let scene = corner_under_sky();
    let s = BakeSettings {
        samples_per_vertex: 8192,
        environment: Vec3::ONE,
        ..settings(8192, 9)
    };
    let layouts = grid_layouts(&scene, &s).unwrap();
    let positions = layouts[0].positions();
    let baker = Baker::new(&scene, s).unwrap();
    let ab = finished(&baker, layouts, AdaptiveSettings::new(0.008, 8192));
    let paths = ab.paths_per_vertex();
    let median = |mut v: Vec<u64>| {
        v.sort_unstable();
        v[v.len() / 2]
    };
    let corner: Vec<u64> = (0..paths.len())
        .filter(|&t| positions[t].x < 0.5 && positions[t].y < 0.5)
        .map(|t| paths[t])
        .collect();
    let open: Vec<u64> = (0..paths.len())
        .filter(|&t| positions[t].x > 1.4 && positions[t].y > 1.4)
        .map(|t| paths[t])
        .collect();
    assert!(!corner.is_empty() && !open.is_empty());
    let (c, o) = (median(corner), median(open));
    eprintln!("median paths: corner {c}, open {o}");
    assert!(c > o, "corner {c} paths vs open {o}: {paths:?}");
}

#[test]
fn energy_weighted_allocation_reaches_the_grid_target_with_fewer_paths() {
    // Both allocations to the same E: per vertex, every vertex reaches E, so
    // the grid's energy-weighted noise ends at or below E; energy-weighted,
    // the grid reaches E with replicas in proportion to each vertex's spread,
    // which (Neyman) needs the fewest paths for that total.
    let scene = corner_under_sky();
    let s = BakeSettings {
        environment: Vec3::ONE,
        ..settings(8192, 9)
    };
    let layouts = grid_layouts(&scene, &s).unwrap();
    let baker = Baker::new(&scene, s).unwrap();
    let target = 0.008;
    let per_vertex = finished(
        &baker,
        layouts.clone(),
        AdaptiveSettings {
            allocation: TargetAllocation::PerVertex,
            ..AdaptiveSettings::new(target, 8192)
        },
    );
    let energy = finished(&baker, layouts, AdaptiveSettings::new(target, 8192));
    let total = |ab: &AdaptiveBake| ab.paths_per_vertex().iter().sum::<u64>();
    let (pv, ew) = (total(&per_vertex), total(&energy));
    let noise = energy.noise()[0];
    eprintln!(
        "paths per vertex-target {pv}, energy-weighted {ew}; noise {:.4} and {noise:.4}",
        per_vertex.noise()[0]
    );
    assert!(per_vertex.noise()[0] <= target, "per vertex");
    // The stop reads the estimate of the last round; its own noise lets the
    // total sit a little above the target.
    assert!(noise <= 1.15 * target && noise > 0.5 * target, "{noise}");
    assert!(ew < pv, "energy-weighted {ew} paths vs per-vertex {pv}");
    // Per vertex: the variance `se²` of its estimate and its replicas `K`,
    // so one replica spreads `s = se·sqrt(K)`.
    let variance: Vec<f64> = energy
        .samples()
        .iter()
        .map(|v| {
            v.std_error
                .iter()
                .map(|&e| f64::from(e).powi(2))
                .sum::<f64>()
        })
        .collect();
    let m = f64::from(AdaptiveSettings::new(target, 8192).replica_paths);
    let k: Vec<f64> = energy
        .paths_per_vertex()
        .iter()
        .map(|&p| p as f64 / m)
        .collect();
    let spread_sq: Vec<f64> = variance.iter().zip(&k).map(|(v, k)| v * k).collect();
    // Near Neyman's optimum: a fixed count needs `V · Σ s² / Σ se²`
    // replicas for the same noise, and no split spends less than the
    // report's bound times that (Cauchy–Schwarz); the allocation's rounding
    // up and growth margin may add some.
    let bound = energy.report(&Decisions::default()).allocation_bound;
    let fixed =
        variance.len() as f64 * spread_sq.iter().sum::<f64>() / variance.iter().sum::<f64>();
    let spent = k.iter().sum::<f64>() / fixed;
    eprintln!("allocation bound {bound:.3}; spent {spent:.3} of a fixed count's replicas");
    assert!(bound > 0.0 && bound < 1.0, "{bound}");
    // Round 0's eight replicas per vertex already tell it.
    let first = energy.rounds()[0].allocation_bound;
    eprintln!("allocation bound after round 0: {first:.3}");
    assert!(
        (first - bound).abs() < 0.05,
        "{first} after round 0, {bound} at the end"
    );
    assert_eq!(energy.rounds().last().unwrap().allocation_bound, bound);
    assert!(
        spent >= bound * 0.999 && spent <= 1.25 * bound,
        "{spent} vs bound {bound}"
    );
    // More paths where one replica spreads more.
    let mut spread_order: Vec<usize> = (0..spread_sq.len()).collect();
    spread_order.sort_by(|&a, &b| spread_sq[a].total_cmp(&spread_sq[b]));
    let paths = energy.paths_per_vertex();
    let quarter = spread_order.len() / 4;
    let mean = |ts: &[usize]| ts.iter().map(|&t| paths[t]).sum::<u64>() / ts.len() as u64;
    let (low, high) = (
        mean(&spread_order[..quarter]),
        mean(&spread_order[spread_order.len() - quarter..]),
    );
    assert!(
        high > low,
        "low-spread quarter {low} paths, high-spread {high}"
    );
}

/// Statuses of the light and pass entries of a plan.
fn status(plan: &EffectPlan, e: Effect) -> Status {
    plan.entry(e).expect("the plan lists every effect").status
}

#[test]
fn the_plan_lists_exactly_the_effects_present_and_absent_ones_cost_nothing() {
    // A spot, no emission, no environment, one 3D grid, no detail.
    let mut spot_scene = cornell(false);
    spot_scene.lights[0].kind = LightKind::Spot {
        inner_cone_angle: 0.5,
        outer_cone_angle: 1.2,
    };
    let s = settings(64, 1);
    let plan = EffectPlan::new(&spot_scene, &s);
    assert_eq!(status(&plan, Effect::Light(0)), Status::Simulated);
    assert!(plan.entry(Effect::Light(1)).is_none());
    assert_eq!(status(&plan, Effect::MissingKind("point")), Status::Absent);
    assert_eq!(
        status(&plan, Effect::MissingKind("directional")),
        Status::Absent
    );
    assert!(plan.entry(Effect::MissingKind("spot")).is_none());
    assert_eq!(status(&plan, Effect::Emissive), Status::Absent);
    assert_eq!(status(&plan, Effect::Environment), Status::Off);
    assert_eq!(status(&plan, Effect::VolumeGrids), Status::Simulated);
    assert_eq!(status(&plan, Effect::PlanarGrids), Status::Absent);
    assert_eq!(status(&plan, Effect::ShadowPass), Status::Simulated);
    assert_eq!(status(&plan, Effect::ApoDetail), Status::Absent);
    assert_eq!(status(&plan, Effect::AtlasDetail), Status::Absent);
    let out = bake(&spot_scene, &s).unwrap();
    assert_eq!(out.report.plan, plan);
    let baker = Baker::new(&spot_scene, s).unwrap();
    assert_eq!(baker.path_tracer().emissive_triangle_count(), 0);
    baker.bake_points(&[Vec3::new(0.3, 1.2, 0.2)], 0);
    let acc = &baker.accounts()[0];
    assert!(acc.punctual_samples[0] > 0);
    assert_eq!(acc.emissive_samples, 0);
    assert_eq!(acc.emissive_energy, 0.0);
    assert_eq!(acc.environment_energy, 0.0);
    assert!(acc.punctual_energy[0] > 0.0);
    // Nothing is found without scattering: no ray past the last bounce.
    let one = Baker::new(
        &spot_scene,
        BakeSettings {
            max_bounces: 1,
            ..s
        },
    )
    .unwrap();
    let sample = one.bake_point(Vec3::new(0.3, 1.2, 0.2), 0, 0);
    assert_eq!(sample.stats.closest_rays, u64::from(s.samples_per_vertex));

    // Emission and environment, a planar grid and detail; no punctual light.
    let mut area = cornell(true);
    area.objects[2].grid = Some(GridSpec::Planar {
        resolution: GridSize::Vertices([2, 2]),
        facing: PlaneFacing::NegY,
        offset: Some(0.1),
    });
    area.objects[0].detail = DetailSpec {
        apo: true,
        atlas: false,
    };
    let lit = BakeSettings {
        environment: Vec3::splat(0.1),
        max_bounces: 4,
        ..BakeSettings::preview()
    };
    let plan = EffectPlan::new(&area, &lit);
    for kind in ["point", "spot", "directional"] {
        assert_eq!(status(&plan, Effect::MissingKind(kind)), Status::Absent);
    }
    let mut sun = area.clone();
    let mut light = point_light(Vec3::ZERO, 0.0);
    light.kind = LightKind::Directional;
    sun.lights.push(light);
    let sun_plan = EffectPlan::new(&sun, &lit);
    assert!(sun_plan.entry(Effect::MissingKind("directional")).is_none());
    assert_eq!(
        status(&sun_plan, Effect::Light(0)),
        Status::Off,
        "zero intensity"
    );
    assert_eq!(status(&sun_plan, Effect::ShadowPass), Status::Simulated);
    assert_eq!(status(&plan, Effect::Emissive), Status::Simulated);
    assert_eq!(status(&plan, Effect::PlanarGrids), Status::Simulated);
    // The lamp is drawn per frame, so it needs the shadow pass.
    assert_eq!(status(&plan, Effect::AreaLights), Status::Simulated);
    assert_eq!(status(&plan, Effect::ShadowPass), Status::Simulated);
    let baked = BakeSettings {
        emissive_direct: ivg_scene::EmissiveDirect::Baked,
        ..lit
    };
    let baked_plan = EffectPlan::new(&area, &baked);
    assert_eq!(status(&baked_plan, Effect::AreaLights), Status::Off);
    assert_eq!(status(&baked_plan, Effect::ShadowPass), Status::Absent);
    assert_eq!(status(&plan, Effect::ApoDetail), Status::Simulated);
    // The environment reaches nothing inside the closed box, but is simulated.
    assert_eq!(status(&plan, Effect::Environment), Status::Simulated);
    let baker = Baker::new(
        &area,
        BakeSettings {
            environment: lit.environment,
            ..settings(64, 1)
        },
    )
    .unwrap();
    baker.bake_points(&[Vec3::new(0.3, 1.2, 0.2)], 0);
    let acc = &baker.accounts()[0];
    assert!(acc.punctual_samples.is_empty() && acc.punctual_energy.is_empty());
    assert!(acc.emissive_samples > 0 && acc.emissive_energy > 0.0);
}

#[test]
fn measured_shares_add_up_and_point_at_the_light() {
    let mut scene = cornell(false);
    let mut second = point_light(Vec3::new(0.5, 1.0, 0.5), 1.0);
    second.name = "second".into();
    scene.lights.push(second);
    let out = bake(&scene, &settings(256, 2)).unwrap();
    let table = out.report.effect_table.as_ref().unwrap();
    let (sources, bounces): (Vec<_>, Vec<_>) = table
        .rows
        .iter()
        .partition(|r| !r.label.starts_with("bounce"));
    let energy =
        |rows: &[&ivg_bake::effects::EffectRow]| rows.iter().map(|r| r.energy_share).sum::<f64>();
    assert!((energy(&sources) - 1.0).abs() < 1e-9, "{table}");
    assert!((energy(&bounces) - 1.0).abs() < 1e-9, "{table}");
    let time: f64 = bounces.iter().chain(&sources).map(|r| r.time_share).sum();
    assert!(time > 0.0 && time < 1.0 + 1e-9, "{table}");
    // Light reaches the vertex after ≥ 1 bounce (punctual direct is the renderer's).
    assert_eq!(bounces[0].energy_share, 0.0, "{table}");
    // The 4 cd light at the ceiling outshines the 1 cd one.
    assert!(sources[0].energy_share > sources[1].energy_share, "{table}");
    assert!(out.report.to_string().contains("bounce 1"));
}
