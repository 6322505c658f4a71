//! The renderer's GPU resources made at build time: the uploaded meshes,
//! the frame's uniform and storage buffers, the shadow sampler and the
//! direct pass's group-0 bind group.

use glam::Vec3;
use ivg_grid::GridKind;
use ivg_scene::{GridSpec, Scene};

use crate::direct::{GpuFrame, GpuLight};
use crate::error::Result;
use crate::material::GpuMaterials;
use crate::mesh::{self, GpuMesh};
use crate::shadow::ShadowMaps;
use crate::tonemap::GpuTonemap;

/// The uploaded meshes of `scene` (objects without triangles are skipped)
/// with, per mesh, the grid kind its object asks for and its world bounds.
#[allow(clippy::type_complexity)]
pub(super) fn upload_meshes(
    device: &wgpu::Device,
    object_layout: &wgpu::BindGroupLayout,
    scene: &Scene,
    materials: &GpuMaterials,
) -> Result<(Vec<GpuMesh>, Vec<Option<GridKind>>, Vec<(Vec3, Vec3)>)> {
    let needs_tangents: Vec<bool> = materials
        .materials
        .iter()
        .map(|m| m.normal_mapped)
        .collect();
    let mut meshes = Vec::with_capacity(scene.objects.len());
    let mut grid_specs = Vec::with_capacity(scene.objects.len());
    let mut object_bounds = Vec::with_capacity(scene.objects.len());
    for object in &scene.objects {
        if let Some(m) = mesh::upload(device, object_layout, scene, object, &needs_tangents)? {
            meshes.push(m);
            grid_specs.push(object.grid.as_ref().map(|g| match g {
                GridSpec::Volume { .. } => GridKind::Volume,
                GridSpec::Planar { .. } => GridKind::Planar,
            }));
            let (b, shift) = (object.mesh.bounds(), object.mesh.origin.as_vec3());
            object_bounds.push((b.min + shift, b.max + shift));
        }
    }
    Ok((meshes, grid_specs, object_bounds))
}

/// What group 0 of the direct pass binds, and the tone-map uniforms.
pub(super) struct FrameResources {
    pub(super) frame_buffer: wgpu::Buffer,
    pub(super) tonemap_buffer: wgpu::Buffer,
    pub(super) shadow_sampler: wgpu::Sampler,
    pub(super) shadow_maps: ShadowMaps,
    pub(super) light_buffer: wgpu::Buffer,
    pub(super) area_triangle_buffer: wgpu::Buffer,
    pub(super) frame_bind_group: wgpu::BindGroup,
}

impl FrameResources {
    /// The uniform buffers, the shadow sampler, and placeholder shadow maps
    /// and lights (until [`Renderer::set_lights`] runs).
    pub(super) fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
    ) -> FrameResources {
        let frame_buffer =
            uniform_buffer(device, "ivg frame", std::mem::size_of::<GpuFrame>() as u64);
        let tonemap_buffer = uniform_buffer(
            device,
            "ivg tonemap",
            std::mem::size_of::<GpuTonemap>() as u64,
        );
        let shadow_sampler = shadow_sampler(device);
        let shadow_maps = ShadowMaps::new(device, None, &[], 1);
        let light_buffer = storage_buffer::<GpuLight>(device, "ivg lights", &[]);
        let area_triangle_buffer = storage_buffer::<[f32; 4]>(device, "ivg area triangles", &[]);
        let frame_bind_group = frame_bind_group(
            device,
            frame_layout,
            &frame_buffer,
            [&light_buffer, &area_triangle_buffer],
            &shadow_maps,
            &shadow_sampler,
        );
        FrameResources {
            frame_buffer,
            tonemap_buffer,
            shadow_sampler,
            shadow_maps,
            light_buffer,
            area_triangle_buffer,
            frame_bind_group,
        }
    }
}

/// A uniform buffer of `size` bytes, written before each use.
pub(super) fn uniform_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The comparison sampler the shadow maps are read with.
pub(super) fn shadow_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("ivg shadow sampler"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        compare: Some(wgpu::CompareFunction::LessEqual),
        ..Default::default()
    })
}

/// A storage buffer holding `items` (one zeroed item when there are none:
/// a storage binding cannot be empty).
pub(super) fn storage_buffer<T: bytemuck::Pod + Default>(
    device: &wgpu::Device,
    label: &str,
    items: &[T],
) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    let placeholder = [T::default()];
    let data = if items.is_empty() {
        &placeholder[..]
    } else {
        items
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::cast_slice(data),
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// Group 0 of the direct pass; `buffers` are the lights and the area-light
/// triangles.
pub(super) fn frame_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    frame: &wgpu::Buffer,
    [lights, triangles]: [&wgpu::Buffer; 2],
    shadows: &ShadowMaps,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ivg frame"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: frame.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: lights.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: shadows.matrices.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: wgpu::BindingResource::TextureView(&shadows.array_view),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
            wgpu::BindGroupEntry {
                binding: 5,
                resource: triangles.as_entire_binding(),
            },
        ],
    })
}
