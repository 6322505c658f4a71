//! Headless captures: a frame rendered into an offscreen texture of any size
//! and read back, as 8-bit sRGB (tone mapped, as the viewer shows it) or as
//! linear 32-bit float (exposure and tone map applied as asked; with
//! [`RenderOptions::linear`] the raw HDR radiance), saved as PNG or OpenEXR.
//!
//! Linear captures are [`ivg_measure::LinearImage`]s, RGB: the tone-map pass
//! writes alpha 1 at every pixel, so the texture's alpha carries nothing.
//! Their `.exr` file is RGBA 32-bit float as the `exr` crate's
//! `write_rgba_file` writes it, alpha 1.

use std::path::Path;

use ivg_measure::LinearImage;
use ivg_scene::Camera;

use crate::error::{RenderError, Result};
use crate::gpu::{checked, read_texture, texture_2d};
use crate::renderer::{RenderOptions, RenderTarget, Renderer};
use crate::tonemap::ToneMap;

/// The default capture size (the paper's 800×800).
pub const DEFAULT_CAPTURE_SIZE: (u32, u32) = (800, 800);

/// Writes `image` as RGBA 32-bit float OpenEXR, alpha 1 (module doc).
fn save_exr(image: &LinearImage, path: &Path) -> Result<()> {
    let w = image.width as usize;
    if image.pixels.len() != w * image.height as usize {
        return Err(RenderError::WriteImage {
            path: path.to_path_buf(),
            message: format!(
                "{} pixels for a {}×{} image",
                image.pixels.len(),
                image.width,
                image.height
            ),
        });
    }
    exr::prelude::write_rgba_file(path, w, image.height as usize, |x, y| {
        let p = image.pixels[y * w + x];
        (p[0], p[1], p[2], 1.0)
    })
    .map_err(|e| RenderError::WriteImage {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

impl Renderer {
    /// Renders `width × height` into an `Rgba8UnormSrgb` texture and reads it back.
    pub fn capture_srgb(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage> {
        let format = wgpu::TextureFormat::Rgba8UnormSrgb;
        let bytes = self.capture_bytes(camera, options, width, height, format, 4)?;
        image::RgbaImage::from_raw(width, height, bytes).ok_or_else(|| RenderError::Readback {
            what: "sRGB capture".into(),
            message: "wrong byte count".into(),
        })
    }

    /// Renders `width × height` into an `Rgba32Float` texture and reads it
    /// back as linear RGB (module doc: its alpha is always 1).
    pub fn capture_linear(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
    ) -> Result<LinearImage> {
        let format = wgpu::TextureFormat::Rgba32Float;
        let bytes = self.capture_bytes(camera, options, width, height, format, 16)?;
        let floats: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        let pixels = floats.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect();
        Ok(LinearImage {
            width,
            height,
            pixels,
        })
    }

    /// Renders and saves by extension: `.png` as 8-bit sRGB (tone mapped),
    /// `.exr` as linear float (exposure applied, no tone map).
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
        match ext.as_str() {
            "png" => self
                .capture_srgb(camera, options, width, height)?
                .save_with_format(path, image::ImageFormat::Png)
                .map_err(|e| RenderError::WriteImage {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }),
            "exr" => {
                let linear = RenderOptions {
                    tone_map: ToneMap::None,
                    ..*options
                };
                save_exr(&self.capture_linear(camera, &linear, width, height)?, path)
            }
            _ => Err(RenderError::WriteImage {
                path: path.to_path_buf(),
                message: "expected a .png or .exr file name".into(),
            }),
        }
    }

    fn capture_bytes(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        bytes_per_texel: u32,
    ) -> Result<Vec<u8>> {
        let device = self.device().clone();
        let queue = self.queue().clone();
        checked(&device, "capturing a frame", || {
            let max = device.limits().max_texture_dimension_2d;
            if width == 0 || height == 0 || width > max || height > max {
                return Err(RenderError::Unsupported(format!(
                    "capture size {width}×{height}: expected 1..={max} pixels per side"
                )));
            }
            let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
            let texture = texture_2d(&device, "ivg capture", (width, height), format, usage);
            let view = texture.create_view(&Default::default());
            self.render(
                &RenderTarget {
                    view: &view,
                    format,
                    width,
                    height,
                },
                camera,
                options,
            )?;
            read_texture(&device, &queue, &texture, bytes_per_texel)
        })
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
