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

use std::borrow::Cow;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::{Mode, Semantic};
use glam::{DMat4, DQuat, DVec3, Quat, Vec2, Vec3, Vec4};
use rayon::prelude::*;

use crate::camera::Camera;
use crate::error::{Result, SceneError};
use crate::light::{Light, LightKind};
use crate::material::{ColorSpace, Material, NormalMap, NormalMapKind, Texture, TextureId};
use crate::mesh::{Mesh, Repairs, recentre};
use crate::scene::Asset;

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
    };
    if lenient {
        loader.warn(
            "POSITION accessors lack the min/max the specification requires; loaded anyway".into(),
        );
    }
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

/// Buffer bytes, and per buffer why its data is absent (if it is).
type Buffers = (Vec<Vec<u8>>, Vec<Option<String>>);

/// Reads every buffer: the GLB BIN chunk, a `data:` URI, or a file beside
/// the glTF. Errors name the buffer and its URI. A buffer file that is a Git
/// LFS pointer (a repository cloned without its LFS objects) is not an error:
/// it is returned empty with the reason in the second list, and the
/// primitives that need it are skipped with a warning, so that the lights,
/// cameras and materials of the JSON still load.
fn read_buffers(
    path: &Path,
    base: &Path,
    doc: &::gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Buffers> {
    let mut out = Vec::new();
    let mut unavailable = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let (data, element) = match buffer.source() {
            ::gltf::buffer::Source::Bin => {
                let element = format!("buffer {i} (GLB BIN chunk)");
                let data = blob.take().ok_or_else(|| {
                    SceneError::parse(path, &element, "the file has no (unused) BIN chunk")
                })?;
                (data, element)
            }
            ::gltf::buffer::Source::Uri(uri) => {
                let element = format!("buffer {i} (`{}`)", short_uri(uri));
                let (data, file) =
                    read_uri(base, uri).map_err(|m| SceneError::parse(path, &element, m))?;
                if is_lfs_pointer(&data) {
                    let file = file.map_or_else(|| uri.to_string(), |f| f.display().to_string());
                    unavailable.push(Some(format!(
                        "{element}: {file} is a Git LFS pointer file, not the data (fetch it with `git lfs pull`)"
                    )));
                    out.push(Vec::new());
                    continue;
                }
                (data, element)
            }
        };
        unavailable.push(None);
        if data.len() < buffer.length() {
            return Err(SceneError::parse(
                path,
                element,
                format!(
                    "holds {} bytes, byteLength says {} (truncated?)",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok((out, unavailable))
}

/// A repository cloned without its LFS objects leaves ~130-byte stubs that
/// would otherwise parse as garbage.
fn is_lfs_pointer(bytes: &[u8]) -> bool {
    bytes.starts_with(b"version https://git-lfs.github.com/spec/")
}

/// A URI for messages: `data:` URIs are cut short.
fn short_uri(uri: &str) -> Cow<'_, str> {
    if uri.starts_with("data:") {
        let head: String = uri.chars().take(40).collect();
        Cow::Owned(format!("{head}…"))
    } else {
        Cow::Borrowed(uri)
    }
}

/// Reads a buffer or image URI: base64 `data:` URIs, `file:` URIs and
/// relative references (percent-decoded, resolved against `base`). Returns
/// the bytes and, for files, their path.
fn read_uri(base: &Path, uri: &str) -> std::result::Result<(Vec<u8>, Option<PathBuf>), String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((_, payload)) = rest.split_once(";base64,") else {
            return Err("only base64 `data:` URIs are supported".into());
        };
        return base64_decode(payload)
            .map(|b| (b, None))
            .map_err(|e| format!("bad base64 in data URI: {e}"));
    }
    let file = if let Some(rest) = uri.strip_prefix("file://") {
        PathBuf::from(percent_decode(rest)?)
    } else if let Some(rest) = uri.strip_prefix("file:") {
        PathBuf::from(percent_decode(rest)?)
    } else {
        // A scheme is letters before the first ':' with no '/' before it.
        // A scheme is two or more characters before the first ':' with no
        // '/' among them (a one-letter "scheme" is a Windows drive).
        if let Some((scheme, _)) = uri.split_once(':')
            && scheme.len() > 1
            && !scheme.contains('/')
        {
            return Err(format!(
                "unsupported URI scheme `{scheme}:` (ivg reads files and data: URIs)"
            ));
        }
        base.join(percent_decode(uri)?)
    };
    let bytes = crate::budget::read_regular(&file).map_err(|e| e.to_string())?;
    Ok((bytes, Some(file)))
}

/// Decodes `%XX` escapes (URIs in glTF are percent-encoded).
fn percent_decode(s: &str) -> std::result::Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape in URI `{s}`"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI `{s}` does not decode to UTF-8"))
}

/// Standard base64 (RFC 4648, padding optional, whitespace ignored).
fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            c if c.is_ascii_whitespace() => continue,
            _ => return Err(format!("invalid character at offset {i}")),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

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
}

/// Which accessor, for messages: "mesh `Box` primitive 0 NORMAL accessor 3".
struct Ctx<'c> {
    prim: &'c str,
    what: &'c str,
}

impl Ctx<'_> {
    fn element(&self, acc: &::gltf::Accessor<'_>) -> String {
        format!("{} {} accessor {}", self.prim, self.what, acc.index())
    }
}

impl Loader<'_> {
    fn warn(&mut self, message: String) {
        if self.warned.insert(message.clone()) {
            self.asset
                .warnings
                .push(format!("{}: {message}", self.path.display()));
        }
    }

    // ---------------------------------------------------------------- materials

    /// Reads every material, then decodes the textures they use.
    fn materials(&mut self) -> Result<()> {
        let mut jobs = TextureJobs::default();
        let materials: Vec<_> = self.doc.materials().collect();
        for m in materials {
            let material = self.material(&m, &mut jobs);
            self.asset.materials.push(material);
        }
        self.asset.textures = self.decode_textures(&jobs.jobs)?;
        Ok(())
    }

    /// One glTF material; its textures get ids from `jobs`.
    fn material(&mut self, m: &::gltf::Material<'_>, jobs: &mut TextureJobs) -> Material {
        let name = m.name().map_or_else(
            || format!("material {}", m.index().unwrap_or(0)),
            str::to_string,
        );
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let base_color = sanitize_colour(Vec3::new(r, g, b)).clamp(Vec3::ZERO, Vec3::ONE);
        let base_color_texture = pbr.base_color_texture().map(|info| {
            jobs.id(
                self,
                info.texture(),
                info.tex_coord(),
                ColorSpace::Srgb,
                "baseColorTexture",
                &name,
            )
        });
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emission = sanitize_colour(Vec3::from(m.emissive_factor()) * strength).max(Vec3::ZERO);
        let emission_texture = m.emissive_texture().map(|info| {
            jobs.id(
                self,
                info.texture(),
                info.tex_coord(),
                ColorSpace::Srgb,
                "emissiveTexture",
                &name,
            )
        });
        let normal_map = m.normal_texture().map(|n| NormalMap {
            texture: jobs.id(
                self,
                n.texture(),
                n.tex_coord(),
                ColorSpace::Linear,
                "normalTexture",
                &name,
            ),
            kind: NormalMapKind::TangentSpace,
            scale: if n.scale().is_finite() {
                n.scale()
            } else {
                1.0
            },
        });
        Material {
            name,
            base_color,
            base_color_texture,
            emission,
            emission_texture,
            normal_map,
            double_sided: m.double_sided(),
        }
    }

    /// Reads the encoded bytes of `jobs` in order (file errors are
    /// deterministic), then decodes in parallel: a textured scan has a few
    /// large JPEGs.
    fn decode_textures(&self, jobs: &[(usize, ColorSpace)]) -> Result<Vec<Texture>> {
        let mut encoded = Vec::with_capacity(jobs.len());
        for &(image, cs) in jobs {
            encoded.push((self.image_bytes(image)?, cs));
        }
        let path = self.path;
        encoded
            .into_par_iter()
            .map(|(img, cs)| {
                let mut t = crate::load::texture::decode_image(&img.bytes, &img.name, cs)
                    .map_err(|m| SceneError::parse(path, &img.element, m))?;
                t.source = img.source.unwrap_or_default();
                Ok(t)
            })
            .collect::<Result<_>>()
    }

    /// The encoded bytes of image `index`, read from the raw JSON because
    /// `gltf::Image::source` unwraps a missing `mimeType`/`uri`.
    fn image_bytes(&self, index: usize) -> Result<EncodedImage<'_>> {
        let json = self.doc.as_json();
        let Some(img) = json.images.get(index) else {
            return Err(SceneError::parse(
                self.path,
                format!("image {index}"),
                "does not exist",
            ));
        };
        let element = match &img.uri {
            Some(uri) => format!("image {index} (`{}`)", short_uri(uri)),
            None => format!("image {index}"),
        };
        let err = |m: String| SceneError::parse(self.path, &element, m);
        if let Some(view) = img.buffer_view {
            let view = self
                .doc
                .views()
                .nth(view.value())
                .ok_or_else(|| err("bufferView does not exist".into()))?;
            let bytes = self.view_bytes(&view).map_err(err)?;
            let name = img.name.clone().unwrap_or_else(|| format!("image {index}"));
            return Ok(EncodedImage {
                bytes: Cow::Borrowed(bytes),
                name,
                source: None,
                element,
            });
        }
        let Some(uri) = &img.uri else {
            return Err(err("has neither a uri nor a bufferView".into()));
        };
        let (bytes, source) = read_uri(self.base, uri).map_err(err)?;
        if is_lfs_pointer(&bytes) {
            return Err(err(format!(
                "{} is a Git LFS pointer file, not the image (fetch it with `git lfs pull`)",
                source
                    .as_ref()
                    .map_or_else(|| uri.clone(), |s| s.display().to_string())
            )));
        }
        let name = img.name.clone().unwrap_or_else(|| {
            source.as_ref().and_then(|s| s.file_name()).map_or_else(
                || format!("image {index}"),
                |n| n.to_string_lossy().into_owned(),
            )
        });
        Ok(EncodedImage {
            bytes: Cow::Owned(bytes),
            name,
            source,
            element,
        })
    }

    // ---------------------------------------------------------------- buffers

    /// The bytes of a buffer view, checked against its buffer.
    fn view_bytes(&self, view: &::gltf::buffer::View<'_>) -> std::result::Result<&[u8], String> {
        let buffer = self
            .buffers
            .get(view.buffer().index())
            .ok_or_else(|| format!("buffer {} does not exist", view.buffer().index()))?;
        view.offset()
            .checked_add(view.length())
            .and_then(|end| buffer.get(view.offset()..end))
            .ok_or_else(|| {
                format!(
                    "bufferView {} (bytes {}..+{}) lies outside buffer {} ({} bytes)",
                    view.index(),
                    view.offset(),
                    view.length(),
                    view.buffer().index(),
                    buffer.len()
                )
            })
    }

    /// `count` elements of `size` bytes at `offset` with `stride`, checked.
    fn strided(
        bytes: &[u8],
        offset: usize,
        stride: usize,
        count: usize,
        size: usize,
    ) -> std::result::Result<&[u8], String> {
        if count == 0 {
            return Ok(&[]);
        }
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(size));
        end.and_then(|end| bytes.get(offset..end)).ok_or_else(|| {
            format!(
                "{count} elements of {size} bytes every {stride} from byte {offset} overrun the bufferView ({} bytes)",
                bytes.len()
            )
        })
    }

    /// Reads an accessor's components (`count × dims` values, row by row),
    /// converting each with `read` (which gets exactly one component's
    /// bytes), applying sparse substitution.
    fn components<T: Copy + Default>(
        &self,
        acc: &::gltf::Accessor<'_>,
        dims: Dimensions,
        ctx: &Ctx<'_>,
        read: impl Fn(&[u8]) -> T,
    ) -> Result<Vec<T>> {
        let err = |m: String| SceneError::parse(self.path, ctx.element(acc), m);
        if acc.dimensions() != dims {
            return Err(err(format!(
                "type {:?}, expected {dims:?}",
                acc.dimensions()
            )));
        }
        let n = dims.multiplicity();
        let csize = acc.data_type().size();
        let esize = n * csize;
        let count = acc.count();
        let mut out: Vec<T>;
        match acc.view() {
            Some(view) => {
                let bytes = self.view_bytes(&view).map_err(err)?;
                let stride = view.stride().unwrap_or(esize);
                if stride < esize {
                    return Err(err(format!(
                        "byteStride {stride} is less than the element size {esize}"
                    )));
                }
                let data = Self::strided(bytes, acc.offset(), stride, count, esize).map_err(err)?;
                out = Vec::with_capacity(count * n);
                for i in 0..count {
                    let e = &data[i * stride..i * stride + esize];
                    out.extend(e.chunks_exact(csize).map(&read));
                }
            }
            None => {
                if acc.sparse().is_none() {
                    return Err(err("has neither a bufferView nor sparse values".into()));
                }
                // All zeros but for the sparse values: bound the allocation
                // by what the file holds.
                let held: usize = self.buffers.iter().map(Vec::len).sum();
                if count > held.max(1024) {
                    return Err(err(format!(
                        "sparse accessor of {count} elements without a bufferView exceeds the file's {held} buffer bytes"
                    )));
                }
                out = vec![T::default(); count * n];
            }
        }
        if let Some(sparse) = acc.sparse() {
            let k = sparse.count();
            let indices = sparse.indices();
            let iview = indices.view();
            let isize = indices.index_type().size();
            let ibytes = self.view_bytes(&iview).map_err(err)?;
            let idata = Self::strided(ibytes, indices.offset(), isize, k, isize).map_err(err)?;
            let values = sparse.values();
            let vview = values.view();
            let vbytes = self.view_bytes(&vview).map_err(err)?;
            let vdata = Self::strided(vbytes, values.offset(), esize, k, esize).map_err(err)?;
            for (j, ib) in idata.chunks_exact(isize).enumerate() {
                let idx = match ib.len() {
                    1 => usize::from(ib[0]),
                    2 => usize::from(u16::from_le_bytes([ib[0], ib[1]])),
                    _ => u32::from_le_bytes([ib[0], ib[1], ib[2], ib[3]]) as usize,
                };
                if idx >= count {
                    return Err(err(format!(
                        "sparse index {idx} out of range ({count} elements)"
                    )));
                }
                let v = &vdata[j * esize..(j + 1) * esize];
                for (c, cb) in v.chunks_exact(csize).enumerate() {
                    out[idx * n + c] = read(cb);
                }
            }
        }
        Ok(out)
    }

    /// Reads a float attribute of `dims`, converting (normalised) integers
    /// per the glTF specification (KHR_mesh_quantization files use them).
    fn floats(
        &self,
        acc: &::gltf::Accessor<'_>,
        dims: Dimensions,
        ctx: &Ctx<'_>,
    ) -> Result<Vec<f32>> {
        let norm = acc.normalized();
        match acc.data_type() {
            DataType::F32 => self.components(acc, dims, ctx, |b| {
                f32::from_le_bytes([b[0], b[1], b[2], b[3]])
            }),
            DataType::U8 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(b[0]);
                if norm { v / 255.0 } else { v }
            }),
            DataType::I8 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(b[0] as i8);
                if norm { (v / 127.0).max(-1.0) } else { v }
            }),
            DataType::U16 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(u16::from_le_bytes([b[0], b[1]]));
                if norm { v / 65535.0 } else { v }
            }),
            DataType::I16 => self.components(acc, dims, ctx, |b| {
                let v = f32::from(i16::from_le_bytes([b[0], b[1]]));
                if norm { (v / 32767.0).max(-1.0) } else { v }
            }),
            DataType::U32 => Err(SceneError::parse(
                self.path,
                ctx.element(acc),
                "component type UNSIGNED_INT is not allowed for vertex attributes",
            )),
        }
    }

    fn indices(&self, acc: &::gltf::Accessor<'_>, ctx: &Ctx<'_>) -> Result<Vec<u32>> {
        match acc.data_type() {
            DataType::U8 => self.components(acc, Dimensions::Scalar, ctx, |b| u32::from(b[0])),
            DataType::U16 => self.components(acc, Dimensions::Scalar, ctx, |b| {
                u32::from(u16::from_le_bytes([b[0], b[1]]))
            }),
            DataType::U32 => self.components(acc, Dimensions::Scalar, ctx, |b| {
                u32::from_le_bytes([b[0], b[1], b[2], b[3]])
            }),
            t => Err(SceneError::parse(
                self.path,
                ctx.element(acc),
                format!("component type {t:?}, expected an unsigned integer"),
            )),
        }
    }

    // ---------------------------------------------------------------- hierarchy

    fn walk(&mut self) -> Result<()> {
        let doc = self.doc;
        let nodes: Vec<::gltf::Node<'_>> = doc.nodes().collect();
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => {
                let mut is_child = vec![false; nodes.len()];
                for n in &nodes {
                    for c in n.children() {
                        if let Some(f) = is_child.get_mut(c.index()) {
                            *f = true;
                        }
                    }
                }
                (0..nodes.len()).filter(|&i| !is_child[i]).collect()
            }
        };
        let mut visited = vec![false; nodes.len()];
        // Iterative, so a deep hierarchy cannot overflow the call stack.
        let mut stack: Vec<(usize, DMat4)> = roots
            .into_iter()
            .rev()
            .map(|i| (i, DMat4::IDENTITY))
            .collect();
        while let Some((i, parent)) = stack.pop() {
            let Some(node) = nodes.get(i) else {
                continue;
            };
            if std::mem::replace(&mut visited[i], true) {
                // glTF requires disjoint trees; a second parent or a cycle
                // would instance (or loop) without bound.
                self.warn(format!(
                    "node {i} is reached more than once (it has several parents or is its own ancestor); used once"
                ));
                continue;
            }
            let label = node
                .name()
                .map_or_else(|| format!("node {i}"), |n| format!("node `{n}`"));
            let world = parent * self.local_transform(node, &label)?;
            if !world.is_finite() {
                return Err(SceneError::parse(
                    self.path,
                    label,
                    "world transform is not finite",
                ));
            }
            if let Some(mesh) = node.mesh() {
                if node.skin().is_some() {
                    self.warn(format!(
                        "{label}: skinning is ignored; the mesh is placed by the node transform"
                    ));
                }
                self.mesh(&mesh, world)?;
            }
            if let Some(light) = node.light() {
                self.light(&light, node, world, &label);
            }
            if let Some(camera) = node.camera() {
                self.camera(camera.index(), node, world, &label)?;
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child.index(), world));
            }
        }
        Ok(())
    }

    fn local_transform(&mut self, node: &::gltf::Node<'_>, label: &str) -> Result<DMat4> {
        let m = match node.transform() {
            ::gltf::scene::Transform::Matrix { matrix } => {
                DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
            }
            ::gltf::scene::Transform::Decomposed {
                translation,
                rotation,
                scale,
            } => {
                let q = DQuat::from_array(rotation.map(f64::from));
                let q = if q.length_squared() > 1e-12 && q.is_finite() {
                    q.normalize()
                } else {
                    self.warn(format!(
                        "{label}: rotation {rotation:?} is not a quaternion; identity used"
                    ));
                    DQuat::IDENTITY
                };
                DMat4::from_scale_rotation_translation(
                    DVec3::from(scale.map(f64::from)),
                    q,
                    DVec3::from(translation.map(f64::from)),
                )
            }
        };
        if !m.is_finite() {
            return Err(SceneError::parse(
                self.path,
                label,
                "transform is not finite",
            ));
        }
        Ok(m)
    }

    /// World translation and rotation (scale and shear removed) of a node.
    fn pose(&mut self, world: DMat4, label: &str) -> (Vec3, Quat) {
        let (_, rotation, translation) = world.to_scale_rotation_translation();
        let rotation = if rotation.is_finite() && rotation.length_squared() > 1e-12 {
            rotation.normalize()
        } else {
            self.warn(format!(
                "{label}: world transform has no rotation (zero scale?); identity used"
            ));
            DQuat::IDENTITY
        };
        (translation.as_vec3(), rotation.as_quat())
    }

    fn light(
        &mut self,
        light: &::gltf::khr_lights_punctual::Light<'_>,
        node: &::gltf::Node<'_>,
        world: DMat4,
        label: &str,
    ) {
        use ::gltf::khr_lights_punctual::Kind;
        let kind = match light.kind() {
            Kind::Point => LightKind::Point,
            Kind::Directional => LightKind::Directional,
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let outer = if outer_cone_angle.is_finite() {
                    outer_cone_angle.clamp(0.0, std::f32::consts::FRAC_PI_2)
                } else {
                    std::f32::consts::FRAC_PI_4
                };
                let inner = if inner_cone_angle.is_finite() {
                    inner_cone_angle.clamp(0.0, outer)
                } else {
                    0.0
                };
                if inner != inner_cone_angle || outer != outer_cone_angle {
                    self.warn(format!(
                        "{label}: spot cone angles {inner_cone_angle}, {outer_cone_angle} must satisfy 0 ≤ inner ≤ outer ≤ π/2; clamped"
                    ));
                }
                LightKind::Spot {
                    inner_cone_angle: inner,
                    outer_cone_angle: outer,
                }
            }
        };
        let (position, rotation) = self.pose(world, label);
        let intensity = light.intensity();
        let intensity = if intensity.is_finite() && intensity >= 0.0 {
            intensity
        } else {
            self.warn(format!(
                "{label}: light intensity {intensity} replaced by 0"
            ));
            0.0
        };
        let name = light
            .name()
            .or(node.name())
            .map_or_else(|| format!("light {}", light.index()), str::to_string);
        self.asset.lights.push(Light {
            name,
            kind,
            color: sanitize_colour(Vec3::from(light.color())).max(Vec3::ZERO),
            intensity,
            range: light.range().filter(|r| r.is_finite() && *r > 0.0),
            position,
            direction: (rotation * Vec3::NEG_Z).normalize_or(Vec3::NEG_Z),
        });
    }

    /// Cameras are read from the raw JSON: `gltf::Camera::projection`
    /// unwraps a missing `perspective` object.
    fn camera(
        &mut self,
        index: usize,
        node: &::gltf::Node<'_>,
        world: DMat4,
        label: &str,
    ) -> Result<()> {
        use ::gltf::json::camera::Type;
        use ::gltf::json::validation::Checked;
        let json = self.doc.as_json();
        let Some(cam) = json.cameras.get(index) else {
            return Ok(());
        };
        let element = format!("camera {index}");
        let err = |m: &str| SceneError::parse(self.path, &element, m);
        match (&cam.type_, &cam.perspective) {
            (Checked::Valid(Type::Perspective), Some(p)) => {
                if !(p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < std::f32::consts::PI) {
                    return Err(err("yfov must be in (0, π) radians"));
                }
                if !(p.znear.is_finite() && p.znear > 0.0) {
                    return Err(err("znear must be positive"));
                }
                if p.zfar.is_some_and(|f| !(f.is_finite() && f > p.znear)) {
                    return Err(err("zfar must be finite and greater than znear"));
                }
                if p.aspect_ratio.is_some_and(|a| !(a.is_finite() && a > 0.0)) {
                    return Err(err("aspectRatio must be positive"));
                }
                let (position, rotation) = self.pose(world, label);
                let name = cam
                    .name
                    .clone()
                    .or_else(|| node.name().map(str::to_string))
                    .unwrap_or_else(|| element.clone());
                self.asset.cameras.push(Camera {
                    name,
                    position,
                    rotation,
                    yfov: p.yfov,
                    aspect_ratio: p.aspect_ratio,
                    znear: p.znear,
                    zfar: p.zfar,
                });
            }
            (Checked::Valid(Type::Perspective), None) => {
                return Err(err(
                    "type is perspective but there is no `perspective` object",
                ));
            }
            _ => self.warn(format!(
                "{element} ({label}) is orthographic; ivg has perspective cameras only, skipped"
            )),
        }
        Ok(())
    }

    // ---------------------------------------------------------------- meshes

    fn mesh(&mut self, mesh: &::gltf::Mesh<'_>, world: DMat4) -> Result<()> {
        let mesh_name = mesh
            .name()
            .map_or_else(|| format!("mesh {}", mesh.index()), str::to_string);
        let several = mesh.primitives().len() > 1;
        for p in mesh.primitives() {
            let prim = format!("mesh `{mesh_name}` primitive {}", p.index());
            let name = if several {
                format!("{mesh_name} primitive {}", p.index())
            } else {
                mesh_name.clone()
            };
            if let Some(reason) = self.missing_buffer(&p) {
                self.warn(format!("{prim}: skipped: {reason}"));
                continue;
            }
            self.reserve(&p, &prim)?;
            if let Some(m) = self.primitive(&p, &prim, name, world)? {
                self.asset.meshes.push(m);
            }
        }
        Ok(())
    }

    /// Adds what one placement of primitive `p` will occupy, from its
    /// accessors' declared counts, to the running total of the file and
    /// refuses it over the memory budget, before any of it is read. Each
    /// node instancing a mesh copies it, so a small mesh placed by 20 000
    /// nodes is counted 20 000 times.
    fn reserve(&mut self, p: &::gltf::Primitive<'_>, prim: &str) -> Result<()> {
        /// f64 world position, f32 copy, normal, UV, colour, tangent.
        const VERTEX_BYTES: u64 = 24 + 12 + 12 + 8 + 12 + 16;
        /// Indices as read, the triangle, its material id.
        const INDEX_BYTES: u64 = 4 + 4 + 4;
        let vertices = p.get(&Semantic::Positions).map_or(0, |a| a.count() as u64);
        let indices = p.indices().map_or(vertices, |a| a.count() as u64);
        let bytes = vertices
            .saturating_mul(VERTEX_BYTES)
            .saturating_add(indices.saturating_mul(INDEX_BYTES));
        self.declared_bytes = self.declared_bytes.saturating_add(bytes);
        let placed = self.asset.meshes.len() + 1;
        crate::budget::check(
            self.path,
            prim,
            &format!("the {placed} primitive placements so far (instances counted each time)"),
            self.declared_bytes,
        )
    }

    /// Why a buffer that the primitive's accessors read is unavailable, if one is.
    fn missing_buffer(&self, p: &::gltf::Primitive<'_>) -> Option<String> {
        let accessors = p.attributes().map(|(_, a)| a).chain(p.indices());
        accessors
            .filter_map(|a| a.view())
            .find_map(|v| self.unavailable.get(v.buffer().index()).cloned().flatten())
    }

    /// One primitive as a mesh placed by `world` (`None`, with a warning,
    /// when it holds no triangles ivg can use).
    fn primitive(
        &mut self,
        p: &::gltf::Primitive<'_>,
        prim: &str,
        name: String,
        world: DMat4,
    ) -> Result<Option<Mesh>> {
        let mode = p.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.warn(format!("{prim}: mode {mode:?} is not triangles; skipped"));
            return Ok(None);
        }
        let Some(pos_acc) = p.get(&Semantic::Positions) else {
            self.warn(format!("{prim}: no POSITION attribute; skipped"));
            return Ok(None);
        };
        let ctx = |what| Ctx { prim, what };
        let positions = self.floats(&pos_acc, Dimensions::Vec3, &ctx("POSITION"))?;
        let n = positions.len() / 3;
        if u32::try_from(n).is_err() {
            return Err(SceneError::parse(
                self.path,
                prim,
                format!("{n} vertices exceed the 2³² ivg indexes"),
            ));
        }
        let VertexAttributes {
            normals,
            uvs,
            tangents,
            colors,
        } = self.vertex_attributes(p, prim)?;
        let indices = match p.indices() {
            Some(a) => self.indices(&a, &ctx("indices"))?,
            None => (0..n as u32).collect(),
        };
        let triangles = self.assemble(&indices, mode, prim);
        if triangles.is_empty() {
            self.warn(format!("{prim}: no triangles; skipped"));
            return Ok(None);
        }
        let material = match p.material().index() {
            Some(i) => i as u32,
            None => self.default_material(),
        };

        let mut mesh = Mesh {
            name,
            normals,
            uvs,
            tangents,
            colors,
            material_ids: vec![material; triangles.len()],
            triangles,
            ..Mesh::default()
        };
        place(&mut mesh, &positions, world);
        self.finish_primitive(mesh, prim).map(Some)
    }

    /// The primitive's optional attributes: normals, first UV set, tangents
    /// (handedness ±1) and first colour set (clamped to [0, 1]).
    fn vertex_attributes(&self, p: &::gltf::Primitive<'_>, prim: &str) -> Result<VertexAttributes> {
        let ctx = |what| Ctx { prim, what };
        let normals = match p.get(&Semantic::Normals) {
            Some(a) => vec3s(&self.floats(&a, Dimensions::Vec3, &ctx("NORMAL"))?),
            None => Vec::new(),
        };
        let uvs = match p.get(&Semantic::TexCoords(0)) {
            Some(a) => Some(
                self.floats(&a, Dimensions::Vec2, &ctx("TEXCOORD_0"))?
                    .chunks_exact(2)
                    .map(|c| Vec2::new(c[0], c[1]))
                    .collect::<Vec<_>>(),
            ),
            None => None,
        };
        let tangents = match p.get(&Semantic::Tangents) {
            Some(a) => Some(
                self.floats(&a, Dimensions::Vec4, &ctx("TANGENT"))?
                    .chunks_exact(4)
                    .map(|c| {
                        // Handedness must be ±1; anything else (NaN too) → +1.
                        let w = if c[3] < 0.0 { -1.0 } else { 1.0 };
                        Vec4::new(c[0], c[1], c[2], w)
                    })
                    .collect::<Vec<_>>(),
            ),
            None => None,
        };
        let colors = match p.get(&Semantic::Colors(0)) {
            Some(a) => {
                let dims = a.dimensions();
                let flat = if dims == Dimensions::Vec4 {
                    self.floats(&a, Dimensions::Vec4, &ctx("COLOR_0"))?
                } else {
                    self.floats(&a, Dimensions::Vec3, &ctx("COLOR_0"))?
                };
                let k = dims.multiplicity();
                // Linear RGB already (glTF §3.7.2.1); alpha is not used.
                Some(
                    flat.chunks_exact(k)
                        .map(|c| Vec3::new(c[0], c[1], c[2]).clamp(Vec3::ZERO, Vec3::ONE))
                        .collect::<Vec<_>>(),
                )
            }
            None => None,
        };
        Ok(VertexAttributes {
            normals,
            uvs,
            tangents,
            colors,
        })
    }

    /// [`Mesh::finish`], its errors named after the primitive and its repairs
    /// added to the file's.
    fn finish_primitive(&mut self, mesh: Mesh, prim: &str) -> Result<Mesh> {
        let (mesh, repairs) = mesh.finish(self.path).map_err(|e| match e {
            SceneError::Parse {
                path,
                element,
                message,
            } => SceneError::Parse {
                path,
                element: if element.starts_with("mesh `") {
                    prim.to_string()
                } else {
                    format!("{prim}, {element}")
                },
                message,
            },
            other => other,
        })?;
        self.repairs.zero_area_triangles += repairs.zero_area_triangles;
        self.repairs.replaced_normals += repairs.replaced_normals;
        self.repairs.computed_normals |= repairs.computed_normals;
        Ok(mesh)
    }

    /// Triangle lists from a primitive's indices, per the glTF specification
    /// (§3.7.2.1): strips alternate winding, fans pivot on the first vertex.
    fn assemble(&mut self, idx: &[u32], mode: Mode, prim: &str) -> Vec<[u32; 3]> {
        match mode {
            Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
                .map(|i| {
                    let odd = i % 2;
                    [idx[i], idx[i + 1 + odd], idx[i + 2 - odd]]
                })
                .collect(),
            Mode::TriangleFan => (0..idx.len().saturating_sub(2))
                .map(|i| [idx[i + 1], idx[i + 2], idx[0]])
                .collect(),
            _ => {
                if !idx.len().is_multiple_of(3) {
                    self.warn(format!(
                        "{prim}: {} indices is not a multiple of 3; the last {} ignored",
                        idx.len(),
                        idx.len() % 3
                    ));
                }
                idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            }
        }
    }

    fn default_material(&mut self) -> u32 {
        *self.default_material.get_or_insert_with(|| {
            self.asset.materials.push(Material::default());
            (self.asset.materials.len() - 1) as u32
        })
    }
}

/// The textures materials use: (image index, sRGB?) → texture id, and the
/// decode jobs in id order.
#[derive(Default)]
struct TextureJobs {
    ids: HashMap<(usize, bool), TextureId>,
    jobs: Vec<(usize, ColorSpace)>,
}

impl TextureJobs {
    /// The id of `tex` decoded as `cs` (a new job the first time), warning
    /// when `what` of material `mat` uses another texture coordinate set.
    fn id(
        &mut self,
        loader: &mut Loader<'_>,
        tex: ::gltf::texture::Texture<'_>,
        tex_coord: u32,
        cs: ColorSpace,
        what: &str,
        mat: &str,
    ) -> TextureId {
        if tex_coord != 0 {
            loader.warn(format!(
                "material `{mat}`: {what} uses TEXCOORD_{tex_coord}; ivg reads TEXCOORD_0 only and uses it instead"
            ));
        }
        let image = tex.source().index();
        let jobs = &mut self.jobs;
        *self
            .ids
            .entry((image, cs == ColorSpace::Srgb))
            .or_insert_with(|| {
                jobs.push((image, cs));
                jobs.len() - 1
            })
    }
}

/// A primitive's optional per-vertex attributes (empty or `None` when absent).
struct VertexAttributes {
    normals: Vec<Vec3>,
    uvs: Option<Vec<Vec2>>,
    tangents: Option<Vec<Vec4>>,
    colors: Option<Vec<Vec3>>,
}

/// Places `mesh` (normals, tangents and winding set, positions still empty)
/// by `world`: normals, tangents and winding through the linear part (it
/// touches nothing else yet), the flat `positions` in f64 so far-away node
/// translations keep their precision through recentring.
fn place(mesh: &mut Mesh, positions: &[f32], world: DMat4) {
    if world != DMat4::IDENTITY {
        let mut linear = world;
        linear.w_axis = glam::DVec4::W;
        mesh.transform(linear.as_mat4());
    }
    let world_positions: Vec<DVec3> = positions
        .chunks_exact(3)
        .map(|c| world.transform_point3(DVec3::new(c[0].into(), c[1].into(), c[2].into())))
        .collect();
    let (local, origin) = recentre(&world_positions);
    mesh.positions = local;
    mesh.origin = origin;
}

/// An image's encoded bytes and how to name it.
struct EncodedImage<'b> {
    bytes: Cow<'b, [u8]>,
    name: String,
    source: Option<PathBuf>,
    element: String,
}

fn vec3s(flat: &[f32]) -> Vec<Vec3> {
    flat.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

/// Non-finite colour components (from out-of-range JSON numbers) become 0.
fn sanitize_colour(c: Vec3) -> Vec3 {
    Vec3::select(c.is_finite_mask(), c, Vec3::ZERO)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("AAECAw==").unwrap(), [0, 1, 2, 3]);
        assert!(base64_decode("a*b").is_err());
    }

    #[test]
    fn percent_escapes() {
        assert_eq!(percent_decode("a%20b.bin").unwrap(), "a b.bin");
        assert!(percent_decode("bad%2").is_err());
        assert!(percent_decode("%FF.bin").is_err());
    }

    #[test]
    fn strips_and_fans() {
        let mut l = Loader {
            path: Path::new("t.gltf"),
            base: Path::new("."),
            doc: &::gltf::Gltf::from_slice(br#"{"asset":{"version":"2.0"}}"#)
                .unwrap()
                .document,
            buffers: &[],
            unavailable: &[],
            asset: Asset::default(),
            default_material: None,
            repairs: Repairs::default(),
            warned: HashSet::new(),
            declared_bytes: 0,
        };
        let strip = l.assemble(&[0, 1, 2, 3, 4], Mode::TriangleStrip, "p");
        assert_eq!(strip, vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        let fan = l.assemble(&[0, 1, 2, 3], Mode::TriangleFan, "p");
        assert_eq!(fan, vec![[1, 2, 0], [2, 3, 0]]);
        let list = l.assemble(&[0, 1, 2, 3], Mode::Triangles, "p");
        assert_eq!(list, vec![[0, 1, 2]]);
        assert_eq!(l.asset.warnings.len(), 1);
    }
}
