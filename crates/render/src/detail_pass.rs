//! Normal detail in the direct pass: the four render modes of the paper's
//! Table 2 — full geometry, simplified geometry with interpolated normals,
//! simplified + APO, simplified + atlas — and what the renderer keeps per
//! object to draw the last two.
//!
//! Full geometry is not a mode of one renderer: it is a [`crate::Renderer`]
//! made from the unsimplified scene (the same lights and grids load into it,
//! grids are keyed by object name). [`DetailMode`] picks, per frame, between
//! the other three on a renderer of the simplified scene; an object without
//! the structure a frame asks for is drawn with its interpolated normal (the
//! frame's pass line and [`crate::RenderReport::warnings`] name it).
//!
//! Group 3 of the direct pass holds an object's light inputs (`inputs_layout`):
//!
//! ```text
//! binding 0..1    grid (grid.wgsl): uniform, packed 3D texture      fragment
//! binding 8..12   detail (apo.wgsl, atlas.wgsl, crate::detail)     fragment
//! binding 13      storage array<f32>: the mesh's GpuVertex array (8 floats each)  vertex
//! binding 14      storage array<u32>: the mesh's index buffer (sorted by material) vertex
//! binding 15      storage array<u32>: per triangle slot s of binding 14,
//!                 the mesh triangle index (GpuMesh::triangle_order[s])             vertex
//! binding 16      storage array<f32>: linear RGB per vertex (3 floats each),
//!                 GpuMesh::colors, read by every vertex entry point                vertex
//! binding 17      storage array<u32>: surface-bake coefficients, f16 pairs
//!                 (crate::surface), only in surface_inputs_layout               vertex
//! ```
//!
//! Why this layout: wgpu's default `max_bind_groups` is 4 and groups 0..2
//! are the frame, material and object, so grid and detail share group 3;
//! absent parts are bound to small shared dummies (a few bytes per object),
//! and the pipelines that read them exist only when a frame draws with them
//! (`direct::VariantKey::detail`).
//!
//! The APO is built in the simplified mesh's frame (positions relative to
//! [`ivg_scene::Mesh::origin`]), which is what the vertex buffer holds, so
//! the fragment gets that position as a varying. The atlas is keyed by
//! (mesh triangle, barycentric): its variant draws without an index buffer
//! over the same range, pulling vertex `slot` as `vertices[indices[slot]]`
//! from bindings 13..14; corner `slot % 3` gets a one-hot barycentric that
//! the rasteriser interpolates perspective-correctly, and binding 15 maps
//! `slot / 3` to the mesh triangle. This needs no optional wgpu feature
//! (`PRIMITIVE_INDEX` or `SHADER_BARYCENTRICS`), so it runs on every
//! adapter, lavapipe included, and on the viewer's device as egui-wgpu
//! creates it. Normal maps are not combined with detail: the detail normal
//! replaces the interpolated one.

use ivg_apo::{Apo, Atlas};
use wgpu::util::DeviceExt;

use crate::detail::{self, DetailResources, GpuApo, GpuAtlas};
use crate::error::{RenderError, Result};
use crate::mesh::GpuMesh;

/// Which normal a frame shades simplified objects with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum DetailMode {
    /// The interpolated vertex normal (the default).
    #[default]
    Simplified,
    /// The object's APO (octree normal texture) at the fragment's position.
    Apo,
    /// The object's normal atlas at the fragment's (triangle, barycentric).
    Atlas,
}

impl DetailMode {
    /// `simplified`, `APO` or `atlas`.
    pub fn label(self) -> &'static str {
        match self {
            DetailMode::Simplified => "simplified",
            DetailMode::Apo => "APO",
            DetailMode::Atlas => "atlas",
        }
    }
}

/// Which geometry and normals a frame draws: the four modes of the paper's
/// Table 2, as `ivg render --detail`, `ivg bench render` and the viewer's
/// detail panel offer them. [`GeometryMode::Full`] draws the unsimplified
/// scene (a renderer of its own); the others draw the simplified one with
/// the normal source [`GeometryMode::detail_mode`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GeometryMode {
    /// The simplified meshes the grids were baked on, interpolated normals.
    #[default]
    Simplified,
    /// The simplified meshes with normals from each object's APO.
    Apo,
    /// The simplified meshes with normals from each object's normal atlas.
    Atlas,
    /// The full, unsimplified meshes.
    Full,
}

impl GeometryMode {
    /// All four, in the paper's table order.
    pub const ALL: [GeometryMode; 4] = [
        GeometryMode::Full,
        GeometryMode::Simplified,
        GeometryMode::Apo,
        GeometryMode::Atlas,
    ];

    /// The short name, on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            GeometryMode::Simplified => "simplified",
            GeometryMode::Apo => "apo",
            GeometryMode::Atlas => "atlas",
            GeometryMode::Full => "full",
        }
    }

    /// The long label, in the viewer's panel.
    pub fn label(self) -> &'static str {
        match self {
            GeometryMode::Simplified => "simplified geometry",
            GeometryMode::Apo => "simplified + APO normals",
            GeometryMode::Atlas => "simplified + atlas normals",
            GeometryMode::Full => "full geometry",
        }
    }

    /// The per-frame normal source (full geometry draws its own normals).
    pub fn detail_mode(self) -> DetailMode {
        match self {
            GeometryMode::Apo => DetailMode::Apo,
            GeometryMode::Atlas => DetailMode::Atlas,
            GeometryMode::Simplified | GeometryMode::Full => DetailMode::Simplified,
        }
    }

    /// Whether it needs detail structures built from the full scans.
    pub fn needs_structures(self) -> bool {
        matches!(self, GeometryMode::Apo | GeometryMode::Atlas)
    }
}

impl std::str::FromStr for GeometryMode {
    type Err = String;

    /// A [`GeometryMode::name`].
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        GeometryMode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("unknown detail mode `{s}` (expected full, simplified, apo or atlas)")
            })
    }
}

/// First binding of the vertex-pulling buffers (13..15) and the vertex colours (16).
pub(crate) const FIRST_DRAW_BINDING: u32 = 13;

/// The layout of group 3 of the direct pass (module doc).
pub(crate) fn inputs_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg object light inputs"),
        entries: &inputs_layout_entries(),
    })
}

/// The entries of [`inputs_layout`] (also described by [`crate::interface`]).
pub(crate) fn inputs_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    let mut entries = crate::grid::grid_layout_entries().to_vec();
    entries.extend(detail::detail_layout_entries(wgpu::ShaderStages::FRAGMENT));
    entries.extend((0..4).map(|i| wgpu::BindGroupLayoutEntry {
        binding: FIRST_DRAW_BINDING + i,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(4),
        },
        count: None,
    }));
    entries
}

/// The layout of group 3 for objects drawn from a surface bake: the
/// inputs and binding 17 ([`crate::surface`]).
pub(crate) fn surface_inputs_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg object light inputs with surface bake"),
        entries: &surface_inputs_layout_entries(),
    })
}

/// The entries of [`surface_inputs_layout`]: [`inputs_layout_entries`] and
/// binding 17.
pub(crate) fn surface_inputs_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    let mut entries = inputs_layout_entries();
    entries.push(crate::surface::surface_layout_entry());
    entries
}

/// An object's detail structures on the GPU.
#[derive(Debug, Default)]
pub(crate) struct ObjectDetail {
    /// Its APO.
    pub apo: Option<GpuApo>,
    /// Its atlas and the slot → triangle buffer (binding 15).
    pub atlas: Option<(GpuAtlas, wgpu::Buffer)>,
}

impl ObjectDetail {
    /// Whether a frame in `mode` draws this object with detail.
    pub fn has(&self, mode: DetailMode) -> bool {
        match mode {
            DetailMode::Simplified => false,
            DetailMode::Apo => self.apo.is_some(),
            DetailMode::Atlas => self.atlas.is_some(),
        }
    }

    /// Bytes of GPU memory.
    pub fn bytes(&self) -> u64 {
        let apo = self
            .apo
            .as_ref()
            .map_or(0, |a| a.nodes.size() + a.uniform.size());
        let atlas = self.atlas.as_ref().map_or(0, |(a, order)| {
            let t = &a.texture;
            u64::from(t.width()) * u64::from(t.height()) * u64::from(t.depth_or_array_layers()) * 4
                + a.charts.size()
                + order.size()
        });
        apo + atlas
    }

    /// Checks `apo` and `atlas` against `mesh` and uploads them.
    pub fn upload(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mesh: &GpuMesh,
        apo: Option<&Apo>,
        atlas: Option<&Atlas>,
    ) -> Result<ObjectDetail> {
        let bad = |message: String| RenderError::Detail {
            object: mesh.name.clone(),
            message,
        };
        if let Some(apo) = apo {
            check_apo_fits(apo, mesh.local_bounds).map_err(bad)?;
        }
        if let Some(atlas) = atlas
            && atlas.corner_uvs.len() != mesh.triangle_order.len()
        {
            return Err(bad(format!(
                "the atlas covers {} triangles, the object's mesh has {} \
                 (built for another mesh or another simplification target?)",
                atlas.corner_uvs.len(),
                mesh.triangle_order.len()
            )));
        }
        let apo = apo.map(|a| GpuApo::upload(device, a)).transpose()?;
        let atlas = match atlas {
            Some(a) => {
                let gpu = GpuAtlas::upload(device, queue, a)?;
                let order = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&format!("{} atlas triangle order", mesh.name)),
                    contents: bytemuck::cast_slice(&mesh.triangle_order),
                    usage: wgpu::BufferUsages::STORAGE,
                });
                Some((gpu, order))
            }
            None => None,
        };
        Ok(ObjectDetail { apo, atlas })
    }
}

/// The APO's cube must be the one `build_apo` puts around this mesh: centred
/// on its bounds, 1.001 × its largest extent (2% slack for rounding).
pub(crate) fn check_apo_fits(
    apo: &Apo,
    (lo, hi): (glam::Vec3, glam::Vec3),
) -> std::result::Result<(), String> {
    let extent = (hi - lo).max_element();
    let centre = (lo + hi) * 0.5;
    let cube_centre = apo.origin + glam::Vec3::splat(apo.size * 0.5);
    let tolerance = 0.02 * extent.max(f32::MIN_POSITIVE);
    if !((apo.size - extent * 1.001).abs() <= tolerance
        && (cube_centre - centre).abs().max_element() <= tolerance)
    {
        return Err(format!(
            "the APO's cube (origin {:.4}, side {:.4}) is not the one around the object's mesh \
             (bounds {:.4} .. {:.4} relative to its origin): built for another mesh or \
             another simplification target?",
            apo.origin, apo.size, lo, hi
        ));
    }
    Ok(())
}

/// Small buffers bound where an object has no atlas (bindings 13..15) or no
/// vertex colours (16), and
/// the detail dummies, shared by all objects of a renderer.
#[derive(Debug)]
pub(crate) struct Dummies {
    /// Detail bindings 8..12 with nothing in them.
    pub detail: DetailResources,
    /// One word, for bindings 13..15.
    pub word: wgpu::Buffer,
}

impl Dummies {
    /// Creates them.
    pub fn new(device: &wgpu::Device) -> Dummies {
        Dummies {
            detail: DetailResources::new(device, None, None),
            word: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ivg draw dummy"),
                size: 4,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            }),
        }
    }
}

/// The group-3 bind group of `mesh`: `grid_entries` (bindings 0..2, the
/// object's grid or the placeholder), its detail or the dummies, and its
/// surface coefficients (binding 17) when `layout` is
/// [`surface_inputs_layout`].
pub(crate) fn inputs_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    mesh: &GpuMesh,
    (grid_entries, surface): ([wgpu::BindGroupEntry<'_>; 2], Option<&wgpu::Buffer>),
    detail: &ObjectDetail,
    dummies: &Dummies,
) -> wgpu::BindGroup {
    let own;
    let resources = if detail.apo.is_some() || detail.atlas.is_some() {
        own = DetailResources::new(
            device,
            detail.apo.as_ref(),
            detail.atlas.as_ref().map(|a| &a.0),
        );
        &own
    } else {
        &dummies.detail
    };
    let mut entries = grid_entries.to_vec();
    entries.extend(resources.entries());
    let (vertices, indices, order) = match &detail.atlas {
        Some((_, order)) => (&mesh.vertices, &mesh.indices, order),
        None => (&dummies.word, &dummies.word, &dummies.word),
    };
    let colors = mesh.colors.as_ref().unwrap_or(&dummies.word);
    entries.extend(
        [vertices, indices, order, colors]
            .into_iter()
            .zip(0..)
            .map(|(b, i)| wgpu::BindGroupEntry {
                binding: FIRST_DRAW_BINDING + i,
                resource: b.as_entire_binding(),
            }),
    );
    if let Some(surface) = surface {
        entries.push(wgpu::BindGroupEntry {
            binding: crate::surface::SURFACE_BINDING,
            resource: surface.as_entire_binding(),
        });
    }
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(&format!("{} light inputs", mesh.name)),
        layout,
        entries: &entries,
    })
}
