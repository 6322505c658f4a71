//! Linear images: the one image type of ivg's measurements (path-traced
//! references, and the images compared with them), and its OpenEXR file.
//!
//! Layout: `width × height` linear RGB pixels, `[f32; 3]` each, row-major,
//! top row first: pixel `(x, y)` is `pixels[x + width·y]`.
//!
//! File: one scan-line layer named `reference`, channels `R`, `G`, `B` as
//! f32, ZIP-compressed (lossless), written atomically with a canonical
//! header ([`ivg_scene::exr_write`]) so the same image gives the same bytes.
//! No NaN or infinity is ever written. Reading checks the file against the
//! memory budget before decoding ([`ivg_scene::load::openexr`]).

use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec,
    WritableImage,
};
use ivg_scene::exr_write::{self, ExrWriteError};
use ivg_scene::load::openexr;

use crate::error::{MeasureError, Result};

/// A linear RGB image, row-major, top row first (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` linear RGB pixels.
    pub pixels: Vec<[f32; 3]>,
}

/// Writes an image as an RGB f32 EXR, atomically.
pub fn write_image(path: &Path, image: &LinearImage) -> Result<()> {
    let (w, h) = (image.width as usize, image.height as usize);
    if image.pixels.len() != w * h {
        return Err(MeasureError::file(
            path,
            "pixel count does not match the image size",
        ));
    }
    if image.pixels.iter().flatten().any(|x| !x.is_finite()) {
        return Err(MeasureError::file(path, "a pixel is not finite"));
    }
    let channel = |c: usize, name: &str| {
        AnyChannel::new(
            name,
            FlatSamples::F32(image.pixels.iter().map(|p| p[c]).collect()),
        )
    };
    let layer = Layer::new(
        (w, h),
        LayerAttributes::named("reference"),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(vec![
            channel(0, "R"),
            channel(1, "G"),
            channel(2, "B"),
        ])),
    );
    exr_write::write_atomically(path, |buf| {
        Image::from_layer(layer).write().to_buffered(buf)
    })
    .map_err(|e| match e {
        ExrWriteError::Io(source) => MeasureError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => MeasureError::file(path, other.to_string()),
    })
}

/// Reads an RGB EXR image (as written by [`write_image`]), checked
/// against the memory budget before any pixel is decoded.
pub fn read_image(path: &Path) -> Result<LinearImage> {
    let io = |source| MeasureError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = |message: String| MeasureError::file(path, message);
    openexr::check_declared_size(path, io, file)?;
    let layer = openexr::read_first_layer(path, io, file)?;
    let pixels = openexr::rgb_texels(&layer, |name| {
        MeasureError::file(path, format!("missing channel `{name}`"))
    })?;
    Ok(LinearImage {
        width: layer.size.0 as u32,
        height: layer.size.1 as u32,
        pixels,
    })
}
