//! Wavefront OBJ meshes and their MTL materials.
//!
//! Layout of the result: one [`Mesh`] per file, named after the file, with
//! one [`crate::MeshGroup`] per OBJ group or object (`g`/`o`; consecutive
//! pieces of the same group split only by `usemtl` stay one group, since
//! materials are per triangle anyway). Polygons are fan-triangulated, and
//! each distinct `v/vt/vn` corner becomes one vertex so that normals and
//! texture coordinates line up with positions. Positions are read as `f64`
//! and recentred (`mesh::recentre`); texture coordinates are stored
//! as `(u, 1 - v)`, because OBJ's `v` points up and ivg's (glTF's) points
//! down. `v x y z r g b` vertex colours are sRGB-encoded display values in
//! every exporter we know of (MeshLab, scanner software) and are decoded to
//! linear.
//!
//! Materials, one per `newmtl` of the libraries named by `mtllib`, in file
//! order, then [`Material::default`] once if some faces have no (known)
//! material: `Kd` → base colour (linear, as written), `map_Kd` → base-colour
//! texture (sRGB), `Ke` → emission (how the McGuire Cornell boxes define their
//! light), `map_Ke` → emission texture (sRGB), `bump`/`map_bump` → a
//! [`NormalMapKind::Bump`] height map scaled by its `-bm` option (1 without),
//! `norm`/`map_Kn` → a [`NormalMapKind::TangentSpace`] normal map (preferred
//! when a material has both). Texture paths are relative to the MTL file;
//! backslashes are read as separators, and a name that matches no file is
//! looked up ignoring case (OBJ files authored on Windows, such as Sponza,
//! name `SP_LUK.JPG` for `sp_luk.JPG`), then by its file name alone next to
//! the MTL file (exporters write absolute paths of the author's machine).
//! Each image file is decoded once; a file used both as colour (sRGB) and as
//! height (linear) appears twice in [`Asset::textures`] with the same texels.
//!
//! Why not tobj's own MTL parser: it panics on `Kd 0.5` (a legal one-value
//! colour), rejects `d -halo 0.5`, drops `Ke`/`norm`/`map_Ke` options into an
//! unparsed map and reports errors without a line. The MTL format is small,
//! so it is read here; tobj reads the OBJ itself through `ObjLines`, a line
//! filter that checks each line first so that every error names its line and
//! nothing a file holds can make tobj panic or overflow (indices out of range,
//! `v nan 0 0`, binary data).
//!
//! Errors ([`SceneError::Parse`]) name the OBJ or MTL file, the line and the
//! statement. A file without a single triangle (empty, only points or lines)
//! is [`SceneError::Invalid`]: an OBJ is read for its surface, and an empty
//! asset would only fail later, further from the cause. `l` (polyline) and
//! `p` (point) statements are skipped with a warning.
//!
//! [`NormalMapKind::Bump`]: crate::NormalMapKind::Bump
//! [`NormalMapKind::TangentSpace`]: crate::NormalMapKind::TangentSpace

use std::io::BufReader;
use std::path::Path;

use crate::error::{Result, SceneError};
use crate::material::Material;
use crate::mesh::{Mesh, recentre};
use crate::scene::{Asset, file_stem};

mod geometry;
mod lines;
mod mtl;
mod paths;
mod shared;

use geometry::Geometry;
use lines::{Counts, ObjLines, describe_tobj_error};
use mtl::{MtlMaterial, TextureCache};
use shared::Shared;

/// Loads an OBJ file, its MTL material libraries and their textures.
pub fn load(path: &Path) -> Result<Asset> {
    let (file, len) = crate::budget::open_regular(path)?;
    // An OBJ declares no counts: its text bounds what it holds. A typical
    // vertex line (~30 bytes) becomes ~60 bytes of parsed and final mesh
    // data, a face line about as much: 4× the file is the estimate checked
    // (an underestimate for the tersest files, so real scans are not refused).
    crate::budget::check(path, "file", "an OBJ of this size", len.saturating_mul(4))?;
    let shared = Shared::new(path);
    let mut lines = ObjLines::new(BufReader::with_capacity(1 << 16, file), &shared);
    // `..Default::default()` covers fields that tobj's optional features add.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let parsed = tobj::load_obj_buf(&mut lines, &options, |_| shared.load_libraries());
    let counts = lines.counts;
    if let Some(e) = shared.error.take() {
        return Err(e);
    }
    let (models, _) = parsed.map_err(|e| {
        SceneError::parse(
            path,
            format!("line {}", shared.line.get()),
            describe_tobj_error(e),
        )
    })?;
    let mut warnings = parse_warnings(path, &shared, &counts);
    let library = shared.materials.take();
    let mut geometry = Geometry::default();
    // By value, so that each model's arrays are freed once copied.
    for model in models {
        geometry.add(path, &model, &mut warnings)?;
    }
    if geometry.triangles.is_empty() {
        return Err(SceneError::invalid(
            path,
            format!(
                "the file holds no triangles ({} vertices, {} faces): ivg reads OBJ surfaces only",
                counts.v, counts.f
            ),
        ));
    }
    let mut asset = Asset::default();
    let material_ids = materials(&library, &geometry, &mut asset, &mut warnings)?;
    let mesh = finished_mesh(path, geometry, material_ids, &mut warnings)?;
    asset.meshes.push(mesh);
    asset.warnings = warnings;
    Ok(asset)
}

/// The warnings of the parse: skipped statements, unknown material names.
fn parse_warnings(path: &Path, shared: &Shared<'_>, counts: &Counts) -> Vec<String> {
    let mut warnings = shared.warnings.take();
    if counts.polylines > 0 || counts.points > 0 {
        warnings.push(format!(
            "{}: skipped {} polyline (`l`) and {} point (`p`) statement(s): ivg reads surfaces only",
            path.display(),
            counts.polylines,
            counts.points
        ));
    }
    let unknown = shared.unknown_materials.take();
    if !unknown.is_empty() {
        let list: Vec<String> = unknown
            .iter()
            .map(|(name, line)| format!("`{name}` (line {line})"))
            .collect();
        warnings.push(format!(
            "{}: usemtl names no material of its libraries: {}; those faces use the default material",
            path.display(),
            list.join(", ")
        ));
    }
    warnings
}

/// Converts the libraries' materials into `asset` (with a default material
/// last when some face has none or names none) and returns each triangle's
/// material index.
fn materials(
    library: &[MtlMaterial],
    geometry: &Geometry,
    asset: &mut Asset,
    warnings: &mut Vec<String>,
) -> Result<Vec<u32>> {
    let needs_default = geometry.material_ids.iter().any(Option::is_none)
        || geometry
            .material_ids
            .iter()
            .any(|id| id.is_some_and(|i| i >= library.len()));
    let default_id = library.len() as u32;
    let material_ids = geometry
        .material_ids
        .iter()
        .map(|id| match id {
            Some(i) if *i < library.len() => *i as u32,
            _ => default_id,
        })
        .collect();

    let mut textures = TextureCache::default();
    for m in library {
        asset.materials.push(m.to_material(&mut textures)?);
    }
    if needs_default {
        asset.materials.push(Material::default());
    }
    warnings.extend(textures.inexact_warnings());
    asset.textures = textures.textures;
    Ok(material_ids)
}

/// The mesh of `geometry`, recentred and repaired; an error when no
/// triangle has area.
fn finished_mesh(
    path: &Path,
    geometry: Geometry,
    material_ids: Vec<u32>,
    warnings: &mut Vec<String>,
) -> Result<Mesh> {
    let (positions, origin) = recentre(&geometry.positions);
    let mesh = Mesh {
        name: file_stem(path),
        origin,
        positions,
        normals: if geometry.any_normals {
            geometry.normals
        } else {
            Vec::new()
        },
        uvs: geometry.any_uvs.then_some(geometry.uvs),
        tangents: None,
        colors: geometry.any_colors.then_some(geometry.colors),
        triangles: geometry.triangles,
        material_ids,
        groups: geometry.groups,
    };
    let (mesh, repairs) = mesh.finish(path)?;
    if mesh.triangles.is_empty() {
        return Err(SceneError::invalid(
            path,
            format!(
                "the file holds no triangles: all {} have zero area",
                repairs.zero_area_triangles
            ),
        ));
    }
    warnings.extend(repairs.warnings(path));
    Ok(mesh)
}
