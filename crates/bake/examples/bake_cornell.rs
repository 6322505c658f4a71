//! Bakes the Cornell box: loads `CornellBox-Original.obj` (by default the
//! copy in `../shared/assets/cornell`, which `scripts/fetch-assets`
//! downloads), gives every object an 8³ grid, bakes, writes one EXR per grid,
//! reads each back and checks it, and renders a small reference image.
//!
//! ```text
//! cargo run --release -p ivg-bake --example bake_cornell -- [OBJ] [OUT_DIR] [SAMPLES]
//! ```

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use glam::Vec3;
use ivg_bake::{BakeSettings, render_reference};
use ivg_grid::{Precision, read_grid, write_grid};
use ivg_measure::write_image;
use ivg_scene::{Camera, GridSize, GridSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let obj = args.next().map_or_else(
        || ivg_testdata::assets_root().join("cornell/CornellBox-Original.obj"),
        PathBuf::from,
    );
    let out_dir = args
        .next()
        .map_or_else(|| std::env::temp_dir().join("ivg-cornell"), PathBuf::from);
    let samples: u32 = match args.next() {
        Some(s) => s.parse()?,
        None => 256,
    };
    std::fs::create_dir_all(&out_dir)?;

    let mut scene = ivg_scene::load(&obj).map_err(|e| {
        format!("{e} (pass the OBJ's path, or run scripts/fetch-assets to download it)")
    })?;
    for o in &mut scene.objects {
        o.grid = Some(GridSpec::Volume {
            resolution: GridSize::Vertices([8, 8, 8]),
            margin: 0.0,
        });
    }
    println!(
        "loaded {} ({} triangles)",
        obj.display(),
        scene.triangle_count()
    );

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
    let result =
        ivg_bake::bake_with_progress(&scene, &settings, &progress, &AtomicBool::new(false))?;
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
