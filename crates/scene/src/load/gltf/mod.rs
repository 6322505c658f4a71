//! glTF 2.0 loader: `.gltf` (JSON with external or `data:` URI buffers and
//! images) and `.glb` (binary container), with `KHR_lights_punctual` and
//! `KHR_materials_emissive_strength`.
//!
//! Layout of what it produces, in the terms of [`Asset`]:
//! - one [`Mesh`] per (node instance, primitive): the default scene's node
//!   hierarchy (else the first scene's, else every root node's) is walked and
//!   each node's world matrix `M = M_root · … · M_node` (glTF column vectors,
//!   `T · R · S` for decomposed nodes) is applied to its mesh, so a mesh
//!   instanced by three nodes appears three times. World positions are
//!   computed in f64 and recentred (`mesh::recentre`) like every
//!   other loader's; normals, tangents and winding (flipped under mirroring
//!   transforms) go through [`Mesh::transform`]. Triangle strips and fans are
//!   converted to triangle lists; points and lines are skipped with a warning.
//! - `materials[i]` is glTF material `i` (so `material_ids` are glTF material
//!   indices); primitives without a material share one [`Material::default`]
//!   appended after them.
//! - `textures`: each glTF image decoded once per colour space it is used in
//!   (sRGB for base colour and emission, linear for normal maps), in order of
//!   first use; images no material reads (occlusion, metal/roughness) are
//!   never decoded.
//! - TEXCOORD_0 as is (v down), TANGENT with its handedness, COLOR_0 as
//!   linear RGB; other texture coordinate sets are not read (a material
//!   using one gets a warning and TEXCOORD_0).
//! - lights at their node's world translation, shining along the node's world
//!   rotation applied to −Z; perspective cameras at their node's world
//!   position and rotation (scale ignored).
//!
//! Why not `gltf::import`: it reports a missing `.bin` as a bare I/O error
//! without the URI, decodes every image (including those ivg never reads),
//! and its accessor readers and URI parser `unwrap`/`assert` on malformed
//! files. This module uses the `gltf` crate for parsing and validating the
//! JSON and GLB container, and reads buffers, images and accessors itself,
//! checking every byte range against the data present before allocating, so
//! that a malformed file is an error naming the file and element, never a
//! panic.
//!
//! [`Mesh`]: crate::Mesh
//! [`Mesh::transform`]: crate::Mesh::transform
//! [`Material::default`]: crate::Material::default

use std::collections::HashSet;
use std::path::Path;

use crate::error::{Result, SceneError};
use crate::mesh::Repairs;
use crate::scene::Asset;

mod accessors;
mod buffers;
mod lights_cameras;
mod materials;
mod meshes;
mod nodes;

use buffers::read_buffers;

/// Loads a `.gltf` or `.glb` file: the default scene flattened to world
/// space, its materials, the textures they use, punctual lights and
/// perspective cameras.
pub fn load(path: &Path) -> Result<Asset> {
    let bytes = crate::budget::read_regular(path)?;
    check_glb_header(path, &bytes)?;
    let (::gltf::Gltf { document, blob }, lenient) = parse(path, &bytes)?;
    drop(bytes);
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    let (buffers, unavailable) = read_buffers(path, base, &document, blob)?;
    let mut loader = Loader {
        path,
        base,
        doc: &document,
        buffers: &buffers,
        unavailable: &unavailable,
        asset: Asset::default(),
        default_material: None,
        repairs: Repairs::default(),
        warned: HashSet::new(),
        declared_bytes: 0,
        room: crate::budget::Room::now(),
    };
    if lenient {
        loader.warn(
            "POSITION accessors lack the min/max the specification requires; loaded anyway".into(),
        );
    }
    loader.check_placements()?;
    loader.materials()?;
    loader.walk()?;
    let Loader {
        mut asset, repairs, ..
    } = loader;
    asset.warnings.extend(repairs.warnings(path));
    Ok(asset)
}

/// Parses and validates the document. Validation must pass (the `gltf`
/// crate's accessors unwrap the indices it checks), except for the one rule
/// exporters commonly break and ivg does not rely on: POSITION accessors
/// without `min`/`max`. Returns whether that rule was waived.
fn parse(path: &Path, bytes: &[u8]) -> Result<(::gltf::Gltf, bool)> {
    // gltf-json 1.4's validation indexes `accessors` with a primitive's
    // POSITION index before checking it (a panic on a dangling index, found
    // by fuzzing): a panic while parsing is a malformed document.
    std::panic::catch_unwind(|| parse_checked(path, bytes)).unwrap_or_else(|_| {
        Err(SceneError::parse(
            path,
            "glTF document",
            "malformed document (an index points outside its array)",
        ))
    })
}

fn parse_checked(path: &Path, bytes: &[u8]) -> Result<(::gltf::Gltf, bool)> {
    let err = |e: ::gltf::Error| SceneError::parse(path, "glTF document", e.to_string());
    match ::gltf::Gltf::from_slice(bytes) {
        Ok(g) => Ok((g, false)),
        Err(::gltf::Error::Validation(errors))
            if errors.iter().all(|(p, e)| {
                matches!(e, ::gltf::json::validation::Error::Missing)
                    && (p.as_str().ends_with(".min") || p.as_str().ends_with(".max"))
            }) =>
        {
            ::gltf::Gltf::from_slice_without_validation(bytes)
                .map(|g| (g, true))
                .map_err(err)
        }
        Err(e) => Err(err(e)),
    }
}

/// `Glb::from_slice` subtracts the header size from the declared length
/// without checking it, so a truncated or corrupt header is rejected here.
fn check_glb_header(path: &Path, bytes: &[u8]) -> Result<()> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    let err = |m: String| SceneError::parse(path, "GLB header", m);
    let Some(length) = bytes.get(8..12) else {
        return Err(err(format!(
            "truncated: {} bytes, the header alone needs 12",
            bytes.len()
        )));
    };
    let length = u32::from_le_bytes([length[0], length[1], length[2], length[3]]) as usize;
    if length < 12 || length > bytes.len() {
        return Err(err(format!(
            "truncated or corrupt: the header says {length} bytes, the file has {}",
            bytes.len()
        )));
    }
    Ok(())
}

/// One load in progress. Its methods live beside what they read, one
/// submodule each: [`accessors`], [`materials`], [`nodes`],
/// [`lights_cameras`] and [`meshes`].
struct Loader<'a> {
    path: &'a Path,
    base: &'a Path,
    doc: &'a ::gltf::Document,
    buffers: &'a [Vec<u8>],
    /// Per buffer, why its data is absent (Git LFS pointer), if it is.
    unavailable: &'a [Option<String>],
    asset: Asset,
    default_material: Option<u32>,
    repairs: Repairs,
    /// Warnings already given, so an instanced mesh warns once.
    warned: HashSet<String>,
    /// Memory the primitives placed so far declare (every instance counted).
    declared_bytes: u64,
    /// The memory budget's room when the file was opened: `declared_bytes`
    /// is checked against it, so this file's meshes count once.
    room: crate::budget::Room,
}

impl Loader<'_> {
    fn warn(&mut self, message: String) {
        if self.warned.insert(message.clone()) {
            self.asset
                .warnings
                .push(format!("{}: {message}", self.path.display()));
        }
    }
}
