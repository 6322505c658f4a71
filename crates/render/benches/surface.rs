//! Frame time of an object drawn from its 3D grid against the same object
//! drawn from a surface bake, side by side in one run on one adapter.
//!
//! A procedural statue (20,000 triangles) fills most of an 800×800 frame
//! (override with `IVG_BENCH_SIZE=WxH`), indirect light only, simplified
//! normals, with a synthetic paper-fit 3D grid (12×16×12, geometry-aware,
//! as bakes write by default) or a synthetic paper-fit surface bake: the
//! values do not change the cost. The two renderers alternate over several
//! rounds so that drift on a shared machine hits both; the medians and
//! their ratio are printed with the adapter name.
//!
//! `cargo bench -p ivg-render --bench surface` (add `--profile dev` to skip
//! a release build: the frame is the GPU's, lavapipe's shaders are
//! compiled by LLVM either way).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use glam::Vec3;
use ivg_grid::grid::FLOATS_PER_VERTEX;
use ivg_grid::{
    BakedGrid, Basis, GridKind, GridLayout, Interpolation, SH_FLOATS, SurfaceBake, VertexState,
};
use ivg_render::timing::{FrameRun, frame_times};
use ivg_render::{GpuContext, LightMode, RenderOptions, Renderer, RendererSettings};
use ivg_scene::shapes::{StatueParams, statue};
use ivg_scene::{Camera, EmissiveDirect, GridSize, GridSpec, Material, Object, Scene};

fn main() {
    let gpu = GpuContext::headless().expect("a graphics adapter (lavapipe will do)");
    let size = std::env::var("IVG_BENCH_SIZE")
        .ok()
        .and_then(|s| {
            let (w, h) = s.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .unwrap_or((800, 800));
    let scene = statue_scene();
    let grid = synthetic_grid(&scene.objects[0]);
    let surface = SurfaceBake {
        emissive_direct: grid.emissive_direct,
        ..synthetic_surface(&scene.objects[0])
    };
    let build = || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        r.set_grids(std::slice::from_ref(&grid)).unwrap();
        r
    };
    let mut from_grid = build();
    let mut from_surface = build();
    from_surface
        .set_surfaces(std::slice::from_ref(&surface))
        .unwrap();
    let camera = Camera::look_at(
        "front",
        Vec3::new(0.0, 0.8, 2.2),
        Vec3::new(0.0, 0.8, 0.0),
        Vec3::Y,
        0.75,
    );
    let options = RenderOptions {
        light: LightMode::Indirect,
        ..RenderOptions::default()
    };
    let run = FrameRun {
        camera: &camera,
        options: &options,
        size,
        warmup: 3,
        frames: 10,
    };
    let (mut grid_ms, mut surface_ms) = (Vec::new(), Vec::new());
    let (mut grid_wall, mut surface_wall) = (Vec::new(), Vec::new());
    let mut method = "";
    for _ in 0..3 {
        let g = frame_times(&mut from_grid, &run).unwrap();
        let s = frame_times(&mut from_surface, &run).unwrap();
        method = g.method.label();
        grid_ms.extend(g.milliseconds);
        surface_ms.extend(s.milliseconds);
        grid_wall.extend(g.wall_milliseconds);
        surface_wall.extend(s.wall_milliseconds);
    }
    let (g, s) = (median(&mut grid_ms), median(&mut surface_ms));
    println!(
        "surface bake vs 3D grid, statue of {} triangles, {}×{}, indirect only, on {} ({method}):",
        from_grid.triangle_count(),
        size.0,
        size.1,
        gpu.adapter_name()
    );
    println!(
        "  grid    (paper-fit, geometry-aware): median {g:.2} ms over {} frames",
        grid_ms.len()
    );
    println!(
        "  surface (paper-fit, per vertex):     median {s:.2} ms over {} frames",
        surface_ms.len()
    );
    println!("  surface / grid = {:.3}", s / g);
    let (gw, sw) = (median(&mut grid_wall), median(&mut surface_wall));
    println!(
        "  wall clock, submit to idle: grid {gw:.2} ms, surface {sw:.2} ms, ratio {:.3}",
        sw / gw
    );
    for (name, r) in [("grid", &from_grid), ("surface", &from_surface)] {
        println!("  {name}: {}", r.report().passes.join(", "));
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn statue_scene() -> Scene {
    let params = StatueParams {
        triangles: 20_000,
        ..StatueParams::default()
    };
    let (mesh, _) = statue("statue", params)
        .finish(std::path::Path::new("statue"))
        .unwrap();
    let object = Object {
        name: "statue".into(),
        source: None,
        mesh,
        grid: Some(GridSpec::Volume {
            resolution: GridSize::Vertices([12, 16, 12]),
            margin: 0.1,
        }),
        detail: Default::default(),
        simplify: None,
        surface: None,
        scan: None,
    };
    Scene {
        name: "surface bench".into(),
        objects: vec![object],
        materials: vec![Material {
            name: "grey".into(),
            base_color: Vec3::splat(0.6),
            ..Material::default()
        }],
        ..Scene::default()
    }
}

/// A 12×16×12 grid around the statue, every vertex valid, uniform light
/// with a gentle gradient.
fn synthetic_grid(object: &Object) -> BakedGrid {
    let b = object.mesh.bounds();
    let (lo, hi) = (b.min - Vec3::splat(0.1), b.max + Vec3::splat(0.1));
    let layout = GridLayout {
        object: object.name.clone(),
        kind: GridKind::Volume,
        resolution: [12, 16, 12],
        origin: lo + object.mesh.origin.as_vec3(),
        basis: [Vec3::X, Vec3::Y, Vec3::Z],
        extent: hi - lo,
        offset: 0.0,
    };
    let n = layout.vertex_count();
    let irradiance = (0..n)
        .map(|v| {
            let mut x = [0.0; FLOATS_PER_VERTEX];
            for (d, axis) in ivg_grid::grid::DIRECTIONS.iter().enumerate() {
                for c in 0..3 {
                    for e in 0..3 {
                        x[ivg_grid::grid::irradiance_index(d, c, e)] =
                            std::f32::consts::PI * axis[e] * (1.0 + 0.001 * v as f32);
                    }
                }
            }
            x
        })
        .collect();
    let sh = (0..n)
        .map(|_| {
            let mut x = [0.0; SH_FLOATS];
            x[..3].fill(2.0 * std::f32::consts::PI.sqrt());
            x
        })
        .collect();
    let mut grid = BakedGrid::from_values(layout, irradiance, sh).unwrap();
    grid.interpolation = Interpolation::DEFAULT;
    grid
}

/// A paper-fit surface bake of the statue's vertices: uniform light with a
/// gradient along the height.
fn synthetic_surface(object: &Object) -> SurfaceBake {
    let basis = Basis::PaperFit;
    let k = basis.coefficients_per_vertex();
    let origin = object.mesh.origin.as_vec3();
    let positions: Vec<Vec3> = object.mesh.positions.iter().map(|&p| p + origin).collect();
    let n = positions.len();
    let mut coefficients = vec![0.0; n * k];
    for (v, p) in positions.iter().enumerate() {
        coefficients[v * k..v * k + 3].fill(2.0 * std::f32::consts::PI.sqrt() * (1.0 + 0.3 * p.y));
    }
    SurfaceBake {
        object: object.name.clone(),
        basis,
        positions,
        coefficients,
        std_error: vec![0.0; n],
        state: vec![VertexState::Valid; n],
        triangles: object.mesh.triangles.len() as u32,
        points: n as u64,
        paths_per_point: 1,
        emissive_direct: EmissiveDirect::PerFrame,
    }
}
