//! The file's schema: one serde struct per table, `deny_unknown_fields`
//! throughout so that a misspelt key is an error naming its line. Only the
//! shape of the file lives here; what the values mean, and the checks on
//! them, are where the scene is built from these structs.

use std::path::PathBuf;

use serde::Deserialize;
use toml::Spanned;

use crate::scene::{BakePreset, GridFilter, PlaneFacing, TargetAllocation};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SceneToml {
    pub(super) name: Option<String>,
    /// Said with every "file does not exist" error, e.g. how to fetch the scans.
    pub(super) missing_file_hint: Option<String>,
    pub(super) camera: Option<Spanned<CameraToml>>,
    pub(super) bake: Option<BakeToml>,
    #[serde(default)]
    pub(super) object: Vec<Spanned<ObjectToml>>,
    #[serde(default)]
    pub(super) light: Vec<Spanned<LightToml>>,
    /// Cameras after `[camera]`, for tours and `?camera=N`.
    #[serde(default)]
    pub(super) view: Vec<Spanned<ViewToml>>,
    pub(super) tour: Option<Spanned<TourToml>>,
    #[serde(default)]
    pub(super) annotation: Vec<Spanned<AnnotationToml>>,
}

/// A `[[view]]`: a named camera with `[camera]`'s keys.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ViewToml {
    pub(super) name: String,
    pub(super) position: [f64; 3],
    pub(super) target: [f64; 3],
    pub(super) up: Option<[f32; 3]>,
    pub(super) fov_deg: Option<f32>,
    pub(super) near: Option<f32>,
    pub(super) far: Option<f32>,
}

/// `[tour]`: the exposure and `[[tour.step]]`s.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TourToml {
    pub(super) exposure: Option<ExposureToml>,
    #[serde(default)]
    pub(super) step: Vec<TourStepToml>,
}

/// `exposure = "auto"` or a linear multiplier.
#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum ExposureToml {
    Manual(f32),
    Named(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TourStepToml {
    pub(super) title: String,
    pub(super) text: Option<String>,
    /// A `[[view]]` name, or "camera" for `[camera]` (the default).
    pub(super) view: Option<String>,
    pub(super) light: Option<crate::tour::TourLight>,
    #[serde(default)]
    pub(super) annotations: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AnnotationToml {
    pub(super) id: String,
    pub(super) text: String,
    pub(super) anchor: [f64; 3],
    pub(super) normal: Option<[f32; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CameraToml {
    pub(super) position: [f64; 3],
    pub(super) target: [f64; 3],
    pub(super) up: Option<[f32; 3]>,
    pub(super) fov_deg: Option<f32>,
    pub(super) near: Option<f32>,
    pub(super) far: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BakeToml {
    pub(super) preset: Option<BakePreset>,
    pub(super) samples_per_vertex: Option<u32>,
    pub(super) max_bounces: Option<u32>,
    pub(super) seed: Option<u64>,
    pub(super) environment: Option<[f32; 3]>,
    pub(super) target_error: Option<f32>,
    pub(super) target_allocation: Option<TargetAllocation>,
    pub(super) environment_map: Option<Spanned<EnvironmentMapToml>>,
    pub(super) grid_filter: Option<GridFilter>,
    pub(super) grid_extrapolation: Option<f32>,
    pub(super) relocation: Option<bool>,
    pub(super) emissive_direct: Option<crate::EmissiveDirect>,
}

/// `environment_map = "sky.exr"` or `{ file = "sky.hdr", rotation = 90.0,
/// intensity = 2.0 }` (rotation in degrees about +Y).
#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum EnvironmentMapToml {
    File(PathBuf),
    Table(EnvironmentMapTable),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EnvironmentMapTable {
    pub(super) file: PathBuf,
    pub(super) rotation: Option<f32>,
    pub(super) intensity: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObjectToml {
    pub(super) name: Option<String>,
    pub(super) path: Option<PathBuf>,
    /// Where the file at `path` comes from (named when it is missing) and
    /// whom to credit.
    pub(super) source: Option<String>,
    /// The terms its file is published under.
    pub(super) terms: Option<String>,
    /// Whether those terms allow copies (`ivg publish` refuses "forbidden").
    pub(super) redistribution: Option<crate::tour::Redistribution>,
    pub(super) shape: Option<ShapeToml>,
    pub(super) translate: Option<[f64; 3]>,
    pub(super) rotate_deg: Option<[f32; 3]>,
    pub(super) scale: Option<ScaleToml>,
    pub(super) fit_height: Option<f32>,
    pub(super) material: Option<MaterialToml>,
    pub(super) simplify: Option<SimplifyToml>,
    pub(super) grid: Option<GridToml>,
    #[serde(default)]
    pub(super) detail: Vec<DetailKind>,
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub(super) enum ShapeToml {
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
pub(super) enum ScaleToml {
    Uniform(f32),
    PerAxis([f32; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MaterialToml {
    pub(super) name: Option<String>,
    pub(super) base_color: Option<[f32; 3]>,
    pub(super) base_color_texture: Option<PathBuf>,
    pub(super) emission: Option<[f32; 3]>,
    pub(super) normal_texture: Option<PathBuf>,
    pub(super) normal_scale: Option<f32>,
    pub(super) bump_texture: Option<PathBuf>,
    pub(super) bump_scale: Option<f32>,
    pub(super) double_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SimplifyToml {
    pub(super) triangles: Option<u32>,
    pub(super) ratio: Option<f32>,
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub(super) enum GridToml {
    Volume {
        resolution: Option<[u32; 3]>,
        cell: Option<f32>,
        margin: Option<f32>,
    },
    Planar {
        resolution: Option<[u32; 2]>,
        cell: Option<f32>,
        facing: Option<PlaneFacing>,
        offset: Option<f32>,
    },
    Surface {
        paths_per_vertex: Option<u32>,
        paths_per_point: Option<u32>,
        smoothness: Option<f32>,
        store: Option<crate::scene::SurfaceStore>,
        points: Option<crate::scene::SurfacePoints>,
    },
    Auto {
        cell_2d: Option<f32>,
        cell_3d: Option<f32>,
        plane_tolerance: Option<f32>,
        min_plane_share: Option<f32>,
        planar_grids: Option<bool>,
        rest: Option<crate::auto_grids::RestKind>,
    },
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub(super) enum DetailKind {
    Apo,
    Atlas,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LightToml {
    pub(super) name: Option<String>,
    pub(super) kind: LightKindToml,
    pub(super) position: Option<[f64; 3]>,
    pub(super) direction: Option<[f32; 3]>,
    pub(super) target: Option<[f64; 3]>,
    pub(super) color: Option<[f32; 3]>,
    pub(super) intensity: f32,
    pub(super) range: Option<f32>,
    pub(super) inner_cone_deg: Option<f32>,
    pub(super) outer_cone_deg: Option<f32>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
pub(super) enum LightKindToml {
    Point,
    Spot,
    Directional,
}
