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

use glam::{DMat4, DVec3, EulerRot, Quat, Vec3};
use serde::Deserialize;
use toml::Spanned;

use crate::camera::Camera;
use crate::error::{Result, SceneError};
use crate::light::{Light, LightKind};
use crate::load::load_asset;
use crate::load::texture::read_image;
use crate::material::{ColorSpace, Material, NormalMap, NormalMapKind};
use crate::mesh::Mesh;
use crate::scene::{
    Asset, BakeConfig, BakePreset, DetailSpec, GridFilter, GridSpec, Object, PlaneFacing, Scene,
    SimplifyTarget, TargetAllocation, file_stem,
};
use crate::shapes::{StatueParams, quad, statue};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneToml {
    name: Option<String>,
    /// Said with every "file does not exist" error, e.g. how to fetch the scans.
    missing_file_hint: Option<String>,
    camera: Option<Spanned<CameraToml>>,
    bake: Option<BakeToml>,
    #[serde(default)]
    object: Vec<Spanned<ObjectToml>>,
    #[serde(default)]
    light: Vec<Spanned<LightToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    position: [f64; 3],
    target: [f64; 3],
    up: Option<[f32; 3]>,
    fov_deg: Option<f32>,
    near: Option<f32>,
    far: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BakeToml {
    preset: Option<BakePreset>,
    samples_per_vertex: Option<u32>,
    max_bounces: Option<u32>,
    seed: Option<u64>,
    environment: Option<[f32; 3]>,
    target_error: Option<f32>,
    target_allocation: Option<TargetAllocation>,
    environment_map: Option<Spanned<EnvironmentMapToml>>,
    grid_filter: Option<GridFilter>,
    grid_extrapolation: Option<f32>,
    relocation: Option<bool>,
    emissive_direct: Option<crate::EmissiveDirect>,
}

/// `environment_map = "sky.exr"` or `{ file = "sky.hdr", rotation = 90.0,
/// intensity = 2.0 }` (rotation in degrees about +Y).
#[derive(Deserialize)]
#[serde(untagged)]
enum EnvironmentMapToml {
    File(PathBuf),
    Table(EnvironmentMapTable),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvironmentMapTable {
    file: PathBuf,
    rotation: Option<f32>,
    intensity: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectToml {
    name: Option<String>,
    path: Option<PathBuf>,
    /// Where the file at `path` comes from (named when it is missing).
    source: Option<String>,
    shape: Option<ShapeToml>,
    translate: Option<[f64; 3]>,
    rotate_deg: Option<[f32; 3]>,
    scale: Option<ScaleToml>,
    fit_height: Option<f32>,
    material: Option<MaterialToml>,
    simplify: Option<SimplifyToml>,
    grid: Option<GridToml>,
    #[serde(default)]
    detail: Vec<DetailKind>,
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum ShapeToml {
    Quad {
        size: [f32; 2],
    },
    Statue {
        triangles: Option<u32>,
        height: Option<f32>,
        seed: Option<u32>,
    },
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ScaleToml {
    Uniform(f32),
    PerAxis([f32; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialToml {
    name: Option<String>,
    base_color: Option<[f32; 3]>,
    base_color_texture: Option<PathBuf>,
    emission: Option<[f32; 3]>,
    normal_texture: Option<PathBuf>,
    normal_scale: Option<f32>,
    bump_texture: Option<PathBuf>,
    bump_scale: Option<f32>,
    double_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SimplifyToml {
    triangles: Option<u32>,
    ratio: Option<f32>,
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum GridToml {
    Volume {
        resolution: [u32; 3],
        margin: Option<f32>,
    },
    Planar {
        resolution: [u32; 2],
        facing: Option<PlaneFacing>,
        offset: Option<f32>,
    },
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum DetailKind {
    Apo,
    Atlas,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightToml {
    name: Option<String>,
    kind: LightKindToml,
    position: Option<[f64; 3]>,
    direction: Option<[f32; 3]>,
    target: Option<[f64; 3]>,
    color: Option<[f32; 3]>,
    intensity: f32,
    range: Option<f32>,
    inner_cone_deg: Option<f32>,
    outer_cone_deg: Option<f32>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum LightKindToml {
    Point,
    Spot,
    Directional,
}

/// Default margin around a 3D grid, as a fraction of the object's largest extent.
const DEFAULT_MARGIN_FRACTION: f32 = 0.05;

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
    };

    let mut scene = Scene {
        name: file.name.unwrap_or_else(|| file_stem(path)),
        source: Some(path.to_path_buf()),
        ..Scene::default()
    };
    if let Some(b) = file.bake {
        scene.bake = ctx.bake(b)?;
    }
    let mut pending = Pending::default();
    for (i, o) in file.object.iter().enumerate() {
        ctx.object(&mut scene, &mut pending, i, o)?;
        let placed = scene_mesh_bytes(&scene);
        crate::budget::check(
            path,
            &format!("{}, object[{i}]", line_col(text, o.span().start)),
            &format!("the scene's {} objects so far", scene.objects.len()),
            placed,
        )?;
    }
    ctx.lights_and_cameras(&mut scene, pending, &file.light, file.camera.as_ref())?;
    scene.generate_missing_tangents();
    Ok(scene)
}

/// Lights and cameras of placed assets, with their world positions in f64,
/// until the scene's origin is known.
#[derive(Default)]
struct Pending {
    lights: Vec<(Light, DVec3)>,
    cameras: Vec<(Camera, DVec3)>,
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
    dir: PathBuf,
    missing_file_hint: Option<&'a str>,
}

impl Ctx<'_> {
    /// The `[bake]` table, checked key by key (its environment map read).
    fn bake(&self, b: BakeToml) -> Result<BakeConfig> {
        let path = self.path;
        let mut bake = BakeConfig {
            preset: b.preset.unwrap_or_default(),
            samples_per_vertex: b.samples_per_vertex,
            max_bounces: b.max_bounces,
            seed: b.seed,
            environment: b.environment.map(Vec3::from),
            target_error: b.target_error,
            target_allocation: b.target_allocation,
            environment_map: None,
            grid_filter: b.grid_filter,
            grid_extrapolation: b.grid_extrapolation,
            relocation: b.relocation,
            emissive_direct: b.emissive_direct,
        };
        if b.target_error
            .is_some_and(|e| !(e.is_finite() && e > 0.0 && e <= 1.0))
        {
            return Err(SceneError::parse(
                path,
                "key `bake.target_error`",
                "must be a relative error in (0, 1]",
            ));
        }
        if b.grid_extrapolation
            .is_some_and(|a| !(0.0..=1.0).contains(&a))
        {
            return Err(SceneError::parse(
                path,
                "key `bake.grid_extrapolation`",
                "must be in [0, 1] (0: none, 1: linear)",
            ));
        }
        if let Some(m) = &b.environment_map {
            bake.environment_map = Some(std::sync::Arc::new(self.environment_map(m)?));
        }
        if b.samples_per_vertex == Some(0) {
            return Err(SceneError::parse(
                path,
                "key `bake.samples_per_vertex`",
                "must be at least 1",
            ));
        }
        if bake
            .environment
            .is_some_and(|e| !e.is_finite() || e.min_element() < 0.0)
        {
            return Err(SceneError::parse(
                path,
                "key `bake.environment`",
                "must be finite and ≥ 0",
            ));
        }
        Ok(bake)
    }

    /// Reads the file `bake.environment_map` names, relative to the scene file.
    fn environment_map(&self, m: &Spanned<EnvironmentMapToml>) -> Result<crate::EnvironmentMap> {
        let (file, rotation, intensity) = match m.get_ref() {
            EnvironmentMapToml::File(f) => (f.clone(), 0.0, 1.0),
            EnvironmentMapToml::Table(t) => (
                t.file.clone(),
                t.rotation.unwrap_or(0.0),
                t.intensity.unwrap_or(1.0),
            ),
        };
        let file = self.dir.join(file);
        crate::EnvironmentMap::read(&file, rotation, intensity).map_err(|e| {
            SceneError::parse(
                self.path,
                format!(
                    "{}, key `bake.environment_map`",
                    line_col(self.text, m.span().start)
                ),
                e.to_string(),
            )
        })
    }

    /// Every object is placed (in f64): chooses the one origin, then adds the
    /// lights and cameras (f64 so far) relative to it, the file's camera first.
    fn lights_and_cameras(
        &self,
        scene: &mut Scene,
        pending: Pending,
        lights: &[Spanned<LightToml>],
        camera: Option<&Spanned<CameraToml>>,
    ) -> Result<()> {
        scene.set_origin(scene.choose_origin());
        let origin = scene.origin;
        let relative = |w: DVec3| (w - origin).as_vec3();
        for (mut l, world) in pending.lights {
            l.position = relative(world);
            scene.lights.push(l);
        }
        for (i, l) in lights.iter().enumerate() {
            scene.lights.push(self.light(i, l, origin)?);
        }
        // The scene file's camera comes first: it is the default view.
        if let Some(c) = camera {
            scene.cameras.push(self.camera(c, origin)?);
        }
        for (mut c, world) in pending.cameras {
            c.position = relative(world);
            scene.cameras.push(c);
        }
        Ok(())
    }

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

    fn camera(&self, c: &Spanned<CameraToml>, origin: DVec3) -> Result<Camera> {
        let span = c.span();
        let c = c.get_ref();
        let fov = c.fov_deg.unwrap_or(50.0);
        if !(fov > 0.0 && fov < 180.0) {
            return self.err(
                &span,
                "key `camera.fov_deg`",
                format!("{fov} is not in (0, 180)"),
            );
        }
        let (eye, target) = (DVec3::from(c.position), DVec3::from(c.target));
        let in_range = |v: DVec3| v.to_array().into_iter().all(crate::mesh::in_range);
        if !in_range(eye) || !in_range(target) || eye == target {
            return self.err(
                &span,
                "key `camera`",
                "position and target must be finite and distinct",
            );
        }
        let (eye, target) = ((eye - origin).as_vec3(), (target - origin).as_vec3());
        let mut cam = Camera::look_at(
            "scene camera",
            eye,
            target,
            c.up.map_or(Vec3::Y, Vec3::from),
            fov.to_radians(),
        );
        if let Some(n) = c.near {
            if !(n > 0.0 && n.is_finite()) {
                return self.err(&span, "key `camera.near`", format!("{n} must be > 0"));
            }
            cam.znear = n;
        }
        if let Some(f) = c.far {
            if !(f > cam.znear && f.is_finite()) {
                return self.err(
                    &span,
                    "key `camera.far`",
                    format!("{f} must be finite and beyond `near`"),
                );
            }
            cam.zfar = Some(f);
        }
        Ok(cam)
    }

    /// Adds `[[object]]` number `index` to `scene`: its asset, placement,
    /// material and per-object settings; its lights and cameras wait in `pending`.
    fn object(
        &self,
        scene: &mut Scene,
        pending: &mut Pending,
        index: usize,
        o: &Spanned<ObjectToml>,
    ) -> Result<()> {
        let span = o.span();
        let o = o.get_ref();
        let key = format!("object[{index}]");
        let (name, mut asset) = self.object_asset(scene, &span, &key, index, o)?;
        if scene.objects.iter().any(|x| x.name == name) {
            return self.err(
                &span,
                &key,
                format!("another object is already named `{name}`"),
            );
        }
        let (lights, cameras) = self.place(&span, &key, o, &mut asset)?;
        pending
            .lights
            .extend(std::mem::take(&mut asset.lights).into_iter().zip(lights));
        pending
            .cameras
            .extend(std::mem::take(&mut asset.cameras).into_iter().zip(cameras));
        let material = match &o.material {
            Some(m) => Some(self.material(scene, &span, &key, &name, m)?),
            None => None,
        };
        let source = o.path.as_ref().map(|rel| self.dir.join(rel));
        let Some(id) = scene.add_asset(
            source.as_deref().unwrap_or(self.path),
            &name,
            asset,
            material,
        )?
        else {
            return self.err(&span, &key, "the file holds no meshes");
        };
        let object = &mut scene.objects[id];
        object.source = source;
        object.detail = DetailSpec {
            apo: o.detail.contains(&DetailKind::Apo),
            atlas: o.detail.contains(&DetailKind::Atlas),
        };
        self.object_settings(object, &span, &key, o)
    }

    /// The object's name and asset: the file at `path` or the built-in `shape`.
    fn object_asset(
        &self,
        scene: &Scene,
        span: &std::ops::Range<usize>,
        key: &str,
        index: usize,
        o: &ObjectToml,
    ) -> Result<(String, Asset)> {
        match (&o.path, &o.shape) {
            (Some(_), Some(_)) | (None, None) => {
                self.err(span, key, "give exactly one of `path` or `shape`")
            }
            (Some(rel), None) => {
                let full = self.existing(span, &format!("{key}.path"), rel, o.source.as_deref())?;
                let asset = load_asset(&full).map_err(|e| {
                    SceneError::parse(
                        self.path,
                        format!("{}, {key}", line_col(self.text, span.start)),
                        e.to_string(),
                    )
                })?;
                Ok((o.name.clone().unwrap_or_else(|| file_stem(rel)), asset))
            }
            (None, Some(shape)) => {
                let mesh = self.shape_mesh(scene, span, key, shape)?;
                let shape_name = match shape {
                    ShapeToml::Quad { .. } => "quad",
                    ShapeToml::Statue { .. } => "statue",
                };
                let asset = Asset {
                    meshes: vec![mesh],
                    materials: vec![Material::default()],
                    ..Asset::default()
                };
                Ok((
                    o.name
                        .clone()
                        .unwrap_or_else(|| format!("{shape_name} {index}")),
                    asset,
                ))
            }
        }
    }

    /// The mesh of a built-in `shape`, its parameters checked.
    fn shape_mesh(
        &self,
        scene: &Scene,
        span: &std::ops::Range<usize>,
        key: &str,
        shape: &ShapeToml,
    ) -> Result<Mesh> {
        match *shape {
            ShapeToml::Quad { size } => {
                if !(size[0] > 0.0 && size[1] > 0.0 && size[0].is_finite() && size[1].is_finite()) {
                    return self.err(
                        span,
                        &format!("{key}.shape.size"),
                        "must be two positive numbers",
                    );
                }
                Ok(quad("quad", size[0], size[1]))
            }
            ShapeToml::Statue {
                triangles,
                height,
                seed,
            } => {
                let d = StatueParams::default();
                let triangles = triangles.map_or(d.triangles, |t| t as usize);
                if !(64..=20_000_000).contains(&triangles) {
                    return self.err(
                        span,
                        &format!("{key}.shape.triangles"),
                        "must be 64..=20000000",
                    );
                }
                // Vertices ≈ triangles / 2, each 12 + 12 bytes; a
                // triangle 12 + 4: ~28 bytes per triangle, over all
                // the scene's meshes so far.
                let need = scene_mesh_bytes(scene) + triangles as u64 * 28;
                crate::budget::check(
                    self.path,
                    &format!("{}, {key}.shape.triangles", line_col(self.text, span.start)),
                    "the scene's meshes with this statue",
                    need,
                )?;
                let height = height.unwrap_or(d.height);
                if !(height > 0.0 && height.is_finite()) {
                    return self.err(span, &format!("{key}.shape.height"), "must be positive");
                }
                Ok(statue(
                    "statue",
                    StatueParams {
                        triangles,
                        height,
                        seed: seed.unwrap_or(d.seed),
                    },
                ))
            }
        }
    }

    /// The object's `simplify` target and `grid`, checked.
    fn object_settings(
        &self,
        object: &mut Object,
        span: &std::ops::Range<usize>,
        key: &str,
        o: &ObjectToml,
    ) -> Result<()> {
        if let Some(s) = &o.simplify {
            object.simplify = Some(match (s.triangles, s.ratio) {
                (Some(t), None) if t >= 1 => SimplifyTarget::Triangles(t),
                (None, Some(r)) if r > 0.0 && r <= 1.0 => SimplifyTarget::Ratio(r),
                _ => {
                    return self.err(
                        span,
                        &format!("{key}.simplify"),
                        "give either `triangles` (≥ 1) or `ratio` in (0, 1]",
                    );
                }
            });
        }
        if let Some(g) = &o.grid {
            let extent = object.mesh.bounds().size().max_element();
            let grid = match *g {
                GridToml::Volume { resolution, margin } => GridSpec::Volume {
                    resolution,
                    margin: margin.unwrap_or(DEFAULT_MARGIN_FRACTION * extent),
                },
                GridToml::Planar {
                    resolution,
                    facing,
                    offset,
                } => GridSpec::Planar {
                    resolution,
                    facing: facing.unwrap_or(PlaneFacing::Auto),
                    offset,
                },
            };
            let what = format!("{}, {key}.grid", line_col(self.text, span.start));
            grid.validate(self.path, &what)?;
            object.grid = Some(grid);
        }
        Ok(())
    }

    /// Applies the placement transform (in f64, to the file's own frame) to
    /// the asset's meshes and to its lights' and cameras' orientations;
    /// returns the lights' and cameras' world positions (f64), which are made
    /// relative once the scene's origin is chosen.
    fn place(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        o: &ObjectToml,
        asset: &mut Asset,
    ) -> Result<(Vec<DVec3>, Vec<DVec3>)> {
        let (m, rotation) = self.placement(span, key, o, asset)?;
        for mesh in &mut asset.meshes {
            mesh.transform_f64(m);
            mesh.check_coordinates(self.path, &format!("after placement by `{key}`"))
                .map_err(|e| self.overflow(span, key, e))?;
        }
        let in_range = |v: DVec3| v.to_array().into_iter().all(crate::mesh::in_range);
        let linear = glam::DMat3::from_mat4(m);
        let mut lights = Vec::new();
        for l in &mut asset.lights {
            let p = m.transform_point3(l.position.as_dvec3());
            if !in_range(p) {
                return self.err(span, key, "a light's position overflows after placement");
            }
            lights.push(p);
            l.direction = (linear * l.direction.as_dvec3())
                .as_vec3()
                .try_normalize()
                .unwrap_or(l.direction);
        }
        let mut cameras = Vec::new();
        for c in &mut asset.cameras {
            let p = m.transform_point3(c.position.as_dvec3());
            if !in_range(p) {
                return self.err(span, key, "a camera's position overflows after placement");
            }
            cameras.push(p);
            c.rotation = (rotation * c.rotation).normalize();
        }
        Ok((lights, cameras))
    }

    /// The placement transform `T · F · R · S` in f64 (identity when the
    /// object has no placement keys) and its rotation `R`.
    fn placement(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        o: &ObjectToml,
        asset: &Asset,
    ) -> Result<(DMat4, Quat)> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        let scale = match o.scale {
            None => Vec3::ONE,
            Some(ScaleToml::Uniform(s)) => Vec3::splat(s),
            Some(ScaleToml::PerAxis(s)) => Vec3::from(s),
        };
        if !finite(&scale.to_array()) || scale.cmpeq(Vec3::ZERO).any() {
            return self.err(span, &format!("{key}.scale"), "must be finite and non-zero");
        }
        let r = o.rotate_deg.unwrap_or([0.0; 3]);
        let t = DVec3::from(o.translate.unwrap_or([0.0; 3]));
        if !finite(&r) || !t.is_finite() {
            return self.err(span, key, "`translate` and `rotate_deg` must be finite");
        }
        let rotation = Quat::from_euler(
            EulerRot::ZYX,
            r[2].to_radians(),
            r[1].to_radians(),
            r[0].to_radians(),
        );
        let mut m = DMat4::from_quat(rotation.as_dquat()) * DMat4::from_scale(scale.as_dvec3());
        if let Some(h) = o.fit_height {
            if !(h > 0.0 && h.is_finite()) {
                return self.err(span, &format!("{key}.fit_height"), "must be positive");
            }
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for mesh in &asset.meshes {
                for p in &mesh.positions {
                    let q = m.transform_point3(mesh.origin + p.as_dvec3());
                    lo = lo.min(q);
                    hi = hi.max(q);
                }
            }
            let height = hi.y - lo.y;
            let s = f64::from(h) / height;
            if !(height > 0.0 && height.is_finite() && s.is_finite() && s < f64::from(f32::MAX)) {
                return self.err(
                    span,
                    &format!("{key}.fit_height"),
                    "the object is flat in Y (or its height overflows); it has no height to fit",
                );
            }
            let centre = (lo + hi) * 0.5;
            let base = DVec3::new(centre.x, lo.y, centre.z);
            m = DMat4::from_scale(DVec3::splat(s)) * DMat4::from_translation(-base) * m;
        }
        m = DMat4::from_translation(t) * m;
        if !m.is_finite() {
            return self.err(
                span,
                key,
                "the placement transform is not finite (scale or fit_height overflows)",
            );
        }
        Ok((m, rotation))
    }

    fn material(
        &self,
        scene: &mut Scene,
        span: &std::ops::Range<usize>,
        key: &str,
        object: &str,
        m: &MaterialToml,
    ) -> Result<Material> {
        let colour = |c: Option<[f32; 3]>, what: &str, default: Vec3| -> Result<Vec3> {
            let v = c.map_or(default, Vec3::from);
            if !v.is_finite() || v.min_element() < 0.0 {
                return self.err(
                    span,
                    &format!("{key}.material.{what}"),
                    "must be three finite numbers ≥ 0",
                );
            }
            Ok(v)
        };
        let base_color = colour(m.base_color, "base_color", Material::default().base_color)?;
        if base_color.max_element() > 1.0 {
            return self.err(
                span,
                &format!("{key}.material.base_color"),
                "an albedo above 1 creates energy",
            );
        }
        let mut texture = |rel: &Path, space: ColorSpace| -> Result<usize> {
            let full = self.existing(span, &format!("{key}.material"), rel, None)?;
            let t = read_image(&full, space, self.path)?;
            scene.textures.push(t);
            Ok(scene.textures.len() - 1)
        };
        let base_color_texture = m
            .base_color_texture
            .as_deref()
            .map(|p| texture(p, ColorSpace::Srgb))
            .transpose()?;
        let normal_map = match (&m.normal_texture, &m.bump_texture) {
            (Some(_), Some(_)) => {
                return self.err(
                    span,
                    &format!("{key}.material"),
                    "give `normal_texture` or `bump_texture`, not both",
                );
            }
            (Some(p), None) => Some(NormalMap {
                texture: texture(p, ColorSpace::Linear)?,
                kind: NormalMapKind::TangentSpace,
                scale: m.normal_scale.unwrap_or(1.0),
            }),
            (None, Some(p)) => Some(NormalMap {
                texture: texture(p, ColorSpace::Linear)?,
                kind: NormalMapKind::Bump,
                scale: m.bump_scale.unwrap_or(0.01),
            }),
            (None, None) => None,
        };
        Ok(Material {
            name: m.name.clone().unwrap_or_else(|| object.to_string()),
            base_color,
            base_color_texture,
            emission: colour(m.emission, "emission", Vec3::ZERO)?,
            emission_texture: None,
            normal_map,
            double_sided: m.double_sided.unwrap_or(false),
        })
    }

    fn light(&self, index: usize, l: &Spanned<LightToml>, origin: DVec3) -> Result<Light> {
        let span = l.span();
        let l = l.get_ref();
        let key = format!("light[{index}]");
        if !(l.intensity.is_finite() && l.intensity >= 0.0) {
            return self.err(&span, &format!("{key}.intensity"), "must be finite and ≥ 0");
        }
        let color = Vec3::from(l.color.unwrap_or([1.0; 3]));
        if !color.is_finite() || color.min_element() < 0.0 {
            return self.err(
                &span,
                &format!("{key}.color"),
                "must be three finite numbers ≥ 0",
            );
        }
        let position = l.position.map(DVec3::from);
        let positional = !matches!(l.kind, LightKindToml::Directional);
        let in_range = |v: DVec3| v.to_array().into_iter().all(crate::mesh::in_range);
        if l.target.is_some_and(|t| !in_range(DVec3::from(t))) {
            return self.err(&span, &format!("{key}.target"), "must be finite");
        }
        if positional && position.is_none_or(|p| !in_range(p)) {
            return self.err(
                &span,
                &format!("{key}.position"),
                "point and spot lights need a finite position",
            );
        }
        let direction = self.light_direction(&span, &key, l, position)?;
        if l.range.is_some_and(|r| !(r > 0.0 && r.is_finite())) {
            return self.err(&span, &format!("{key}.range"), "must be positive");
        }
        let kind = self.light_kind(&span, &key, l)?;
        Ok(Light {
            name: l.name.clone().unwrap_or_else(|| format!("light {index}")),
            kind,
            color,
            intensity: l.intensity,
            range: l.range,
            position: position.map_or(Vec3::ZERO, |p| (p - origin).as_vec3()),
            direction,
        })
    }

    /// The light's unit direction: `direction`, towards `target`, or straight
    /// down for a point light given neither.
    fn light_direction(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        l: &LightToml,
        position: Option<DVec3>,
    ) -> Result<Vec3> {
        let direction = match (l.direction, l.target) {
            (Some(_), Some(_)) => {
                return self.err(span, key, "give `direction` or `target`, not both");
            }
            (Some(d), None) => Vec3::from(d).try_normalize(),
            (None, Some(t)) => (DVec3::from(t) - position.unwrap_or(DVec3::ZERO))
                .try_normalize()
                .map(|d| d.as_vec3()),
            (None, None) => {
                if matches!(l.kind, LightKindToml::Point) {
                    Some(Vec3::NEG_Y)
                } else {
                    None
                }
            }
        };
        let Some(direction) = direction else {
            return self.err(
                span,
                key,
                "spot and directional lights need a non-zero `direction` or a `target`",
            );
        };
        Ok(direction)
    }

    /// The light's kind, with a spot light's cone angles checked.
    fn light_kind(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        l: &LightToml,
    ) -> Result<LightKind> {
        Ok(match l.kind {
            LightKindToml::Point => LightKind::Point,
            LightKindToml::Directional => LightKind::Directional,
            LightKindToml::Spot => {
                let inner = l.inner_cone_deg.unwrap_or(0.0);
                let outer = l.outer_cone_deg.unwrap_or(45.0);
                if !(0.0 <= inner && inner < outer && outer <= 90.0) {
                    return self.err(
                        span,
                        key,
                        format!("cone angles must satisfy 0 ≤ inner_cone_deg < outer_cone_deg ≤ 90 (got {inner}, {outer})"),
                    );
                }
                LightKind::Spot {
                    inner_cone_angle: inner.to_radians(),
                    outer_cone_angle: outer.to_radians(),
                }
            }
        })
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
