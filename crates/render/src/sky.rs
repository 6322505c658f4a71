//! The environment map drawn where no geometry is, so that an open-air
//! scene shows the sky that lights it (`shaders/sky.wgsl`).
//!
//! Layout: the map as an `Rgba32Float` texture (RGB, alpha unused), texel
//! `(x, y)` as in [`ivg_scene::EnvironmentMap`] (row 0 the zenith); a map
//! wider or taller than [`MAX_SIDE`] texels (or the device's 2D texture
//! limit) is box-averaged by the smallest integer factor that fits, so the
//! texture stays within 256 MiB (128 MiB for a 2:1 map; a background needs
//! no more detail). Each pixel reads the nearest texel of
//! its view direction, the piecewise-constant radiance the bake samples,
//! times the map's intensity. Uniform [`GpuSky`]: the camera's scaled
//! right, up and forward vectors (a direction per pixel without inverting
//! a projection that may have an infinite far plane) and the rotation.
//!
//! Drawn first in the direct pass with depth test `Always` and no depth
//! write, so geometry drawn after covers it; a scene without a map creates
//! none of this.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use ivg_scene::{Camera, EnvironmentMap};

use crate::direct::{DEPTH_FORMAT, HDR_FORMAT};

/// Texels a side of the sky texture at most.
pub(crate) const MAX_SIDE: u32 = 4096;

/// `struct Sky` of `sky.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct GpuSky {
    right: [f32; 4],
    up: [f32; 4],
    forward: [f32; 4],
    rotation: [f32; 2],
    intensity: f32,
    _pad: f32,
}

/// The sky pass of a scene with an environment map.
#[derive(Debug)]
pub(crate) struct Sky {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    uniform: wgpu::Buffer,
    rotation: [f32; 2],
    intensity: f32,
}

impl Sky {
    /// Uploads `map` and builds the pass.
    pub(crate) fn new(device: &wgpu::Device, queue: &wgpu::Queue, map: &EnvironmentMap) -> Sky {
        let max = device.limits().max_texture_dimension_2d.min(MAX_SIDE);
        let (width, height, texels) = fitted(map, max);
        let texture = crate::gpu::texture_2d(
            device,
            "ivg sky map",
            (width, height),
            wgpu::TextureFormat::Rgba32Float,
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        );
        queue.write_texture(
            texture.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(16 * width),
                rows_per_image: Some(height),
            },
            texture.size(),
        );
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ivg sky uniform"),
            size: std::mem::size_of::<GpuSky>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = bind_group_layout(device);
        let view = texture.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ivg sky"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
            ],
        });
        let (s, c) = map.rotation_deg.to_radians().sin_cos();
        Sky {
            pipeline: pipeline(device, &layout),
            bind_group,
            uniform,
            rotation: [c, s],
            intensity: map.intensity,
        }
    }

    /// Writes this frame's camera (`aspect`: width / height of the target).
    pub(crate) fn write(&self, queue: &wgpu::Queue, camera: &Camera, aspect: f32) {
        let tan = (camera.yfov * 0.5).tan();
        let along = |v: Vec3| (camera.rotation * v).extend(0.0).to_array();
        let sky = GpuSky {
            right: along(Vec3::X * tan * aspect),
            up: along(Vec3::Y * tan),
            forward: along(Vec3::NEG_Z),
            rotation: self.rotation,
            intensity: self.intensity,
            _pad: 0.0,
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&sky));
    }

    /// Draws the sky into `pass` (the direct pass, before any geometry).
    pub(crate) fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// `map`'s texels as RGBA, box-averaged by the smallest integer factor that
/// brings both sides within `max` texels.
fn fitted(map: &EnvironmentMap, max: u32) -> (u32, u32, Vec<[f32; 4]>) {
    let max = max.max(1);
    let factor = map.width.div_ceil(max).max(map.height.div_ceil(max));
    let (width, height) = (map.width.div_ceil(factor), map.height.div_ceil(factor));
    let mut texels = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height {
        for x in 0..width {
            let (mut sum, mut n) = (Vec3::ZERO, 0.0f32);
            for sy in y * factor..((y + 1) * factor).min(map.height) {
                for sx in x * factor..((x + 1) * factor).min(map.width) {
                    sum += Vec3::from_array(map.texels[(sy * map.width + sx) as usize]);
                    n += 1.0;
                }
            }
            texels.push((sum / n.max(1.0)).extend(1.0).to_array());
        }
    }
    (width, height, texels)
}

fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg sky"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
        ],
    })
}

fn pipeline(device: &wgpu::Device, layout: &wgpu::BindGroupLayout) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("ivg sky"),
        source: wgpu::ShaderSource::Wgsl(ivg_shaders::SKY.into()),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("ivg sky"),
        bind_group_layouts: &[Some(layout)],
        ..Default::default()
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("ivg sky"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_sky"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(false),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_sky"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: HDR_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_wgsl_struct_matches_its_twin() {
        let module = ivg_shaders::check_wgsl(ivg_shaders::SKY).unwrap();
        let (size, _) = ivg_shaders::struct_layout(&module, "Sky").unwrap();
        assert_eq!(size as usize, std::mem::size_of::<GpuSky>());
    }

    #[test]
    fn a_map_over_the_limit_is_box_averaged_to_fit() {
        let texels: Vec<[f32; 3]> = (0..8 * 4).map(|i| [i as f32, 0.0, 1.0]).collect();
        let map =
            EnvironmentMap::new(std::path::Path::new("t.exr"), 8, 4, texels, 0.0, 1.0).unwrap();
        let (w, h, t) = fitted(&map, 3);
        // 8 / 3 needs a factor 3: 3 × 2 texels, the last column of 2.
        assert_eq!((w, h), (3, 2));
        // Top-left: texels (0..3, 0..3) of row-major index 8 y + x.
        let expect: f32 = [0, 1, 2, 8, 9, 10, 16, 17, 18].iter().sum::<i32>() as f32 / 9.0;
        assert_eq!(t[0], [expect, 0.0, 1.0, 1.0]);
        // Top-right: x 6..8, y 0..3.
        let expect: f32 = [6, 7, 14, 15, 22, 23].iter().sum::<i32>() as f32 / 6.0;
        assert_eq!(t[2][0], expect);
        assert_eq!(fitted(&map, 16).2.len(), 32);
    }
}
