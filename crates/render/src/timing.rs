//! Frame timing for benchmarks (`ivg bench render`): wall-clock milliseconds
//! per frame, rendering into one offscreen sRGB texture and waiting for the
//! GPU once at the end, so readback never enters the figure. Warm-up frames
//! (pipeline creation, shadow maps) are run first and not counted.
//! GPU timestamp queries are not used yet: on lavapipe (a CPU) the wall clock
//! is the GPU time, and the figure is reported together with the adapter.

use std::time::Instant;

use ivg_scene::Camera;

use crate::error::{RenderError, Result};
use crate::renderer::{RenderOptions, RenderTarget, Renderer};

/// Milliseconds per frame over `frames` frames at `width × height`, after
/// `warmup` uncounted ones.
pub fn frame_milliseconds(
    renderer: &mut Renderer,
    camera: &Camera,
    options: &RenderOptions,
    (width, height): (u32, u32),
    warmup: u32,
    frames: u32,
) -> Result<f64> {
    if frames == 0 {
        return Err(RenderError::Unsupported(
            "timing needs at least one frame".into(),
        ));
    }
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let texture = renderer.device().create_texture(&wgpu::TextureDescriptor {
        label: Some("timed frames"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let target = RenderTarget {
        view: &view,
        format,
        width,
        height,
    };
    let wait = |renderer: &Renderer| {
        renderer
            .device()
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| RenderError::Wgpu {
                during: "waiting for timed frames".into(),
                message: e.to_string(),
            })
    };
    for _ in 0..warmup {
        renderer.render(&target, camera, options)?;
    }
    wait(renderer)?;
    let start = Instant::now();
    for _ in 0..frames {
        renderer.render(&target, camera, options)?;
    }
    wait(renderer)?;
    Ok(start.elapsed().as_secs_f64() * 1e3 / f64::from(frames))
}
