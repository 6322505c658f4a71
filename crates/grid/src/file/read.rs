//! Reading a grid file (layout in the parent module's doc): the version,
//! every attribute and channel checked against the layout before the grid
//! is built, each error naming the file and the element.

use std::collections::HashMap;
use std::path::Path;

use exr::prelude::{AttributeValue, FlatSamples, Text};
use glam::{DVec3, Vec3};
use ivg_scene::EmissiveDirect;
use ivg_scene::load::openexr::{self, FlatLayer};

use super::*;

/// Checks `path`'s headers against the budget, then decodes its first layer.
pub(super) fn read_layer(path: &Path) -> Result<FlatLayer> {
    openexr::check_declared_size(
        path,
        |source| GridError::io(path, source),
        |message| GridError::file(path, message),
    )?;
    openexr::read_first_layer(
        path,
        |source| GridError::io(path, source),
        |message| GridError::file(path, message),
    )
}

/// Reads a grid file, checking its version, attributes, channels and values.
pub fn read_grid(path: &Path) -> Result<BakedGrid> {
    read_grid_stamped(path).map(|(grid, _)| grid)
}

/// [`read_grid`] and the scene the file records it was baked for (origin
/// zero and no hash when absent). The checks run in a fixed order (header,
/// then channels), so a file with several faults always names the same
/// first one.
pub fn read_grid_stamped(path: &Path) -> Result<(BakedGrid, SceneStamp)> {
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
    let stamp = SceneStamp {
        origin: header.scene_origin,
        content_hash: read_scene_hash(&attrs)?,
    };
    Ok((grid, stamp))
}

/// The optional `ivgSceneHash` attribute (module doc).
pub(super) fn read_scene_hash(attrs: &Attributes) -> Result<Option<u64>> {
    match attrs.optional(SCENE_HASH) {
        None => Ok(None),
        Some(AttributeValue::Text(t)) => {
            let hex = untext(t);
            u64::from_str_radix(&hex, 16).map(Some).map_err(|_| {
                GridError::file(
                    attrs.path,
                    format!("attribute `{SCENE_HASH}`: `{hex}` is not 16 hex digits"),
                )
            })
        }
        Some(_) => Err(attrs.wrong(SCENE_HASH, "text")),
    }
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
pub(super) struct Attributes<'a> {
    pub(super) path: &'a Path,
    pub(super) attrs: &'a HashMap<Text, AttributeValue>,
}

impl Attributes<'_> {
    /// A required attribute.
    pub(super) fn get(&self, k: &str) -> Result<&AttributeValue> {
        self.attrs.get(&Text::from(k)).ok_or_else(|| {
            GridError::file(
                self.path,
                format!("missing attribute `{k}` (not an ivg grid file?)"),
            )
        })
    }

    /// An optional attribute.
    pub(super) fn optional(&self, k: &str) -> Option<&AttributeValue> {
        self.attrs.get(&Text::from(k))
    }

    /// The error for attribute `k` that is not `what`.
    pub(super) fn wrong(&self, k: &str, what: &str) -> GridError {
        GridError::file(self.path, format!("attribute `{k}`: expected {what}"))
    }

    /// A required i32.
    pub(super) fn i32(&self, k: &str) -> Result<i32> {
        match self.get(k)? {
            AttributeValue::I32(v) => Ok(*v),
            _ => Err(self.wrong(k, "an i32")),
        }
    }

    /// A required finite f32.
    pub(super) fn f32(&self, k: &str) -> Result<f32> {
        match self.get(k)? {
            AttributeValue::F32(v) if v.is_finite() => Ok(*v),
            _ => Err(self.wrong(k, "a finite f32")),
        }
    }

    /// A required vector of three finite f32.
    pub(super) fn v3(&self, k: &str) -> Result<Vec3> {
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
    pub(super) fn text(&self, k: &str) -> Result<String> {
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
        return Err(GridError::file(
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
                .map_err(|e| GridError::file(attrs.path, format!("attribute `ivgBases`: {e}")))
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
            return Err(GridError::file(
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
            return Err(GridError::file(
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
        return Err(GridError::file(
            attrs.path,
            "a planar grid must have nz = 1",
        ));
    }
    let [nx, ny, nz] = resolution.map(|r| r as usize);
    nx.checked_mul(ny)
        .and_then(|v| v.checked_mul(nz))
        .ok_or_else(|| attrs.wrong("ivgResolution", "a grid size that fits in memory"))?;
    if size.0 != nx || size.1 != ny * nz {
        return Err(GridError::file(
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
            return Err(GridError::file(
                attrs.path,
                format!("{k} {stored} disagrees with the vertices the layout places ({have})"),
            ));
        }
    }
    Ok(())
}

/// The optional f64 scene origin (zero where absent).
pub(super) fn read_scene_origin(attrs: &Attributes) -> Result<DVec3> {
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
pub(super) struct Channels<'a> {
    path: &'a Path,
    pub(super) by_name: HashMap<String, &'a FlatSamples>,
    n: usize,
}

impl<'a> Channels<'a> {
    pub(super) fn new(path: &'a Path, layer: &'a FlatLayer, n: usize) -> Self {
        let by_name = layer
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), &c.sample_data))
            .collect();
        Channels { path, by_name, n }
    }

    /// The samples of a required channel, checking their count.
    pub(super) fn channel(&self, name: &str) -> Result<&'a FlatSamples> {
        let s = self
            .by_name
            .get(name)
            .ok_or_else(|| GridError::file(self.path, format!("missing channel `{name}`")))?;
        if s.len() != self.n {
            return Err(GridError::file(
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
    pub(super) fn floats(&self, name: &str) -> Result<Vec<f32>> {
        let values: Vec<f32> = match self.channel(name)? {
            FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
            FlatSamples::F32(v) => v.clone(),
            FlatSamples::U32(_) => {
                return Err(GridError::file(
                    self.path,
                    format!("channel `{name}`: expected floats"),
                ));
            }
        };
        if let Some(bad) = values.iter().position(|x| !x.is_finite()) {
            return Err(GridError::file(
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
    pub(super) fn state(&self) -> Result<Vec<VertexState>> {
        match self.channel("state")? {
            FlatSamples::U32(v) => v
                .iter()
                .enumerate()
                .map(|(i, &c)| {
                    VertexState::from_code(c).ok_or_else(|| {
                        GridError::file(
                            self.path,
                            format!("channel `state`: vertex {i} has code {c}, expected 0, 1 or 2"),
                        )
                    })
                })
                .collect(),
            _ => Err(GridError::file(self.path, "channel `state`: expected u32")),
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
            return Err(GridError::file(
                self.path,
                format!("unexpected channel `{k}`"),
            ));
        }
        let expected = FLOATS_PER_VERTEX
            + 8
            + if has_sh { SH_FLOATS } else { 0 }
            + if has_offsets { 3 } else { 0 };
        if self.by_name.len() != expected {
            return Err(GridError::file(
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
                .map_err(|e| GridError::file(path, format!("attribute `ivgFilter`: {e}")))?;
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
        .map_err(|m| GridError::file(path, format!("interpolation attributes: {m}")))?;
    Ok(out)
}

/// The optional `ivgEmissiveDirect` attribute (module doc); absent: `baked`.
pub(super) fn read_emissive_direct(attrs: &Attributes) -> Result<EmissiveDirect> {
    match attrs.optional("ivgEmissiveDirect") {
        None => Ok(EmissiveDirect::Baked),
        Some(AttributeValue::Text(t)) => untext(t).parse::<EmissiveDirect>().map_err(|e| {
            GridError::file(attrs.path, format!("attribute `ivgEmissiveDirect`: {e}"))
        }),
        Some(_) => Err(attrs.wrong("ivgEmissiveDirect", "text")),
    }
}
