//! Bakes the Cornell box: loads `../shared/assets/cornell/CornellBox-Original.obj`
//! (or, while the OBJ loader is not built, the same box built in code), bakes
//! its grids, writes one EXR per grid, reads each back and checks it, and
//! renders a small reference image.
//!
//! ```text
//! cargo run --release -p ivg-bake --example bake_cornell -- [OUT_DIR] [SAMPLES]
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use glam::Vec3;
use ivg_bake::exr_file::{Precision, read_grid, write_grid, write_image};
use ivg_bake::{BakeSettings, bake, reference::render_reference};
use ivg_scene::{Camera, DetailSpec, GridSpec, Material, Mesh, Object, PlaneFacing, Scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out_dir = PathBuf::from(args.next().unwrap_or_else(|| {
        std::env::temp_dir()
            .join("ivg-cornell")
            .to_string_lossy()
            .into_owned()
    }));
    let samples: u32 = match args.next() {
        Some(s) => s.parse()?,
        None => 256,
    };
    std::fs::create_dir_all(&out_dir)?;

    let obj = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/assets/cornell/CornellBox-Original.obj");
    let scene = match ivg_scene::load(&obj) {
        Ok(mut scene) => {
            for o in &mut scene.objects {
                o.grid = Some(GridSpec::Volume {
                    resolution: [8, 8, 8],
                    margin: 0.0,
                });
            }
            println!(
                "loaded {} ({} triangles)",
                obj.display(),
                scene.triangle_count()
            );
            scene
        }
        Err(e) => {
            println!("cannot load the OBJ yet ({e}); building the Cornell box in code");
            cornell_in_code()
        }
    };

    let settings = BakeSettings {
        samples_per_vertex: samples,
        ..BakeSettings::preview()
    };
    let last = AtomicU64::new(0);
    let progress = |done: u64, total: u64| {
        let pct = done * 10 / total.max(1);
        if last.fetch_max(pct, Ordering::Relaxed) < pct {
            println!("  {}%", pct * 10);
        }
    };
    let result = bake(&scene, &settings, &progress, &AtomicBool::new(false))?;
    let r = &result.report;
    println!(
        "baked in {:.2} s (setup {:.3} s): {} paths, {} rays, {:.2} Mrays/s, {} NaN samples, {:.1} MiB",
        r.seconds,
        r.setup_seconds,
        r.paths,
        r.rays,
        r.rays_per_second / 1e6,
        r.nan_samples,
        r.memory_bytes as f64 / (1024.0 * 1024.0)
    );
    println!("effects: {}", r.effects);
    for w in &r.warnings {
        println!("warning: {w}");
    }
    for (g, gr) in result.grids.iter().zip(&r.grids) {
        let path = out_dir.join(format!("{}.exr", gr.object));
        write_grid(&path, g, Precision::F32)?;
        let back = read_grid(&path)?;
        if back != *g {
            return Err(format!(
                "{}: read back differs from what was written",
                path.display()
            )
            .into());
        }
        println!(
            "grid `{}`: {:?} vertices, mean standard error {:.4}, invalid {} (filled {}, unassigned {}) -> {}",
            gr.object,
            g.layout.resolution,
            gr.mean_std_error,
            gr.invalid,
            gr.filled,
            gr.unassigned,
            path.display()
        );
    }

    let camera = scene.cameras.first().cloned().unwrap_or_else(|| {
        Camera::look_at(
            "front",
            Vec3::new(0.0, 1.0, 3.4),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            0.8,
        )
    });
    let reference = render_reference(&scene, &camera, 96, 96, 16, 1)?;
    let path = out_dir.join("reference.exr");
    write_image(&path, &reference.image)?;
    println!(
        "reference 96×96 × 16 spp in {:.2} s ({} rays) -> {}",
        reference.seconds,
        reference.rays,
        path.display()
    );
    Ok(())
}

/// A quad `a b c d` (counter-clockwise seen from its front).
fn quad(name: &str, corners: [Vec3; 4], material: u32) -> Mesh {
    Mesh {
        name: name.into(),
        positions: corners.to_vec(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material_ids: vec![material; 2],
        ..Mesh::default()
    }
}

/// An axis-aligned box rotated about Y by `angle` around its centre, outward.
fn block(name: &str, centre: Vec3, half: Vec3, angle: f32, material: u32) -> Mesh {
    let rot = glam::Quat::from_rotation_y(angle);
    let p = |x: f32, y: f32, z: f32| centre + rot * (half * Vec3::new(x, y, z));
    let v = [
        p(-1., -1., -1.),
        p(1., -1., -1.),
        p(1., 1., -1.),
        p(-1., 1., -1.),
        p(-1., -1., 1.),
        p(1., -1., 1.),
        p(1., 1., 1.),
        p(-1., 1., 1.),
    ];
    let faces: [[usize; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 4, 7, 3],
        [1, 2, 6, 5],
        [3, 7, 6, 2],
        [0, 1, 5, 4],
    ];
    let mut triangles = Vec::new();
    for f in faces {
        triangles.push([f[0] as u32, f[1] as u32, f[2] as u32]);
        triangles.push([f[0] as u32, f[2] as u32, f[3] as u32]);
    }
    Mesh {
        name: name.into(),
        positions: v.to_vec(),
        material_ids: vec![material; triangles.len()],
        triangles,
        ..Mesh::default()
    }
}

fn object(mesh: Mesh, grid: Option<GridSpec>) -> Object {
    let mesh = match mesh.clone().finish(Path::new("<generated>")) {
        Ok((m, _)) => m,
        Err(_) => mesh,
    };
    Object {
        name: mesh.name.clone(),
        source: None,
        mesh,
        grid,
        detail: DetailSpec::default(),
        simplify: None,
    }
}

/// The Cornell box of `CornellBox-Original.obj` (its 2 × 2 × 2 m room, the
/// red and green walls, the two blocks and the ceiling light), in code.
fn cornell_in_code() -> Scene {
    let m = |name: &str, albedo: Vec3, emission: Vec3| Material {
        name: name.into(),
        base_color: albedo,
        emission,
        ..Material::default()
    };
    let materials = vec![
        m("white", Vec3::new(0.725, 0.71, 0.68), Vec3::ZERO),
        m("red", Vec3::new(0.63, 0.065, 0.05), Vec3::ZERO),
        m("green", Vec3::new(0.14, 0.45, 0.091), Vec3::ZERO),
        m("light", Vec3::splat(0.78), Vec3::new(17.0, 12.0, 4.0)),
    ];
    let v = Vec3::new;
    let (x0, x1, y1, z0, z1) = (-1.0, 1.0, 1.99, -1.04, 0.99);
    let objects = vec![
        object(
            quad(
                "floor",
                [v(x0, 0., z1), v(x1, 0., z1), v(x1, 0., z0), v(x0, 0., z0)],
                0,
            ),
            Some(GridSpec::Planar {
                resolution: [16, 16],
                facing: PlaneFacing::PosY,
                offset: None,
            }),
        ),
        object(
            quad(
                "ceiling",
                [v(x0, y1, z1), v(x0, y1, z0), v(x1, y1, z0), v(x1, y1, z1)],
                0,
            ),
            None,
        ),
        object(
            quad(
                "backWall",
                [v(x0, 0., z0), v(x1, 0., z0), v(x1, y1, z0), v(x0, y1, z0)],
                0,
            ),
            None,
        ),
        object(
            quad(
                "rightWall",
                [v(x1, 0., z0), v(x1, 0., z1), v(x1, y1, z1), v(x1, y1, z0)],
                2,
            ),
            None,
        ),
        object(
            quad(
                "leftWall",
                [v(x0, 0., z1), v(x0, 0., z0), v(x0, y1, z0), v(x0, y1, z1)],
                1,
            ),
            None,
        ),
        object(
            quad(
                "light",
                [
                    v(-0.24, 1.98, 0.16),
                    v(-0.24, 1.98, -0.22),
                    v(0.23, 1.98, -0.22),
                    v(0.23, 1.98, 0.16),
                ],
                3,
            ),
            None,
        ),
        object(
            block("shortBox", v(0.33, 0.3, 0.37), Vec3::splat(0.3), -0.3, 0),
            None,
        ),
        object(
            block("tallBox", v(-0.33, 0.6, -0.29), v(0.3, 0.6, 0.3), 0.3, 0),
            Some(GridSpec::Volume {
                resolution: [8, 8, 8],
                margin: 0.25,
            }),
        ),
    ];
    Scene {
        name: "cornell (in code)".into(),
        objects,
        materials,
        ..Scene::default()
    }
}
