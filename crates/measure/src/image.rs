//! Linear images: the one image type of ivg's measurements (path-traced
//! references, render captures, and the images compared with them), and its
//! OpenEXR file.
//!
//! Layout: `width × height` linear RGB pixels, `[f32; 3]` each, row-major,
//! top row first: pixel `(x, y)` is `pixels[x + width·y]`. No alpha: every
//! image ivg measures covers its whole frame.
//!
//! Shown: [`LinearImage::display`] through the caller's display transform
//! (the renderer's exposure, tone map and sRGB), rounded to 8 bits.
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
use glam::Vec3;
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

impl LinearImage {
    /// The pixel at column `x`, row `y` (top row 0).
    pub fn get(&self, x: u32, y: u32) -> Option<[f32; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.pixels.get((y * self.width + x) as usize).copied()
    }

    /// The pixels as RGB vectors, in the same order (the estimator's values).
    pub fn vectors(&self) -> Vec<Vec3> {
        self.pixels.iter().map(|p| Vec3::from_array(*p)).collect()
    }

    /// The per-pixel mean of two images of the same size (two independent
    /// halves of a path-traced image make one with their summed samples).
    pub fn mean(&self, other: &LinearImage) -> LinearImage {
        let pixels = self
            .pixels
            .iter()
            .zip(&other.pixels)
            .map(|(a, b)| {
                [
                    0.5 * (a[0] + b[0]),
                    0.5 * (a[1] + b[1]),
                    0.5 * (a[2] + b[2]),
                ]
            })
            .collect();
        LinearImage {
            width: self.width,
            height: self.height,
            pixels,
        }
    }

    /// The image as displayed, 8-bit sRGB: `to_display` maps a pixel's
    /// linear RGB to display-encoded values in [0, 1] (exposure, tone map
    /// and sRGB encoding: the renderer's transform, passed in), each
    /// rounded to 8 bits.
    pub fn display(&self, to_display: impl Fn([f32; 3]) -> [f32; 3]) -> image::RgbImage {
        let bytes = self
            .pixels
            .iter()
            .flat_map(|&p| to_display(p))
            .map(|c| (c * 255.0).round() as u8)
            .collect();
        image::RgbImage::from_raw(self.width, self.height, bytes)
            .unwrap_or_else(|| image::RgbImage::new(self.width, self.height))
    }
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
        ExrWriteError::Io(source) => MeasureError::io(path, source),
        other => MeasureError::file(path, other.to_string()),
    })
}

/// Reads an RGB EXR image (as written by [`write_image`]), checked
/// against the memory budget before any pixel is decoded.
pub fn read_image(path: &Path) -> Result<LinearImage> {
    let io = |source| MeasureError::io(path, source);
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
