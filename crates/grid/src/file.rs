//! Grid files: one OpenEXR file per baked grid, and EXR images for the
//! reference renderer.
//!
//! Layout of a grid file (format version [`FORMAT_VERSION`]): one scan-line
//! layer, ZIP-compressed (lossless), `width = nx`, `height = ny·nz`; the pixel
//! at column `x`, row `y` is grid vertex
//!
//! ```text
//! (i, j, k) = (x, y mod ny, y div ny),   linear index  x + nx·y = i + nx·(j + ny·k)
//! ```
//!
//! (2D grids: `nz = 1`, one row per `v` step). Channels, by name:
//!
//! - `I.<d>.<c>.<e>`: the irradiance vector component `e ∈ {x, y, z}` of colour
//!   `c ∈ {R, G, B}` for hemisphere `d ∈ {px, nx, py, ny, pz, nz}` (+x, −x, …):
//!   54 channels, f16 or f32 ([`Precision`]). It is float `(d·3 + c)·3 + e` of
//!   [`crate::grid`]'s per-vertex layout.
//! - `stderr.<d>`: standard error of `I_d · d` (mean over RGB), f32.
//! - `backface`: fraction of the vertex's rays whose first hit was a back face, f32.
//! - `state`: u32, 1 valid, 2 invalid and filled from neighbours, 0 unassigned.
//! - `SH.<k>.<c>` (version 2, when the grid has SH data): coefficient
//!   `k ∈ 0..9` of colour `c` of the SH L2 projection of the incident
//!   radiance ([`crate::basis`], float `k·3 + c`), same precision as `I.*`.
//!
//! Header attributes (layer attributes, all required by the loader):
//! `ivgFormatVersion` (i32), `ivgKind` (`volume` | `planar`), `ivgObject`
//! (UTF-8 bytes), `ivgResolution` (i32 × 3: nx, ny, nz), `ivgOrigin`,
//! `ivgBasisU`, `ivgBasisV`, `ivgBasisN`, `ivgExtent` (f32 × 3, see
//! [`crate::grid`] for the vertex-position formula), `ivgOffset` (f32),
//! `ivgBoundsMin`, `ivgBoundsMax` (f32 × 3: world AABB of the vertices),
//! `ivgSamples` (i32, sphere samples per vertex), `ivgPrecision` (`f16` |
//! `f32`), `ivgUnits` (text) and, from version 2, `ivgBases` (text: the
//! comma-separated [`Basis`] names the file's data can reconstruct; the SH
//! channels are present exactly when it lists a basis that needs them).
//!
//! Optional: `ivgSceneOriginX`, `ivgSceneOriginY`, `ivgSceneOriginZ` (f64
//! each), the world position of the scene origin that the f32 layout is
//! relative to ([`ivg_scene::Scene::origin`]: survey coordinates); a file
//! without them (older, or a scene near zero) has origin 0.
//!
//! Optional, geometry-aware lookups ([`crate::interpolation`],
//! the bake's relocation): attributes `ivgFilter` (text: `trilinear` |
//! `geometry-aware`), `ivgNormalOffset` and `ivgSideTolerance` (f32, in
//! cells) and `ivgExtrapolation` (f32, `α`), always written; a file without
//! them (older files) gets [`Interpolation::DEFAULT`]'s values. Informational, written by bakes that
//! relocate: `ivgRelocation` (text, the settings). Channels `offset.x`,
//! `offset.y`, `offset.z` (f32): the vertex's virtual offset (where it was
//! baked minus its lattice position, world units), written only when some
//! vertex moved, so a bake without relocation writes a file that readers
//! of format 2 without this feature still read.
//!
//! Optional, `ivgEmissiveDirect` (text: `per-frame` | `baked`, always
//! written): whether the grid leaves the emitters' direct light to the
//! renderer ([`ivg_scene::area_light`]); a file without it was baked with
//! emission in full (`baked`).
//!
//! Version 1 files (no SH channels, no `ivgBases`) still read: their grids
//! hold the paper's 54 values only (bases `paper`, `ambient-cube` and
//! `paper-fit`, which derive from them).
//!
//! Why EXR: named float channels, lossless compression, f16 support that the
//! GPU upload can use directly, and every image tool can inspect the files.
//! Files are written to a temporary name in the target directory and renamed,
//! so a reader never sees half a file. No NaN or infinity is ever written:
//! such a value, or one beyond f16's range when writing f16, is an error.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

use exr::prelude::traits::*;
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer, LayerAttributes,
    SmallVec, Text, f16,
};
use glam::{DVec3, Vec3};
use ivg_scene::EmissiveDirect;
use ivg_scene::exr_write::{self, ExrWriteError};
use ivg_scene::load::openexr::{self, FlatLayer};

use crate::basis::{Basis, SH_COEFFICIENTS, SH_FLOATS};
use crate::error::{GridError, Result};
use crate::grid::{
    BakedGrid, DIRECTION_NAMES, FLOATS_PER_VERTEX, GridKind, GridLayout, VertexState,
    irradiance_index,
};
use crate::interpolation::{GridFilter, Interpolation};

/// The grid file format version this crate writes and reads.
pub const FORMAT_VERSION: i32 = 2;

/// The oldest grid format version this crate reads.
pub const OLDEST_VERSION: i32 = 1;

/// The units written in `ivgUnits`.
pub const UNITS: &str = "irradiance vectors in scene radiance units x sr (W/m2 for W/(m2 sr) radiance); positions in scene units (m)";

/// Sample type of the irradiance channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// Half floats: 108 bytes per vertex, what the renderer uploads.
    F16,
    /// Full floats: exact.
    F32,
}

const COLOURS: [&str; 3] = ["R", "G", "B"];
const COMPONENTS: [&str; 3] = ["x", "y", "z"];

fn file_err(path: &Path, message: impl Into<String>) -> GridError {
    GridError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The name of irradiance channel `(d, c, e)`.
pub fn channel_name(d: usize, c: usize, e: usize) -> String {
    format!("I.{}.{}.{}", DIRECTION_NAMES[d], COLOURS[c], COMPONENTS[e])
}

fn text(s: &str) -> Text {
    // Store UTF-8 bytes one per EXR text byte (EXR text is bytes).
    let latin: String = s.bytes().map(char::from).collect();
    Text::new_or_none(latin).unwrap_or_default()
}

fn untext(t: &Text) -> String {
    String::from_utf8_lossy(t.bytes()).into_owned()
}

fn v3(v: Vec3) -> AttributeValue {
    AttributeValue::FloatVec3((v.x, v.y, v.z))
}

/// The name of SH channel `(k, c)`.
pub fn sh_channel_name(k: usize, c: usize) -> String {
    format!("SH.{k}.{}", COLOURS[c])
}

/// One float channel at `precision`, refusing non-finite values and values
/// beyond f16's range when writing f16.
fn float_channel(
    path: &Path,
    name: &str,
    values: Vec<f32>,
    precision: Precision,
) -> Result<AnyChannel<FlatSamples>> {
    if let Some(bad) = values.iter().position(|x| !x.is_finite()) {
        return Err(file_err(
            path,
            format!("vertex {bad}: channel {name} is not finite"),
        ));
    }
    let samples = match precision {
        Precision::F32 => FlatSamples::F32(values),
        Precision::F16 => {
            if let Some(bad) = values.iter().position(|x| x.abs() > f32::from(f16::MAX)) {
                return Err(file_err(
                    path,
                    format!(
                        "vertex {bad}: {name} = {} exceeds the f16 range; write f32",
                        values[bad]
                    ),
                ));
            }
            FlatSamples::F16(values.into_iter().map(f16::from_f32).collect())
        }
    };
    Ok(AnyChannel::new(name, samples))
}

/// Names of the optional virtual-offset channels (see the module doc).
const OFFSET_CHANNELS: [&str; 3] = ["offset.x", "offset.y", "offset.z"];

/// Names of the optional f64 scene-origin attributes (see the module doc).
const SCENE_ORIGIN: [&str; 3] = ["ivgSceneOriginX", "ivgSceneOriginY", "ivgSceneOriginZ"];

/// Writes `grid` to `path` atomically (temporary file, then rename), for a
/// scene whose origin is zero.
pub fn write_grid(path: &Path, grid: &BakedGrid, precision: Precision) -> Result<()> {
    write_grid_with_origin(path, grid, precision, DVec3::ZERO)
}

/// [`write_grid`] recording `scene_origin`, the world position (f64) the
/// grid's layout is relative to.
pub fn write_grid_with_origin(
    path: &Path,
    grid: &BakedGrid,
    precision: Precision,
    scene_origin: DVec3,
) -> Result<()> {
    if !scene_origin.is_finite() {
        return Err(file_err(path, "the scene origin is not finite"));
    }
    let [nx, ny, nz] = grid.layout.resolution.map(|r| r as usize);
    let n = nx * ny * nz;
    if grid.irradiance.len() != n
        || grid.std_error.len() != n
        || grid.backface_ratio.len() != n
        || grid.state.len() != n
        || !(grid.sh.is_empty() || grid.sh.len() == n)
    {
        return Err(file_err(path, "grid data does not match its resolution"));
    }
    let mut channels = Vec::with_capacity(FLOATS_PER_VERTEX + 8);
    push_irradiance_channels(&mut channels, path, grid, precision)?;
    push_sh_channels(&mut channels, path, grid, precision)?;
    push_other_channels(&mut channels, path, grid, n)?;
    let layer = Layer::new(
        (nx, ny * nz),
        grid_attributes(grid, precision, scene_origin),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    write_atomically(path, |buf| {
        Image::from_layer(layer).write().to_buffered(buf)
    })
}

/// Appends the `I.*` channels at `precision` and the f32 `stderr.*`
/// channels, direction by direction.
fn push_irradiance_channels(
    channels: &mut Vec<AnyChannel<FlatSamples>>,
    path: &Path,
    grid: &BakedGrid,
    precision: Precision,
) -> Result<()> {
    for d in 0..6 {
        for c in 0..3 {
            for e in 0..3 {
                let f = irradiance_index(d, c, e);
                let values: Vec<f32> = grid.irradiance.iter().map(|v| v[f]).collect();
                channels.push(float_channel(
                    path,
                    &channel_name(d, c, e),
                    values,
                    precision,
                )?);
            }
        }
        let se: Vec<f32> = grid.std_error.iter().map(|v| v[d]).collect();
        if se.iter().any(|x| !x.is_finite()) {
            return Err(file_err(path, "a standard error is not finite"));
        }
        channels.push(AnyChannel::new(
            format!("stderr.{}", DIRECTION_NAMES[d]).as_str(),
            FlatSamples::F32(se),
        ));
    }
    Ok(())
}

/// Appends the `SH.*` channels at `precision` when the grid has SH data.
fn push_sh_channels(
    channels: &mut Vec<AnyChannel<FlatSamples>>,
    path: &Path,
    grid: &BakedGrid,
    precision: Precision,
) -> Result<()> {
    if grid.sh.is_empty() {
        return Ok(());
    }
    for k in 0..SH_COEFFICIENTS {
        for c in 0..3 {
            let values: Vec<f32> = grid.sh.iter().map(|v| v[k * 3 + c]).collect();
            channels.push(float_channel(
                path,
                &sh_channel_name(k, c),
                values,
                precision,
            )?);
        }
    }
    Ok(())
}

/// Appends `backface`, `state` and, when some vertex moved, the
/// `offset.*` channels of a grid of `n` vertices.
fn push_other_channels(
    channels: &mut Vec<AnyChannel<FlatSamples>>,
    path: &Path,
    grid: &BakedGrid,
    n: usize,
) -> Result<()> {
    if grid.backface_ratio.iter().any(|x| !x.is_finite()) {
        return Err(file_err(path, "a back-face ratio is not finite"));
    }
    channels.push(AnyChannel::new(
        "backface",
        FlatSamples::F32(grid.backface_ratio.clone()),
    ));
    channels.push(AnyChannel::new(
        "state",
        FlatSamples::U32(grid.state.iter().map(|s| s.code()).collect()),
    ));
    if !grid.relocation.is_empty() {
        if grid.relocation.len() != n || grid.relocation.iter().any(|o| !o.is_finite()) {
            return Err(file_err(
                path,
                "virtual offsets do not match the resolution or are not finite",
            ));
        }
        for (a, name) in OFFSET_CHANNELS.into_iter().enumerate() {
            let values = grid.relocation.iter().map(|o| o[a]).collect();
            channels.push(AnyChannel::new(name, FlatSamples::F32(values)));
        }
    }
    Ok(())
}

/// The header attributes of a grid file (module doc).
fn grid_attributes(grid: &BakedGrid, precision: Precision, scene_origin: DVec3) -> LayerAttributes {
    let l = &grid.layout;
    let (lo, hi) = bounds(l);
    let mut attrs = LayerAttributes::named("ivg-grid");
    let mut put = |k: &str, v: AttributeValue| {
        attrs.other.insert(Text::from(k), v);
    };
    put("ivgFormatVersion", AttributeValue::I32(FORMAT_VERSION));
    put(
        "ivgKind",
        AttributeValue::Text(text(match l.kind {
            GridKind::Volume => "volume",
            GridKind::Planar => "planar",
        })),
    );
    put("ivgObject", AttributeValue::Text(text(&l.object)));
    let res = l.resolution.map(|r| r as i32);
    put(
        "ivgResolution",
        AttributeValue::IntVec3((res[0], res[1], res[2])),
    );
    put("ivgOrigin", v3(l.origin));
    put("ivgBasisU", v3(l.basis[0]));
    put("ivgBasisV", v3(l.basis[1]));
    put("ivgBasisN", v3(l.basis[2]));
    put("ivgExtent", v3(l.extent));
    put("ivgOffset", AttributeValue::F32(l.offset));
    put("ivgBoundsMin", v3(lo));
    put("ivgBoundsMax", v3(hi));
    put(
        "ivgSamples",
        AttributeValue::I32(i32::try_from(grid.samples_per_vertex).unwrap_or(i32::MAX)),
    );
    put(
        "ivgPrecision",
        AttributeValue::Text(text(match precision {
            Precision::F16 => "f16",
            Precision::F32 => "f32",
        })),
    );
    put("ivgUnits", AttributeValue::Text(text(UNITS)));
    let bases: Vec<&str> = grid.bases().iter().map(|b| b.name()).collect();
    put("ivgBases", AttributeValue::Text(text(&bases.join(","))));
    for (k, v) in SCENE_ORIGIN.into_iter().zip(scene_origin.to_array()) {
        put(k, AttributeValue::F64(v));
    }
    let i = &grid.interpolation;
    put("ivgFilter", AttributeValue::Text(text(i.filter.name())));
    put("ivgNormalOffset", AttributeValue::F32(i.normal_offset));
    put("ivgSideTolerance", AttributeValue::F32(i.side_tolerance));
    put("ivgExtrapolation", AttributeValue::F32(i.extrapolation));
    put(
        "ivgEmissiveDirect",
        AttributeValue::Text(text(grid.emissive_direct.name())),
    );
    attrs
}

/// World AABB of a layout's vertices (its eight corner vertices suffice).
fn bounds(l: &GridLayout) -> (Vec3, Vec3) {
    let [nx, ny, nz] = l.resolution.map(|r| r.saturating_sub(1));
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for k in [0, nz] {
        for j in [0, ny] {
            for i in [0, nx] {
                let p = l.position(i, j, k);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
    }
    (lo, hi)
}

/// Writes the EXR that `write` encodes to `path`, with canonical header
/// order and atomically ([`ivg_scene::exr_write`]).
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut Cursor<Vec<u8>>) -> std::result::Result<(), exr::error::Error>,
) -> Result<()> {
    exr_write::write_atomically(path, write).map_err(|e| match e {
        ExrWriteError::Io(source) => GridError::io(path, source),
        other => file_err(path, other.to_string()),
    })
}

/// Checks `path`'s headers against the budget, then decodes its first layer.
fn read_layer(path: &Path) -> Result<FlatLayer> {
    openexr::check_declared_size(
        path,
        |source| GridError::io(path, source),
        |message| file_err(path, message),
    )?;
    openexr::read_first_layer(
        path,
        |source| GridError::Io {
            path: path.to_path_buf(),
            source,
        },
        |message| file_err(path, message),
    )
}

/// Reads a grid file, checking its version, attributes, channels and values.
pub fn read_grid(path: &Path) -> Result<BakedGrid> {
    read_grid_with_origin(path).map(|(grid, _)| grid)
}

/// [`read_grid`] and the scene origin the file records (zero when absent).
/// The checks run in a fixed order (header, then channels), so a file with
/// several faults always names the same first one.
pub fn read_grid_with_origin(path: &Path) -> Result<(BakedGrid, DVec3)> {
    let layer = read_layer(path)?;
    let attrs = Attributes {
        path,
        attrs: &layer.attributes.other,
    };
    let header = read_header(&attrs, layer.size)?;
    let n = header.layout.vertex_count();
    let channels = Channels::new(path, &layer, n);
    let (irradiance, std_error) = channels.irradiance_and_error()?;
    let has_sh = header.bases.iter().any(|b| b.needs_sh());
    let has_offsets = OFFSET_CHANNELS
        .iter()
        .any(|c| channels.by_name.contains_key(*c));
    // Fields are evaluated in this order: the channels' checks run as listed.
    let grid = BakedGrid {
        layout: header.layout,
        samples_per_vertex: header.samples,
        irradiance,
        std_error,
        sh: if has_sh { channels.sh()? } else { Vec::new() },
        backface_ratio: channels.floats("backface")?,
        state: channels.state()?,
        relocation: if has_offsets {
            channels.offsets()?
        } else {
            Vec::new()
        },
        interpolation: read_interpolation(&attrs)?,
        emissive_direct: read_emissive_direct(&attrs)?,
    };
    channels.check_no_others(has_sh, has_offsets)?;
    Ok((grid, header.scene_origin))
}

/// What a grid file's header says, checked.
struct Header {
    bases: Vec<Basis>,
    layout: GridLayout,
    samples: u32,
    scene_origin: DVec3,
}

/// Reads and checks the header attributes (module doc) of a layer of
/// `size` pixels: version and bases, layout, samples, precision, units and
/// scene origin, in that order.
fn read_header(attrs: &Attributes, size: exr::math::Vec2<usize>) -> Result<Header> {
    let bases = read_bases(attrs)?;
    let layout = read_layout(attrs, size)?;
    let samples = attrs.i32("ivgSamples")?;
    if samples < 1 {
        return Err(attrs.wrong("ivgSamples", "a positive sample count"));
    }
    let precision = attrs.text("ivgPrecision")?;
    if precision != "f16" && precision != "f32" {
        return Err(attrs.wrong("ivgPrecision", "f16 or f32"));
    }
    attrs.text("ivgUnits")?;
    let scene_origin = read_scene_origin(attrs)?;
    Ok(Header {
        bases,
        layout,
        samples: samples as u32,
        scene_origin,
    })
}

/// The layer attributes of a grid file, with the loader's messages for
/// missing and mistyped ones.
struct Attributes<'a> {
    path: &'a Path,
    attrs: &'a HashMap<Text, AttributeValue>,
}

impl Attributes<'_> {
    /// A required attribute.
    fn get(&self, k: &str) -> Result<&AttributeValue> {
        self.attrs.get(&Text::from(k)).ok_or_else(|| {
            file_err(
                self.path,
                format!("missing attribute `{k}` (not an ivg grid file?)"),
            )
        })
    }

    /// An optional attribute.
    fn optional(&self, k: &str) -> Option<&AttributeValue> {
        self.attrs.get(&Text::from(k))
    }

    /// The error for attribute `k` that is not `what`.
    fn wrong(&self, k: &str, what: &str) -> GridError {
        file_err(self.path, format!("attribute `{k}`: expected {what}"))
    }

    /// A required i32.
    fn i32(&self, k: &str) -> Result<i32> {
        match self.get(k)? {
            AttributeValue::I32(v) => Ok(*v),
            _ => Err(self.wrong(k, "an i32")),
        }
    }

    /// A required finite f32.
    fn f32(&self, k: &str) -> Result<f32> {
        match self.get(k)? {
            AttributeValue::F32(v) if v.is_finite() => Ok(*v),
            _ => Err(self.wrong(k, "a finite f32")),
        }
    }

    /// A required vector of three finite f32.
    fn v3(&self, k: &str) -> Result<Vec3> {
        match self.get(k)? {
            AttributeValue::FloatVec3((x, y, z)) => {
                let v = Vec3::new(*x, *y, *z);
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(self.wrong(k, "finite values"))
                }
            }
            _ => Err(self.wrong(k, "three f32")),
        }
    }

    /// A required text (UTF-8 bytes).
    fn text(&self, k: &str) -> Result<String> {
        match self.get(k)? {
            AttributeValue::Text(t) => Ok(untext(t)),
            _ => Err(self.wrong(k, "text")),
        }
    }
}

/// The format version (refusing one this build does not read) and the
/// bases the file's data reconstructs (version 1: the paper's only).
fn read_bases(attrs: &Attributes) -> Result<Vec<Basis>> {
    let version = attrs.i32("ivgFormatVersion")?;
    if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(file_err(
            attrs.path,
            format!(
                "grid format version {version}; this build reads versions \
                 {OLDEST_VERSION} to {FORMAT_VERSION}"
            ),
        ));
    }
    if version == 1 {
        return Ok(vec![Basis::Paper]);
    }
    attrs
        .text("ivgBases")?
        .split(',')
        .map(|name| {
            name.trim()
                .parse::<Basis>()
                .map_err(|e| file_err(attrs.path, format!("attribute `ivgBases`: {e}")))
        })
        .collect()
}

/// The grid layout, checked against the image `size`, unit basis vectors
/// and the stored vertex bounds.
fn read_layout(attrs: &Attributes, size: exr::math::Vec2<usize>) -> Result<GridLayout> {
    let path = attrs.path;
    let kind = match attrs.text("ivgKind")?.as_str() {
        "volume" => GridKind::Volume,
        "planar" => GridKind::Planar,
        other => {
            return Err(file_err(
                path,
                format!("ivgKind `{other}`: expected volume or planar"),
            ));
        }
    };
    let resolution = read_resolution(attrs, kind, size)?;
    let layout = GridLayout {
        object: attrs.text("ivgObject")?,
        kind,
        resolution,
        origin: attrs.v3("ivgOrigin")?,
        basis: [
            attrs.v3("ivgBasisU")?,
            attrs.v3("ivgBasisV")?,
            attrs.v3("ivgBasisN")?,
        ],
        extent: attrs.v3("ivgExtent")?,
        offset: attrs.f32("ivgOffset")?,
    };
    for (i, b) in layout.basis.iter().enumerate() {
        if (b.length() - 1.0).abs() > 1e-4 {
            return Err(file_err(
                path,
                format!("basis vector {i} is not unit length ({b})"),
            ));
        }
    }
    check_bounds(attrs, &layout)?;
    Ok(layout)
}

/// `ivgResolution`, checked against the grid kind and the image `size`
/// (`nx × ny·nz` pixels, a vertex count that fits in memory).
fn read_resolution(
    attrs: &Attributes,
    kind: GridKind,
    size: exr::math::Vec2<usize>,
) -> Result<[u32; 3]> {
    let resolution = match attrs.get("ivgResolution")? {
        AttributeValue::IntVec3((x, y, z)) if *x >= 1 && *y >= 1 && *z >= 1 => {
            [*x as u32, *y as u32, *z as u32]
        }
        _ => return Err(attrs.wrong("ivgResolution", "three positive i32")),
    };
    if kind == GridKind::Planar && resolution[2] != 1 {
        return Err(file_err(attrs.path, "a planar grid must have nz = 1"));
    }
    let [nx, ny, nz] = resolution.map(|r| r as usize);
    nx.checked_mul(ny)
        .and_then(|v| v.checked_mul(nz))
        .ok_or_else(|| attrs.wrong("ivgResolution", "a grid size that fits in memory"))?;
    if size.0 != nx || size.1 != ny * nz {
        return Err(file_err(
            attrs.path,
            format!(
                "image is {}×{} but ivgResolution {resolution:?} needs {nx}×{}",
                size.0,
                size.1,
                ny * nz
            ),
        ));
    }
    Ok(resolution)
}

/// Refuses `ivgBoundsMin`/`ivgBoundsMax` that disagree with the vertices
/// `layout` places (relative tolerance 1e-5).
fn check_bounds(attrs: &Attributes, layout: &GridLayout) -> Result<()> {
    let (lo, hi) = bounds(layout);
    let tol = 1e-5 * (lo.abs().max(hi.abs()).max_element() + layout.extent.max_element() + 1.0);
    for (k, have) in [("ivgBoundsMin", lo), ("ivgBoundsMax", hi)] {
        let stored = attrs.v3(k)?;
        if (stored - have).abs().max_element() > tol {
            return Err(file_err(
                attrs.path,
                format!("{k} {stored} disagrees with the vertices the layout places ({have})"),
            ));
        }
    }
    Ok(())
}

/// The optional f64 scene origin (zero where absent).
fn read_scene_origin(attrs: &Attributes) -> Result<DVec3> {
    let mut scene_origin = DVec3::ZERO;
    for (i, k) in SCENE_ORIGIN.into_iter().enumerate() {
        match attrs.optional(k) {
            None => {}
            Some(AttributeValue::F64(v)) if v.is_finite() => scene_origin[i] = *v,
            Some(_) => return Err(attrs.wrong(k, "a finite f64")),
        }
    }
    Ok(scene_origin)
}

/// A grid file's channels by name, each expected to hold `n` samples.
struct Channels<'a> {
    path: &'a Path,
    by_name: HashMap<String, &'a FlatSamples>,
    n: usize,
}

impl<'a> Channels<'a> {
    fn new(path: &'a Path, layer: &'a FlatLayer, n: usize) -> Self {
        let by_name = layer
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), &c.sample_data))
            .collect();
        Channels { path, by_name, n }
    }

    /// The samples of a required channel, checking their count.
    fn channel(&self, name: &str) -> Result<&'a FlatSamples> {
        let s = self
            .by_name
            .get(name)
            .ok_or_else(|| file_err(self.path, format!("missing channel `{name}`")))?;
        if s.len() != self.n {
            return Err(file_err(
                self.path,
                format!(
                    "channel `{name}` has {} samples, expected {}",
                    s.len(),
                    self.n
                ),
            ));
        }
        Ok(s)
    }

    /// A required float channel (f16 or f32) as finite f32 values.
    fn floats(&self, name: &str) -> Result<Vec<f32>> {
        let values: Vec<f32> = match self.channel(name)? {
            FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
            FlatSamples::F32(v) => v.clone(),
            FlatSamples::U32(_) => {
                return Err(file_err(
                    self.path,
                    format!("channel `{name}`: expected floats"),
                ));
            }
        };
        if let Some(bad) = values.iter().position(|x| !x.is_finite()) {
            return Err(file_err(
                self.path,
                format!("channel `{name}`: vertex {bad} is not finite"),
            ));
        }
        Ok(values)
    }

    /// The `I.*` and `stderr.*` channels as per-vertex arrays, read
    /// direction by direction.
    #[allow(clippy::type_complexity)]
    fn irradiance_and_error(&self) -> Result<(Vec<[f32; FLOATS_PER_VERTEX]>, Vec<[f32; 6]>)> {
        let mut irradiance = vec![[0.0f32; FLOATS_PER_VERTEX]; self.n];
        let mut std_error = vec![[0.0f32; 6]; self.n];
        for d in 0..6 {
            for c in 0..3 {
                for e in 0..3 {
                    let f = irradiance_index(d, c, e);
                    for (v, x) in self.floats(&channel_name(d, c, e))?.into_iter().enumerate() {
                        irradiance[v][f] = x;
                    }
                }
            }
            for (v, x) in self
                .floats(&format!("stderr.{}", DIRECTION_NAMES[d]))?
                .into_iter()
                .enumerate()
            {
                std_error[v][d] = x;
            }
        }
        Ok((irradiance, std_error))
    }

    /// The `SH.*` channels as per-vertex arrays.
    fn sh(&self) -> Result<Vec<[f32; SH_FLOATS]>> {
        let mut sh = vec![[0.0f32; SH_FLOATS]; self.n];
        for k in 0..SH_COEFFICIENTS {
            for c in 0..3 {
                for (v, x) in self.floats(&sh_channel_name(k, c))?.into_iter().enumerate() {
                    sh[v][k * 3 + c] = x;
                }
            }
        }
        Ok(sh)
    }

    /// The `state` channel (u32 codes 0, 1, 2).
    fn state(&self) -> Result<Vec<VertexState>> {
        match self.channel("state")? {
            FlatSamples::U32(v) => v
                .iter()
                .enumerate()
                .map(|(i, &c)| {
                    VertexState::from_code(c).ok_or_else(|| {
                        file_err(
                            self.path,
                            format!("channel `state`: vertex {i} has code {c}, expected 0, 1 or 2"),
                        )
                    })
                })
                .collect(),
            _ => Err(file_err(self.path, "channel `state`: expected u32")),
        }
    }

    /// The `offset.*` channels as per-vertex virtual offsets.
    fn offsets(&self) -> Result<Vec<Vec3>> {
        let mut relocation = vec![Vec3::ZERO; self.n];
        for (a, name) in OFFSET_CHANNELS.into_iter().enumerate() {
            for (v, x) in self.floats(name)?.into_iter().enumerate() {
                relocation[v][a] = x;
            }
        }
        Ok(relocation)
    }

    /// Refuses channels the module doc does not list, and a channel count
    /// other than the one the optional SH and offset channels make.
    fn check_no_others(&self, has_sh: bool, has_offsets: bool) -> Result<()> {
        let extra: Vec<&String> = self
            .by_name
            .keys()
            .filter(|k| {
                !(k.starts_with("I.")
                    || k.starts_with("stderr.")
                    || (has_sh && k.starts_with("SH."))
                    || (has_offsets && k.starts_with("offset."))
                    || *k == "backface"
                    || *k == "state")
            })
            .collect();
        if let Some(k) = extra.first() {
            return Err(file_err(self.path, format!("unexpected channel `{k}`")));
        }
        let expected = FLOATS_PER_VERTEX
            + 8
            + if has_sh { SH_FLOATS } else { 0 }
            + if has_offsets { 3 } else { 0 };
        if self.by_name.len() != expected {
            return Err(file_err(
                self.path,
                format!("{} channels, expected {expected}", self.by_name.len()),
            ));
        }
        Ok(())
    }
}

/// The optional interpolation attributes (module doc); absent ones take
/// [`Interpolation::DEFAULT`]'s values.
fn read_interpolation(attrs: &Attributes) -> Result<Interpolation> {
    let path = attrs.path;
    let mut out = Interpolation::DEFAULT;
    match attrs.optional("ivgFilter") {
        None => {}
        Some(AttributeValue::Text(t)) => {
            out.filter = untext(t)
                .parse::<GridFilter>()
                .map_err(|e| file_err(path, format!("attribute `ivgFilter`: {e}")))?;
        }
        Some(_) => return Err(attrs.wrong("ivgFilter", "text")),
    }
    for (k, field) in [
        ("ivgNormalOffset", &mut out.normal_offset),
        ("ivgSideTolerance", &mut out.side_tolerance),
        ("ivgExtrapolation", &mut out.extrapolation),
    ] {
        match attrs.optional(k) {
            None => {}
            Some(AttributeValue::F32(v)) => *field = *v,
            Some(_) => return Err(attrs.wrong(k, "an f32")),
        }
    }
    out.validate()
        .map_err(|m| file_err(path, format!("interpolation attributes: {m}")))?;
    Ok(out)
}

/// The optional `ivgEmissiveDirect` attribute (module doc); absent: `baked`.
fn read_emissive_direct(attrs: &Attributes) -> Result<EmissiveDirect> {
    match attrs.optional("ivgEmissiveDirect") {
        None => Ok(EmissiveDirect::Baked),
        Some(AttributeValue::Text(t)) => untext(t)
            .parse::<EmissiveDirect>()
            .map_err(|e| file_err(attrs.path, format!("attribute `ivgEmissiveDirect`: {e}"))),
        Some(_) => Err(attrs.wrong("ivgEmissiveDirect", "text")),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// A fixed sequence of floats in `[0, 1)` (a 64-bit LCG).
    fn sequence(seed: u64) -> impl FnMut() -> f32 {
        let mut state = seed;
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("ivg-grid-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn grid() -> BakedGrid {
        let layout = GridLayout {
            object: "statue · Λ".into(),
            kind: GridKind::Volume,
            resolution: [3, 2, 4],
            origin: Vec3::new(-1.0, 0.5, 2.0),
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent: Vec3::new(2.0, 1.0, 3.0),
            offset: 0.0,
        };
        let n = layout.vertex_count();
        let mut next = sequence(1);
        let mut r = || (next() - 0.3) * 100.0;
        BakedGrid {
            layout,
            samples_per_vertex: 256,
            irradiance: (0..n).map(|_| std::array::from_fn(|_| r())).collect(),
            sh: (0..n).map(|_| std::array::from_fn(|_| r())).collect(),
            std_error: (0..n).map(|_| std::array::from_fn(|_| r().abs())).collect(),
            backface_ratio: (0..n).map(|v| v as f32 / n as f32).collect(),
            state: (0..n)
                .map(|v| VertexState::from_code(v as u32 % 3).unwrap())
                .collect(),
            relocation: (0..n)
                .map(|v| Vec3::new(v as f32 * 0.01, -0.02, 0.0))
                .collect(),
            interpolation: Interpolation {
                normal_offset: 0.3,
                extrapolation: 0.25,
                ..Interpolation::DEFAULT
            },
            emissive_direct: EmissiveDirect::PerFrame,
        }
    }

    #[test]
    fn round_trip_is_exact_in_f32_and_f16() {
        let g = grid();
        let p = temp("exact.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        assert_eq!(read_grid(&p).unwrap(), g);
        // f16: exactly the f16-rounded values; everything else unchanged.
        write_grid(&p, &g, Precision::F16).unwrap();
        let back = read_grid(&p).unwrap();
        let mut expect = g.clone();
        let round = |x: &mut f32| *x = f16::from_f32(*x).to_f32();
        expect.irradiance.iter_mut().flatten().for_each(round);
        expect.sh.iter_mut().flatten().for_each(round);
        assert_eq!(back, expect);
        // A grid without SH data (read from an old file) writes and reads as such.
        let mut old = g.clone();
        old.sh.clear();
        write_grid(&p, &old, Precision::F32).unwrap();
        let back = read_grid(&p).unwrap();
        assert_eq!(back, old);
        assert_eq!(
            back.bases(),
            [Basis::Paper, Basis::AmbientCube, Basis::PaperFit]
        );
        // No temporary file is left behind (other tests write beside it).
        let leftovers = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".exact.exr.")
            })
            .count();
        assert_eq!(leftovers, 0);
    }

    #[test]
    fn bad_values_are_refused_before_writing() {
        let mut g = grid();
        g.irradiance[3][7] = f32::NAN;
        let p = temp("nan.exr");
        let e = write_grid(&p, &g, Precision::F32).unwrap_err().to_string();
        assert!(e.contains("vertex 3") && e.contains("not finite"), "{e}");
        assert!(!p.exists());
        let mut g = grid();
        g.irradiance[1][0] = 1e6;
        let e = write_grid(&p, &g, Precision::F16).unwrap_err().to_string();
        assert!(e.contains("f16"), "{e}");
        write_grid(&p, &g, Precision::F32).unwrap();
    }

    #[test]
    fn corrupted_or_mismatched_files_give_clear_errors() {
        let g = grid();
        let p = temp("corrupt.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_grid(&p).unwrap_err().to_string();
        assert!(e.contains("corrupt.exr"), "{e}");
        std::fs::write(&p, b"not an exr at all").unwrap();
        let e = read_grid(&p).unwrap_err().to_string();
        assert!(e.contains("corrupt.exr") && e.contains("EXR"), "{e}");

        // An EXR that is not a grid.
        let img = temp("image.exr");
        exr::prelude::write_rgb_file(&img, 2, 1, |x, _| (x as f32, 2.0, 3.0)).unwrap();
        let e = read_grid(&img).unwrap_err().to_string();
        assert!(e.contains("missing attribute `ivgFormatVersion`"), "{e}");

        // A grid whose header disagrees with its data or version.
        let edit = |f: &dyn Fn(&mut FlatLayer)| {
            let p = temp("edited.exr");
            write_grid(&p, &g, Precision::F32).unwrap();
            let mut layer = read_layer(&p).unwrap();
            f(&mut layer);
            Image::from_layer(layer).write().to_file(&p).unwrap();
            read_grid(&p).unwrap_err().to_string()
        };
        let e = edit(&|l| {
            l.attributes
                .other
                .insert(Text::from("ivgFormatVersion"), AttributeValue::I32(99));
        });
        assert!(e.contains("version 99"), "{e}");
        let e = edit(&|l| {
            l.attributes.other.insert(
                Text::from("ivgResolution"),
                AttributeValue::IntVec3((3, 2, 3)),
            );
        });
        assert!(e.contains("needs 3×6"), "{e}");
        let e = edit(&|l| {
            l.attributes.other.insert(
                Text::from("ivgOrigin"),
                AttributeValue::FloatVec3((0.0, 0.0, 0.0)),
            );
        });
        assert!(e.contains("ivgBoundsMin"), "{e}");
        let e = edit(&|l| {
            l.channel_data
                .list
                .retain(|c| c.name.to_string() != "I.pz.G.y");
        });
        assert!(e.contains("missing channel `I.pz.G.y`"), "{e}");
        let e = edit(&|l| {
            for c in &mut l.channel_data.list {
                if c.name.to_string() == "state" {
                    c.sample_data = FlatSamples::U32(vec![7; 24]);
                }
            }
        });
        assert!(e.contains("code 7"), "{e}");
        let e = edit(&|l| {
            l.attributes.other.insert(
                Text::from("ivgBases"),
                AttributeValue::Text(text("paper,sh-l9")),
            );
        });
        assert!(
            e.contains("edited.exr") && e.contains("ivgBases") && e.contains("`sh-l9`"),
            "{e}"
        );
        let e = edit(&|l| {
            l.channel_data
                .list
                .retain(|c| c.name.to_string() != "SH.4.B");
        });
        assert!(e.contains("missing channel `SH.4.B`"), "{e}");
    }

    /// The scene origin survives in f64 (survey coordinates keep their
    /// millimetres), and a file without it (older) reads with origin 0.
    #[test]
    fn scene_origin_round_trips_and_defaults_to_zero() {
        let g = grid();
        let p = temp("origin.exr");
        let origin = DVec3::new(512_345.678, 250.0, 4_123_456.789);
        write_grid_with_origin(&p, &g, Precision::F32, origin).unwrap();
        assert_eq!(read_grid_with_origin(&p).unwrap(), (g.clone(), origin));
        let mut layer = read_layer(&p).unwrap();
        for k in SCENE_ORIGIN {
            layer.attributes.other.remove(&Text::from(k));
        }
        Image::from_layer(layer).write().to_file(&p).unwrap();
        assert_eq!(read_grid_with_origin(&p).unwrap(), (g, DVec3::ZERO));
    }

    /// A version-1 file (the paper's 54 values, no SH channels, no
    /// `ivgBases`) still reads, as a grid of the paper-derived bases.
    #[test]
    fn version_1_files_read_as_paper() {
        let g = grid();
        let p = temp("v1.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        let mut layer = read_layer(&p).unwrap();
        layer
            .channel_data
            .list
            .retain(|c| !c.name.to_string().starts_with("SH."));
        layer.attributes.other.remove(&Text::from("ivgBases"));
        layer
            .attributes
            .other
            .insert(Text::from("ivgFormatVersion"), AttributeValue::I32(1));
        Image::from_layer(layer).write().to_file(&p).unwrap();
        let back = read_grid(&p).unwrap();
        let mut expect = g.clone();
        expect.sh.clear();
        assert_eq!(back, expect);
        assert!(!back.bases().contains(&Basis::ShL2));
        let e = back
            .irradiance_at(Vec3::ZERO, Vec3::Y, Basis::ShL2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("statue") && e.contains("sh-l2"), "{e}");
        back.irradiance_at(Vec3::ZERO, Vec3::Y, Basis::Paper)
            .unwrap();
    }

    /// Files written before geometry-aware lookups (no filter attributes, no
    /// offset channels) read with the default lookup and no offsets; a bake
    /// that moved no vertex writes no offset channel.
    #[test]
    fn files_without_lookup_data_read_with_the_defaults() {
        let mut g = grid();
        g.relocation.clear();
        let p = temp("plain.exr");
        write_grid(&p, &g, Precision::F32).unwrap();
        let mut layer = read_layer(&p).unwrap();
        let names: Vec<String> = layer
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        assert!(!names.iter().any(|n| n.starts_with("offset.")), "{names:?}");
        for k in [
            "ivgFilter",
            "ivgNormalOffset",
            "ivgSideTolerance",
            "ivgExtrapolation",
            "ivgEmissiveDirect",
        ] {
            assert!(
                layer.attributes.other.remove(&Text::from(k)).is_some(),
                "{k}"
            );
        }
        Image::from_layer(layer).write().to_file(&p).unwrap();
        let back = read_grid(&p).unwrap();
        assert_eq!(back.interpolation, Interpolation::DEFAULT);
        assert_eq!(back.emissive_direct, EmissiveDirect::Baked);
        assert!(back.relocation.is_empty());
        assert_eq!(back.irradiance, g.irradiance);

        // A bad filter name, emissive direct light or extrapolation is a clear error.
        let error_with = |key: &str, value: AttributeValue| {
            write_grid(&p, &g, Precision::F32).unwrap();
            let mut layer = read_layer(&p).unwrap();
            layer.attributes.other.insert(Text::from(key), value);
            Image::from_layer(layer).write().to_file(&p).unwrap();
            read_grid(&p).unwrap_err().to_string()
        };
        let text = |v: &str| AttributeValue::Text(Text::from(v));
        let e = error_with("ivgFilter", text("nearest"));
        assert!(e.contains("ivgFilter") && e.contains("nearest"), "{e}");
        let e = error_with("ivgEmissiveDirect", text("sometimes"));
        assert!(
            e.contains("ivgEmissiveDirect") && e.contains("per-frame or baked"),
            "{e}"
        );
        let e = error_with("ivgExtrapolation", AttributeValue::F32(2.0));
        assert!(e.contains("extrapolation 2") && e.contains("[0, 1]"), "{e}");
        let e = error_with("ivgExtrapolation", text("half"));
        assert!(e.contains("ivgExtrapolation") && e.contains("f32"), "{e}");
    }
}
