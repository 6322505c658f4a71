//! Bakes with known answers. Tolerances are k·σ/√N from the sample count:
//! σ is derived analytically where the integrand is simple, and taken from
//! the baker's own standard-error estimate where it is not (from randomised
//! replicas, valid under the stratified sampling).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;

use glam::Vec3;
use ivg_bake::{BakeSettings, Baker, bake};
use ivg_grid::VertexState;
use ivg_grid::grid::DIRECTIONS;
use ivg_scene::{GridSize, GridSpec};
use ivg_testdata::scenes::*;

fn settings(samples: u32, bounces: u32, environment: Vec3) -> BakeSettings {
    settings_with_seed(samples, bounces, environment, 1234)
}

#[test]
fn meshes_face_the_way_they_claim() {
    for (mesh, inward) in [
        (box_mesh(Vec3::ZERO, Vec3::ONE, 3, false), false),
        (box_mesh(Vec3::ZERO, Vec3::ONE, 3, true), true),
        (icosphere(Vec3::splat(0.5), 1.0, 2, false), false),
        (icosphere(Vec3::splat(0.5), 1.0, 2, true), true),
    ] {
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = mesh.triangle_positions(t);
            let outward = (b - a)
                .cross(c - a)
                .dot((a + b + c) / 3.0 - Vec3::splat(0.5))
                > 0.0;
            assert_eq!(outward, !inward);
        }
    }
}

#[test]
fn uniform_environment_gives_pi_l_delta() {
    // No geometry: L(ω) = L. X = 4πL (ω·δ)⁺ has mean πL and variance
    // (16π²/6 − π²) L² per δ component; off-axis components X = 4πL ω_e [ω·δ>0]
    // have mean 0 and variance 16π²L²/6.
    let l = Vec3::new(1.0, 0.5, 2.0);
    let n = 4096;
    let scene = scene(Vec::new(), Vec::new(), Vec::new());
    let baker = Baker::new(&scene, settings(n, 4, l)).unwrap();
    let points = [Vec3::ZERO, Vec3::new(3.0, -1.0, 7.0)];
    for s in baker.bake_points(&points, 0) {
        for (d, delta) in DIRECTIONS.iter().enumerate() {
            for c in 0..3 {
                let lc = l[c];
                let sigma_on = PI * lc * (16.0f32 / 6.0 - 1.0).sqrt();
                let sigma_off = PI * lc * (16.0f32 / 6.0).sqrt();
                for e in 0..3 {
                    let expect = PI * lc * delta[e];
                    let sigma = if delta[e] != 0.0 { sigma_on } else { sigma_off };
                    let got = comp(&s.irradiance, d, c, e);
                    assert!(
                        (got - expect).abs() < 4.0 * sigma / (n as f32).sqrt(),
                        "δ {d} c {c} e {e}: {got} vs {expect}"
                    );
                }
            }
            // The stored standard error comes from randomised replicas: for
            // this smooth integrand stratification puts it far below the iid
            // σ/√N (mean over RGB), yet it still covers the actual error.
            let iid_se =
                (16.0f32 / 6.0 - 1.0).sqrt() * PI * l.element_sum() / 3.0 / (n as f32).sqrt();
            assert!(
                s.std_error[d] > 0.0 && s.std_error[d] < 0.5 * iid_se,
                "{:?} vs iid {iid_se}",
                s.std_error
            );
            let got: f32 = (0..3)
                .map(|c| {
                    Vec3::from(std::array::from_fn(|e| comp(&s.irradiance, d, c, e))).dot(*delta)
                })
                .sum::<f32>()
                / 3.0;
            let expect = PI * l.element_sum() / 3.0;
            assert!(
                (got - expect).abs() < 6.0 * s.std_error[d],
                "δ {d}: {got} vs {expect} ± {}",
                s.std_error[d]
            );
        }
        assert_eq!(s.backface_ratio, 0.0);
        assert_eq!(s.nan_samples, 0);
    }
}

#[test]
fn closed_emissive_enclosure_gives_le_over_one_minus_rho() {
    // Every wall has albedo ρ and emission Le: L = Le/(1−ρ) everywhere, so
    // I_δ = π Le/(1−ρ) δ at interior vertices, whatever the geometry.
    // Grey albedo: every channel follows the same random walk, so a channel's
    // standard error is the stored (RGB-mean) one scaled by its emission.
    let rho = Vec3::splat(0.5);
    let le = Vec3::new(1.0, 0.5, 0.25);
    let room = box_mesh(Vec3::splat(-1.0), Vec3::new(1.0, 2.0, 1.5), 4, true);
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([4, 4, 4]),
        margin: 0.0,
    };
    let scene = scene(
        vec![object("room", room, 0, Some(grid))],
        vec![emissive(rho, le)],
        Vec::new(),
    );
    let s = settings(1024, 1000, Vec3::ZERO);
    let out = bake(&scene, &s).unwrap();
    assert!(
        out.report.effects.contains("emissive triangles: 192"),
        "{}",
        out.report.effects
    );
    let g = &out.grids[0];
    let mut checked = 0;
    for k in 1..3 {
        for j in 1..3 {
            for i in 1..3 {
                let v = i + 4 * (j + 4 * k);
                assert_eq!(g.state[v], VertexState::Valid);
                for (d, delta) in DIRECTIONS.iter().enumerate() {
                    for c in 0..3 {
                        let expect = PI * le[c] / (1.0 - rho[c]);
                        let iv = &g.irradiance[v];
                        let got =
                            Vec3::new(comp(iv, d, c, 0), comp(iv, d, c, 1), comp(iv, d, c, 2));
                        let se = g.std_error[v][d] * 3.0 * le[c] / le.element_sum();
                        let tol = 5.0 * se;
                        assert!(
                            (got.dot(*delta) - expect).abs() < tol,
                            "v {v} δ {d} c {c}: {got} vs {expect} ± {tol}"
                        );
                        // Off-axis components: mean 0, σ at most ~1.3× the on-axis one.
                        let off = got - *delta * got.dot(*delta);
                        assert!(off.abs().max_element() < 6.5 * se, "{off} ± {se}");
                    }
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 8);
    assert_eq!(out.report.nan_samples, 0);
}

#[test]
fn closed_enclosure_with_few_bounces_and_roulette_gives_the_truncated_series() {
    // As above, but paths stop after B = 2 scattering events and Russian
    // roulette may end them from the first: L = Le (1 + ρ + ρ²), so
    // I_δ·δ = π L. Every decision past the first direction is taken here
    // (emitter choice and point, each bounce's direction, roulette): were
    // any of them not uniform, the light sample's 1/pdf or the survival
    // probability would be off and the mean with it. The truncated series
    // is 1/8 below the full one, more than 6 standard errors here, so a
    // wrong depth count fails too.
    let (rho, bounces) = (0.5f32, 2);
    let le = Vec3::new(1.0, 0.5, 0.25);
    let room = box_mesh(Vec3::splat(-1.0), Vec3::new(1.0, 2.0, 1.5), 4, true);
    let grid = GridSpec::Volume {
        resolution: GridSize::Vertices([4, 4, 4]),
        margin: 0.0,
    };
    let scene = scene(
        vec![object("room", room, 0, Some(grid))],
        vec![emissive(Vec3::splat(rho), le)],
        Vec::new(),
    );
    let s = BakeSettings {
        rr_start_bounce: 1,
        emissive_direct: ivg_scene::EmissiveDirect::Baked,
        ..settings(4096, bounces, Vec3::ZERO)
    };
    let out = bake(&scene, &s).unwrap();
    let g = &out.grids[0];
    let series: f32 = (0..=bounces).map(|k| rho.powi(k as i32)).sum();
    let full = 1.0 / (1.0 - rho);
    let (mut checked, mut z_sum) = (0, 0.0f32);
    for v in [21, 22, 25, 26, 37, 38, 41, 42] {
        assert_eq!(g.state[v], VertexState::Valid);
        for (d, delta) in DIRECTIONS.iter().enumerate() {
            let iv = &g.irradiance[v];
            let got = (0..3)
                .map(|c| {
                    Vec3::new(comp(iv, d, c, 0), comp(iv, d, c, 1), comp(iv, d, c, 2)).dot(*delta)
                })
                .sum::<f32>()
                / 3.0;
            let expect = PI * le.element_sum() / 3.0 * series;
            let se = g.std_error[v][d];
            assert!(se > 0.0);
            assert!(
                (got - expect).abs() < 5.0 * se,
                "v {v} δ {d}: {got} vs {expect} ± 5 × {se}"
            );
            // The test can tell the truncated series from the full one.
            let gap = PI * le.element_sum() / 3.0 * (full - series);
            assert!(gap > 6.0 * se, "{gap} vs {se}");
            z_sum += (got - expect) / se;
            checked += 1;
        }
    }
    // The 8 vertices' streams are independent; a vertex's six z-scores
    // share paths, so their mean has a variance of at most 1, and the mean
    // of all 48 one of at most 1/8: within 4/√8 of 0 unless the estimator
    // is biased by more than about 1.4 standard errors everywhere.
    assert_eq!(checked, 48);
    let z_mean = z_sum / checked as f32;
    assert!(z_mean.abs() < 4.0 / 8.0f32.sqrt(), "mean z {z_mean}");
}

#[test]
fn point_light_in_a_sphere_bakes_only_the_indirect_light() {
    // Irradiance on the sphere from the light: I/R². Radiance after the first
    // bounce ρI/(πR²), after all bounces ρI/(πR²(1−ρ)); a uniform field of
    // radiance L gives |I_δ| = πL, so I_δ = ρI/(R²(1−ρ)) δ. The direct I/d²
    // term at the vertex is not in the grid. The inscribed icosphere (3
    // subdivisions, facets within 2.6° of the sphere) is at most ~0.5% closer
    // than R: a bias allowance of 1.5% on top of 5 standard errors.
    let (r, rho, intensity) = (1.5f32, 0.5f32, 10.0f32);
    let sphere = icosphere(Vec3::ZERO, r, 3, true);
    let light_at = Vec3::ZERO;
    let scene = scene(
        vec![object("sphere", sphere, 0, None)],
        vec![diffuse(Vec3::splat(rho))],
        vec![point_light(light_at, intensity)],
    );
    let expect = rho * intensity / (r * r * (1.0 - rho));
    let baker = Baker::new(&scene, settings(2048, 1000, Vec3::ZERO)).unwrap();
    // Off the light, and one vertex exactly on it (the direct term is not
    // baked, so nothing diverges there).
    let points = [
        Vec3::new(0.5, 0.4, -0.3),
        light_at,
        Vec3::new(-0.6, 0.0, 0.2),
    ];
    for s in baker.bake_points(&points, 0) {
        for (d, delta) in DIRECTIONS.iter().enumerate() {
            let got = comp(&s.irradiance, d, 0, 0) * delta.x
                + comp(&s.irradiance, d, 0, 1) * delta.y
                + comp(&s.irradiance, d, 0, 2) * delta.z;
            assert!(got.is_finite());
            let tol = 5.0 * s.std_error[d] + 0.015 * expect;
            assert!(
                (got - expect).abs() < tol,
                "δ {d}: {got} vs {expect} ± {tol}"
            );
        }
    }
}

#[test]
fn emissive_sphere_above_a_vertex() {
    // A sphere of radius r and radiance L whose centre is D above the vertex
    // subtends a cap of sin²α = (r/D)²: I_{+y} = πL (r/D)² ŷ exactly, I_{−y} = 0.
    // A sample hits the cap with probability p = (1 − cos α)/2, and
    // X = 4πL ω_y 1[hit] has E[X²] = 16π²L² E[ω_y² 1[hit]] ≤ 16π²L² p.
    let (r, dist, l) = (1.0f32, 2.0f32, 3.0f32);
    let sphere = icosphere(Vec3::new(0.0, dist, 0.0), r, 4, false);
    let scene = scene(
        vec![object("lamp", sphere, 0, None)],
        vec![emissive(Vec3::ZERO, Vec3::splat(l))],
        Vec::new(),
    );
    let n = 16384;
    let baker = Baker::new(&scene, settings(n, 2, Vec3::ZERO)).unwrap();
    let s = &baker.bake_points(&[Vec3::ZERO], 0)[0];
    let expect = PI * l * (r / dist).powi(2);
    let cos_a = (1.0 - (r / dist).powi(2)).sqrt();
    let p = (1.0 - cos_a) / 2.0;
    let sigma = 4.0 * PI * l * p.sqrt();
    let tol = 4.0 * sigma / (n as f32).sqrt() + 0.005 * expect;
    for c in 0..3 {
        let y = comp(&s.irradiance, 2, c, 1);
        assert!((y - expect).abs() < tol, "{y} vs {expect} ± {tol}");
        assert!(comp(&s.irradiance, 2, c, 0).abs() < tol);
        assert!(comp(&s.irradiance, 2, c, 2).abs() < tol);
        assert_eq!(comp(&s.irradiance, 3, c, 1), 0.0);
    }
}

#[test]
fn a_lamp_drawn_per_frame_leaves_only_its_bounced_light_in_the_bake() {
    // A 0.6 m square lamp (radiance L, facing down) 1 m above the vertex and
    // a grey floor 0.5 m below it. Baked in full, the vertex sees
    // I_{+y}·ŷ = L·Σ triangle_irradiance (Lambert's polygon formula, the
    // renderer's); drawn per frame, the lamp seen directly is left out, so
    // I_{+y} is exactly 0, while the floor's bounce (−y) stays. Bound as
    // above: σ ≤ 4πL·sqrt(p), p = Ω/4π ≤ 0.36/4π.
    use ivg_scene::{EmissiveDirect, EmitterPlan};
    let l = 3.0f32;
    let mut lamp = ivg_scene::shapes::quad("lamp", 0.6, 0.6);
    lamp.transform(
        glam::Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)) * glam::Mat4::from_rotation_x(PI),
    );
    let floor = box_mesh(
        Vec3::new(-1.0, -1.0, -1.0),
        Vec3::new(1.0, -0.5, 1.0),
        1,
        false,
    );
    let scene = scene(
        vec![
            object("lamp", lamp, 0, None),
            object("floor", floor, 1, None),
        ],
        vec![
            emissive(Vec3::ZERO, Vec3::splat(l)),
            diffuse(Vec3::splat(0.5)),
        ],
        Vec::new(),
    );
    let EmitterPlan::PerFrame(lights) = EmitterPlan::of_scene(&scene) else {
        panic!("a small flat lamp is drawn per frame");
    };
    let expect = lights[0].irradiance(Vec3::ZERO, Vec3::Y).x;
    let n = 16384;
    let sigma = 4.0 * PI * l * (0.36 / (4.0 * PI)).sqrt();
    let tol = 4.0 * sigma / (n as f32).sqrt() + 0.005 * expect;
    let bake_at = |emissive_direct| {
        let settings = BakeSettings {
            emissive_direct,
            ..settings(n, 2, Vec3::ZERO)
        };
        let baker = Baker::new(&scene, settings).unwrap();
        baker.bake_points(&[Vec3::ZERO], 0).remove(0)
    };
    let baked = bake_at(EmissiveDirect::Baked);
    let per_frame = bake_at(EmissiveDirect::PerFrame);
    for c in 0..3 {
        let y = comp(&baked.irradiance, 2, c, 1);
        assert!((y - expect).abs() < tol, "{y} vs {expect} ± {tol}");
        assert_eq!(comp(&per_frame.irradiance, 2, c, 1), 0.0);
        let bounce = comp(&per_frame.irradiance, 3, c, 1);
        assert!(bounce < 0.0, "the floor's bounce stays: {bounce}");
    }
}

#[test]
fn planar_grid_over_a_textured_floor_under_a_uniform_sky() {
    // A floor of albedo ρ (factor × a constant linear texture) under a sky of
    // radiance L: it reflects ρL. Its 2D grid's vertices, offset above it, see
    // I_{+y} = πL ŷ (the sky) and I_{−y} = −πρL ŷ (the floor, one bounce; a
    // second, huge coplanar ground hides the floor's edges). Both estimators
    // are X = 4π L' |ω_y| over a hemisphere: σ = πL'·sqrt(16/6 − 1).
    use ivg_scene::{ColorSpace, GridSpec, PlaneFacing, Texture};
    let sky = Vec3::new(1.0, 2.0, 0.5);
    let texture = Texture {
        name: "grey".into(),
        source: Default::default(),
        width: 1,
        height: 1,
        rgba8: vec![128, 64, 255, 255],
        color_space: ColorSpace::Linear,
    };
    let rho = Vec3::new(1.0, 1.0, 0.5) * Vec3::new(128.0, 64.0, 255.0) / 255.0;
    let mut material = diffuse(Vec3::new(1.0, 1.0, 0.5));
    material.base_color_texture = Some(0);
    let quad = |half: f32| {
        let mut m = box_mesh(
            Vec3::new(-half, -1.0, -half),
            Vec3::new(half, 0.0, half),
            1,
            false,
        );
        m.uvs = Some(vec![glam::Vec2::new(0.3, 0.7); m.positions.len()]);
        m
    };
    let grid = GridSpec::Planar {
        resolution: GridSize::Vertices([3, 3]),
        facing: PlaneFacing::PosY,
        offset: None,
    };
    let mut s = scene(
        vec![
            object("floor", quad(1.0), 0, Some(grid)),
            object("ground", quad(1000.0), 0, None),
        ],
        vec![material],
        Vec::new(),
    );
    s.textures.push(texture);
    let n = 2048;
    let out = bake(&s, &settings(n, 3, sky)).unwrap();
    let g = &out.grids[0];
    // The floor's box is 1 deep, so its top face is the plane; cells are 1 × 1.
    assert!((g.layout.offset - 0.25).abs() < 1e-6);
    let k = (16.0f32 / 6.0 - 1.0).sqrt() * PI / (n as f32).sqrt();
    for (v, iv) in g.irradiance.iter().enumerate() {
        assert_eq!(g.state[v], VertexState::Valid);
        for c in 0..3 {
            let up = comp(iv, 2, c, 1);
            let down = comp(iv, 3, c, 1);
            assert!(
                (up - PI * sky[c]).abs() < 4.0 * k * sky[c],
                "v {v} c {c}: up {up}"
            );
            let expect = -PI * rho[c] * sky[c];
            assert!(
                (down - expect).abs() < 4.0 * k * rho[c] * sky[c],
                "v {v} c {c}: down {down} vs {expect}"
            );
        }
    }
}

#[test]
fn double_sided_surfaces_are_lit_and_seen_from_both_sides() {
    // A single huge quad (no thickness) under a uniform sky L, seen from
    // below: double-sided, its underside reflects ρL (I_{+y} = πρL ŷ) and is
    // no back face; single-sided, it is a black back face over the upper
    // hemisphere (ratio ≈ 1/2, I_{+y} ≈ 0).
    let (rho, sky, n) = (0.6f32, 2.0f32, 2048u32);
    let g = 1000.0;
    let quad = ivg_scene::Mesh {
        name: "sheet".into(),
        positions: vec![
            Vec3::new(-g, 0.0, g),
            Vec3::new(g, 0.0, g),
            Vec3::new(g, 0.0, -g),
            Vec3::new(-g, 0.0, -g),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material_ids: vec![0, 0],
        ..ivg_scene::Mesh::default()
    };
    let k = 4.0 * (16.0f32 / 6.0 - 1.0).sqrt() * PI / (n as f32).sqrt();
    for double_sided in [true, false] {
        let mut m = diffuse(Vec3::splat(rho));
        m.double_sided = double_sided;
        let s = scene(
            vec![object("sheet", quad.clone(), 0, None)],
            vec![m],
            Vec::new(),
        );
        let baker = Baker::new(&s, settings(n, 3, Vec3::splat(sky))).unwrap();
        let v = &baker.bake_points(&[Vec3::new(0.3, -0.5, 0.2)], 0)[0];
        let up = comp(&v.irradiance, 2, 0, 1);
        let down = comp(&v.irradiance, 3, 0, 1);
        assert!((down + PI * sky).abs() < k * sky, "{down}");
        if double_sided {
            assert_eq!(v.backface_ratio, 0.0);
            assert!((up - PI * rho * sky).abs() < k * rho * sky, "{up}");
        } else {
            assert!(
                (v.backface_ratio - 0.5).abs() < 0.05,
                "{}",
                v.backface_ratio
            );
            // Only rays grazing past the sheet's far edges (0.5 m below, 1 km
            // away) reach the sky above.
            assert!(up.abs() < 1e-3 * PI * sky, "{up}");
        }
    }
}
