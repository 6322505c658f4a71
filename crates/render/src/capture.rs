//! Headless captures: a frame rendered into an offscreen texture of any size
//! and read back, as 8-bit sRGB (tone mapped, as the viewer shows it) or as
//! linear 32-bit float (exposure and tone map applied as asked; with
//! [`RenderOptions::linear`] the raw HDR radiance), saved as PNG or OpenEXR.
//!
//! # Tiles
//!
//! A capture larger than one tile ([`DEFAULT_TILE`], or
//! [`Renderer::set_capture_tile`]) is drawn tile by tile into one
//! tile-sized target and read back tile by tile
//! ([`Renderer::render_tile`]), so the render targets of a capture are
//! bounded whatever its size:
//!
//! ```text
//! per tile: T² · (8 HDR + 4 depth + 2 · B)  bytes,  B = 4 (sRGB) or 16 (linear)
//!           T = 2048: 112 MiB for a PNG, 176 MiB for an EXR
//! ```
//!
//! Each tile keeps the whole frame's projection and viewport (offset by
//! the tile's origin), so a tiled capture has the pixels of an untiled one
//! of the same size, but for a few on triangle edges, where the shifted
//! viewport transform rounds differently (3 of 6912 on lavapipe). The frame may be as large as the device's largest
//! viewport (`max_texture_dimension_2d`, 16384 on lavapipe and most
//! GPUs); a larger one is refused. The assembled image is checked against
//! the memory budget ([`ivg_scene::budget`]) before it is allocated:
//! `W · H · 4` bytes for a PNG, `W · H · 12` for an EXR. With automatic
//! exposure, a tiled capture first measures the exposure on an untiled
//! frame of the same view at most one tile in size, and every tile uses it.
//!
//! Files are written atomically (a temporary file beside the target,
//! flushed, renamed): a full disk or a refused write leaves no partial
//! image behind.
//!
//! Linear captures are [`ivg_measure::LinearImage`]s, RGB: the tone-map pass
//! writes alpha 1 at every pixel, so the texture's alpha carries nothing.
//! Their `.exr` file is RGBA 32-bit float as the `exr` crate's
//! `write_rgba_file` writes it, alpha 1.

use std::path::Path;

use ivg_measure::LinearImage;
use ivg_scene::Camera;

use crate::error::{RenderError, Result};
use ivg_scene::exr_write;

use crate::gpu::{checked, read_texture, read_texture_region, texture_2d};
use crate::renderer::{FrameTile, RenderOptions, RenderTarget, Renderer};
use crate::tonemap::ToneMap;

/// The default capture size (the paper's 800×800).
pub const DEFAULT_CAPTURE_SIZE: (u32, u32) = (800, 800);

/// What receives a capture's tiles: `(x, y, width, height, bytes)`, the
/// tile's origin in the frame, its size and its tightly packed rows.
type TileSink<'a> = dyn FnMut(u32, u32, u32, u32, &[u8]) + 'a;

/// The largest tile edge of a capture (module doc).
pub const DEFAULT_TILE: u32 = 2048;

/// Writes `image` as RGBA 32-bit float OpenEXR, alpha 1 (module doc).
fn save_exr(image: &LinearImage, path: &Path) -> Result<()> {
    let w = image.width as usize;
    let failed = |message: String| RenderError::WriteImage {
        path: path.to_path_buf(),
        message,
    };
    if image.pixels.len() != w * image.height as usize {
        return Err(failed(format!(
            "{} pixels for a {}×{} image",
            image.pixels.len(),
            image.width,
            image.height
        )));
    }
    let staged = exr_write::stage_with(path, |tmp| {
        exr::prelude::write_rgba_file(tmp, w, image.height as usize, |x, y| {
            let p = image.pixels[y * w + x];
            (p[0], p[1], p[2], 1.0)
        })
        .map_err(|e| match e {
            exr::error::Error::Io(io) => io,
            other => std::io::Error::other(other.to_string()),
        })
    })
    .map_err(|e| failed(e.to_string()))?;
    staged.commit().map_err(|e| failed(e.to_string()))
}

/// Writes `image` as PNG, streamed into the temporary file (no second copy
/// of a large image in memory), then renamed into place.
fn save_png(image: &image::RgbaImage, path: &Path) -> Result<()> {
    use image::ImageEncoder;
    use std::io::Write;
    let failed = |message: String| RenderError::WriteImage {
        path: path.to_path_buf(),
        message,
    };
    let staged = exr_write::stage_with(path, |tmp| {
        let mut out = std::io::BufWriter::new(std::fs::File::create(tmp)?);
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                image.as_raw(),
                image.width(),
                image.height(),
                image::ExtendedColorType::Rgba8,
            )
            .map_err(|e| match e {
                image::ImageError::IoError(io) => io,
                other => std::io::Error::other(other.to_string()),
            })?;
        out.flush()
    })
    .map_err(|e| failed(e.to_string()))?;
    staged.commit().map_err(|e| failed(e.to_string()))
}

/// Refuses an assembled image of `bytes` (`what`) over the memory budget.
fn check_image_budget(what: &str, bytes: u64) -> Result<()> {
    match ivg_scene::budget::over_budget(what, bytes) {
        Some(message) => Err(RenderError::Unsupported(message)),
        None => Ok(()),
    }
}

impl Renderer {
    /// Sets the largest tile edge of captures (`None`: [`DEFAULT_TILE`]);
    /// a capture no larger than one tile is drawn in one piece.
    pub fn set_capture_tile(&mut self, tile: Option<u32>) {
        self.capture_tile = tile.map(|t| t.max(1));
    }

    /// Renders `width × height` into `Rgba8UnormSrgb` targets and reads it back.
    pub fn capture_srgb(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage> {
        let format = wgpu::TextureFormat::Rgba8UnormSrgb;
        let bytes = u64::from(width) * u64::from(height) * 4;
        check_image_budget(&format!("a {width}×{height} sRGB capture"), bytes)?;
        let mut image = image::RgbaImage::new(width, height);
        let stride = width as usize * 4;
        let buf: &mut [u8] = &mut image;
        self.capture_tiles(
            camera,
            options,
            width,
            height,
            format,
            4,
            &mut |x, y, w, h, tile| {
                let row = w as usize * 4;
                for r in 0..h as usize {
                    let at = (y as usize + r) * stride + x as usize * 4;
                    buf[at..at + row].copy_from_slice(&tile[r * row..(r + 1) * row]);
                }
            },
        )?;
        Ok(image)
    }

    /// Renders `width × height` into `Rgba32Float` targets and reads it
    /// back as linear RGB (module doc: its alpha is always 1).
    pub fn capture_linear(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
    ) -> Result<LinearImage> {
        let format = wgpu::TextureFormat::Rgba32Float;
        let bytes = u64::from(width) * u64::from(height) * 12;
        check_image_budget(&format!("a {width}×{height} linear capture"), bytes)?;
        let mut pixels = vec![[0.0f32; 3]; width as usize * height as usize];
        self.capture_tiles(
            camera,
            options,
            width,
            height,
            format,
            16,
            &mut |x, y, w, h, tile| {
                let floats: &[f32] = bytemuck::cast_slice(tile);
                for r in 0..h as usize {
                    let at = (y as usize + r) * width as usize + x as usize;
                    let src = &floats[r * w as usize * 4..(r + 1) * w as usize * 4];
                    for (dst, c) in pixels[at..at + w as usize]
                        .iter_mut()
                        .zip(src.chunks_exact(4))
                    {
                        *dst = [c[0], c[1], c[2]];
                    }
                }
            },
        )?;
        Ok(LinearImage {
            width,
            height,
            pixels,
        })
    }

    /// Renders and saves by extension: `.png` as 8-bit sRGB (tone mapped),
    /// `.exr` as linear float (exposure applied, no tone map). Errors name
    /// the file.
    pub fn capture_to_file(
        &mut self,
        path: &Path,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
    ) -> Result<()> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let named = |e: RenderError| match e {
            e @ RenderError::WriteImage { .. } => e,
            other => RenderError::WriteImage {
                path: path.to_path_buf(),
                message: other.to_string(),
            },
        };
        match ext.as_str() {
            "png" => {
                let image = self
                    .capture_srgb(camera, options, width, height)
                    .map_err(named)?;
                save_png(&image, path)
            }
            "exr" => {
                let linear = RenderOptions {
                    tone_map: ToneMap::None,
                    ..*options
                };
                let image = self
                    .capture_linear(camera, &linear, width, height)
                    .map_err(named)?;
                save_exr(&image, path)
            }
            _ => Err(RenderError::WriteImage {
                path: path.to_path_buf(),
                message: "expected a .png or .exr file name".into(),
            }),
        }
    }

    /// The tile edge for texels of `bytes_per_texel`: the set or default
    /// tile, at most the device's largest texture, and small enough that
    /// one tile's readback fits the device's largest buffer.
    fn tile_edge(&self, bytes_per_texel: u32) -> u32 {
        let limits = self.device().limits();
        let by_buffer = (limits.max_buffer_size / u64::from(bytes_per_texel)).isqrt();
        let by_buffer = u32::try_from(by_buffer).unwrap_or(u32::MAX);
        self.capture_tile
            .unwrap_or(DEFAULT_TILE)
            .min(limits.max_texture_dimension_2d)
            .min(by_buffer.max(1))
    }

    /// Renders `width × height` in tiles (module doc), handing each tile's
    /// pixels to `sink(x, y, w, h, bytes)` (rows tightly packed).
    #[allow(clippy::too_many_arguments)]
    fn capture_tiles(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        bytes_per_texel: u32,
        sink: &mut TileSink<'_>,
    ) -> Result<()> {
        let device = self.device().clone();
        let queue = self.queue().clone();
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Unsupported(format!(
                "capture size {width}×{height}: expected 1..={max} pixels per side (the largest frame this device draws)"
            )));
        }
        let tile = self.tile_edge(bytes_per_texel);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let (tw, th) = (tile.min(width), tile.min(height));
        checked(&device, "capturing a frame", || {
            if width <= tile && height <= tile {
                let texture = texture_2d(&device, "ivg capture", (width, height), format, usage);
                let view = texture.create_view(&Default::default());
                let target = RenderTarget {
                    view: &view,
                    format,
                    width,
                    height,
                };
                self.render(&target, camera, options)?;
                let bytes = read_texture(&device, &queue, &texture, bytes_per_texel)?;
                sink(0, 0, width, height, &bytes);
                return Ok(());
            }
            if options.auto_exposure.is_some() {
                self.measure_exposure(camera, options, (width, height), tile, format)?;
            }
            let texture = texture_2d(&device, "ivg capture tile", (tw, th), format, usage);
            let view = texture.create_view(&Default::default());
            let target = RenderTarget {
                view: &view,
                format,
                width: tw,
                height: th,
            };
            for y in (0..height).step_by(th as usize) {
                for x in (0..width).step_by(tw as usize) {
                    let tile = FrameTile {
                        x,
                        y,
                        frame_width: width,
                        frame_height: height,
                    };
                    self.render_tile(&target, camera, options, tile)?;
                    let (w, h) = (tw.min(width - x), th.min(height - y));
                    let bytes =
                        read_texture_region(&device, &queue, &texture, bytes_per_texel, (w, h))?;
                    sink(x, y, w, h, &bytes);
                }
            }
            Ok(())
        })
    }

    /// The automatic exposure of a tiled capture: an untiled frame of the
    /// same view whose longer side is at most `tile` (module doc).
    fn measure_exposure(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        (width, height): (u32, u32),
        tile: u32,
        format: wgpu::TextureFormat,
    ) -> Result<()> {
        let k = width.max(height).div_ceil(tile);
        let (w, h) = (width.div_ceil(k).max(1), height.div_ceil(k).max(1));
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let texture = texture_2d(self.device(), "ivg exposure frame", (w, h), format, usage);
        let view = texture.create_view(&Default::default());
        let target = RenderTarget {
            view: &view,
            format,
            width: w,
            height: h,
        };
        self.render(&target, camera, options)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_captures_check_their_size() {
        let short = LinearImage {
            width: 2,
            height: 2,
            pixels: vec![[1.0; 3]; 3],
        };
        let path = std::env::temp_dir().join("ivg-render-short.exr");
        let err = save_exr(&short, &path).unwrap_err();
        assert!(
            err.to_string().contains("3 pixels for a 2×2 image"),
            "{err}"
        );
        assert!(!path.exists());
    }
}
