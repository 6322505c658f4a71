//! `ivg reference`: a path-traced image of a camera view with full global
//! illumination (punctual lights included): the ground truth for render
//! tests and accuracy figures. Written as linear OpenEXR.
//!
//! [`trace_halves`] traces the same image in two independent halves, the
//! reference `ivg report` and `ivg study` measure renders against: their
//! mean is the reference, their difference its noise, and the estimator
//! ([`ivg_measure::ReferenceHalves`]) cancels that noise.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

#[derive(Args)]
pub struct ReferenceArgs {
    /// Scene file or model (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// Output image (.exr, linear RGB).
    #[arg(short, long, default_value = "out/reference.exr")]
    pub output: PathBuf,
    /// Paths per pixel.
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x800", value_parser = crate::parse_size)]
    pub size: (u32, u32),
    /// Which of the scene's cameras (0 = the default view).
    #[arg(long, default_value_t = 0)]
    pub camera: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Render the simplified scene (what the bake sees) instead of the full one.
    #[arg(long)]
    pub simplified: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// `scene` from `camera` at `width × height`, path-traced twice with `spp`
/// paths per pixel each, with `seeds[0]` then `seeds[1]`.
pub fn trace_halves(
    scene: &ivg_scene::Scene,
    camera: &ivg_scene::Camera,
    (width, height): (u32, u32),
    spp: u32,
    seeds: [u64; 2],
) -> Result<[ivg_bake::Reference; 2]> {
    let half = |seed| ivg_bake::render_reference(scene, camera, width, height, spp, seed);
    Ok([half(seeds[0])?, half(seeds[1])?])
}

pub fn run(args: ReferenceArgs) -> Result<()> {
    if let Some(n) = args.threads {
        crate::set_threads(n)?;
    }
    let ext = args.output.extension().map(|e| e.to_ascii_lowercase());
    if ext.as_deref() != Some(std::ffi::OsStr::new("exr")) {
        bail!(
            "{}: the reference image is linear HDR; give a .exr file name",
            args.output.display()
        );
    }
    let mut scene = crate::load_scene(args.scene.as_deref())?;
    if args.simplified {
        scene = ivg_scene::simplify::simplify_scene(&scene).0;
    }
    let camera = crate::pick_camera(&scene, args.camera)?;
    let (w, h) = args.size;
    println!(
        "path tracing `{}` at {w}×{h}, {} spp, {} thread(s)…",
        scene.name,
        args.spp,
        rayon::current_num_threads()
    );
    let r = ivg_bake::render_reference(&scene, &camera, w, h, args.spp, args.seed)?;
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::create_output_dir(dir, "-o")?;
    }
    ivg_measure::write_image(&args.output, &r.image)?;
    println!(
        "wrote {} in {:.2} s: {} rays ({:.2} Mrays/s), {} NaN sample(s) dropped",
        args.output.display(),
        r.seconds,
        r.rays,
        r.rays as f64 / r.seconds.max(1e-9) / 1e6,
        r.nan_samples
    );
    Ok(())
}
