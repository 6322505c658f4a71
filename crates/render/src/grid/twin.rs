//! The lookup's compute twin: `grid_eval.wgsl` runs the direct pass's
//! grid lookup and reconstruction for a list of `(point, normal)` queries,
//! through the same upload, so tests compare the shader with [`CpuGrid`].

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::{CpuGrid, GridTexture, basis_code};
use crate::error::Result;

/// The compute twin: `grid.wgsl`'s reconstruction on the GPU for each
/// `(point, normal)` query, through the same upload as the renderer (the
/// GPU tests compare it with [`CpuGrid::reconstruct`]).
pub fn reconstruct_gpu(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    grid: &CpuGrid,
    queries: &[(Vec3, Vec3)],
) -> Result<Vec<Vec3>> {
    if queries.is_empty() {
        return Ok(Vec::new());
    }
    crate::gpu::checked(device, "reconstructing a grid on the GPU", || {
        let texture = GridTexture::upload(device, queue, grid)?;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("grid.wgsl"),
            source: wgpu::ShaderSource::Wgsl(ivg_shaders::GRID_EVAL.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("grid reconstruct"),
            layout: None,
            module: &module,
            entry_point: Some("cs_grid_reconstruct"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &[
                    ("GRID_BASIS", f64::from(basis_code(grid.basis))),
                    ("GRID_PLANAR", f64::from(u8::from(grid.planar()))),
                    ("GRID_EXTRAPOLATE", f64::from(u8::from(grid.extrapolates()))),
                ],
                ..Default::default()
            },
            cache: None,
        });
        let data: Vec<[f32; 8]> = queries
            .iter()
            .map(|(p, n)| [p.x, p.y, p.z, 0.0, n.x, n.y, n.z, 0.0])
            .collect();
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("grid queries"),
            contents: bytemuck::cast_slice(&data),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let size = queries.len() as u64 * 16;
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grid results"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grid readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = texture.bind_group(
            device,
            &pipeline.get_bind_group_layout(3),
            &[
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: output.as_entire_binding(),
                },
            ],
        );
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(3, &bind_group, &[]);
            pass.dispatch_workgroups((queries.len() as u32).div_ceil(64), 1, 1);
        }
        encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, size);
        queue.submit([encoder.finish()]);
        let bytes = crate::gpu::read_mapped(device, &readback, "grid results")?;
        let values: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(values.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect())
    })
}
