//! Surface files: one OpenEXR file per surface bake ([`crate::surface`]),
//! `<object>.surface.exr` in a bake's folder ([`crate::folder`]).
//!
//! Layout (surface format version [`SURFACE_VERSION`]): one scan-line
//! layer, ZIP-compressed, `width = min(n, ROW)`, `height = ⌈n / width⌉` for
//! `n` vertices ([`ROW`] = 1024, so that any tool shows a readable image);
//! the pixel at column `x`, row `y` is vertex `x + width·y` of the object's
//! simplified mesh, and pixels past the last vertex are zero with state 0.
//! Channels, by name:
//!
//! - `C.<k>`: coefficient `k` of the basis `ivgBasis` (f16 or f32,
//!   `ivgPrecision`); for the SH bases coefficient `k = 3·m + c` is SH
//!   coefficient `m` of colour `c`, as in [`crate::basis`].
//! - `stderr` (f32): standard error of the irradiance along the vertex's
//!   normal, mean over RGB.
//! - `state` (u32): 1 sampled, 2 filled from its neighbours, 0 padding.
//! - `P.x`, `P.y`, `P.z` (f32): the vertex's position in the scene frame,
//!   so that a reader can check the file belongs to the mesh it holds.
//!
//! Header attributes, all required: `ivgFormatVersion` (i32), `ivgKind`
//! (`surface`), `ivgObject` (UTF-8 bytes), `ivgBasis` (text, a [`Basis`]
//! name), `ivgVertexCount`, `ivgTriangleCount`, `ivgPathsPerPoint` (i32),
//! `ivgPoints` (f64: sample points traced), `ivgPrecision` (`f16` | `f32`),
//! `ivgUnits` (text), `ivgEmissiveDirect` (`per-frame` | `baked`) and the
//! scene stamp of grid files (`ivgSceneOriginX/Y/Z`, `ivgSceneHash`).

use std::path::Path;

use exr::prelude::traits::*;
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer, LayerAttributes,
    SmallVec, Text,
};
use glam::Vec3;
use ivg_scene::exr_write;

use super::read::{
    Attributes, Channels, read_emissive_direct, read_layer, read_scene_hash, read_scene_origin,
};
use super::write::{exr_error, float_channel};
use super::*;
use crate::surface::SurfaceBake;

/// The surface file format version this crate writes and reads.
pub const SURFACE_VERSION: i32 = 1;

/// Vertices per image row.
pub const ROW: usize = 1024;

/// The most vertices a surface file may claim (a header claiming more is
/// refused before anything is decoded).
pub const MAX_SURFACE_VERTICES: usize = 1 << 26;

const POSITION_CHANNELS: [&str; 3] = ["P.x", "P.y", "P.z"];

/// The name of coefficient channel `k`.
pub fn coefficient_channel(k: usize) -> String {
    format!("C.{k}")
}

/// Image width and height of `n` vertices.
fn image_size(n: usize) -> (usize, usize) {
    let width = n.clamp(1, ROW);
    (width, n.div_ceil(width).max(1))
}

/// Writes `surface` to `path` atomically, stamped with the scene it was
/// baked for.
pub fn write_surface(
    path: &Path,
    surface: &SurfaceBake,
    precision: Precision,
    stamp: &SceneStamp,
) -> Result<()> {
    stage_surface(path, surface, precision, stamp)?
        .commit()
        .map_err(|e| exr_error(path, e))
}

/// [`write_surface`] up to the rename into place.
pub fn stage_surface(
    path: &Path,
    surface: &SurfaceBake,
    precision: Precision,
    stamp: &SceneStamp,
) -> Result<exr_write::Staged> {
    surface.check(path)?;
    if !stamp.origin.is_finite() {
        return Err(GridError::file(path, "the scene origin is not finite"));
    }
    let n = surface.vertex_count();
    let (width, height) = image_size(n);
    let padded = |mut v: Vec<f32>| {
        v.resize(width * height, 0.0);
        v
    };
    let k = surface.stride();
    let mut channels = Vec::with_capacity(k + 5);
    for c in 0..k {
        let values = (0..n).map(|v| surface.coefficients[v * k + c]).collect();
        let name = coefficient_channel(c);
        channels.push(float_channel(path, &name, padded(values), precision)?);
    }
    channels.push(AnyChannel::new(
        "stderr",
        FlatSamples::F32(padded(surface.std_error.clone())),
    ));
    let mut state: Vec<u32> = surface.state.iter().map(|s| s.code()).collect();
    state.resize(width * height, 0);
    channels.push(AnyChannel::new("state", FlatSamples::U32(state)));
    for (a, name) in POSITION_CHANNELS.into_iter().enumerate() {
        let values = surface.positions.iter().map(|p| p[a]).collect();
        channels.push(AnyChannel::new(name, FlatSamples::F32(padded(values))));
    }
    let layer = Layer::new(
        (width, height),
        surface_attributes(surface, precision, stamp),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    exr_write::stage(path, |buf| {
        Image::from_layer(layer).write().to_buffered(buf)
    })
    .map_err(|e| exr_error(path, e))
}

/// The header attributes of a surface file (module doc).
fn surface_attributes(
    s: &SurfaceBake,
    precision: Precision,
    stamp: &SceneStamp,
) -> LayerAttributes {
    let mut attrs = LayerAttributes::named("ivg-surface");
    let mut put = |k: &str, v: AttributeValue| {
        attrs.other.insert(Text::from(k), v);
    };
    let count = |n: usize| AttributeValue::I32(i32::try_from(n).unwrap_or(i32::MAX));
    put("ivgFormatVersion", AttributeValue::I32(SURFACE_VERSION));
    put("ivgKind", AttributeValue::Text(text("surface")));
    put("ivgObject", AttributeValue::Text(text(&s.object)));
    put("ivgBasis", AttributeValue::Text(text(s.basis.name())));
    put("ivgVertexCount", count(s.vertex_count()));
    put("ivgTriangleCount", count(s.triangles as usize));
    put("ivgPathsPerPoint", count(s.paths_per_point as usize));
    put("ivgPoints", AttributeValue::F64(s.points as f64));
    put(
        "ivgPrecision",
        AttributeValue::Text(text(match precision {
            Precision::F16 => "f16",
            Precision::F32 => "f32",
        })),
    );
    put("ivgUnits", AttributeValue::Text(text(UNITS)));
    put(
        "ivgEmissiveDirect",
        AttributeValue::Text(text(s.emissive_direct.name())),
    );
    for (k, v) in SCENE_ORIGIN.into_iter().zip(stamp.origin.to_array()) {
        put(k, AttributeValue::F64(v));
    }
    if let Some(hash) = stamp.content_hash {
        put(
            SCENE_HASH,
            AttributeValue::Text(text(&format!("{hash:016x}"))),
        );
    }
    attrs
}

/// Reads a surface file, checking version, attributes, channels and values,
/// with the scene it records it was baked for.
pub fn read_surface_stamped(path: &Path) -> Result<(SurfaceBake, SceneStamp)> {
    let layer = read_layer(path)?;
    let attrs = Attributes {
        path,
        attrs: &layer.attributes.other,
    };
    let (basis, n) = read_surface_header(&attrs, layer.size)?;
    let size = layer.size.0 * layer.size.1;
    let channels = Channels::new(path, &layer, size);
    let k = basis.coefficients_per_vertex();
    let mut coefficients = vec![0.0f32; n * k];
    for c in 0..k {
        for (v, x) in channels.floats(&coefficient_channel(c))?[..n]
            .iter()
            .enumerate()
        {
            coefficients[v * k + c] = *x;
        }
    }
    let std_error = channels.floats("stderr")?[..n].to_vec();
    let state = channels.state()?[..n].to_vec();
    let mut positions = vec![Vec3::ZERO; n];
    for (a, name) in POSITION_CHANNELS.into_iter().enumerate() {
        for (p, x) in positions.iter_mut().zip(channels.floats(name)?) {
            p[a] = x;
        }
    }
    if channels.by_name.len() != k + 5 {
        return Err(GridError::file(
            path,
            format!("{} channels, expected {}", channels.by_name.len(), k + 5),
        ));
    }
    let surface = SurfaceBake {
        object: attrs.text("ivgObject")?,
        basis,
        positions,
        coefficients,
        std_error,
        state,
        triangles: positive(&attrs, "ivgTriangleCount")?,
        points: match attrs.get("ivgPoints")? {
            AttributeValue::F64(p) if p.is_finite() && *p >= 0.0 && *p < 1e18 => *p as u64,
            _ => return Err(attrs.wrong("ivgPoints", "a non-negative f64")),
        },
        paths_per_point: positive(&attrs, "ivgPathsPerPoint")?,
        emissive_direct: read_emissive_direct(&attrs)?,
    };
    surface.check(path)?;
    let stamp = SceneStamp {
        origin: read_scene_origin(&attrs)?,
        content_hash: read_scene_hash(&attrs)?,
    };
    Ok((surface, stamp))
}

/// A required positive i32 attribute.
fn positive(attrs: &Attributes, k: &str) -> Result<u32> {
    match attrs.i32(k)? {
        v if v >= 1 => Ok(v as u32),
        _ => Err(attrs.wrong(k, "a positive i32")),
    }
}

/// Version, kind, basis and vertex count (checked against the image size),
/// precision and units.
fn read_surface_header(attrs: &Attributes, size: exr::math::Vec2<usize>) -> Result<(Basis, usize)> {
    let version = attrs.i32("ivgFormatVersion")?;
    if version != SURFACE_VERSION {
        return Err(GridError::file(
            attrs.path,
            format!("surface format version {version}; this build reads version {SURFACE_VERSION}"),
        ));
    }
    let kind = attrs.text("ivgKind")?;
    if kind != "surface" {
        return Err(GridError::file(
            attrs.path,
            format!("ivgKind `{kind}`: expected surface (a grid file? read it as a grid)"),
        ));
    }
    let basis = attrs
        .text("ivgBasis")?
        .parse::<Basis>()
        .map_err(|e| GridError::file(attrs.path, format!("attribute `ivgBasis`: {e}")))?;
    let n = positive(attrs, "ivgVertexCount")? as usize;
    if n > MAX_SURFACE_VERTICES || image_size(n) != (size.0, size.1) {
        return Err(GridError::file(
            attrs.path,
            format!(
                "ivgVertexCount {n} does not match the {}×{} image (or exceeds {MAX_SURFACE_VERTICES})",
                size.0, size.1
            ),
        ));
    }
    let precision = attrs.text("ivgPrecision")?;
    if precision != "f16" && precision != "f32" {
        return Err(attrs.wrong("ivgPrecision", "f16 or f32"));
    }
    attrs.text("ivgUnits")?;
    Ok((basis, n))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use glam::DVec3;
    use ivg_scene::EmissiveDirect;

    use super::*;
    use crate::grid::VertexState;

    fn surface(n: usize) -> SurfaceBake {
        let basis = Basis::PaperFit;
        let k = basis.coefficients_per_vertex();
        SurfaceBake {
            object: "Lucy / scan".into(),
            basis,
            positions: (0..n).map(|v| Vec3::new(v as f32, 0.5, -2.0)).collect(),
            coefficients: (0..n * k).map(|i| (i % 97) as f32 * 0.125 - 3.0).collect(),
            std_error: (0..n).map(|v| v as f32 * 1e-3).collect(),
            state: (0..n)
                .map(|v| {
                    if v % 5 == 0 {
                        VertexState::Filled
                    } else {
                        VertexState::Valid
                    }
                })
                .collect(),
            triangles: 7,
            points: 12_345,
            paths_per_point: 16,
            emissive_direct: EmissiveDirect::PerFrame,
        }
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("ivg-surface-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn surface_files_round_trip_with_their_stamp() {
        let stamp = SceneStamp {
            origin: DVec3::new(5e5, 1.0, 4e6),
            content_hash: Some(0xABCD),
        };
        // 1, a partial row, and several rows with padding.
        for n in [1, 700, 2 * ROW + 3] {
            let s = surface(n);
            let path = temp(&format!("s{n}.surface.exr"));
            write_surface(&path, &s, Precision::F32, &stamp).unwrap();
            let (back, back_stamp) = read_surface_stamped(&path).unwrap();
            assert_eq!(back, s);
            assert_eq!(back_stamp, stamp);
            // At f16 the coefficients round (these values are exact in f16).
            write_surface(&path, &s, Precision::F16, &stamp).unwrap();
            assert_eq!(read_surface_stamped(&path).unwrap().0, s);
        }
    }

    #[test]
    fn bad_surface_files_are_refused_naming_the_file() {
        let stamp = SceneStamp::default();
        let path = temp("bad.surface.exr");
        let mut s = surface(10);
        s.coefficients[3] = f32::NAN;
        let e = write_surface(&path, &s, Precision::F32, &stamp).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        assert!(!path.exists(), "nothing written");

        write_surface(&path, &surface(10), Precision::F32, &stamp).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_surface_stamped(&path).unwrap_err().to_string();
        assert!(e.contains("bad.surface.exr"), "{e}");

        // A grid file is not a surface file.
        let grid_path = temp("grid.exr");
        let layout = crate::GridLayout {
            object: "g".into(),
            kind: crate::GridKind::Volume,
            resolution: [2, 2, 2],
            origin: Vec3::ZERO,
            basis: [Vec3::X, Vec3::Y, Vec3::Z],
            extent: Vec3::ONE,
            offset: 0.0,
        };
        let grid = crate::BakedGrid::from_values(layout, vec![[0.0; 54]; 8], Vec::new()).unwrap();
        write_grid(&grid_path, &grid, Precision::F32).unwrap();
        let e = read_surface_stamped(&grid_path).unwrap_err().to_string();
        assert!(e.contains("grid.exr") && e.contains("version"), "{e}");
    }
}
