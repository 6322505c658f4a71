//! `ivg bake`: simplify, bake every grid a scene asks for, write one OpenEXR
//! file per grid, and print the report.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ivg_bake::{BakeSettings, Precision};
use ivg_scene::BakePreset;

#[derive(Args)]
pub struct BakeArgs {
    /// Scene file or model (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Folder for the grid files (created if missing).
    #[arg(short, long, default_value = "out/grids")]
    pub output: PathBuf,
    /// Quality preset; overrides the scene file's.
    #[arg(long, value_parser = ["preview", "production"])]
    pub preset: Option<String>,
    /// Sphere sample paths per grid vertex (overrides preset and scene file).
    #[arg(long)]
    pub samples: Option<u32>,
    /// Maximum bounces per path.
    #[arg(long)]
    pub bounces: Option<u32>,
    /// Random seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Store irradiance as f16 (half the size) instead of f32.
    #[arg(long)]
    pub f16: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn run(args: BakeArgs) -> Result<()> {
    if let Some(n) = args.threads {
        crate::set_threads(n)?;
    }
    let mut scene = crate::load_scene(args.scene.as_deref())?;
    if let Some(p) = &args.preset {
        scene.bake.preset = if p == "production" {
            BakePreset::Production
        } else {
            BakePreset::Preview
        };
    }
    let (scene, simplified) = ivg_scene::simplify::simplify_scene(&scene);
    for s in &simplified {
        println!(
            "simplified `{}`: {} → {} triangles in {:.2} s (error {:.5})",
            s.object, s.source_triangles, s.triangles, s.seconds, s.error
        );
    }
    let mut settings = BakeSettings::from_config(&scene.bake);
    if let Some(n) = args.samples {
        settings.samples_per_vertex = n;
    }
    if let Some(b) = args.bounces {
        settings.max_bounces = b;
    }
    if let Some(s) = args.seed {
        settings.seed = s;
    }
    println!(
        "baking `{}`: {} samples/vertex, ≤ {} bounces, seed {}, {} thread(s)",
        scene.name,
        settings.samples_per_vertex,
        settings.max_bounces,
        settings.seed,
        rayon::current_num_threads()
    );
    let baked = bake_with_progress_bar(&scene, &settings)?;
    print!("{}", baked.report);
    if baked.grids.is_empty() {
        println!("no object asks for a grid: nothing written");
        return Ok(());
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let precision = if args.f16 {
        Precision::F16
    } else {
        Precision::F32
    };
    let mut written = std::collections::HashSet::new();
    for grid in &baked.grids {
        let path = crate::detail::file_for(&args.output, &grid.layout.object, "exr");
        if !written.insert(path.clone()) {
            bail!(
                "two objects map to the grid file {}: rename one",
                path.display()
            );
        }
        ivg_bake::write_grid_with_origin(&path, grid, precision, scene.origin)?;
        let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!(
            "wrote {} ({:.1} KiB)",
            path.display(),
            bytes as f64 / 1024.0
        );
    }
    Ok(())
}

/// Bakes `scene` with an indicatif bar (vertices done, elapsed, ETA); the one
/// progress display of `ivg bake` and `ivg report`.
pub fn bake_with_progress_bar(
    scene: &ivg_scene::Scene,
    settings: &BakeSettings,
) -> Result<ivg_bake::Bake> {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} vertices  {elapsed_precise} elapsed, ETA {eta_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let result = ivg_bake::bake(scene, settings, &progress, &AtomicBool::new(false));
    bar.finish_and_clear();
    Ok(result?)
}
