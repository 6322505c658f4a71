//! The scene: objects (a world-space mesh each, with what it asks to be
//! baked and built), the materials and textures they index, punctual lights,
//! cameras and bake settings.
//!
//! Loaders produce an [`Asset`] (a file's meshes with node transforms already
//! flattened, its materials, textures, lights and cameras); a scene is built
//! from one or more assets, renumbering their material and texture ids into
//! the scene's lists. An object is one asset's meshes merged, their parts kept
//! as [`crate::MeshGroup`]s, so that "the dragon" is one thing to bake a grid
//! around however many primitives its file had.
//!
//! Coordinates: a scene has one world origin [`Scene::origin`] in `f64`, and
//! every `f32` position it holds is relative to it — vertex `v` of an object
//! lies at `scene.origin + mesh.origin + mesh.positions[v]` (the sum in
//! `f64`; loaders leave `mesh.origin` zero, see [`Scene::set_origin`]), a
//! light at `scene.origin + light.position`, a camera likewise.
//! Loaders choose the origin once ([`Scene::choose_origin`]): zero for
//! ordinary models, the centre of the scene's `f64` bounds for scenes in
//! survey coordinates, where f32 spacing (0.03 m at 5·10⁵, 0.5 m at 4·10⁶)
//! would move geometry. The tracer, grids and renderer then work in the
//! relative frame only (see `mesh::far_origin`).

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3, Vec4};

use crate::camera::Camera;
use crate::error::{Result, SceneError};
use crate::light::Light;
use crate::material::{Material, Texture};
use crate::mesh::{Aabb, Mesh};

/// What one file holds, world transforms applied.
#[derive(Clone, Debug, Default)]
pub struct Asset {
    /// Meshes in world space; their `material_ids` index `materials`.
    pub meshes: Vec<Mesh>,
    /// Materials (at least one when there are meshes).
    pub materials: Vec<Material>,
    /// Textures referenced by `materials`.
    pub textures: Vec<Texture>,
    /// Punctual lights.
    pub lights: Vec<Light>,
    /// Cameras.
    pub cameras: Vec<Camera>,
    /// Repairs and oddities worth telling the user, each naming the file.
    pub warnings: Vec<String>,
}

impl Asset {
    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }
}

/// Where a 2D grid's plane faces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum PlaneFacing {
    /// The area-weighted mean normal of the object's triangles.
    #[serde(rename = "auto")]
    Auto,
    /// +X.
    #[serde(rename = "+x")]
    PosX,
    /// −X.
    #[serde(rename = "-x")]
    NegX,
    /// +Y.
    #[serde(rename = "+y")]
    PosY,
    /// −Y.
    #[serde(rename = "-y")]
    NegY,
    /// +Z.
    #[serde(rename = "+z")]
    PosZ,
    /// −Z.
    #[serde(rename = "-z")]
    NegZ,
}

impl PlaneFacing {
    /// The unit normal this facing names, or `None` for `Auto`.
    pub fn axis(self) -> Option<Vec3> {
        Some(match self {
            PlaneFacing::Auto => return None,
            PlaneFacing::PosX => Vec3::X,
            PlaneFacing::NegX => Vec3::NEG_X,
            PlaneFacing::PosY => Vec3::Y,
            PlaneFacing::NegY => Vec3::NEG_Y,
            PlaneFacing::PosZ => Vec3::Z,
            PlaneFacing::NegZ => Vec3::NEG_Z,
        })
    }
}

/// How many vertices a grid has along its axes: given outright, or derived
/// from a cell size and the object's extent when the grid is laid out.
///
/// A planar grid's axes read as a person reads a wall: across first (left
/// to right, facing the wall), then up; on floors and ceilings, along the
/// scene's x, then z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GridSize<const N: usize> {
    /// Vertices per axis (≥ 2 each).
    Vertices([u32; N]),
    /// The largest cell edge in scene units (> 0): an axis of extent `e`
    /// gets `max(2, ⌈e / cell⌉ + 1)` vertices, so no cell is longer.
    Cell(f32),
}

impl<const N: usize> GridSize<N> {
    /// Vertices per axis for the extents `extent` (scene units).
    pub fn vertices(&self, extent: [f32; N]) -> [u32; N] {
        match *self {
            GridSize::Vertices(r) => r,
            GridSize::Cell(cell) => extent.map(|e| {
                let cells = (f64::from(e) / f64::from(cell) - 1e-6).ceil();
                (cells.clamp(0.0, f64::from(MAX_GRID_RESOLUTION)) as u32 + 1).max(2)
            }),
        }
    }

    /// `"[32, 16]"` or `"cell 0.15"`, for messages.
    pub fn describe(&self) -> String {
        match self {
            GridSize::Vertices(r) => format!("{r:?}"),
            GridSize::Cell(c) => format!("cell {c}"),
        }
    }
}

/// The irradiance grid an object asks for (docs/light-model.md).
#[derive(Clone, Debug, PartialEq)]
pub enum GridSpec {
    /// A 3D grid on the object's bounds grown by `margin` on every side.
    Volume {
        /// Vertices along x, y and z.
        resolution: GridSize<3>,
        /// Scene units added to the bounds on each side.
        margin: f32,
    },
    /// A 2D grid over a planar object, vertices displaced along its normal.
    Planar {
        /// Vertices across, then up (floors and ceilings: along x, then z).
        resolution: GridSize<2>,
        /// Which way the plane faces.
        facing: PlaneFacing,
        /// Displacement along the normal in scene units; `None` lets the baker
        /// choose a fraction of the cell size.
        offset: Option<f32>,
    },
}

/// Default margin around a 3D grid, as a fraction of the object's largest extent.
pub const DEFAULT_MARGIN_FRACTION: f32 = 0.05;

/// The largest grid resolution per axis ivg accepts (wgpu's 3D texture limit).
pub const MAX_GRID_RESOLUTION: u32 = 2048;

impl GridSpec {
    /// Checks resolutions (2..=2048 per axis), cell sizes (finite, > 0)
    /// and offsets, naming `what`.
    pub fn validate(&self, path: &Path, what: &str) -> Result<()> {
        fn check<const N: usize>(path: &Path, what: &str, size: &GridSize<N>) -> Result<()> {
            let bad = match size {
                GridSize::Vertices(r)
                    if r.iter().any(|&n| !(2..=MAX_GRID_RESOLUTION).contains(&n)) =>
                {
                    format!("grid resolution {r:?}: each axis must be 2..={MAX_GRID_RESOLUTION}")
                }
                GridSize::Cell(c) if !(c.is_finite() && *c > 0.0) => {
                    format!("grid cell {c}: must be a finite length > 0")
                }
                _ => return Ok(()),
            };
            Err(SceneError::parse(path, what, bad))
        }
        match self {
            GridSpec::Volume { resolution, margin } => {
                check(path, what, resolution)?;
                if !(margin.is_finite() && *margin >= 0.0) {
                    return Err(SceneError::parse(
                        path,
                        what,
                        format!("margin {margin} must be finite and ≥ 0"),
                    ));
                }
            }
            GridSpec::Planar {
                resolution, offset, ..
            } => {
                check(path, what, resolution)?;
                if let Some(o) = offset.filter(|o| !o.is_finite()) {
                    return Err(SceneError::parse(
                        path,
                        what,
                        format!("offset {o} must be finite"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Detail structures an object asks for, built from its full mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DetailSpec {
    /// An APO octree normal texture.
    pub apo: bool,
    /// A triangle-packed normal atlas.
    pub atlas: bool,
}

/// How far to simplify an object for baking and rendering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimplifyTarget {
    /// About this many triangles.
    Triangles(u32),
    /// This fraction of the original triangle count, in (0, 1].
    Ratio(f32),
}

impl SimplifyTarget {
    /// The triangle count this target asks of a mesh with `triangles` triangles.
    pub fn target_count(self, triangles: usize) -> usize {
        match self {
            SimplifyTarget::Triangles(n) => (n as usize).min(triangles),
            SimplifyTarget::Ratio(r) => ((triangles as f64) * f64::from(r)).round() as usize,
        }
    }
}

/// Named bake quality presets; the bake crate maps them to settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BakePreset {
    /// Fast, noisy: for interactive previews.
    #[default]
    Preview,
    /// Converged: for figures and measurements.
    Production,
}

/// How the renderer interpolates a grid between its vertices (the formulas
/// are the grid crate's, `ivg_grid::interpolation`; the name lives here so
/// that scene files can choose it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GridFilter {
    /// Plain trilinear (bilinear for 2D): every corner, trilinear weights.
    Trilinear,
    /// Weighted by validity and side.
    #[default]
    GeometryAware,
}

impl GridFilter {
    /// Its name in scene files, grid files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            GridFilter::Trilinear => "trilinear",
            GridFilter::GeometryAware => "geometry-aware",
        }
    }
}

impl std::fmt::Display for GridFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A filter name that is neither `trilinear` nor `geometry-aware`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown grid filter `{0}`: expected trilinear or geometry-aware")]
pub struct UnknownGridFilter(pub String);

impl std::str::FromStr for GridFilter {
    type Err = UnknownGridFilter;

    fn from_str(s: &str) -> Result<GridFilter, UnknownGridFilter> {
        match s {
            "trilinear" => Ok(GridFilter::Trilinear),
            "geometry-aware" => Ok(GridFilter::GeometryAware),
            other => Err(UnknownGridFilter(other.to_string())),
        }
    }
}

/// How a bake to a target error shares it among the grid vertices (the
/// rounds are the bake crate's, `ivg_bake::adaptive`; the name lives here so
/// that scene files can choose it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetAllocation {
    /// The bake's energy-weighted relative noise reaches the target, with
    /// paths where one path's spread is largest (the accuracy instrument's
    /// weighting).
    #[default]
    EnergyWeighted,
    /// Every vertex's relative error reaches the target (even, dark
    /// vertices included; dearer).
    PerVertex,
}

impl TargetAllocation {
    /// Its name in scene files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            TargetAllocation::EnergyWeighted => "energy-weighted",
            TargetAllocation::PerVertex => "per-vertex",
        }
    }
}

impl std::fmt::Display for TargetAllocation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An allocation name that is neither `energy-weighted` nor `per-vertex`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown target allocation `{0}`: expected energy-weighted or per-vertex")]
pub struct UnknownTargetAllocation(pub String);

impl std::str::FromStr for TargetAllocation {
    type Err = UnknownTargetAllocation;

    fn from_str(s: &str) -> Result<TargetAllocation, UnknownTargetAllocation> {
        match s {
            "energy-weighted" => Ok(TargetAllocation::EnergyWeighted),
            "per-vertex" => Ok(TargetAllocation::PerVertex),
            other => Err(UnknownTargetAllocation(other.to_string())),
        }
    }
}

/// A scene's bake settings; fields left `None` take the preset's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakeConfig {
    /// The preset the other fields override.
    pub preset: BakePreset,
    /// Sphere sample paths per grid vertex.
    pub samples_per_vertex: Option<u32>,
    /// Maximum path length in bounces.
    pub max_bounces: Option<u32>,
    /// Random seed.
    pub seed: Option<u64>,
    /// Uniform environment radiance (linear RGB), zero by default.
    pub environment: Option<Vec3>,
    /// Relative standard error to sample adaptively to, shared among the
    /// vertices as `target_allocation` says (`samples_per_vertex` becomes
    /// the cap); fixed counts when `None`.
    pub target_error: Option<f32>,
    /// How `target_error` is shared (`None`: the default, energy-weighted).
    pub target_allocation: Option<TargetAllocation>,
    /// An equirectangular HDR environment map, added to the uniform
    /// environment (importance-sampled by the bake). Shared: scenes are
    /// cloned (simplified copies) and maps are large.
    pub environment_map: Option<std::sync::Arc<crate::EnvironmentMap>>,
    /// How the renderer interpolates the grids (`None`: the bake's default).
    pub grid_filter: Option<GridFilter>,
    /// How much of a rejected corner's weight geometry-aware lookups
    /// extrapolate from the vertices in front of it, in `[0, 1]` (`None`:
    /// the bake's default, 0).
    pub grid_extrapolation: Option<f32>,
    /// Whether vertices inside or too close to geometry are baked from a
    /// nearby free position (`None`: the bake's default, on).
    pub relocation: Option<bool>,
    /// Where emissive surfaces' direct light comes from (`None`: the
    /// default, per frame where the emitters qualify; [`crate::area_light`]).
    pub emissive_direct: Option<crate::EmissiveDirect>,
}

/// One thing in the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Unique name.
    pub name: String,
    /// The file it came from (`None` for generated geometry).
    pub source: Option<PathBuf>,
    /// World-space geometry; `material_ids` index [`Scene::materials`].
    pub mesh: Mesh,
    /// The grid it gets, if any.
    pub grid: Option<GridSpec>,
    /// Detail structures it gets.
    pub detail: DetailSpec,
    /// Simplification target for baking and rendering, if any.
    pub simplify: Option<SimplifyTarget>,
    /// A surface bake instead of a grid: indirect light per vertex of the
    /// simplified mesh (`grid = { kind = "surface" }`); `grid` is then `None`.
    pub surface: Option<SurfaceSpec>,
    /// The full mesh `mesh` was simplified from, kept by
    /// [`crate::simplify::simplify_scene`] for an object with a surface bake:
    /// its sample points lie on the scan the renderer's detail normals and
    /// the instrument's probes come from, not on the simplified triangles.
    pub scan: Option<std::sync::Arc<Mesh>>,
}

/// A surface bake's settings (`grid = { kind = "surface", ... }`): the
/// object's indirect light as per-vertex coefficients of its simplified mesh,
/// fitted by least squares to samples on its surface (`ivg_bake::surface`).
/// Each vertex gets the bake's paths per vertex in all, traced from sample
/// points of [`SurfaceSpec::paths_per_point`] paths each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSpec {
    /// Paths per vertex in all, when not the bake's `samples_per_vertex`
    /// (a surface bake pools each vertex's neighbourhood, so it needs fewer
    /// than a grid vertex).
    pub paths_per_vertex: Option<u32>,
    /// Paths traced from each sample point (≥ 1).
    pub paths_per_point: u32,
    /// Weight of the smoothness term of the fit, relative to the samples'
    /// (≥ 0; 0 fits the samples alone, vertices without samples still take
    /// their neighbours' mean).
    pub smoothness: f32,
    /// What each vertex stores.
    pub store: SurfaceStore,
    /// Where the sample points lie.
    pub points: SurfacePoints,
}

/// Where a surface bake's sample points lie (`points = "..."` in a scene
/// file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
pub enum SurfacePoints {
    /// On the full scan ([`Object::scan`], traced with the scan in place of
    /// the simplified mesh), each mapped to the simplified triangle the
    /// renderer draws there: the light the detail actually gets, where the
    /// simplified surface bridges a fold or a crevice.
    #[serde(rename = "scan")]
    Scan,
    /// On the simplified triangles themselves.
    #[serde(rename = "simplified")]
    Simplified,
}

/// What a surface bake stores per vertex (`store = "..."` in a scene file;
/// the names are the `ivg_grid::Basis` names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
pub enum SurfaceStore {
    /// The irradiance vector of the hemisphere around the vertex normal (9
    /// floats): exact along the surface's own normal for any light.
    #[serde(rename = "hemisphere-vector")]
    HemisphereVector,
    /// SH L2 of the incident radiance over the whole sphere (27 floats),
    /// the grids' default basis.
    #[serde(rename = "paper-fit")]
    PaperFit,
}

impl SurfaceSpec {
    /// The bake's paths per vertex, 16 paths per point, smoothness 0.01 (a
    /// vertex's neighbours weigh about 6% against its samples), hemisphere
    /// vectors, points on the scan.
    pub const DEFAULT: SurfaceSpec = SurfaceSpec {
        paths_per_vertex: None,
        paths_per_point: 16,
        smoothness: 0.01,
        store: SurfaceStore::HemisphereVector,
        points: SurfacePoints::Scan,
    };

    /// Checks the settings, naming `what` (the scene file's line and key).
    pub fn validate(&self, path: &Path, what: &str) -> Result<()> {
        let bad = if let Some(n) = self.paths_per_vertex
            && !(2..=1 << 24).contains(&n)
        {
            format!("paths_per_vertex {n}: must be 2..=16777216")
        } else if !(1..=65_536).contains(&self.paths_per_point) {
            format!(
                "paths_per_point {}: must be 1..=65536",
                self.paths_per_point
            )
        } else if !(self.smoothness.is_finite() && (0.0..=1e6).contains(&self.smoothness)) {
            format!(
                "smoothness {}: must be a finite number in 0..=1e6",
                self.smoothness
            )
        } else {
            return Ok(());
        };
        Err(SceneError::parse(path, what, bad))
    }
}

impl Object {
    /// An object of `mesh`, named as the mesh, with no grid, no detail and
    /// no simplification (set those fields, or use [`Object::with_grid`]).
    pub fn new(mesh: Mesh) -> Object {
        Object {
            name: mesh.name.clone(),
            source: None,
            mesh,
            grid: None,
            detail: DetailSpec::default(),
            simplify: None,
            surface: None,
            scan: None,
        }
    }

    /// Whether its indirect light is baked for it: it has a grid or a
    /// surface bake of its own.
    pub fn bakes(&self) -> bool {
        self.grid.is_some() || self.surface.is_some()
    }

    /// The same object with `grid`.
    pub fn with_grid(self, grid: GridSpec) -> Object {
        Object {
            grid: Some(grid),
            ..self
        }
    }
}

/// A complete scene.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Display name.
    pub name: String,
    /// The file it was loaded from (`None` for the built-in scene).
    pub source: Option<PathBuf>,
    /// World position (f64) that every f32 position of the scene is relative
    /// to (see the module doc); zero unless the scene is in survey coordinates.
    pub origin: DVec3,
    /// Objects.
    pub objects: Vec<Object>,
    /// All materials.
    pub materials: Vec<Material>,
    /// All textures.
    pub textures: Vec<Texture>,
    /// Punctual lights.
    pub lights: Vec<Light>,
    /// Cameras; the first is the default view.
    pub cameras: Vec<Camera>,
    /// Bake settings.
    pub bake: BakeConfig,
    /// Warnings from loading, each naming its file.
    pub warnings: Vec<String>,
    /// What ivg chose where the file said nothing (a default light,
    /// automatic grids), each with its reason; `ivg info` prints them.
    pub notes: Vec<String>,
    /// What a published tour shows ([`crate::tour`]); empty by default.
    pub tour: crate::tour::Tour,
    /// Each file-based object's credit and terms ([`crate::tour::Credit`]).
    pub credits: Vec<crate::tour::Credit>,
}

impl Scene {
    /// Gives every object that has a 3D grid a surface bake of `spec`
    /// instead (the grid removed); returns how many it changed. What
    /// `ivg study`'s and `ivg report`'s surface rows bake.
    pub fn scans_as_surfaces(&mut self, spec: SurfaceSpec) -> usize {
        let mut changed = 0;
        for object in &mut self.objects {
            if matches!(object.grid, Some(GridSpec::Volume { .. })) {
                object.grid = None;
                object.surface = Some(spec);
                changed += 1;
            }
        }
        changed
    }

    /// Gives every object an `n³` 3D grid (margin `margin` scene units)
    /// when no object asks for a grid, as a plain model file does not;
    /// returns whether it did. Scenes that place their own grids are kept.
    pub fn give_grids_if_none(&mut self, n: u32, margin: f32) -> bool {
        if self.objects.iter().any(|o| o.bakes()) {
            return false;
        }
        for o in &mut self.objects {
            o.grid = Some(GridSpec::Volume {
                resolution: GridSize::Vertices([n; 3]),
                margin,
            });
        }
        true
    }

    /// A scene of one file, all its meshes merged into one object (what
    /// else it gets: [`crate::load`]).
    pub(crate) fn from_asset(path: &Path, asset: Asset) -> Result<Scene> {
        let name = file_stem(path);
        let mut scene = Scene {
            name: name.clone(),
            source: Some(path.to_path_buf()),
            ..Scene::default()
        };
        scene.add_asset(path, &name, asset, None)?;
        scene.set_origin(scene.choose_origin());
        Ok(scene)
    }

    /// World bounds (f64) of all objects' vertices, `None` without vertices.
    pub fn world_bounds(&self) -> Option<(DVec3, DVec3)> {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for o in &self.objects {
            let b = o.mesh.bounds();
            if b.is_empty() {
                continue;
            }
            let base = self.origin + o.mesh.origin;
            lo = lo.min(base + b.min.as_dvec3());
            hi = hi.max(base + b.max.as_dvec3());
        }
        (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
    }

    /// The origin [`crate::Scene::set_origin`] should get: `mesh::far_origin`
    /// of the world bounds (zero when the scene lies near zero or is empty).
    pub fn choose_origin(&self) -> DVec3 {
        self.world_bounds()
            .map_or(DVec3::ZERO, |(lo, hi)| crate::mesh::far_origin(lo, hi))
    }

    /// Re-expresses everything relative to a new world origin, in f64: each
    /// mesh's vertices become `mesh.origin + position` relative to it (the
    /// sum in f64, rounded once to f32, and `mesh.origin` then zero, so code
    /// that reads positions alone sees the same frame as the tracer); light
    /// and camera positions move by `old − new`. Choose an origin near the
    /// geometry ([`Scene::choose_origin`]): relative values are f32.
    pub fn set_origin(&mut self, origin: DVec3) {
        let delta = self.origin - origin;
        for o in &mut self.objects {
            let m = &mut o.mesh;
            let base = m.origin + delta;
            if base != DVec3::ZERO {
                for p in &mut m.positions {
                    *p = (base + p.as_dvec3()).as_vec3();
                }
            }
            m.origin = DVec3::ZERO;
        }
        if delta == DVec3::ZERO {
            return;
        }
        for l in &mut self.lights {
            l.position = (l.position.as_dvec3() + delta).as_vec3();
        }
        for c in &mut self.cameras {
            c.position = (c.position.as_dvec3() + delta).as_vec3();
        }
        self.origin = origin;
    }

    /// The f64 world position of a point given relative to the scene origin.
    pub fn to_world(&self, relative: Vec3) -> DVec3 {
        self.origin + relative.as_dvec3()
    }

    /// Adds an asset: its materials and textures appended (ids renumbered),
    /// its meshes merged into one object named `name` (none if it has no
    /// meshes), with `material_override` replacing all its materials when
    /// given. Lights, cameras and warnings are appended. Returns the index of
    /// the new object, if one was made.
    pub(crate) fn add_asset(
        &mut self,
        path: &Path,
        name: &str,
        asset: Asset,
        material_override: Option<Material>,
    ) -> Result<Option<usize>> {
        let Asset {
            mut meshes,
            materials,
            textures,
            lights,
            cameras,
            warnings,
        } = asset;
        self.warnings.extend(warnings);
        self.lights.extend(lights);
        self.cameras.extend(cameras);
        if meshes.is_empty() {
            return Ok(None);
        }
        if meshes.iter().all(|m| m.triangles.is_empty()) {
            return Err(SceneError::invalid(path, "the file holds no triangles"));
        }
        let material_base = self.materials.len() as u32;
        match material_override {
            Some(m) => {
                self.materials.push(m);
                for mesh in &mut meshes {
                    mesh.material_ids.fill(0);
                }
            }
            None => self.append_materials(path, materials, textures, &meshes)?,
        }
        for mesh in &mut meshes {
            for id in &mut mesh.material_ids {
                *id += material_base;
            }
        }
        let mesh = if meshes.len() == 1 {
            let mut m = meshes.remove(0);
            m.name = name.to_string();
            m
        } else {
            Mesh::merge(name, meshes)
        };
        self.objects.push(Object {
            name: name.to_string(),
            source: Some(path.to_path_buf()),
            mesh,
            grid: None,
            detail: DetailSpec::default(),
            simplify: None,
            surface: None,
            scan: None,
        });
        Ok(Some(self.objects.len() - 1))
    }

    /// Appends an asset's materials (the default one if it has none) and
    /// textures, texture ids renumbered; every material id of `meshes` must
    /// name one of them.
    fn append_materials(
        &mut self,
        path: &Path,
        materials: Vec<Material>,
        mut textures: Vec<Texture>,
        meshes: &[Mesh],
    ) -> Result<()> {
        let texture_base = self.textures.len();
        let renumber = |t: &mut Option<usize>| {
            if let Some(i) = t {
                *i += texture_base;
            }
        };
        let count = materials.len().max(1);
        if materials.is_empty() {
            self.materials.push(Material::default());
        }
        for mut m in materials {
            renumber(&mut m.base_color_texture);
            renumber(&mut m.emission_texture);
            if let Some(n) = &mut m.normal_map {
                n.texture += texture_base;
            }
            self.materials.push(m);
        }
        self.textures.append(&mut textures);
        for mesh in meshes {
            if let Some(&bad) = mesh.material_ids.iter().find(|&&id| id as usize >= count) {
                return Err(SceneError::parse(
                    path,
                    format!("mesh `{}`", mesh.name),
                    format!("material {bad} does not exist (the file has {count})"),
                ));
            }
        }
        Ok(())
    }

    /// Total triangles over all objects.
    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.mesh.triangle_count()).sum()
    }

    /// Bounds of all objects relative to [`Scene::origin`] (each mesh's
    /// origin applied in f64, then rounded once to f32).
    pub fn bounds(&self) -> Aabb {
        self.world_bounds().map_or(Aabb::EMPTY, |(lo, hi)| Aabb {
            min: (lo - self.origin).as_vec3(),
            max: (hi - self.origin).as_vec3(),
        })
    }

    /// Whether any material emits light.
    pub fn has_emissive_triangles(&self) -> bool {
        self.objects.iter().any(|o| {
            o.mesh.material_ids.iter().any(|&id| {
                self.materials
                    .get(id as usize)
                    .is_some_and(Material::is_emissive)
            })
        })
    }

    /// Fills in tangents where normal maps need them and the file had none:
    /// per-triangle UV derivatives accumulated per vertex, Gram–Schmidt
    /// orthogonalised, handedness in `w` (the usual MikkTSpace-compatible
    /// approximation for smooth meshes).
    pub fn generate_missing_tangents(&mut self) {
        for o in &mut self.objects {
            let needs = o.mesh.tangents.is_none()
                && o.mesh.uvs.is_some()
                && o.mesh.material_ids.iter().any(|&id| {
                    self.materials
                        .get(id as usize)
                        .is_some_and(|m| m.normal_map.is_some())
                });
            if needs {
                o.mesh.tangents = Some(tangents_from_uvs(&o.mesh));
            }
        }
    }
}

/// Per-vertex tangents from UV derivatives (see [`Scene::generate_missing_tangents`]),
/// with glTF's handedness: the tangent runs along +u and `cross(N, T)·w`
/// along −v (up the image). Checked against the file tangents of Khronos's
/// NormalTangentMirrorTest in the glTF loader's tests.
pub fn tangents_from_uvs(mesh: &Mesh) -> Vec<Vec4> {
    let n = mesh.positions.len();
    let Some(uvs) = &mesh.uvs else {
        return vec![Vec4::new(1.0, 0.0, 0.0, 1.0); n];
    };
    let mut tan = vec![Vec3::ZERO; n];
    let mut bit = vec![Vec3::ZERO; n];
    for tri in &mesh.triangles {
        let [a, b, c] = tri.map(|i| i as usize);
        let (e1, e2) = (
            mesh.positions[b] - mesh.positions[a],
            mesh.positions[c] - mesh.positions[a],
        );
        let (d1, d2) = (uvs[b] - uvs[a], uvs[c] - uvs[a]);
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() < 1e-20 {
            continue;
        }
        let r = 1.0 / det;
        let t = (e1 * d2.y - e2 * d1.y) * r;
        let bt = (e2 * d1.x - e1 * d2.x) * r;
        for i in [a, b, c] {
            tan[i] += t;
            bit[i] += bt;
        }
    }
    (0..n)
        .map(|i| {
            let nrm = mesh.normals.get(i).copied().unwrap_or(Vec3::Z);
            let t = (tan[i] - nrm * nrm.dot(tan[i]))
                .try_normalize()
                .unwrap_or_else(|| nrm.any_orthonormal_vector());
            // glTF's v runs down the image while a normal map's +Y points up
            // it, so glTF's bitangent cross(N, T)·w points along −v.
            let w = if nrm.cross(t).dot(bit[i]) < 0.0 {
                1.0
            } else {
                -1.0
            };
            t.extend(w)
        })
        .collect()
}

/// `object` as a file name: every character other than ASCII letters,
/// digits, `-` and `_` becomes `_`. The one naming rule of the files that
/// carry an object's name (grid files, APO and atlas files).
pub fn file_safe_name(object: &str) -> String {
    object
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The file name without its extensions (`dragon_vrip.ply.gz` → `dragon_vrip`).
pub(crate) fn file_stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    name.split('.').next().unwrap_or_default().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::quad;

    #[test]
    fn grids_are_given_only_to_a_scene_without_any() {
        let mut scene = Scene {
            objects: vec![
                Object::new(quad("a", 1.0, 1.0)),
                Object::new(quad("b", 1.0, 1.0)),
            ],
            ..Scene::default()
        };
        assert!(scene.give_grids_if_none(4, 0.05));
        let cube = Some(GridSpec::Volume {
            resolution: GridSize::Vertices([4; 3]),
            margin: 0.05,
        });
        assert!(scene.objects.iter().all(|o| o.grid == cube));
        // A scene that places one grid keeps its choice for every object.
        scene.objects[1].grid = None;
        assert!(!scene.give_grids_if_none(8, 0.1));
        assert_eq!(
            (&scene.objects[0].grid, &scene.objects[1].grid),
            (&cube, &None)
        );
    }
}
