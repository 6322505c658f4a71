//! Writing a grid file (layout in the parent module's doc): the channels
//! in the order the layout gives, the header attributes, canonical bytes
//! written atomically.

use std::path::Path;

use exr::prelude::traits::*;
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer, LayerAttributes,
    SmallVec, f16,
};
use ivg_scene::exr_write::{self, ExrWriteError};

use super::*;

/// One float channel at `precision`, refusing non-finite values and values
/// beyond f16's range when writing f16.
pub(super) fn float_channel(
    path: &Path,
    name: &str,
    values: Vec<f32>,
    precision: Precision,
) -> Result<AnyChannel<FlatSamples>> {
    if let Some(bad) = values.iter().position(|x| !x.is_finite()) {
        return Err(GridError::file(
            path,
            format!("vertex {bad}: channel {name} is not finite"),
        ));
    }
    let samples = match precision {
        Precision::F32 => FlatSamples::F32(values),
        Precision::F16 => {
            if let Some(bad) = values.iter().position(|x| x.abs() > f32::from(f16::MAX)) {
                return Err(GridError::file(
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

/// Writes `grid` to `path` atomically (temporary file, then rename), for a
/// scene whose origin is zero, with no content hash.
pub fn write_grid(path: &Path, grid: &BakedGrid, precision: Precision) -> Result<()> {
    write_grid_stamped(path, grid, precision, &SceneStamp::default())
}

/// [`write_grid`] recording the scene it was baked for: its origin (the
/// world position, f64, the layout is relative to) and content hash.
pub fn write_grid_stamped(
    path: &Path,
    grid: &BakedGrid,
    precision: Precision,
    stamp: &SceneStamp,
) -> Result<()> {
    stage_grid(path, grid, precision, stamp)?
        .commit()
        .map_err(|e| exr_error(path, e))
}

/// [`write_grid_stamped`] up to the rename into place
/// ([`ivg_scene::exr_write::stage`]): the file is on disk under its
/// temporary name until [`exr_write::Staged::commit`].
pub fn stage_grid(
    path: &Path,
    grid: &BakedGrid,
    precision: Precision,
    stamp: &SceneStamp,
) -> Result<exr_write::Staged> {
    if !stamp.origin.is_finite() {
        return Err(GridError::file(path, "the scene origin is not finite"));
    }
    let [nx, ny, nz] = grid.layout.resolution.map(|r| r as usize);
    let n = nx * ny * nz;
    if grid.irradiance.len() != n
        || grid.std_error.len() != n
        || grid.backface_ratio.len() != n
        || grid.state.len() != n
        || !(grid.sh.is_empty() || grid.sh.len() == n)
    {
        return Err(GridError::file(
            path,
            "grid data does not match its resolution",
        ));
    }
    let mut channels = Vec::with_capacity(FLOATS_PER_VERTEX + 8);
    push_irradiance_channels(&mut channels, path, grid, precision)?;
    push_sh_channels(&mut channels, path, grid, precision)?;
    push_other_channels(&mut channels, path, grid, n)?;
    let layer = Layer::new(
        (nx, ny * nz),
        grid_attributes(grid, precision, stamp),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    exr_write::stage(path, |buf| {
        Image::from_layer(layer).write().to_buffered(buf)
    })
    .map_err(|e| exr_error(path, e))
}

/// The grid error of a failed EXR write of `path`.
pub(super) fn exr_error(path: &Path, e: ExrWriteError) -> GridError {
    match e {
        ExrWriteError::Io(source) => GridError::io(path, source),
        other => GridError::file(path, other.to_string()),
    }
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
            return Err(GridError::file(path, "a standard error is not finite"));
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
        return Err(GridError::file(path, "a back-face ratio is not finite"));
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
            return Err(GridError::file(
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
fn grid_attributes(grid: &BakedGrid, precision: Precision, stamp: &SceneStamp) -> LayerAttributes {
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
    for (k, v) in SCENE_ORIGIN.into_iter().zip(stamp.origin.to_array()) {
        put(k, AttributeValue::F64(v));
    }
    if let Some(hash) = stamp.content_hash {
        put(
            SCENE_HASH,
            AttributeValue::Text(text(&format!("{hash:016x}"))),
        );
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
