//! Mesh upload: each scene object becomes a vertex buffer, an optional
//! tangent buffer (only when one of its materials has a normal map), an index
//! buffer sorted by material, and a small per-object uniform.
//!
//! Layout (v1): buffer 0 holds `GpuVertex` (position, normal, uv: 32 bytes
//! per vertex, locations 0–2); buffer 1 holds glTF tangents `[x, y, z, w]`
//! (16 bytes, location 3). Positions stay relative to [`ivg_scene::Mesh::origin`];
//! the origin travels in `GpuObject` and is added in the vertex shaders.
//! Both buffers also have `STORAGE` usage: the atlas variant of the direct
//! pass pulls its vertices from them ([`crate::detail_pass`]), with
//! `GpuMesh::triangle_order` mapping a triangle's slot in the index buffer
//! back to its index in the mesh (which atlases are keyed by).
//! Vertex colours (PLY scans often carry them; linear RGB) go in a storage
//! buffer of 3 floats per vertex, read by every vertex entry point through
//! the vertex's index ([`crate::detail_pass`] binding 16), so they need no
//! extra vertex-buffer layouts and combine with normal maps and detail.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use ivg_scene::{Object, Scene};
use wgpu::util::DeviceExt;

use crate::error::{RenderError, Result};

/// One vertex, GPU layout v1 (32 bytes; `direct.wgsl` `VertexIn`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuVertex {
    /// Position relative to the mesh origin.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Texture coordinate (glTF convention, v down); zero without UVs.
    pub uv: [f32; 2],
}

/// Per-object uniform, GPU layout v1 (16 bytes; `Object` in the shaders).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuObject {
    /// Position of the mesh origin relative to the scene origin (xyz), w unused.
    pub origin: [f32; 4],
}

/// Vertex buffer layouts: [`GpuVertex`] at slot 0 (locations 0–2).
pub(crate) const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
/// Tangents at slot 1 (location 3), for normal-mapped draws.
pub(crate) const TANGENT_ATTRIBUTES: [wgpu::VertexAttribute; 1] =
    wgpu::vertex_attr_array![3 => Float32x4];
/// Position only at slot 0 (location 0), for the shadow pass.
pub(crate) const POSITION_ATTRIBUTES: [wgpu::VertexAttribute; 1] =
    wgpu::vertex_attr_array![0 => Float32x3];

/// The layout of buffer 0 with the given attributes.
pub(crate) fn vertex_layout(attributes: &[wgpu::VertexAttribute]) -> wgpu::VertexBufferLayout<'_> {
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<GpuVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes,
    }
}

/// The layout of the tangent buffer.
pub(crate) fn tangent_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: 16,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &TANGENT_ATTRIBUTES,
    }
}

/// The bind group layout of [`GpuObject`] (group 2 of the direct pass, 1 of the shadow pass).
pub(crate) fn object_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg object"),
        entries: &object_layout_entries(),
    })
}

/// The entries of [`object_layout`] (also described by [`crate::interface`]).
pub(crate) fn object_layout_entries() -> [wgpu::BindGroupLayoutEntry; 1] {
    [wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<GpuObject>() as u64),
        },
        count: None,
    }]
}

/// A run of triangles sharing one material.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Draw {
    /// Index into the scene's materials.
    pub material: usize,
    /// Index range (three per triangle) in the object's index buffer.
    pub indices: Range<u32>,
}

/// An object's buffers on the GPU.
#[derive(Debug)]
pub(crate) struct GpuMesh {
    /// The object's name.
    pub name: String,
    /// [`GpuVertex`] per vertex.
    pub vertices: wgpu::Buffer,
    /// Tangents per vertex, when a material of this object has a normal map.
    pub tangents: Option<wgpu::Buffer>,
    /// Linear RGB colour per vertex (3 × f32, storage), when the mesh has them.
    pub colors: Option<wgpu::Buffer>,
    /// `u32` indices, sorted by material.
    pub indices: wgpu::Buffer,
    /// One draw per material used.
    pub draws: Vec<Draw>,
    /// The [`GpuObject`] bind group.
    pub bind_group: wgpu::BindGroup,
    /// Per triangle slot of the index buffer (sorted by material), the
    /// triangle's index in the scene mesh.
    pub triangle_order: Vec<u32>,
    /// Bounds of the triangles' corners, relative to the mesh origin.
    pub local_bounds: (glam::Vec3, glam::Vec3),
    /// Vertex positions in the scene frame, in vertex-buffer order (what a
    /// surface bake is checked against).
    pub positions: Vec<glam::Vec3>,
    /// Bytes of GPU memory in the buffers above.
    pub bytes: u64,
}

/// Uploads one object. `needs_tangents[m]` says whether material `m` is
/// drawn with a normal map; tangents come from the mesh or, when it has none,
/// from [`ivg_scene::scene::tangents_from_uvs`]. Returns `None` for an object
/// without triangles.
pub(crate) fn upload(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    scene: &Scene,
    object: &Object,
    needs_tangents: &[bool],
) -> Result<Option<GpuMesh>> {
    let mesh = &object.mesh;
    if mesh.triangles.is_empty() {
        return Ok(None);
    }
    let invalid = |message: String| RenderError::InvalidScene {
        element: format!("object `{}`", object.name),
        message,
    };
    validate(mesh, scene.materials.len()).map_err(invalid)?;
    let (indices, triangle_order, draws) = sorted_by_material(mesh, scene.materials.len());
    let wants_tangents = draws
        .iter()
        .any(|d| needs_tangents.get(d.material).copied().unwrap_or(false));
    let buffer = |what: &str, contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} {what}", object.name)),
            contents,
            usage,
        })
    };
    let tangents = wants_tangents.then(|| {
        let data = tangent_data(mesh);
        buffer(
            "tangents",
            bytemuck::cast_slice(&data),
            wgpu::BufferUsages::VERTEX,
        )
    });
    let colors = vertex_colors(mesh).map_err(invalid)?.map(|data| {
        let usage = wgpu::BufferUsages::STORAGE;
        buffer("vertex colours", bytemuck::cast_slice(&data), usage)
    });
    let vertex_usage = wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE;
    let vertex_buffer = buffer(
        "vertices",
        bytemuck::cast_slice(&gpu_vertices(mesh)),
        vertex_usage,
    );
    let index_usage = wgpu::BufferUsages::INDEX | wgpu::BufferUsages::STORAGE;
    let index_buffer = buffer("indices", bytemuck::cast_slice(&indices), index_usage);
    let origin = mesh.origin.as_vec3();
    let object_data = GpuObject {
        origin: [origin.x, origin.y, origin.z, 0.0],
    };
    let uniform = buffer(
        "object",
        bytemuck::bytes_of(&object_data),
        wgpu::BufferUsages::UNIFORM,
    );
    let bind_group = object_bind_group(device, layout, &object.name, &uniform);
    let bytes = vertex_buffer.size()
        + index_buffer.size()
        + tangents.as_ref().map_or(0, wgpu::Buffer::size)
        + colors.as_ref().map_or(0, wgpu::Buffer::size)
        + uniform.size();
    Ok(Some(GpuMesh {
        name: object.name.clone(),
        vertices: vertex_buffer,
        tangents,
        colors,
        indices: index_buffer,
        draws,
        bind_group,
        triangle_order,
        local_bounds: local_bounds(mesh),
        positions: mesh.positions.iter().map(|&p| p + origin).collect(),
        bytes,
    }))
}

/// The tangents of `mesh` as vertex data: its own where it has one per
/// vertex, else [`ivg_scene::scene::tangents_from_uvs`].
pub(crate) fn tangent_data(mesh: &ivg_scene::Mesh) -> Vec<[f32; 4]> {
    let generated;
    let source = match &mesh.tangents {
        Some(t) if t.len() == mesh.positions.len() => t,
        _ => {
            generated = ivg_scene::scene::tangents_from_uvs(mesh);
            &generated
        }
    };
    source.iter().map(|t| t.to_array()).collect()
}

/// The vertex colours of `mesh` as storage data (`None` without any);
/// an error when there are not one per vertex.
pub(crate) fn vertex_colors(
    mesh: &ivg_scene::Mesh,
) -> std::result::Result<Option<Vec<[f32; 3]>>, String> {
    let vertex_count = mesh.positions.len();
    match &mesh.colors {
        Some(c) if c.len() == vertex_count => Ok(Some(c.iter().map(|c| c.to_array()).collect())),
        Some(c) => Err(format!(
            "{} vertex colours for {vertex_count} vertices",
            c.len()
        )),
        None => Ok(None),
    }
}

/// The object's [`GpuObject`] bind group (group 2 of the direct pass).
fn object_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    name: &str,
    uniform: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(&format!("{name} object")),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: uniform.as_entire_binding(),
        }],
    })
}

/// Why `mesh` cannot be drawn with `materials` materials, if it cannot.
pub(crate) fn validate(
    mesh: &ivg_scene::Mesh,
    materials: usize,
) -> std::result::Result<(), String> {
    if mesh.normals.len() != mesh.positions.len() {
        return Err(format!(
            "{} normals for {} vertices (meshes must go through Mesh::finish)",
            mesh.normals.len(),
            mesh.positions.len()
        ));
    }
    if mesh.material_ids.len() != mesh.triangles.len() {
        return Err(format!(
            "{} material ids for {} triangles",
            mesh.material_ids.len(),
            mesh.triangles.len()
        ));
    }
    let vertex_count = mesh.positions.len();
    if let Some(bad) = mesh
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= vertex_count)
    {
        return Err(format!(
            "vertex index {bad} out of range ({vertex_count} vertices)"
        ));
    }
    if let Some(bad) = mesh.material_ids.iter().find(|&&m| m as usize >= materials) {
        return Err(format!(
            "material {bad} does not exist (the scene has {materials})"
        ));
    }
    Ok(())
}

fn gpu_vertices(mesh: &ivg_scene::Mesh) -> Vec<GpuVertex> {
    (0..mesh.positions.len())
        .map(|i| GpuVertex {
            position: mesh.positions[i].to_array(),
            normal: mesh.normals[i].to_array(),
            uv: mesh
                .uvs
                .as_ref()
                .and_then(|uv| uv.get(i))
                .map_or([0.0; 2], |uv| uv.to_array()),
        })
        .collect()
}

/// Counting sort of triangles by material, one draw per material: the
/// index buffer, each sorted slot's original triangle, and the draws.
pub(crate) fn sorted_by_material(
    mesh: &ivg_scene::Mesh,
    materials: usize,
) -> (Vec<u32>, Vec<u32>, Vec<Draw>) {
    let mut counts = vec![0u32; materials];
    for &m in &mesh.material_ids {
        counts[m as usize] += 1;
    }
    let mut starts = vec![0u32; materials];
    let mut total = 0;
    for (s, &c) in starts.iter_mut().zip(&counts) {
        *s = total;
        total += c;
    }
    let mut cursor = starts.clone();
    let mut indices = vec![0u32; 3 * mesh.triangles.len()];
    let mut triangle_order = vec![0u32; mesh.triangles.len()];
    for (t, (tri, &m)) in mesh.triangles.iter().zip(&mesh.material_ids).enumerate() {
        let slot = cursor[m as usize] as usize;
        indices[3 * slot..3 * slot + 3].copy_from_slice(tri);
        triangle_order[slot] = t as u32;
        cursor[m as usize] += 1;
    }
    let draws = (0..materials)
        .filter(|&m| counts[m] > 0)
        .map(|m| Draw {
            material: m,
            indices: 3 * starts[m]..3 * (starts[m] + counts[m]),
        })
        .collect();
    (indices, triangle_order, draws)
}

/// The bounds of the vertices the triangles use, in the mesh's frame.
pub(crate) fn local_bounds(mesh: &ivg_scene::Mesh) -> (glam::Vec3, glam::Vec3) {
    mesh.triangles.iter().flatten().fold(
        (
            glam::Vec3::splat(f32::INFINITY),
            glam::Vec3::splat(f32::NEG_INFINITY),
        ),
        |(lo, hi), &i| {
            (
                lo.min(mesh.positions[i as usize]),
                hi.max(mesh.positions[i as usize]),
            )
        },
    )
}
