//! `ivg publish`: a static web site of a scene ([`ivg_publish`]): the
//! simplified meshes, the baked grids, the surface bakes beside them
//! (`*.surface.exr`, as `ivg render --grids` reads them) and the detail
//! structures, the tour,
//! and a still image rendered here for browsers without WebGPU. Grids and
//! detail are baked and built first where `--grids` / `--detail-dir` have
//! none (into `SITE.work/`, reused by the next run), as the viewer does.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser};
use ivg_grid::Basis;
use ivg_publish::{Budget, SiteInput, Still};
use ivg_render::{GeometryMode, GpuContext, LightMode, RenderOptions, RendererSettings};

#[derive(Args)]
pub struct PublishArgs {
    /// Scene file or model (default: the built-in scene).
    pub scene: Option<PathBuf>,
    /// The site's folder (created; files already there are replaced).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Folder of grid and surface files written by `ivg bake` (default: baked into SITE.work/grids).
    #[arg(long)]
    pub grids: Option<PathBuf>,
    /// Folder of .apo/.atlas files written by `ivg detail` (default: built into SITE.work/detail).
    #[arg(long)]
    pub detail_dir: Option<PathBuf>,
    /// Bake preset for grids baked here: preview or production (default: the scene's).
    #[arg(long)]
    pub preset: Option<String>,
    /// Size limit of the site in megabytes: over it, atlases, then APOs are
    /// left out and the grids drawn in a smaller basis; an error if it still does not fit.
    #[arg(long)]
    pub budget_mb: Option<f64>,
    /// Reconstruction basis of the grids (default: each grid's, as `ivg render`).
    #[arg(long)]
    pub basis: Option<Basis>,
    /// Size of the fallback still image, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x600", value_parser = crate::parse_size)]
    pub still_size: (u32, u32),
    /// Publish objects whose terms forbid redistribution (you have permission).
    #[arg(long)]
    pub allow_restricted: bool,
    /// After writing, serve the site on 127.0.0.1 and print its address (Ctrl-C ends).
    #[arg(long)]
    pub serve: bool,
    /// Port for --serve (0: any free port).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
}

/// `bake::BakeArgs` / `detail::DetailArgs` from command-line words.
#[derive(Parser)]
struct Bake {
    #[command(flatten)]
    args: crate::bake::BakeArgs,
}

#[derive(Parser)]
struct Detail {
    #[command(flatten)]
    args: crate::detail::DetailArgs,
}

fn has_files(dir: &Path, extensions: &[&str]) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            e.path()
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| extensions.contains(&x))
        })
    })
}

pub fn run(args: PublishArgs) -> Result<()> {
    let budget = match args.budget_mb {
        Some(mb) => Budget::megabytes(mb)?,
        None => Budget::default(),
    };
    let scene = crate::load_scene(args.scene.as_deref())?;
    // Before any bake: a scene that may not be published costs nothing.
    ivg_publish::site::check_terms(&scene, args.allow_restricted, &mut Vec::new())?;
    let (simplified, _) = ivg_scene::simplify::simplify_scene(&scene);
    let work = PathBuf::from(format!("{}.work", args.output.display()));
    let scene_word = args.scene.as_ref().map(|p| p.display().to_string());
    // A grid or a surface bake: both come from `ivg bake`'s folder.
    let needs_grids = scene.objects.iter().any(ivg_scene::Object::bakes);
    let grids_dir = args.grids.clone().unwrap_or_else(|| work.join("grids"));
    if needs_grids && !has_files(&grids_dir, &["exr"]) {
        if args.grids.is_some() {
            bail!(
                "--grids {}: no grid files there (run `ivg bake -o {}` first, or leave out --grids to bake here)",
                grids_dir.display(),
                grids_dir.display()
            );
        }
        println!("baking the grids into {}", grids_dir.display());
        let mut words: Vec<String> = vec!["bake".into()];
        words.extend(scene_word.clone());
        words.extend(["-o".into(), grids_dir.display().to_string()]);
        if let Some(p) = &args.preset {
            words.extend(["--preset".into(), p.clone()]);
        }
        crate::bake::run(Bake::try_parse_from(words)?.args)?;
    }
    let stamp = ivg_grid::SceneStamp::of(&simplified);
    let (grids, surfaces) = if needs_grids {
        (
            ivg_grid::read_grid_folder(&grids_dir, &stamp)
                .with_context(|| format!("reading the grids of {}", grids_dir.display()))?,
            ivg_grid::read_surface_folder(&grids_dir, &stamp)
                .with_context(|| format!("reading the surface bakes of {}", grids_dir.display()))?,
        )
    } else {
        (Vec::new(), Vec::new())
    };
    let detail_dir = args
        .detail_dir
        .clone()
        .unwrap_or_else(|| work.join("detail"));
    let wants_detail = scene.objects.iter().any(|o| o.detail.apo || o.detail.atlas);
    if wants_detail && !has_files(&detail_dir, &["apo", "atlas"]) {
        if args.detail_dir.is_some() {
            bail!(
                "--detail-dir {}: no .apo or .atlas files there (run `ivg detail -o {}` first)",
                detail_dir.display(),
                detail_dir.display()
            );
        }
        println!(
            "building the detail structures into {}",
            detail_dir.display()
        );
        let mut words: Vec<String> = vec!["detail".into()];
        words.extend(scene_word.clone());
        words.extend(["-o".into(), detail_dir.display().to_string()]);
        crate::detail::run(Detail::try_parse_from(words)?.args)?;
    }
    let names: Vec<&str> = simplified.objects.iter().map(|o| o.name.as_str()).collect();
    let details = if wants_detail {
        ivg_apo::read_detail_folder(&detail_dir, names)?
    } else {
        Vec::new()
    };
    let still = render_still(
        &args,
        &scene,
        &simplified,
        needs_grids.then_some(&*grids_dir),
        wants_detail.then_some(&*detail_dir),
    )?;
    let input = SiteInput {
        scene: &scene,
        simplified: &simplified,
        grids: &grids,
        surfaces: &surfaces,
        details: &details,
        settings: RendererSettings::default(),
        basis: args.basis,
        with_apo: true,
        with_atlas: true,
        still,
        allow_restricted: args.allow_restricted,
    };
    let (site, report) = ivg_publish::publish(&input, budget)?;
    site.write(&args.output)?;
    for w in &site.warnings {
        println!("warning: {w}");
    }
    println!(
        "wrote {} ({} files)\n{report}",
        args.output.display(),
        site.files.len()
    );
    if args.serve {
        let listener = ivg_publish::serve::bind(args.port)
            .with_context(|| format!("binding 127.0.0.1:{}", args.port))?;
        println!(
            "serving {} at http://{}/ (Ctrl-C ends)",
            args.output.display(),
            listener.local_addr()?
        );
        ivg_publish::serve::serve(&listener, &args.output)?;
    }
    Ok(())
}

/// The still image: `ivg render`'s frame of the first tour step's camera
/// (else camera 0) with the tour's exposure, where a GPU adapter exists.
fn render_still(
    args: &PublishArgs,
    scene: &ivg_scene::Scene,
    simplified: &ivg_scene::Scene,
    grids: Option<&Path>,
    detail_dir: Option<&Path>,
) -> Result<Option<Still>> {
    let gpu = match GpuContext::headless() {
        Ok(gpu) => gpu,
        Err(e) => {
            println!("warning: no still image for browsers without WebGPU ({e})");
            return Ok(None);
        }
    };
    let camera_index = scene.tour.steps.first().map_or(0, |s| s.camera);
    let camera = crate::pick_camera(simplified, camera_index)?;
    let has_apo = detail_dir.is_some() && scene.objects.iter().any(|o| o.detail.apo);
    let mode = if has_apo {
        GeometryMode::Apo
    } else {
        GeometryMode::Simplified
    };
    let mut renderer = crate::render::detail_renderer(
        &gpu, scene, simplified, mode, grids, detail_dir, args.basis,
    )?;
    let (exposure, auto_exposure) = match scene.tour.exposure {
        ivg_scene::tour::TourExposure::Auto => {
            (1.0, Some(ivg_render::tonemap::AutoExposure::snap()))
        }
        ivg_scene::tour::TourExposure::Manual(e) => (e, None),
    };
    let options = RenderOptions {
        detail: mode.detail_mode(),
        exposure,
        auto_exposure,
        light: LightMode::Both,
        ..RenderOptions::default()
    };
    let (w, h) = args.still_size;
    let image = renderer.capture_srgb(&camera, &options, w, h)?;
    let mut png = std::io::Cursor::new(Vec::new());
    image.write_to(&mut png, image::ImageFormat::Png)?;
    Ok(Some(Still {
        png: png.into_inner(),
        camera: camera_index,
        size: (w, h),
    }))
}
