//! A packed grid on the GPU: its `Rgba32Uint` 3D texture and uniform
//! (layout in the parent module's doc), the bind-group entries the direct
//! pass and the compute twin read them through.

use wgpu::util::DeviceExt;

use super::{CpuGrid, GpuGrid, TEXEL_FORMAT, grid_error};
use crate::error::Result;
use crate::gpu::uniform_entry;
use ivg_grid::Basis;

/// The grid's bindings 0..1 (group 3 of the direct pass, shared with
/// detail: [`crate::detail_pass::inputs_layout`]).
pub(crate) fn grid_layout_entries() -> [wgpu::BindGroupLayoutEntry; 2] {
    let fragment = wgpu::ShaderStages::FRAGMENT;
    [
        uniform_entry(0, fragment, std::mem::size_of::<GpuGrid>() as u64),
        wgpu::BindGroupLayoutEntry {
            binding: 1,
            visibility: fragment,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Uint,
                view_dimension: wgpu::TextureViewDimension::D3,
                multisampled: false,
            },
            count: None,
        },
    ]
}

/// A grid's texture and uniform on the GPU (cloning shares them: an object
/// without a grid reads a clone of the grid it borrows, [`ivg_grid::assign`]).
#[derive(Clone, Debug)]
pub(crate) struct GridTexture {
    /// The object it belongs to.
    pub object: String,
    /// The basis its texels hold (the pipeline variant's `GRID_BASIS`).
    pub basis: Basis,
    /// One vertex deep (the pipeline variant's `GRID_PLANAR`).
    pub planar: bool,
    /// Its lookups extrapolate (the pipeline variant's `GRID_EXTRAPOLATE`).
    pub extrapolates: bool,
    /// The texels.
    pub view: wgpu::TextureView,
    /// The [`GpuGrid`] uniform.
    pub uniform: wgpu::Buffer,
    /// Bytes of GPU memory.
    pub bytes: u64,
}

impl GridTexture {
    /// Uploads `grid`, checking the device's 3D texture limit.
    pub fn upload(device: &wgpu::Device, queue: &wgpu::Queue, grid: &CpuGrid) -> Result<Self> {
        let size = grid.extent();
        let max = device.limits().max_texture_dimension_3d;
        if size.width > max || size.height > max || size.depth_or_array_layers > max {
            return Err(grid_error(
                &grid.object,
                format!(
                    "{:?} vertices need a {}×{}×{} texture; this device allows {max} per side \
                     ({}·nz ≤ {max} for basis {})",
                    grid.resolution,
                    size.width,
                    size.height,
                    size.depth_or_array_layers,
                    grid.slabs(),
                    grid.basis
                ),
            ));
        }
        let texture = device.create_texture_with_data(
            queue,
            &wgpu::TextureDescriptor {
                label: Some(&format!("{} grid", grid.object)),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format: TEXEL_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&grid.gpu_texels()),
        );
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} grid", grid.object)),
            contents: bytemuck::bytes_of(&grid.params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        Ok(GridTexture {
            object: grid.object.clone(),
            basis: grid.basis,
            planar: grid.planar(),
            extrapolates: grid.extrapolates(),
            view: texture.create_view(&Default::default()),
            bytes: grid.bytes() + uniform.size(),
            uniform,
        })
    }

    /// Its bind group (bindings 0–1 of `layout`, plus `extra` entries).
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        extra: &[wgpu::BindGroupEntry<'_>],
    ) -> wgpu::BindGroup {
        let mut entries = self.entries().to_vec();
        entries.extend_from_slice(extra);
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{} grid", self.object)),
            layout,
            entries: &entries,
        })
    }

    /// Its bindings 0–1.
    pub fn entries(&self) -> [wgpu::BindGroupEntry<'_>; 2] {
        [
            wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&self.view),
            },
        ]
    }
}
