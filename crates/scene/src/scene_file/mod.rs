//! TOML scene files: several meshes placed in a room with lights, a camera,
//! and per object the grid, detail structures and simplification it gets.
//!
//! The format, key by key, is documented in `assets/scenes/example.toml`
//! (which a test loads). In short:
//!
//! ```toml
//! name = "Lucy room"
//! missing_file_hint = "…"  # added to every "file does not exist" error
//! [camera]   # position, target, up, fov_deg, near, far
//! [bake]     # preset = "preview" | "production", samples_per_vertex, max_bounces, seed, environment, target_error,
//!            # target_allocation = "energy-weighted" | "per-vertex", environment_map,
//!            # grid_filter = "geometry-aware" | "trilinear", grid_extrapolation (0..1),
//!            # relocation = true | false, emissive_direct = "per-frame" | "baked"
//! [[object]] # path = "scan.ply" (relative to this file; source = "where it comes from")
//!            # or shape = { kind = "quad" | "statue", ... }
//!            # translate, rotate_deg (X then Y then Z), scale, fit_height, material = { ... },
//!            # simplify = { triangles | ratio }, grid = { kind = "volume" | "planar", ... },
//!            # detail = ["apo", "atlas"]
//! [[light]]  # kind = "point" | "spot" | "directional", position, direction or target,
//!            # color, intensity (cd or lux), range, inner_cone_deg, outer_cone_deg
//! ```
//!
//! Object placement: `M = T · F · R · S` — scale, then rotate, then (with
//! `fit_height`) scale uniformly to that height and move the base centre to the
//! origin, then translate. `M` acts on the file's own frame, the survey frame
//! for georeferenced scans: a scan recentred on load (see
//! [`crate::Mesh::origin`]) keeps its survey offset, so scans of one survey
//! keep their relative placement and a `translate` of a wall or a light's
//! `position` may be given in the same survey coordinates. Positions, targets
//! and translations are read and composed in `f64`; once every object is
//! placed the scene's origin is chosen ([`crate::Scene::choose_origin`]) and
//! everything is made relative to it.
//! Unknown keys and bad values are errors naming the file, the line and the key.

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::camera::Camera;
use crate::error::{Result, SceneError};
use crate::light::Light;
use crate::scene::{Scene, file_stem};

mod bake;
mod lights_cameras;
mod objects;
mod placement;
mod schema;
mod tour;

use schema::SceneToml;

/// Loads a TOML scene file and everything it references.
pub fn load(path: &Path) -> Result<Scene> {
    let text = crate::budget::read_regular_text(path)?;
    parse(path, &text)
}

/// Bytes the meshes of `scene`'s objects occupy.
fn scene_mesh_bytes(scene: &Scene) -> u64 {
    scene
        .objects
        .iter()
        .map(|o| o.mesh.memory_bytes() as u64)
        .sum()
}

/// Parses scene-file text; `path` names the file in errors and anchors relative paths.
pub fn parse(path: &Path, text: &str) -> Result<Scene> {
    let file: SceneToml = toml::from_str(text).map_err(|e| {
        let element = e.span().map_or_else(
            || "TOML".to_string(),
            |s| match key_at(text, s.start) {
                Some(key) => format!("{}, {key}", line_col(text, s.start)),
                None => line_col(text, s.start),
            },
        );
        SceneError::parse(path, element, e.message().trim())
    })?;
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let ctx = Ctx {
        path,
        text,
        dir,
        missing_file_hint: file.missing_file_hint.as_deref(),
        room: crate::budget::Room::now(),
    };

    let mut scene = Scene {
        name: file.name.unwrap_or_else(|| file_stem(path)),
        source: Some(path.to_path_buf()),
        ..Scene::default()
    };
    if let Some(b) = file.bake {
        scene.bake = ctx.bake(b)?;
    }
    ctx.check_shapes(&file.object)?;
    let mut pending = Pending::default();
    for (i, o) in file.object.iter().enumerate() {
        ctx.object(&mut scene, &mut pending, i, o)?;
        let placed = scene_mesh_bytes(&scene);
        ctx.room.check(
            path,
            &format!("{}, object[{i}]", line_col(text, o.span().start)),
            &format!("the scene's {} objects so far", scene.objects.len()),
            placed,
        )?;
    }
    let auto = std::mem::take(&mut pending.auto);
    ctx.lights_and_cameras(&mut scene, pending, &file.light, file.camera.as_ref())?;
    crate::auto_grids::place_named(&mut scene, &auto);
    let first_view = scene.cameras.len();
    for (i, v) in file.view.iter().enumerate() {
        let camera = ctx.view(v, scene.origin)?;
        if scene.cameras[first_view..]
            .iter()
            .any(|c| c.name == camera.name)
        {
            return ctx.err(
                &v.span(),
                &format!("view[{i}].name"),
                format!("another [[view]] is already named `{}`", camera.name),
            );
        }
        scene.cameras.push(camera);
    }
    scene.tour = ctx.tour(
        file.tour.as_ref(),
        &file.annotation,
        &scene.cameras,
        first_view,
        scene.origin,
    )?;
    scene.generate_missing_tangents();
    Ok(scene)
}

/// Lights and cameras of placed assets, with their world positions in f64,
/// until the scene's origin is known.
#[derive(Default)]
struct Pending {
    lights: Vec<(Light, DVec3)>,
    cameras: Vec<(Camera, DVec3)>,
    /// Objects (by name) whose grids are placed automatically, once the
    /// scene's origin is known.
    auto: Vec<(String, crate::auto_grids::AutoGrids)>,
}

/// The file being read, for errors and relative paths. The methods that
/// build each part of the scene live beside it, one submodule each:
/// [`bake`], [`objects`], [`placement`] and [`lights_cameras`].
struct Ctx<'a> {
    path: &'a Path,
    /// The memory budget's room when the file was opened: the scene's
    /// meshes, summed, are checked against it.
    room: crate::budget::Room,
    text: &'a str,
    dir: PathBuf,
    missing_file_hint: Option<&'a str>,
}

impl Ctx<'_> {
    /// `self.dir/rel`, or an error naming the file, where it comes from
    /// (`source`) and the scene's hint when it does not exist.
    fn existing(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        rel: &Path,
        source: Option<&str>,
    ) -> Result<PathBuf> {
        let full = self.dir.join(rel);
        if full.exists() {
            return Ok(full);
        }
        let mut message = format!("`{}` does not exist", full.display());
        for extra in [
            source.map(|s| format!("it is {s}")),
            self.missing_file_hint.map(str::to_string),
        ]
        .into_iter()
        .flatten()
        {
            message.push_str("; ");
            message.push_str(&extra);
        }
        self.err(span, key, message)
    }

    fn err<T>(
        &self,
        span: &std::ops::Range<usize>,
        what: &str,
        message: impl Into<String>,
    ) -> Result<T> {
        Err(SceneError::parse(
            self.path,
            format!("{}, {what}", line_col(self.text, span.start)),
            message,
        ))
    }

    /// An error found in an object's mesh after the file placed it, reported
    /// at the object's line (the mesh file itself was fine).
    fn overflow(&self, span: &std::ops::Range<usize>, key: &str, e: SceneError) -> SceneError {
        let message = match e {
            SceneError::Parse {
                element, message, ..
            } => format!("{element}: {message}"),
            other => other.to_string(),
        };
        SceneError::parse(
            self.path,
            format!("{}, {key}", line_col(self.text, span.start)),
            message,
        )
    }
}

/// The dotted key whose value holds byte `offset`, read from the text around
/// it (the serde error of a mistyped value names only its position): the
/// last table header above (`[bake]`, `[[object]]`), the line's first key,
/// and the key of an inline table's entry the offset falls in, e.g.
/// `object.grid.resolution`. `None` when the offset's line assigns no key
/// before it (a continued multi-line array).
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[line_start..offset];
    let first = before.split_once('=')?.0.trim();
    let last = before.rsplit_once('=')?.0;
    let inner = last.rsplit(['{', ',']).next().unwrap_or(last).trim();
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(['[', ']']).trim());
    let mut parts: Vec<&str> = table.into_iter().collect();
    parts.push(first);
    if inner != first {
        parts.push(inner);
    }
    let valid = |k: &&str| {
        !k.is_empty()
            && k.chars()
                .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | '"'))
    };
    parts.iter().all(valid).then(|| parts.join("."))
}

/// "line L, column C" (1-based) of a byte offset.
fn line_col(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {column}")
}
