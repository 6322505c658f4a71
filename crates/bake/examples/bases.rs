//! Measures each reconstruction basis against path-traced irradiance, with
//! the reference's noise removed.
//!
//! ```text
//! cargo run -p ivg-bake --example bases -- SCENE [PATHS] [RES] [PROBES] [REF]
//! ```
//!
//! Bakes `SCENE` (objects without a grid get a `RES³` 3D grid, margin 0.05)
//! with `PATHS` paths per vertex, then at two probe sets compares every basis's
//! `BakedGrid::irradiance_at` with the irradiance `E(n) = π·mean L` path-traced
//! from `REF` cosine-weighted directions, in two independent halves `r1`, `r2`:
//!
//! - *surface probes*: `PROBES` points sampled by area on the objects with
//!   grids, with their face normal, looked up in their object's grid
//!   (reconstruction and interpolation error together);
//! - *off-axis surface probes*: the same, keeping only normals that are not
//!   axis-aligned (statues rather than walls);
//! - *vertex probes*: `PROBES` valid 3D grid vertices with uniformly random
//!   normals (the reconstruction alone: no interpolation at a vertex).
//!
//! Relative error `sqrt(Σ (a−r1)·(a−r2) / Σ r̄²)` over RGB and probes (the
//! cross term has no reference-noise floor; the bake's own noise stays in),
//! ± one standard error from the spread of the per-probe terms, per normal
//! class: axis (`max|n_a| ≥ 0.99`), face diagonal, body diagonal
//! (`min|n_a| ≥ 0.3`) and, overlapping them, downward (`n_y < −0.3`).

mod support;

use glam::Vec3;
use ivg_bake::sampling::{Distribution, Rng, cosine_hemisphere, uniform_sphere, uniform_triangle};
use ivg_bake::{BakeSettings, Baker, PathParams, bake};
use ivg_grid::{BakedGrid, Basis, GridKind, VertexState};
use ivg_testdata::example::ExampleArgs;
use rayon::prelude::*;

struct Probe {
    point: Vec3,
    normal: Vec3,
    grid: usize,
}

const CLASSES: [&str; 5] = ["all", "axis", "face-diagonal", "body-diagonal", "downward"];

fn classes(n: Vec3) -> [bool; 5] {
    let a = n.abs();
    let axis = a.max_element() >= 0.99;
    let body = !axis && a.min_element() >= 0.3;
    [true, axis, !axis && !body, body, n.y < -0.3]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = ExampleArgs::from_env();
    let path = args.scene("usage: bases SCENE [PATHS] [RES] [PROBES] [REF]")?;
    let paths: u32 = args.number(2, 1024);
    let probes: usize = args.number(4, 1000);
    let reference: u32 = args.number(5, 1024);
    let scene = support::scene_with_grids(path, args.number(3, 8))?;
    let settings = support::study_settings(&scene, paths);
    let start = std::time::Instant::now();
    let baked = bake(&scene, &settings)?;
    println!(
        "{}: {} grids baked with {paths} paths per vertex in {:.1} s; reference {reference} paths per probe",
        path.display(),
        baked.grids.len(),
        start.elapsed().as_secs_f64()
    );
    let surface = surface_probes(&scene, &baked.grids, probes, false);
    let off_axis = surface_probes(&scene, &baked.grids, probes, true);
    let vertex = vertex_probes(&baked.grids, probes);
    let baker = Baker::new(&scene, settings)?;
    let params = PathParams {
        max_bounces: settings.max_bounces,
        rr_start_bounce: settings.rr_start_bounce,
        environment: settings.environment,
    };
    instrument(&scene, &settings, &baked.grids, probes, reference)?;
    for (name, set) in [
        ("surface probes", &surface),
        ("off-axis surface probes", &off_axis),
        ("vertex probes", &vertex),
    ] {
        let halves: Vec<[Vec3; 2]> = set
            .par_iter()
            .enumerate()
            .map(|(i, p)| [1, 2].map(|h| irradiance(&baker, &params, p, reference, h, i as u64)))
            .collect();
        println!("\n{name} ({}):", set.len());
        println!(
            "{:15} {}",
            "basis",
            CLASSES.map(|c| format!("{c:>20}")).join("")
        );
        for basis in Basis::ALL {
            let mut sums = [(0.0f64, 0.0f64, 0.0f64, 0usize); 5];
            for (p, r) in set.iter().zip(&halves) {
                let a = baked.grids[p.grid].irradiance_at(p.point, p.normal, basis)?;
                let t = ((a - r[0]) * (a - r[1])).element_sum() as f64;
                let d = ((r[0] + r[1]) * 0.5).length_squared() as f64;
                for (s, on) in sums.iter_mut().zip(classes(p.normal)) {
                    if on {
                        *s = (s.0 + t, s.1 + d, s.2 + t * t, s.3 + 1);
                    }
                }
            }
            let cells = sums.map(|(t, d, tt, n)| {
                if n < 2 || d <= 0.0 {
                    return format!("{:>20}", "-");
                }
                let mse = t / d;
                let var = (tt / n as f64 - (t / n as f64).powi(2)).max(0.0);
                let se = (var * n as f64).sqrt() / d;
                let rms = |m: f64| m.max(0.0).sqrt() * 100.0;
                format!(
                    "{:>20}",
                    format!(
                        "{:.1}% [{:.1},{:.1}] n{n}",
                        rms(mse),
                        rms(mse - se),
                        rms(mse + se)
                    )
                )
            });
            println!("{:15} {}", basis.name(), cells.join(""));
        }
    }
    Ok(())
}

/// The accuracy instrument's probes (`ivg_bake::accuracy`: shading normals,
/// robust offsets, stratified two-half reference): every basis's error per
/// normal class, with its confidence interval.
fn instrument(
    scene: &ivg_scene::Scene,
    settings: &BakeSettings,
    grids: &[BakedGrid],
    count: usize,
    reference: u32,
) -> Result<(), Box<dyn std::error::Error>> {
    use ivg_bake::accuracy::{Instrument, ProbeSettings};
    let set = Instrument::new(scene, settings)?.probe_set(&ProbeSettings {
        count,
        paths_per_half: reference / 2,
        ..ProbeSettings::standard()
    })?;
    let grid_of: Vec<Option<usize>> = scene
        .objects
        .iter()
        .map(|o| grids.iter().position(|g| g.layout.object == o.name))
        .collect();
    println!(
        "\ninstrument probes ({}, {} paths per half, {:.1} s):",
        set.probes.len(),
        reference / 2,
        set.seconds
    );
    for basis in Basis::ALL {
        let mut estimate = Vec::with_capacity(set.probes.len());
        for p in &set.probes {
            let g = grid_of[p.object].ok_or("a probe on an object without a grid")?;
            estimate.push(grids[g].irradiance_at(p.point, p.normal, basis)?);
        }
        let mut cells = Vec::new();
        for (c, name) in CLASSES.iter().enumerate() {
            let keep = |i: usize| classes(set.probes[i].normal)[c];
            let n = (0..set.probes.len()).filter(|&i| keep(i)).count();
            cells.push(match set.reference.error_where(&estimate, keep) {
                Ok(e) if n > 1 => format!("{name} {e} (n {n})"),
                _ => format!("{name} - (n {n})"),
            });
        }
        println!("{:15} {}", basis.name(), cells.join("; "));
    }
    Ok(())
}

/// `E(n) = π/R Σ L(ω_i)`, ω cosine-distributed: half `h` of the reference.
fn irradiance(baker: &Baker<'_>, params: &PathParams, p: &Probe, r: u32, h: u64, i: u64) -> Vec3 {
    let mut rng = Rng::for_item(1000 + h, 77, i);
    let mut stats = Default::default();
    let mut sum = Vec3::ZERO;
    for _ in 0..r {
        let w = cosine_hemisphere(p.normal, rng.next_f32(), rng.next_f32());
        let (l, _) = baker
            .path_tracer()
            .incoming(p.point, w, params, &mut rng, &mut stats);
        if l.is_finite() {
            sum += l;
        }
    }
    sum * (std::f32::consts::PI / r as f32)
}

/// `count` probes by area (with `off_axis`, only those whose normal is not
/// axis-aligned, from at most 50·count draws).
fn surface_probes(
    scene: &ivg_scene::Scene,
    grids: &[BakedGrid],
    count: usize,
    off_axis: bool,
) -> Vec<Probe> {
    let mut tris = Vec::new();
    let mut weights = Vec::new();
    for o in &scene.objects {
        let Some(g) = grids.iter().position(|g| g.layout.object == o.name) else {
            continue;
        };
        let shift = o.mesh.origin.as_vec3();
        for t in 0..o.mesh.triangles.len() {
            let [a, b, c] = o.mesh.triangle_positions(t).map(|v| v + shift);
            let cross = (b - a).cross(c - a);
            if cross.length() > 0.0 {
                weights.push(f64::from(cross.length()));
                tris.push(([a, b, c], cross.normalize(), g));
            }
        }
    }
    let Some(dist) = Distribution::new(&weights) else {
        return Vec::new();
    };
    let mut rng = Rng::new(5);
    (0..count * 50)
        .map(|_| {
            let ([a, b, c], n, grid) = tris[dist.sample(rng.next_f32())];
            let uv = uniform_triangle(rng.next_f32(), rng.next_f32());
            let p = a + (b - a) * uv.x + (c - a) * uv.y;
            Probe {
                point: p + n * 1e-3,
                normal: n,
                grid,
            }
        })
        .filter(|p| !off_axis || !classes(p.normal)[1])
        .take(count)
        .collect()
}

fn vertex_probes(grids: &[BakedGrid], count: usize) -> Vec<Probe> {
    let mut all = Vec::new();
    for (g, grid) in grids.iter().enumerate() {
        if grid.layout.kind != GridKind::Volume {
            continue;
        }
        for (v, p) in grid.layout.positions().into_iter().enumerate() {
            if grid.state[v] == VertexState::Valid {
                all.push((p, g));
            }
        }
    }
    let mut rng = Rng::new(9);
    if all.is_empty() {
        return Vec::new();
    }
    (0..count)
        .map(|_| {
            let (point, grid) = all[(rng.next_u32() as usize) % all.len()];
            Probe {
                point,
                normal: uniform_sphere(rng.next_f32(), rng.next_f32()),
                grid,
            }
        })
        .collect()
}
