//! GPU context for headless use (tests, captures, benchmarks) and the error
//! scope helper that turns wgpu validation errors into [`RenderError`]s.
//!
//! The viewer brings its own device from egui-wgpu and never needs this
//! module; everything else creates a [`GpuContext`] on whatever adapter wgpu
//! finds (a GPU, or Mesa's lavapipe on machines without one).

use crate::error::{RenderError, Result};

/// An instance, adapter, device and queue, created without a window.
#[derive(Debug)]
pub struct GpuContext {
    /// The wgpu instance.
    pub instance: wgpu::Instance,
    /// The adapter the device runs on.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl GpuContext {
    /// A device on the adapter wgpu picks (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`
    /// and `WGPU_POWER_PREF` are honoured), with wgpu's default limits and,
    /// where the adapter offers them, `TIMESTAMP_QUERY` and
    /// `PIPELINE_STATISTICS_QUERY` (for benchmarks, [`crate::timing`];
    /// nothing else depends on them).
    /// [`RenderError::NoAdapter`] when the machine has none at all.
    pub fn headless() -> Result<GpuContext> {
        pollster::block_on(Self::headless_async())
    }

    /// [`GpuContext::headless`] without blocking.
    pub async fn headless_async() -> Result<GpuContext> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = wgpu::util::initialize_adapter_from_env_or_default(&instance, None)
            .await
            .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("ivg headless device"),
                required_features: adapter.features()
                    & (wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::PIPELINE_STATISTICS_QUERY),
                // The device's own largest frame: headless captures draw
                // frames up to it in tiles (`crate::capture`).
                required_limits: wgpu::Limits {
                    max_texture_dimension_2d: adapter.limits().max_texture_dimension_2d,
                    ..wgpu::Limits::default()
                },
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::RequestDevice {
                adapter: adapter.get_info().name,
                message: e.to_string(),
            })?;
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// The adapter's name and backend, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)`.
    pub fn adapter_name(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }
}

/// Runs `f` inside validation and out-of-memory error scopes and returns
/// [`RenderError::Wgpu`] naming `during` if wgpu reported anything.
pub(crate) fn checked<T>(
    device: &wgpu::Device,
    during: &str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let value = f();
    let validation = pollster::block_on(validation.pop());
    let oom = pollster::block_on(oom.pop());
    if let Some(e) = validation.or(oom) {
        return Err(RenderError::Wgpu {
            during: during.to_string(),
            message: e.to_string(),
        });
    }
    value
}

/// The descriptor of a 2D texture of `width × height` texels of `format`,
/// one layer and one mip level, single-sampled.
pub(crate) fn texture_2d_descriptor(
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureDescriptor<'_> {
    wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}

/// A 2D texture of `width × height` texels of `format`, one layer and one
/// mip level, single-sampled: a render target, an offscreen image or a
/// placeholder.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    size: (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&texture_2d_descriptor(label, size, format, usage))
}

/// A bind group layout entry for a uniform buffer of at least `size`
/// bytes at `binding`, visible to `visibility`.
pub(crate) fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    size: u64,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size),
        },
        count: None,
    }
}

/// A bind group layout entry for a filterable float texture of
/// `view_dimension` at `binding`, visible to `visibility`.
pub fn texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    view_dimension: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension,
            multisampled: false,
        },
        count: None,
    }
}

/// A bind group layout entry for a filtering sampler at `binding`, visible
/// to `visibility`.
pub fn sampler_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// Rounds `bytes` up to wgpu's 256-byte row pitch for texture-buffer copies.
pub(crate) const fn padded_row_bytes(bytes: u32) -> u32 {
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    bytes.div_ceil(align) * align
}

/// Copies mip 0 of a 2D `texture` of `width × height` texels of
/// `bytes_per_texel` bytes to the CPU, rows tightly packed, top row first.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<u8>> {
    read_texture_region(
        device,
        queue,
        texture,
        bytes_per_texel,
        (texture.width(), texture.height()),
    )
}

/// The top-left `width × height` texels of `texture`, tightly packed rows
/// ([`read_texture`] of part of a texture: the edge tiles of a capture).
pub fn read_texture_region(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
    (width, height): (u32, u32),
) -> Result<Vec<u8>> {
    let row = width * bytes_per_texel;
    let padded = padded_row_bytes(row);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("ivg readback"),
        size: u64::from(padded) * u64::from(height),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("ivg readback"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    let what = format!("{width}×{height} {:?} texture", texture.format());
    let mapped = read_mapped(device, &buffer, &what)?;
    let mut out = Vec::with_capacity((row * height) as usize);
    for y in 0..height as usize {
        let start = y * padded as usize;
        out.extend_from_slice(&mapped[start..start + row as usize]);
    }
    Ok(out)
}

/// The bytes of `buffer` (`MAP_READ`, with the copy into it already
/// submitted): maps it, waits for the GPU and unmaps it again. `what` names
/// the data in errors. The one readback of the crate's GPU-to-CPU copies.
pub(crate) fn read_mapped(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    what: &str,
) -> Result<Vec<u8>> {
    let failed = |message: String| RenderError::Readback {
        what: what.to_string(),
        message,
    };
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        // The receiver outlives the poll below; a failed send only means it gave up.
        let _ = sender.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| failed(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| failed(e.to_string()))?
        .map_err(|e| failed(e.to_string()))?;
    let mapped = buffer
        .get_mapped_range(..)
        .map_err(|e| failed(e.to_string()))?;
    let bytes = mapped.to_vec();
    drop(mapped);
    buffer.unmap();
    Ok(bytes)
}
