//! OpenEXR images as linear RGB, for environment maps: the first valid
//! layer at its largest resolution level, channels `R`, `G`, `B` (any
//! sample type; a missing `G`/`B` is an error, `A` and others are ignored).
//! The data windows the headers declare are checked against the memory
//! budget ([`crate::budget`]) before any pixel is decoded.
//!
//! The one home of ivg's OpenEXR reading: [`read_first_layer`],
//! [`check_declared_size`] and [`rgb_texels`] also serve `ivg-grid`'s grid
//! files and `ivg-measure`'s linear images, each caller keeping its own
//! error type. Writing is [`crate::exr_write`].

use std::path::Path;

use exr::prelude::*;

use crate::error::{Result, SceneError};

/// Reads `path`: `(width, height, linear RGB texels, top row first)`.
pub fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    check_budget(path)?;
    let layer = read_first_layer(
        path,
        |source| SceneError::io(path, source),
        |message| SceneError::invalid(path, message),
    )?;
    let (w, h) = (layer.size.0, layer.size.1);
    let texels = rgb_texels(&layer, |name| {
        SceneError::parse(path, format!("channel `{name}`"), "missing")
    })?;
    let (width, height) = (
        u32::try_from(w).map_err(|_| SceneError::invalid(path, "wider than 2³² pixels"))?,
        u32::try_from(h).map_err(|_| SceneError::invalid(path, "taller than 2³² pixels"))?,
    );
    Ok((width, height, texels))
}

/// One decoded OpenEXR layer: every channel as flat samples, every attribute.
pub type FlatLayer = Layer<AnyChannels<FlatSamples>>;

/// Decodes the first valid layer of `path` at its largest resolution level,
/// with all its channels and attributes: the one way ivg reads OpenEXR
/// (environment maps here, grid files and reference images in `ivg-bake`).
/// The caller checks the headers against the budget first ([`read_headers`]).
/// Errors: `io` gets the operating system's reason, `invalid` the message
/// `not a readable EXR file: …`.
pub fn read_first_layer<E>(
    path: &Path,
    io: impl FnOnce(std::io::Error) -> E,
    invalid: impl FnOnce(String) -> E,
) -> std::result::Result<FlatLayer, E> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| match e {
            exr::error::Error::Io(source) => io(source),
            other => invalid(format!("not a readable EXR file: {other}")),
        })?;
    Ok(image.layer_data)
}

/// The layer headers of `path`, read without decoding any pixel (for the
/// budget checks); `invalid` gets the message `not a readable EXR file: …`.
pub fn read_headers<E>(
    path: &Path,
    invalid: impl FnOnce(String) -> E,
) -> std::result::Result<exr::meta::Headers, E> {
    Ok(exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| invalid(format!("not a readable EXR file: {e}")))?
        .headers)
}

/// Bytes one pixel of `header`'s channels occupies: `Σ_channels bytes per sample`.
pub fn bytes_per_pixel(header: &exr::meta::header::Header) -> u64 {
    header
        .channels
        .list
        .iter()
        .map(|c| c.sample_type.bytes_per_sample() as u64)
        .sum()
}

/// The channels `R`, `G`, `B` of `layer` as interleaved RGB texels, row-major
/// (any sample type, as f32); `missing` names the first channel absent.
pub fn rgb_texels<E>(
    layer: &FlatLayer,
    missing: impl Fn(&str) -> E,
) -> std::result::Result<Vec<[f32; 3]>, E> {
    let channel = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
            .ok_or_else(|| missing(name))
    };
    let (r, g, b) = (channel("R")?, channel("G")?, channel("B")?);
    let n = layer.size.0 * layer.size.1;
    Ok((0..n).map(|i| [r[i], g[i], b[i]]).collect())
}

/// Checks that `path` is a regular file and that its EXR headers declare
/// data windows whose pixels fit the memory budget ([`crate::budget`]):
/// `width · height · Σ_channels bytes per sample`, ×2 for the decoded
/// blocks and the flat copy, so a 3 KB file claiming 10⁹ pixels is refused
/// before any pixel is read. For grid files and linear images; `io` gets
/// the operating system's reason, `file` the message.
pub fn check_declared_size<E>(
    path: &Path,
    io: impl FnOnce(std::io::Error) -> E,
    file: impl Fn(String) -> E,
) -> std::result::Result<(), E> {
    let meta = std::fs::metadata(path).map_err(io)?;
    if let Some(why) = crate::budget::not_regular(&meta) {
        return Err(file(why.into()));
    }
    let headers = read_headers(path, &file)?;
    let mut total: u128 = 0;
    for (i, h) in headers.iter().enumerate() {
        let size = h.layer_size;
        let per_pixel = u128::from(bytes_per_pixel(h));
        total += size.0 as u128 * size.1 as u128 * per_pixel * 2;
        let bytes = u64::try_from(total).unwrap_or(u64::MAX);
        let what = format!(
            "layer {i}'s data window of {}x{} pixels ({} channels)",
            size.0,
            size.1,
            h.channels.list.len()
        );
        if let Some(m) = crate::budget::over_budget(&what, bytes) {
            return Err(file(m));
        }
    }
    Ok(())
}

fn check_budget(path: &Path) -> Result<()> {
    let (_, _) = crate::budget::open_regular(path)?;
    let headers = read_headers(path, |message| SceneError::invalid(path, message))?;
    for (i, h) in headers.iter().enumerate() {
        let (w, ht) = (h.layer_size.0 as u64, h.layer_size.1 as u64);
        let per_pixel: u64 = bytes_per_pixel(h) + 12;
        crate::budget::check(
            path,
            &format!("layer {i}"),
            &format!("a data window of {w}×{ht} pixels"),
            w.saturating_mul(ht).saturating_mul(per_pixel),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::EnvironmentMap;

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("ivg-scene-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn write(path: &Path, w: usize, h: usize, f: impl Fn(usize, usize) -> (f32, f32, f32) + Sync) {
        exr::prelude::write_rgb_file(path, w, h, f).unwrap();
    }

    #[test]
    fn maps_read_back_and_hostile_files_are_clear_errors() {
        let good = temp("sky.exr");
        write(&good, 8, 4, |x, y| (x as f32, y as f32, 0.25));
        let m = EnvironmentMap::read(&good, 0.0, 1.0).unwrap();
        assert_eq!((m.width, m.height), (8, 4));
        assert_eq!(m.texels[8 * 2 + 3], [3.0, 2.0, 0.25]);

        let nan = temp("nan.exr");
        write(&nan, 8, 4, |x, y| {
            if (x, y) == (5, 1) {
                (f32::NAN, 0.0, 0.0)
            } else {
                (1.0, 1.0, 1.0)
            }
        });
        let e = EnvironmentMap::read(&nan, 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nan.exr") && e.contains("texel (5, 1)"), "{e}");

        let bytes = std::fs::read(&good).unwrap();
        let truncated = temp("truncated.exr");
        std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
        let e = EnvironmentMap::read(&truncated, 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated.exr"), "{e}");

        // A header claiming a 1e6 × 1e6 data window, refused before decoding.
        let tag = b"dataWindow\0box2i\0";
        let at = bytes.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len() + 4;
        let mut huge = bytes.clone();
        huge[at + 8..at + 12].copy_from_slice(&999_999i32.to_le_bytes());
        huge[at + 12..at + 16].copy_from_slice(&999_999i32.to_le_bytes());
        let huge_path = temp("huge.exr");
        std::fs::write(&huge_path, &huge).unwrap();
        let e = EnvironmentMap::read(&huge_path, 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("huge.exr") && e.contains("1000000×1000000") && e.contains("memory limit"),
            "{e}"
        );
        std::fs::remove_dir_all(good.parent().unwrap()).ok();
    }
}
