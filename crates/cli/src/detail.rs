//! `ivg detail`: build the APO octree normal textures and triangle-packed
//! normal atlases that a scene's objects ask for (`detail = ["apo", "atlas"]`),
//! from each full mesh over its simplified copy, and write them as `.apo` and
//! `.atlas` files (formats: `crates/apo/src/file.rs`).
//!
//! The build itself is [`ivg_apo::build_object_detail`], which `ivg report`
//! and the viewer call too, so the figures they print are this command's.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ivg_apo::{ApoParams, AtlasParams, ObjectDetail};
use ivg_scene::{Mesh, Object};

#[derive(Args)]
pub struct DetailArgs {
    /// Scene file or model (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Folder for the detail files (created if missing).
    #[arg(short, long, default_value = "out/detail")]
    pub output: PathBuf,
    /// Deepest APO level (1..=16).
    #[arg(long, default_value_t = ApoParams::standard().max_depth)]
    pub apo_depth: u32,
    /// Atlas memory budget in MiB (the texel density is the largest that fits).
    #[arg(long, default_value_t = (AtlasParams::default().budget_bytes >> 20) as u32)]
    pub atlas_mib: u32,
    /// Atlas page side in texels.
    #[arg(long, default_value_t = AtlasParams::default().page_size)]
    pub page: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Builds what `object.detail` asks for over `simplified` (the object's
/// simplified mesh, `error` its simplification error in scene units) with
/// [`ivg_apo::build_object_detail`], drawing a progress bar per stage.
pub fn build_object_detail(
    object: &Object,
    simplified: &Mesh,
    error: f32,
    apo_params: &ApoParams,
    atlas_params: &AtlasParams,
) -> Result<ObjectDetail> {
    let bar = stage_bar();
    let progress = |structure: &str, p: ivg_apo::Progress| {
        bar.set_message(format!("{structure}: {}", p.stage));
        bar.set_position((p.fraction * 1000.0) as u64);
    };
    let built = ivg_apo::build_object_detail(
        object,
        simplified,
        error,
        (apo_params, atlas_params),
        &progress,
        &AtomicBool::new(false),
    );
    bar.finish_and_clear();
    Ok(built?)
}

/// The simplification target of an object that asks for detail structures,
/// or an error saying why it needs one.
pub fn detail_target(object: &Object) -> Result<ivg_scene::SimplifyTarget> {
    match object.simplify {
        Some(target) => Ok(target),
        None => bail!(
            "object `{}` asks for detail structures but not for simplification: \
             detail restores the full mesh's normals on a simplified copy, so give it `simplify = {{ triangles = N }}`",
            object.name
        ),
    }
}

pub fn run(args: DetailArgs) -> Result<()> {
    if let Some(n) = args.threads {
        crate::set_threads(n)?;
    }
    let scene = crate::load_scene(args.scene.as_deref())?;
    let wanted: Vec<_> = scene
        .objects
        .iter()
        .filter(|o| o.detail.apo || o.detail.atlas)
        .collect();
    if wanted.is_empty() {
        println!(
            "no object of `{}` asks for detail structures: nothing to build",
            scene.name
        );
        return Ok(());
    }
    crate::create_output_dir(&args.output, "-o")?;
    let apo_params = ApoParams {
        max_depth: args.apo_depth,
        ..ApoParams::standard()
    };
    let atlas_params = AtlasParams {
        budget_bytes: u64::from(args.atlas_mib) << 20,
        page_size: args.page,
        ..AtlasParams::default()
    };
    for object in wanted {
        let target = detail_target(object)?;
        let start = Instant::now();
        let simple = ivg_scene::simplify::simplify(&object.mesh, target);
        println!(
            "`{}`: {} → {} triangles (error {:.5}) in {:.2} s",
            object.name,
            simple.source_triangles,
            simple.mesh.triangle_count(),
            simple.error,
            start.elapsed().as_secs_f64()
        );
        let detail = build_object_detail(
            object,
            &simple.mesh,
            simple.error,
            &apo_params,
            &atlas_params,
        )?;
        println!("  full-mesh BVH in {:.2} s", detail.transfer_setup_seconds);
        print_detail_stats(&detail);
        let structures = detail.into_structures(&object.name);
        for (path, bytes) in ivg_apo::write_detail_folder(&args.output, &[structures])? {
            println!(
                "  wrote {} ({:.1} MiB)",
                path.display(),
                bytes as f64 / (1 << 20) as f64
            );
        }
    }
    Ok(())
}
fn stage_bar() -> ProgressBar {
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("  {msg:14} {bar:40} {percent}%  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// What the APO and atlas of one object cost.
fn print_detail_stats(detail: &ObjectDetail) {
    if let Some((_, stats)) = &detail.apo {
        println!(
            "  APO: {} nodes, {} leaves, {:.1} MiB, transfer {:.2} s + build {:.2} s",
            stats.nodes,
            stats.leaves,
            stats.bytes as f64 / (1 << 20) as f64,
            stats.transfer_seconds,
            stats.build_seconds,
        );
    }
    if let Some((_, stats, seconds)) = &detail.atlas {
        println!(
            "  atlas: {} page(s) of {}², {:.0} texels per unit, {:.1} MiB, {:.0}% of texels used, {:.2} s",
            stats.layers,
            stats.page_size,
            stats.texel_density,
            stats.bytes as f64 / (1 << 20) as f64,
            100.0 * stats.occupancy,
            seconds,
        );
    }
}
