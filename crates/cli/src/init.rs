//! `ivg init MODEL -o scene.toml`: a model file as an editable, commented
//! scene file.
//!
//! The file names the model, asks for automatic grids with the cell sizes
//! the model gets by default (`grid = { kind = "auto", ... }`), writes the
//! default sun and sky as a `[[light]]` and `[bake] environment` where the
//! model names no light, ivg's view from inside as `[camera]` where it
//! chose one, and lists as comments the placement ivg found and why. It is written only after it has been read back and gives the same
//! parts; an existing file is kept unless `--force`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use ivg_scene::auto_grids::AutoGrids;
use ivg_scene::{LightKind, Scene, default_light};

/// `ivg init` arguments.
#[derive(Args, Debug)]
pub struct InitArgs {
    /// A .gltf/.glb/.obj/.ply/.ply.gz model.
    pub model: PathBuf,
    /// The scene file to write.
    #[arg(short, long, default_value = "scene.toml")]
    pub output: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Writes the scene file (module doc).
pub fn run(args: InitArgs) -> Result<()> {
    if matches!(
        ivg_scene::FileFormat::of(&args.model)?,
        ivg_scene::FileFormat::SceneFile
    ) {
        bail!(
            "{} is already a scene file: `ivg init` takes a model (.gltf, .glb, .obj, .ply)",
            args.model.display()
        );
    }
    if args.output.exists() && !args.force {
        bail!(
            "{} exists: choose another -o or pass --force to replace it",
            args.output.display()
        );
    }
    let scene = ivg_scene::load(&args.model)?;
    let model = model_path(&args.model, &args.output)?;
    let text = scene_text(&scene, &args.model, &model);
    // Beside the output (the model path is relative to its folder), still
    // ending in `.toml` so that it reads as a scene file.
    let name = args
        .output
        .file_name()
        .unwrap_or_default()
        .to_string_lossy();
    let tmp = args.output.with_file_name(format!(".{name}.ivg-init.toml"));
    std::fs::write(&tmp, &text).with_context(|| format!("writing {}", tmp.display()))?;
    let check = ivg_scene::load(&tmp).map(|s| s.objects.len());
    if check.as_ref().ok() != Some(&scene.objects.len()) {
        let _ = std::fs::remove_file(&tmp);
        bail!(
            "the scene file written for {} does not read back as the same scene ({check:?}): \
             nothing written",
            args.model.display()
        );
    }
    std::fs::rename(&tmp, &args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    println!(
        "wrote {}: `{}`, {} part(s) with grids, {} light(s); `ivg info {}` shows it",
        args.output.display(),
        scene.name,
        scene.objects.iter().filter(|o| o.grid.is_some()).count(),
        scene.lights.len(),
        args.output.display()
    );
    Ok(())
}

/// The model's path as the scene file names it: relative to the file's
/// folder where the model lies below it, absolute otherwise.
fn model_path(model: &Path, output: &Path) -> Result<PathBuf> {
    let model =
        std::fs::canonicalize(model).with_context(|| format!("finding {}", model.display()))?;
    let dir = output.parent().filter(|p| !p.as_os_str().is_empty());
    let dir = std::fs::canonicalize(dir.unwrap_or(Path::new(".")))
        .with_context(|| format!("finding the folder of {}", output.display()))?;
    Ok(model
        .strip_prefix(&dir)
        .map_or(model.clone(), Path::to_path_buf))
}

/// A TOML basic string: JSON's escapes (`\"`, `\\`, `\n`, `\uXXXX`) are
/// TOML's too.
fn quoted(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

/// The scene file's text (module doc).
fn scene_text(scene: &Scene, source: &Path, model: &Path) -> String {
    // The parts cover the model's triangles: their bounds are the model's.
    let diagonal = scene
        .world_bounds()
        .map_or(0.0, |(lo, hi)| (hi - lo).length() as f32);
    let auto = AutoGrids::default();
    let (cell_2d, cell_3d) = auto.cells_for_diagonal(diagonal);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Scene for {}, written by `ivg init` (ivg {}).\n\
         # Every key is explained in assets/scenes/example.toml of the ivg repository;\n\
         # `ivg info` on this file shows what it gives, `ivg bake` bakes it.\n",
        source.display(),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(s, "name = {}\n", quoted(&scene.name));
    let defaulted = scene.lights == vec![default_light::sun()];
    if let Some(e) = scene.bake.environment.filter(|_| defaulted) {
        let _ = writeln!(
            s,
            "[bake]\n# The default sky (uniform radiance seen through any opening); [0, 0, 0]\n\
             # for a closed room lit from inside.\nenvironment = [{}, {}, {}]\n",
            e.x, e.y, e.z
        );
    }
    let _ = writeln!(
        s,
        "[[object]]\nname = {}\npath = {}",
        quoted(&scene.name),
        quoted(&model.to_string_lossy())
    );
    placement_comments(&mut s, scene);
    let _ = writeln!(
        s,
        "grid = {{ kind = \"auto\", cell_2d = {cell_2d}, cell_3d = {cell_3d}, \
         plane_tolerance = {}, min_plane_share = {}, rest = \"{}\" }}\n",
        auto.plane_tolerance,
        auto.min_plane_share,
        auto.rest.name()
    );
    if defaulted {
        write_sun(&mut s);
    }
    write_inside_view(&mut s, scene);
    s
}

/// The view from inside the model, where ivg chose one, as `[camera]`.
fn write_inside_view(s: &mut String, scene: &Scene) {
    let Some(c) = scene
        .cameras
        .first()
        .filter(|c| c.name == ivg_scene::first_view::VIEW_NAME)
    else {
        return;
    };
    let eye = scene.origin + c.position.as_dvec3();
    let target = eye + c.forward().as_dvec3();
    let _ = writeln!(
        s,
        "\n# The model brings no camera and encloses space: the view from inside it\n\
         # that ivg chose (`ivg info` on the model says why).\n\
         [camera]\nposition = [{}, {}, {}]\ntarget = [{}, {}, {}]\nfov_deg = {}",
        eye.x,
        eye.y,
        eye.z,
        target.x,
        target.y,
        target.z,
        c.yfov.to_degrees().round()
    );
}

/// The placement ivg found, as comments.
fn placement_comments(s: &mut String, scene: &Scene) {
    s.push_str(
        "# Grids placed automatically when this file is read: planes holding at least\n\
         # `min_plane_share` of the area get 2D grids of `cell_2d`; the rest gets one 3D\n\
         # grid of `cell_3d` (scene units) with `rest = \"volume\"`, a surface bake on its\n\
         # own vertices with `rest = \"surface\"`. Found now:\n",
    );
    for note in &scene.notes {
        if let Some(n) = note.strip_prefix("automatic grids: ") {
            let _ = writeln!(s, "#   {n}");
        }
    }
    s.push_str(
        "# To place a part yourself, split the model into files and give each its\n\
         # `grid = { kind = \"planar\", cell = ... }` or `{ kind = \"volume\", cell = ... }`.\n\
         # `planar_grids = false` keeps the parts but gives the planes no grid (they\n\
         # read one 3D grid of as many bytes): the baseline to measure against.\n",
    );
}

/// The default sun as a `[[light]]`.
fn write_sun(s: &mut String) {
    let sun = default_light::sun();
    debug_assert!(matches!(sun.kind, LightKind::Directional));
    let (d, c) = (sun.direction, sun.color);
    let _ = writeln!(
        s,
        "# The model names no light: the default sun (lux; `direction` is where its\n\
         # light travels). Replace it with the lights of the place.\n\
         [[light]]\nname = {}\nkind = \"directional\"\ndirection = [{}, {}, {}]\n\
         intensity = {}\ncolor = [{}, {}, {}]",
        quoted(&sun.name),
        d.x,
        d.y,
        d.z,
        sun.intensity,
        c.x,
        c.y,
        c.z
    );
}
