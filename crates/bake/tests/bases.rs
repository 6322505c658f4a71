//! Reconstruction bases against analytic answers.
//!
//! The vertex data (the paper's 54 values and the SH L2 projection) are
//! built from a radiance function by deterministic quadrature — a Fibonacci
//! set for smooth radiance, a spiral over the cap for a small cone — with the
//! very estimators the bake uses, and the true irradiance is that of the same
//! discretised radiance, so every difference measured is the basis's own.
//! The bounds asserted are the measured errors rounded up (the doc of each
//! test says which); one bake test checks the bake's own estimates.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;

use glam::Vec3;
use ivg_bake::{BakeSettings, Baker};
use ivg_grid::basis::{SH_FLOATS, accumulate_sh};
use ivg_grid::grid::{FLOATS_PER_VERTEX, irradiance_index};
use ivg_grid::{BakedGrid, Basis, GridKind, GridLayout};

/// One quadrature node: a unit direction and its radiance times solid angle.
type Node = (Vec3, Vec3);

const GOLDEN: f32 = 2.399_963_2; // π (3 − √5)

/// `n` Fibonacci directions on the sphere.
fn fibonacci(n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = GOLDEN * i as f32;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Smooth radiance `radiance(ω)` on `n` nodes of equal solid angle.
fn sphere(n: usize, radiance: impl Fn(Vec3) -> Vec3) -> Vec<Node> {
    let w = 4.0 * PI / n as f32;
    fibonacci(n)
        .into_iter()
        .map(|d| (d, radiance(d) * w))
        .collect()
}

/// A cone of half-angle `alpha` around `axis`, radiance `l`, on `n` nodes.
fn cone(axis: Vec3, alpha: f32, l: Vec3, n: usize) -> Vec<Node> {
    let (t, b) = axis.any_orthonormal_pair();
    let omega = 2.0 * PI * (1.0 - alpha.cos());
    (0..n)
        .map(|i| {
            let z = 1.0 - (1.0 - alpha.cos()) * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = GOLDEN * i as f32;
            let d = t * (r * phi.cos()) + b * (r * phi.sin()) + axis * z;
            (d.normalize(), l * (omega / n as f32))
        })
        .collect()
}

/// The bake's estimators on quadrature nodes: the paper's 54 and SH L2.
fn project(nodes: &[Node]) -> ([f32; FLOATS_PER_VERTEX], [f32; SH_FLOATS]) {
    let mut paper = [0.0f64; FLOATS_PER_VERTEX];
    let mut sh = [0.0f64; SH_FLOATS];
    for &(w, x) in nodes {
        let (wd, xd) = (w.as_dvec3(), x.as_dvec3());
        accumulate_sh(&mut sh, xd, wd);
        for axis in 0..3 {
            let d = 2 * axis + usize::from(w[axis] < 0.0);
            for c in 0..3 {
                for e in 0..3 {
                    paper[irradiance_index(d, c, e)] += xd[c] * wd[e];
                }
            }
        }
    }
    (paper.map(|v| v as f32), sh.map(|v| v as f32))
}

/// The exact irradiance of the nodes at `n`.
fn truth(nodes: &[Node], n: Vec3) -> Vec3 {
    nodes.iter().map(|&(w, x)| x * n.dot(w).max(0.0)).sum()
}

fn reconstruct(basis: Basis, data: &([f32; 54], [f32; 27]), n: Vec3) -> Vec3 {
    let c = basis.coefficients(&data.0, Some(&data.1)).unwrap();
    assert_eq!(c.len(), basis.coefficients_per_vertex());
    basis.irradiance(&c, n)
}

/// Uniform radiance: every basis but `paper` is exact at every normal; the
/// paper's formula gives `πL Σ|n_a|³`.
#[test]
fn uniform_radiance_is_exact_except_for_the_papers_cubic_weights() {
    let l = Vec3::new(1.0, 0.5, 2.0);
    let data = project(&sphere(40_000, |_| l));
    for n in fibonacci(300) {
        let cubic: f32 = n.abs().to_array().iter().map(|a| a.powi(3)).sum();
        for basis in Basis::ALL {
            let e = reconstruct(basis, &data, n);
            let expect = if basis == Basis::Paper {
                PI * l * cubic
            } else {
                PI * l
            };
            let err = ((e - expect) / (PI * l)).abs().max_element();
            assert!(err < 2e-3, "{basis} at {n}: {e} vs {expect}");
        }
    }
}

/// Relative errors of each basis over a sphere of normals: (max, RMS) of
/// `|E − E_true| / scale`, the worst colour.
fn errors(nodes: &[Node], scale: f32) -> Vec<(Basis, f32, f32)> {
    let data = project(nodes);
    let normals = fibonacci(2000);
    Basis::ALL
        .into_iter()
        .map(|basis| {
            let (mut max, mut sq) = (0.0f32, 0.0f32);
            for &n in &normals {
                let err = ((reconstruct(basis, &data, n) - truth(nodes, n)) / scale)
                    .abs()
                    .max_element();
                max = max.max(err);
                sq += err * err;
            }
            (basis, max, (sq / normals.len() as f32).sqrt())
        })
        .collect()
}

fn check(what: &str, measured: &[(Basis, f32, f32)], bounds: &[(Basis, f32, f32)]) {
    for ((basis, max, rms), (b, max_bound, rms_bound)) in measured.iter().zip(bounds) {
        assert_eq!(basis, b);
        println!("{what}: {basis:15} max {max:.4} rms {rms:.4}");
        assert!(
            *max <= *max_bound && *rms <= *rms_bound,
            "{what}, {basis}: max {max} (bound {max_bound}), rms {rms} (bound {rms_bound})"
        );
    }
}

/// A small distant source (5° cone, flux Φ): irradiance ≈ Φ max(0, n·l).
/// Errors in units of Φ over 2,000 normals. For a point source SH L2 gives
/// `Φ(¼ + ½cos θ + (5/32)(3cos²θ − 1))` (0.06 too bright at the peak, 0.09
/// at the horizon); SH L1 `Φ(¼ + ½cos θ)` (0.25 at the peak and horizon).
/// Measured (max, RMS): paper 0.229/0.053, ambient-cube 0.394/0.156, sh-l1
/// 0.249/0.124, sh-l2 0.076/0.031, sh-l2-windowed 0.104/0.055, paper-fit
/// 0.130/0.045.
#[test]
fn small_distant_source_errors_are_bounded_per_basis() {
    let l = Vec3::new(0.3, 0.8, -0.5).normalize();
    let alpha = 5f32.to_radians();
    let nodes = cone(l, alpha, Vec3::ONE, 4000);
    let flux = 2.0 * PI * (1.0 - alpha.cos());
    let measured = errors(&nodes, flux);
    check(
        "cone",
        &measured,
        &[
            (Basis::Paper, 0.25, 0.06),
            (Basis::AmbientCube, 0.42, 0.17),
            (Basis::ShL1, 0.26, 0.13),
            (Basis::ShL2, 0.08, 0.035),
            (Basis::ShL2Windowed, 0.11, 0.06),
            (Basis::PaperFit, 0.14, 0.05),
        ],
    );
    // At the source's own direction the paper's formula is exact for a
    // point source (the three hemispheres of l all contain it).
    let data = project(&nodes);
    let e = reconstruct(Basis::Paper, &data, l);
    assert!((e.x / truth(&nodes, l).x - 1.0).abs() < 1e-3, "{e}");
}

/// Light from above (uniform radiance over `y > 0`), dark below: the true
/// irradiance is `πL(1 + n_y)/2`. Odd SH bands above 1 do not reach
/// irradiance, so SH L1 and L2 are exact (and so is the fit to the paper's
/// values); every basis but the windowed one is dark facing down. Measured
/// (max, RMS in units of πL): paper 0.211/0.131, ambient-cube 0.125/0.091,
/// sh-l2-windowed 0.071/0.041, the others below 1e-4.
#[test]
fn light_from_above_dark_below() {
    let nodes = sphere(40_000, |w| if w.y > 0.0 { Vec3::ONE } else { Vec3::ZERO });
    let measured = errors(&nodes, PI);
    check(
        "two-sided",
        &measured,
        &[
            (Basis::Paper, 0.23, 0.14),
            (Basis::AmbientCube, 0.14, 0.10),
            (Basis::ShL1, 1e-3, 1e-3),
            (Basis::ShL2, 1e-3, 1e-3),
            (Basis::ShL2Windowed, 0.08, 0.045),
            (Basis::PaperFit, 1e-3, 1e-3),
        ],
    );
    let data = project(&nodes);
    for basis in Basis::ALL {
        let down = reconstruct(basis, &data, Vec3::NEG_Y).max_element() / PI;
        let bound = if basis == Basis::ShL2Windowed {
            0.08
        } else {
            3e-3
        };
        assert!(down < bound, "{basis} facing down: {down}·π");
    }
}

/// The bake's SH projection: uniform environment L gives `c_0 = 4πL·Y_0`
/// and every basis returns πL within the sampling error at any normal.
#[test]
fn baked_uniform_environment_reconstructs_pi_l_in_every_basis() {
    let l = Vec3::new(1.0, 0.5, 2.0);
    let n = 4096;
    let scene = ivg_testdata::scenes::scene(Vec::new(), Vec::new(), Vec::new());
    let settings = BakeSettings {
        samples_per_vertex: n,
        environment: l,
        seed: 77,
        ..BakeSettings::preview()
    };
    let baker = Baker::new(&scene, settings).unwrap();
    let s = baker.bake_point(Vec3::new(0.5, -2.0, 1.0), 0, 3);
    let y0 = 0.5 / PI.sqrt();
    for c in 0..3 {
        assert!((s.sh[c] - 4.0 * PI * l[c] * y0).abs() < 1e-4 * l[c]);
    }
    // With constant L the estimates' only error is the sample set's
    // imbalance; 4π·|Y_k| ≤ 4π·1.1, so 5/√N in units of πL bounds it widely.
    let data = (s.irradiance, s.sh);
    let tol = 5.0 / (n as f32).sqrt();
    for normal in fibonacci(100) {
        for basis in Basis::ALL.into_iter().filter(|b| *b != Basis::Paper) {
            let e = reconstruct(basis, &data, normal);
            let err = ((e - PI * l) / (PI * l)).abs().max_element();
            assert!(err < tol, "{basis} at {normal}: {e}");
        }
    }
}

/// `irradiance_at`: interpolated trilinearly in the data and clamped to the
/// grid's box, 2D grids bilinearly in their plane; a basis the grid has no
/// data for is a clear error.
#[test]
fn irradiance_at_interpolates_like_the_renderer() {
    // Vertex v holds uniform radiance value(v) in both data sets.
    let at = |value: f32| project(&sphere(4000, |_| Vec3::splat(value)));
    let grid = |kind, resolution: [u32; 3], extent: Vec3| {
        let layout = GridLayout {
            object: "slab".into(),
            kind,
            resolution,
            origin: Vec3::new(1.0, 0.0, 0.0),
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent,
            offset: if kind == GridKind::Planar { 0.5 } else { 0.0 },
        };
        let n = layout.vertex_count();
        let data: Vec<_> = (0..n)
            .map(|v| at(1.0 + (v % resolution[0] as usize) as f32))
            .collect();
        let irradiance = data.iter().map(|d| d.0).collect();
        BakedGrid::from_values(layout, irradiance, data.iter().map(|d| d.1).collect()).unwrap()
    };
    let volume = grid(GridKind::Volume, [3, 2, 2], Vec3::new(2.0, 1.0, 1.0));
    let planar = grid(GridKind::Planar, [3, 2, 1], Vec3::new(2.0, 1.0, 0.0));
    let n = Vec3::new(1.0, 2.0, -2.0) / 3.0;
    for g in [&volume, &planar] {
        for basis in Basis::ALL.into_iter().filter(|b| *b != Basis::Paper) {
            let e = |x: f32| g.irradiance_at(Vec3::new(x, 0.3, 0.7), n, basis).unwrap().x / PI;
            assert!((e(1.0) - 1.0).abs() < 5e-3, "{basis}");
            assert!((e(2.5) - 2.5).abs() < 5e-3, "{basis}");
            assert!((e(-4.0) - 1.0).abs() < 5e-3, "{basis}");
            assert!((e(9.0) - 3.0).abs() < 5e-3, "{basis}");
        }
    }
    let mut old = volume.clone();
    old.sh.clear();
    let e = old
        .irradiance_at(Vec3::ONE, n, Basis::ShL1)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("slab") && e.contains("sh-l1") && e.contains("paper-fit"),
        "{e}"
    );
}
