//! `[[object]]` tables as scene objects: the asset (a file or a built-in
//! shape), its material and its per-object settings (simplification, grid,
//! detail structures). Placement is [`placement`](super::placement).

use std::path::Path;

use glam::Vec3;
use toml::Spanned;

use crate::error::{Result, SceneError};
use crate::load::load_asset;
use crate::load::texture::read_image;
use crate::material::{ColorSpace, Material, NormalMap, NormalMapKind};
use crate::mesh::Mesh;
use crate::scene::{
    Asset, DetailSpec, GridSize, GridSpec, Object, PlaneFacing, Scene, SimplifyTarget, SurfaceSpec,
    file_stem,
};
use crate::shapes::{StatueParams, quad, statue};

use super::schema::{DetailKind, GridToml, MaterialToml, ObjectToml, ShapeToml};
use super::{Ctx, Pending, line_col, scene_mesh_bytes};

use crate::auto_grids::AutoGrids;
use crate::scene::DEFAULT_MARGIN_FRACTION;

/// Bytes a procedural statue's triangle occupies at the peak of its
/// generation: vertices ≈ triangles / 2, each position and normal (24), a
/// triangle's indices and material id (16), and the generator's working
/// copies (measured: see `docs/robustness.md`).
const STATUE_TRIANGLE_BYTES: u64 = 28;

/// The keys of `grid = { kind = "auto", ... }` as the file gives them.
struct AutoFields {
    cell_2d: Option<f32>,
    cell_3d: Option<f32>,
    plane_tolerance: Option<f32>,
    min_plane_share: Option<f32>,
    planar_grids: Option<bool>,
    rest: Option<crate::auto_grids::RestKind>,
}

impl Ctx<'_> {
    /// Adds `[[object]]` number `index` to `scene`: its asset, placement,
    /// material and per-object settings; its lights and cameras wait in `pending`.
    pub(super) fn object(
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
        if o.source.is_some() || o.terms.is_some() || o.redistribution.is_some() {
            scene.credits.push(crate::tour::Credit {
                object: name.clone(),
                source: o.source.clone(),
                terms: o.terms.clone(),
                redistribution: o.redistribution.unwrap_or_default(),
            });
        }
        let object = &mut scene.objects[id];
        object.source = source;
        object.detail = DetailSpec {
            apo: o.detail.contains(&DetailKind::Apo),
            atlas: o.detail.contains(&DetailKind::Atlas),
        };
        self.object_settings(object, pending, &span, &key, o)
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

    /// The settings of `grid = { kind = "auto", ... }`, each checked.
    fn auto_grids(
        &self,
        span: &std::ops::Range<usize>,
        key: &str,
        raw: AutoFields,
    ) -> Result<AutoGrids> {
        let AutoFields {
            cell_2d,
            cell_3d,
            plane_tolerance,
            min_plane_share,
            planar_grids,
            rest,
        } = raw;
        let d = AutoGrids::default();
        let lengths = [
            ("cell_2d", cell_2d),
            ("cell_3d", cell_3d),
            ("plane_tolerance", plane_tolerance),
        ];
        for (name, v) in lengths {
            if v.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
                return self.err(
                    span,
                    &format!("{key}.grid.{name}"),
                    "must be a finite number > 0",
                );
            }
        }
        if min_plane_share.is_some_and(|v| !(v > 0.0 && v <= 1.0)) {
            return self.err(
                span,
                &format!("{key}.grid.min_plane_share"),
                "must be in (0, 1]",
            );
        }
        Ok(AutoGrids {
            cell_2d,
            cell_3d,
            plane_tolerance: plane_tolerance.unwrap_or(d.plane_tolerance),
            min_plane_share: min_plane_share.unwrap_or(d.min_plane_share),
            planar_grids: planar_grids.unwrap_or(d.planar_grids),
            rest: rest.unwrap_or(d.rest),
        })
    }

    /// Refuses a scene file whose procedural statues, summed over the
    /// file, would not fit the memory budget, before any is generated: 40
    /// statues of 20 M triangles are refused at the one that crosses the
    /// room, naming its line and key, with nothing allocated for them.
    pub(super) fn check_shapes(&self, objects: &[Spanned<ObjectToml>]) -> Result<()> {
        let mut need: u64 = 0;
        for (i, o) in objects.iter().enumerate() {
            if let Some(ShapeToml::Statue {
                triangles: Some(t), ..
            }) = &o.get_ref().shape
            {
                need = need.saturating_add(u64::from(*t).saturating_mul(STATUE_TRIANGLE_BYTES));
                self.room.check(
                    self.path,
                    &format!(
                        "{}, object[{i}].shape.triangles",
                        line_col(self.text, o.span().start)
                    ),
                    &format!("the scene's statues up to object[{i}]"),
                    need,
                )?;
            }
        }
        Ok(())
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
                let need = scene_mesh_bytes(scene) + triangles as u64 * STATUE_TRIANGLE_BYTES;
                self.room.check(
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
        pending: &mut Pending,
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
            let size_err = || {
                self.err(
                    span,
                    &format!("{key}.grid"),
                    "give either `resolution` (vertices per axis) or `cell` (the cell edge in scene units)",
                )
            };
            let grid = match *g {
                GridToml::Volume {
                    resolution,
                    cell,
                    margin,
                } => GridSpec::Volume {
                    resolution: match grid_size(resolution, cell) {
                        Some(size) => size,
                        None => return size_err(),
                    },
                    margin: margin.unwrap_or(DEFAULT_MARGIN_FRACTION * extent),
                },
                GridToml::Planar {
                    resolution,
                    cell,
                    facing,
                    offset,
                } => GridSpec::Planar {
                    resolution: match grid_size(resolution, cell) {
                        Some(size) => size,
                        None => return size_err(),
                    },
                    facing: facing.unwrap_or(PlaneFacing::Auto),
                    offset,
                },
                GridToml::Surface {
                    paths_per_vertex,
                    paths_per_point,
                    smoothness,
                    store,
                    points,
                } => {
                    let surface = SurfaceSpec {
                        paths_per_vertex,
                        paths_per_point: paths_per_point
                            .unwrap_or(SurfaceSpec::DEFAULT.paths_per_point),
                        smoothness: smoothness.unwrap_or(SurfaceSpec::DEFAULT.smoothness),
                        store: store.unwrap_or(SurfaceSpec::DEFAULT.store),
                        points: points.unwrap_or(SurfaceSpec::DEFAULT.points),
                    };
                    let what = format!("{}, {key}.grid", line_col(self.text, span.start));
                    surface.validate(self.path, &what)?;
                    object.surface = Some(surface);
                    return Ok(());
                }
                GridToml::Auto {
                    cell_2d,
                    cell_3d,
                    plane_tolerance,
                    min_plane_share,
                    planar_grids,
                    rest,
                } => {
                    let raw = AutoFields {
                        cell_2d,
                        cell_3d,
                        plane_tolerance,
                        min_plane_share,
                        planar_grids,
                        rest,
                    };
                    let auto = self.auto_grids(span, key, raw)?;
                    pending.auto.push((object.name.clone(), auto));
                    return Ok(());
                }
            };
            let what = format!("{}, {key}.grid", line_col(self.text, span.start));
            grid.validate(self.path, &what)?;
            object.grid = Some(grid);
        }
        Ok(())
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
}

/// A grid's size from its `resolution` or `cell` key: exactly one is given.
fn grid_size<const N: usize>(
    resolution: Option<[u32; N]>,
    cell: Option<f32>,
) -> Option<GridSize<N>> {
    match (resolution, cell) {
        (Some(r), None) => Some(GridSize::Vertices(r)),
        (None, Some(c)) => Some(GridSize::Cell(c)),
        _ => None,
    }
}
