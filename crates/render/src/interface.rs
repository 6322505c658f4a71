//! The renderer's GPU interface as data, for a second WebGPU client that
//! must draw the same frames from the same WGSL (ivg-publish's browser
//! viewer): the bind-group layouts, the pipelines and their vertex
//! buffers, every direct-pass variant a scene uses with its override
//! constants, the size and member offsets of every uniform and storage
//! struct, and a scene's static data packed exactly as the renderer
//! uploads it ([`pack_scene`]).
//!
//! Everything here comes from the definitions the renderer itself builds
//! its pipelines from (the `*_layout_entries` functions beside each pass,
//! `direct::VariantKey`, `direct::pack_lights`, `grid::CpuGrid`, the
//! surface bakes' packing of [`crate::Renderer::set_surfaces`]), so a
//! change to the renderer changes the description with it; a test checks
//! every struct against naga's layout of the WGSL.
//!
//! What a client does per frame is only what changes per frame: the
//! `Frame` uniform (camera, light mode) and the tone-map `Params`. The
//! renderer's optional depth pre-pass is left out: it changes a pixel only
//! where two surfaces have exactly the same depth
//! ([`crate::Renderer::set_depth_prepass`]).

use std::mem::{offset_of, size_of};
use std::ops::Range;

use glam::Vec3;
use ivg_apo::{Apo, Atlas};
use ivg_grid::{BakedGrid, Basis, GridKind, GridSource, SurfaceBake, grid_sources};
use ivg_scene::{EmissiveDirect, EmitterPlan, NormalMapKind, Scene, Texture};

use crate::detail::GpuAtlasChart;
use crate::direct::{DrawInputs, GpuFrame, GpuLight, VariantKey};
use crate::error::{RenderError, Result};
use crate::grid::{CpuGrid, GpuGrid};
use crate::material::GpuMaterial;
use crate::mesh::{GpuObject, GpuVertex};
use crate::shadow::GpuShadowView;
use crate::tonemap::{ExposureState, GpuAutoExposure, GpuTonemap};
use crate::{DetailMode, LightMode, RendererSettings};

/// One bind-group layout, by the name pipelines refer to it with.
#[derive(Clone, Debug)]
pub struct GroupLayout {
    /// `frame`, `material`, `object`, `inputs`, `surface_inputs` (the
    /// inputs and binding 17, for objects drawn from a surface bake),
    /// `shadow_view`, `tonemap` or `exposure`.
    pub name: &'static str,
    /// Its entries, as the renderer creates them.
    pub entries: Vec<wgpu::BindGroupLayoutEntry>,
}

/// Every bind-group layout of the renderer's passes.
pub fn group_layouts() -> Vec<GroupLayout> {
    vec![
        GroupLayout {
            name: "frame",
            entries: crate::direct::frame_layout_entries().to_vec(),
        },
        GroupLayout {
            name: "material",
            entries: crate::material::material_layout_entries().to_vec(),
        },
        GroupLayout {
            name: "object",
            entries: crate::mesh::object_layout_entries().to_vec(),
        },
        GroupLayout {
            name: "inputs",
            entries: crate::detail_pass::inputs_layout_entries(),
        },
        GroupLayout {
            name: "surface_inputs",
            entries: crate::detail_pass::surface_inputs_layout_entries(),
        },
        GroupLayout {
            name: "shadow_view",
            entries: crate::shadow::shadow_view_layout_entries().to_vec(),
        },
        GroupLayout {
            name: "tonemap",
            entries: crate::tonemap::tonemap_layout_entries().to_vec(),
        },
        GroupLayout {
            name: "exposure",
            entries: crate::tonemap::exposure_layout_entries().to_vec(),
        },
    ]
}

/// One vertex buffer of a pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexBuffer {
    /// Bytes per vertex.
    pub stride: u64,
    /// `(shader location, format, offset)`.
    pub attributes: Vec<(u32, wgpu::VertexFormat, u64)>,
}

fn vertex_buffer(stride: u64, attributes: &[wgpu::VertexAttribute]) -> VertexBuffer {
    VertexBuffer {
        stride,
        attributes: attributes
            .iter()
            .map(|a| (a.shader_location, a.format, a.offset))
            .collect(),
    }
}

/// The shape of one of the renderer's pipelines.
#[derive(Clone, Debug)]
pub struct Pipeline {
    /// `direct`, `direct_surface` (the direct pass's variants that read a
    /// surface bake: group 3 is `surface_inputs`), `shadow`, `tonemap` or
    /// `exposure`.
    pub name: &'static str,
    /// The module of [`ivg_shaders::MODULES`] it is built from (file name).
    pub module: &'static str,
    /// Its bind groups, by [`GroupLayout::name`], group 0 first.
    pub groups: Vec<&'static str>,
    /// Vertex buffers by slot (the direct pass's slot 1, tangents, only
    /// for normal-mapped variants; none for `vs_atlas`).
    pub vertex_buffers: Vec<VertexBuffer>,
    /// Colour target format (`None`: no colour target, or the caller's).
    pub color_format: Option<wgpu::TextureFormat>,
    /// Depth format, compare and write, and the constant and slope bias.
    pub depth: Option<(wgpu::TextureFormat, wgpu::CompareFunction, bool, i32, f32)>,
}

/// The renderer's pipelines with `settings`' shadow biases.
pub fn pipelines(settings: &RendererSettings) -> Vec<Pipeline> {
    use crate::direct::{DEPTH_FORMAT, HDR_FORMAT};
    use crate::mesh::{POSITION_ATTRIBUTES, TANGENT_ATTRIBUTES, VERTEX_ATTRIBUTES};
    let stride = size_of::<GpuVertex>() as u64;
    let s = &settings.shadows;
    let direct = |name, inputs| Pipeline {
        name,
        module: "direct.wgsl",
        groups: vec!["frame", "material", "object", inputs],
        vertex_buffers: vec![
            vertex_buffer(stride, &VERTEX_ATTRIBUTES),
            vertex_buffer(16, &TANGENT_ATTRIBUTES),
        ],
        color_format: Some(HDR_FORMAT),
        depth: Some((DEPTH_FORMAT, wgpu::CompareFunction::Less, true, 0, 0.0)),
    };
    vec![
        direct("direct", "inputs"),
        // The renderer's second pipeline layout, made when the first
        // surface bake is attached (`DirectPipelines::surface_inputs_layout`).
        direct("direct_surface", "surface_inputs"),
        Pipeline {
            name: "shadow",
            module: "shadow.wgsl",
            groups: vec!["shadow_view", "object"],
            vertex_buffers: vec![vertex_buffer(stride, &POSITION_ATTRIBUTES)],
            color_format: None,
            depth: Some((
                wgpu::TextureFormat::Depth32Float,
                wgpu::CompareFunction::Less,
                true,
                s.depth_bias,
                s.slope_bias,
            )),
        },
        Pipeline {
            name: "tonemap",
            module: "tonemap.wgsl",
            groups: vec!["tonemap"],
            vertex_buffers: Vec::new(),
            color_format: None,
            depth: None,
        },
        Pipeline {
            name: "exposure",
            module: "exposure.wgsl",
            groups: vec!["exposure"],
            vertex_buffers: Vec::new(),
            color_format: None,
            depth: None,
        },
    ]
}

/// A `#[repr(C)]` struct of the renderer and the WGSL struct it mirrors.
#[derive(Clone, Debug)]
pub struct StructLayout {
    /// The Rust type.
    pub rust: &'static str,
    /// The module of [`ivg_shaders::MODULES`] that declares the WGSL twin.
    pub module: &'static str,
    /// The WGSL struct's name.
    pub wgsl: &'static str,
    /// Bytes of the Rust struct (what a buffer holds per element).
    pub size: usize,
    /// Bytes of the WGSL struct (smaller only for `GpuShadowView`'s
    /// padding to the 256-byte dynamic-offset alignment).
    pub wgsl_size: usize,
    /// `(WGSL member, byte offset)`.
    pub members: Vec<(&'static str, usize)>,
}

macro_rules! members {
    ($t:ty: $($wgsl:literal = $field:ident),* $(,)?) => {
        vec![$(($wgsl, offset_of!($t, $field))),*]
    };
}

/// Every uniform and storage struct a client writes or reads.
pub fn struct_layouts() -> Vec<StructLayout> {
    let layout = |rust, module, wgsl, size, members| StructLayout {
        rust,
        module,
        wgsl,
        size,
        wgsl_size: size,
        members,
    };
    vec![
        layout(
            "GpuFrame",
            "direct.wgsl",
            "Frame",
            size_of::<GpuFrame>(),
            members!(GpuFrame: "view_proj" = view_proj, "camera_position" = camera_position,
                "light_count" = light_count, "shadow_map_size" = shadow_map_size,
                "light_mode" = light_mode),
        ),
        layout(
            "GpuLight",
            "direct.wgsl",
            "Light",
            size_of::<GpuLight>(),
            members!(GpuLight: "position" = position, "kind" = kind, "direction" = direction,
                "range" = range, "color" = color, "intensity" = intensity,
                "cos_inner" = cos_inner, "cos_outer" = cos_outer,
                "shadow_layer" = shadow_layer, "shadow_texel" = shadow_texel,
                "first_triangle" = first_triangle, "triangle_count" = triangle_count,
                "two_sided" = two_sided, "radius" = radius,
                "shadow_depth_range" = shadow_depth_range),
        ),
        layout(
            "GpuMaterial",
            "direct.wgsl",
            "Material",
            size_of::<GpuMaterial>(),
            members!(GpuMaterial: "base_color" = base_color, "emission" = emission,
                "normal_scale" = normal_scale),
        ),
        layout(
            "GpuObject",
            "direct.wgsl",
            "Object",
            size_of::<GpuObject>(),
            members!(GpuObject: "origin" = origin),
        ),
        layout(
            "GpuGrid",
            "grid.wgsl",
            "Grid",
            size_of::<GpuGrid>(),
            members!(GpuGrid: "origin" = origin, "axis_u" = axis_u, "axis_v" = axis_v,
                "axis_n" = axis_n, "resolution" = resolution),
        ),
        layout(
            "GpuAtlasChart",
            "atlas.wgsl",
            "AtlasChart",
            size_of::<GpuAtlasChart>(),
            vec![
                ("uv0", offset_of!(GpuAtlasChart, uv)),
                ("uv1", offset_of!(GpuAtlasChart, uv) + 8),
                ("uv2", offset_of!(GpuAtlasChart, uv) + 16),
                ("layer", offset_of!(GpuAtlasChart, layer)),
            ],
        ),
        layout(
            "ApoUniform",
            "apo.wgsl",
            "ApoUniform",
            size_of::<ivg_apo::octree::ApoUniform>(),
            vec![
                ("origin", 0),
                ("size", 12),
                ("max_depth", 16),
                ("node_count", 20),
            ],
        ),
        StructLayout {
            wgsl_size: 64,
            ..layout(
                "GpuShadowView",
                "shadow.wgsl",
                "ShadowView",
                size_of::<GpuShadowView>(),
                members!(GpuShadowView: "view_proj" = view_proj),
            )
        },
        layout(
            "GpuTonemap",
            "tonemap.wgsl",
            "Params",
            size_of::<GpuTonemap>(),
            members!(GpuTonemap: "exposure" = exposure, "tone_map" = tone_map,
                "auto_exposure" = auto_exposure, "highlight" = highlight),
        ),
        layout(
            "GpuAutoExposure",
            "exposure.wgsl",
            "Params",
            size_of::<GpuAutoExposure>(),
            members!(GpuAutoExposure: "key" = key, "blend" = blend, "percentile" = percentile),
        ),
        layout(
            "ExposureState",
            "exposure.wgsl",
            "State",
            size_of::<ExposureState>(),
            members!(ExposureState: "exposure" = exposure, "log_average" = log_average,
                "samples" = samples, "highlight" = highlight),
        ),
    ]
}

/// The `Frame.light_mode` bits of `light` (`direct.wgsl`).
pub fn light_mode_bits(light: LightMode) -> u32 {
    light.bits()
}

/// The tone-map operator code of `Params.tone_map` (`tonemap.wgsl`).
pub fn tone_map_code(tone_map: crate::ToneMap) -> u32 {
    tone_map.code()
}

/// One direct-pass pipeline variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Its readable name, as [`crate::RenderReport::variants`] lists it.
    pub name: String,
    /// The override constants of `direct.wgsl` that select it.
    pub constants: Vec<(&'static str, f64)>,
    /// The [`Pipeline`] whose layout it is built with: `direct`, or
    /// `direct_surface` for the variants that read a surface bake.
    pub pipeline: &'static str,
    /// The vertex entry point.
    pub vertex_entry: &'static str,
    /// The fragment entry point (`fs_main`, or `fs_surface`).
    pub fragment_entry: &'static str,
    /// Vertex buffers it reads: 0 (`vs_atlas` pulls its vertices from
    /// storage), 1 (slot 0) or 2 (slot 0 and the tangents).
    pub vertex_buffers: u32,
    /// Back faces culled.
    pub cull_back: bool,
}

impl Variant {
    fn of(key: VariantKey) -> Variant {
        let (vertex_entry, tangents) = key.vertex_entry();
        Variant {
            name: key.name(),
            constants: key.constants().to_vec(),
            pipeline: if key.surface.is_some() {
                "direct_surface"
            } else {
                "direct"
            },
            vertex_entry,
            fragment_entry: key.fragment_entry(),
            vertex_buffers: if key.detail == DetailMode::Atlas {
                0
            } else if tangents {
                2
            } else {
                1
            },
            cull_back: !key.double_sided,
        }
    }
}

/// The light modes a frame may draw, in the order [`PackedDraw::variants`] holds them.
pub const LIGHT_MODES: [LightMode; 3] = [LightMode::Both, LightMode::Direct, LightMode::Indirect];
/// The detail modes, in the order [`PackedDraw::variants`] holds them.
pub const DETAIL_MODES: [DetailMode; 3] =
    [DetailMode::Simplified, DetailMode::Apo, DetailMode::Atlas];

/// A texture a material binds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureRef {
    /// `Scene::textures[i]`.
    Scene(usize),
    /// [`PackedScene::derived_textures`]`[i]` (a bump map's normal map).
    Derived(usize),
}

/// A material: its uniform and what its bind group binds.
#[derive(Clone, Debug)]
pub struct PackedMaterial {
    /// Its name.
    pub name: String,
    /// The `Material` uniform's bytes.
    pub uniform: Vec<u8>,
    /// Base colour map (sRGB), white without one.
    pub base_color: Option<TextureRef>,
    /// Emission map (sRGB), white without one.
    pub emission: Option<TextureRef>,
    /// Tangent-space normal map (linear), flat without one.
    pub normal: Option<TextureRef>,
    /// Drawn with its normal map.
    pub normal_mapped: bool,
    /// No back-face culling.
    pub double_sided: bool,
}

/// A run of triangles of one material.
#[derive(Clone, Debug)]
pub struct PackedDraw {
    /// Index into [`PackedScene::materials`].
    pub material: usize,
    /// Range in the object's index buffer (sorted by material).
    pub indices: Range<u32>,
    /// Index into [`PackedScene::variants`] per detail mode
    /// ([`DETAIL_MODES`]) and light mode ([`LIGHT_MODES`]).
    pub variants: [[usize; 3]; 3],
}

/// An object's APO or atlas, as the GPU holds it.
#[derive(Clone, Debug, Default)]
pub struct PackedDetail {
    /// `ApoUniform` (32 bytes) and the node words.
    pub apo: Option<(Vec<u8>, Vec<u32>)>,
    /// Page side, page count, `Rgba8Snorm` texels as words, and the
    /// `AtlasChart` array (32 bytes each, by triangle of the mesh).
    pub atlas: Option<(u32, u32, Vec<u32>, Vec<u8>)>,
}

/// An object as the renderer draws it.
#[derive(Clone, Debug)]
pub struct PackedObject {
    /// Its name.
    pub name: String,
    /// The `Object` uniform's bytes.
    pub uniform: Vec<u8>,
    /// The index buffer sorted by material (three per triangle).
    pub indices: Vec<u32>,
    /// Per triangle slot of [`PackedObject::indices`], the mesh triangle (binding 15).
    pub triangle_order: Vec<u32>,
    /// One draw per material used.
    pub draws: Vec<PackedDraw>,
    /// The grid it reads (its own or a lent one), in [`PackedScene::grids`].
    pub grid: Option<usize>,
    /// Whether it has a tangent buffer (a material of it is normal-mapped).
    pub tangents: bool,
    /// Whether its mesh has vertex colours (binding 16).
    pub colors: bool,
    /// Its APO and atlas.
    pub detail: PackedDetail,
    /// Its surface bake, drawn instead of any grid by the variants of the
    /// `direct_surface` pipeline (those of frames with indirect light).
    pub surface: Option<PackedSurface>,
}

/// An object's surface bake as the GPU holds it (binding 17, `crate::surface`'s
/// "Data layout": per vertex `slabs` slabs of four f16 coefficients, two
/// words a slab, vertex after vertex in the order of the object's vertex
/// buffer).
#[derive(Clone, Debug)]
pub struct PackedSurface {
    /// The basis its coefficients are in.
    pub basis: Basis,
    /// Vertices (the mesh's).
    pub vertex_count: usize,
    /// Slabs per vertex.
    pub slabs: u32,
    /// The buffer's words: `2 · slabs · vertex_count`.
    pub words: Vec<u32>,
}

/// A grid as the GPU holds it ([`crate::grid`]'s "GPU layout").
#[derive(Clone, Debug)]
pub struct PackedGrid {
    /// The object it belongs to.
    pub object: String,
    /// The basis its texels hold.
    pub basis: Basis,
    /// 3D or 2D.
    pub kind: GridKind,
    /// The `Grid` uniform's bytes.
    pub uniform: Vec<u8>,
    /// Texture size `[width, height, depth]` (`Rgba32Uint`).
    pub extent: [u32; 3],
    /// Its texels, four words each, layer-major.
    pub texels: Vec<u32>,
    /// The override constants `grid.wgsl` reads it with (`GRID_BASIS`,
    /// `GRID_PLANAR`, `GRID_EXTRAPOLATE`), for its compute twin.
    pub constants: [(&'static str, f64); 3],
}

/// A scene's static GPU data, packed as the renderer uploads it.
#[derive(Clone, Debug)]
pub struct PackedScene {
    /// The `Light` array (at least one element: a storage binding is never empty).
    pub lights: Vec<u8>,
    /// Valid lights in it (`Frame.light_count`).
    pub light_count: u32,
    /// Area-light triangle corners (`vec4` each, at least one).
    pub area_triangles: Vec<u8>,
    /// Area lights drawn per frame.
    pub area_lights: usize,
    /// Shadow layers (0: the 1×1 placeholder is bound and no shadow pass runs).
    pub shadow_layers: u32,
    /// Texels per side of a shadow layer (1 for the placeholder).
    pub shadow_map_size: u32,
    /// The layers' view-projection matrices (64 bytes each, at least one).
    pub shadow_matrices: Vec<u8>,
    /// The shadow pass's views (`ShadowView`, 256 bytes each).
    pub shadow_views: Vec<u8>,
    /// Materials, in scene order.
    pub materials: Vec<PackedMaterial>,
    /// Normal maps derived from bump maps ([`crate::bump`]).
    pub derived_textures: Vec<Texture>,
    /// Objects with triangles, in scene order.
    pub objects: Vec<PackedObject>,
    /// Attached grids.
    pub grids: Vec<PackedGrid>,
    /// Every variant a draw uses.
    pub variants: Vec<Variant>,
    /// What was skipped, as the renderer's report says it.
    pub warnings: Vec<String>,
}

/// The APO and atlas of one object for [`pack_scene`].
#[derive(Clone, Copy, Debug)]
pub struct ObjectDetailRef<'a> {
    /// The object's name.
    pub object: &'a str,
    /// Its APO.
    pub apo: Option<&'a Apo>,
    /// Its atlas (keyed by the scene mesh's triangles).
    pub atlas: Option<&'a Atlas>,
}

/// Packs `scene` (the scene the renderer draws: the simplified one) with
/// `grids` (in the scene's frame, matched to objects by name as
/// [`crate::Renderer::set_grids`] matches them, drawn in `basis` or each
/// grid's default), `surfaces` (in the scene's frame and in the vertex
/// order of each object's mesh in `scene`, as
/// [`crate::Renderer::set_surfaces`] takes them) and `details`, as a
/// [`crate::Renderer`] built with `settings` uploads them. Errors as the
/// renderer's would.
pub fn pack_scene(
    scene: &Scene,
    grids: &[BakedGrid],
    surfaces: &[SurfaceBake],
    details: &[ObjectDetailRef<'_>],
    settings: &RendererSettings,
    basis: Option<Basis>,
) -> Result<PackedScene> {
    let limits = wgpu::Limits::default();
    let grids_emissive = crate::renderer::grids::grids_emissive_direct(grids)?;
    // As `Renderer::emissive_direct`: the grids', else the surface bakes'.
    let emissive = grids_emissive.or(crate::surface::surfaces_emissive_direct(
        grids_emissive,
        surfaces,
    )?);
    let plan = EmitterPlan::new(scene, EmissiveDirect::PerFrame);
    let area = match emissive.unwrap_or(scene.bake.emissive_direct.unwrap_or_default()) {
        EmissiveDirect::PerFrame => plan.lights().to_vec(),
        EmissiveDirect::Baked => Vec::new(),
    };
    let lights = crate::direct::pack_lights(
        &scene.lights,
        &area,
        scene.bounds(),
        &settings.shadows,
        limits.max_texture_array_layers,
    );
    let mut warnings = lights.warnings.clone();
    let (materials, derived_textures) = pack_materials(scene, &mut warnings)?;
    let shadow_layers = lights.matrices.len() as u32;
    let mut out = PackedScene {
        lights: bytes_or_default(&lights.gpu),
        light_count: lights.gpu.len() as u32,
        area_triangles: bytes_or_default(&crate::direct::area_triangles(&area)),
        area_lights: area.len(),
        shadow_layers,
        shadow_map_size: if shadow_layers > 0 {
            settings.shadows.map_size
        } else {
            1
        },
        shadow_matrices: if lights.matrices.is_empty() {
            bytemuck::bytes_of(&glam::Mat4::IDENTITY.to_cols_array_2d()).to_vec()
        } else {
            lights
                .matrices
                .iter()
                .flat_map(|m| m.to_cols_array())
                .flat_map(f32::to_le_bytes)
                .collect()
        },
        shadow_views: lights
            .matrices
            .iter()
            .flat_map(|m| {
                let view = GpuShadowView {
                    view_proj: m.to_cols_array_2d(),
                    _pad: [[0.0; 4]; 12],
                };
                bytemuck::bytes_of(&view).to_vec()
            })
            .collect(),
        materials,
        derived_textures,
        objects: Vec::new(),
        grids: Vec::new(),
        variants: Vec::new(),
        warnings,
    };
    let object_grids = pack_grids(scene, grids, basis, &mut out)?;
    let object_surfaces = match_surfaces(scene, surfaces)?;
    for ((object, grid), surface) in scene
        .objects
        .iter()
        .zip(object_grids)
        .zip(object_surfaces)
        .filter(|((o, _), _)| !o.mesh.triangles.is_empty())
    {
        let detail = details.iter().find(|d| d.object == object.name);
        let surface = surface
            .map(|s| pack_surface(object, s, &limits))
            .transpose()?;
        let packed = pack_object(scene, object, grid, surface, detail, &mut out)?;
        out.objects.push(packed);
    }
    if let Some(d) = details
        .iter()
        .find(|d| !scene.objects.iter().any(|o| o.name == d.object))
    {
        return Err(RenderError::Detail {
            object: d.object.to_string(),
            message: "no object of that name in the scene".into(),
        });
    }
    Ok(out)
}

/// Per scene object, its surface bake: matched by name as
/// [`crate::Renderer::set_surfaces`] matches them (an object drawn, one
/// bake at most).
fn match_surfaces<'a>(
    scene: &Scene,
    surfaces: &'a [SurfaceBake],
) -> Result<Vec<Option<&'a SurfaceBake>>> {
    let mut out: Vec<Option<&SurfaceBake>> = vec![None; scene.objects.len()];
    for s in surfaces {
        let bad = |message: String| RenderError::Surface {
            object: s.object.clone(),
            message,
        };
        let Some(o) = scene
            .objects
            .iter()
            .position(|o| o.name == s.object && !o.mesh.triangles.is_empty())
        else {
            let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
            return Err(bad(format!(
                "no object of that name in the scene (objects: {})",
                names.join(", ")
            )));
        };
        if out[o].is_some() {
            return Err(bad("more than one surface bake for this object".into()));
        }
        out[o] = Some(s);
    }
    Ok(out)
}

/// `bake` packed for `object`'s mesh as [`crate::surface::GpuSurface::upload`]
/// packs it, within `limits`' storage binding.
fn pack_surface(
    object: &ivg_scene::Object,
    bake: &SurfaceBake,
    limits: &wgpu::Limits,
) -> Result<PackedSurface> {
    let origin = object.mesh.origin.as_vec3();
    let positions: Vec<Vec3> = object.mesh.positions.iter().map(|&p| p + origin).collect();
    let words = crate::surface::pack(bake, &positions)?;
    let bytes = 4 * words.len() as u64;
    let max = limits.max_storage_buffer_binding_size;
    if bytes > max {
        return Err(RenderError::Surface {
            object: bake.object.clone(),
            message: format!(
                "{bytes} bytes of coefficients: more than WebGPU's default {max}-byte storage binding"
            ),
        });
    }
    Ok(PackedSurface {
        basis: bake.basis,
        vertex_count: bake.vertex_count(),
        slabs: crate::grid::slabs(bake.basis),
        words,
    })
}

fn bytes_or_default<T: bytemuck::Pod + Default>(items: &[T]) -> Vec<u8> {
    if items.is_empty() {
        bytemuck::bytes_of(&T::default()).to_vec()
    } else {
        bytemuck::cast_slice(items).to_vec()
    }
}

fn pack_materials(
    scene: &Scene,
    warnings: &mut Vec<String>,
) -> Result<(Vec<PackedMaterial>, Vec<Texture>)> {
    let mut derived = Vec::new();
    let mut materials = Vec::new();
    let check = |id: usize, m: &ivg_scene::Material| {
        if id < scene.textures.len() {
            Ok(TextureRef::Scene(id))
        } else {
            Err(RenderError::InvalidScene {
                element: format!("material `{}`", m.name),
                message: format!(
                    "texture {id} does not exist (the scene has {})",
                    scene.textures.len()
                ),
            })
        }
    };
    for (index, m) in scene.materials.iter().enumerate() {
        let mut normal_mapped = crate::material::uses_normal_map(m);
        let normal = match m.normal_map {
            None => None,
            Some(n) if n.kind == NormalMapKind::TangentSpace => Some(check(n.texture, m)?),
            Some(n) => {
                let TextureRef::Scene(id) = check(n.texture, m)? else {
                    unreachable!("check returns scene textures")
                };
                match crate::bump::units_per_uv(scene, index) {
                    Some(units) => {
                        let map = crate::bump::normal_map_from_heights(
                            &scene.textures[id],
                            n.scale,
                            units,
                        );
                        derived.push(map);
                        Some(TextureRef::Derived(derived.len() - 1))
                    }
                    None => {
                        warnings.push(format!(
                            "material `{}`: bump map `{}` needs texture coordinates on the \
                             triangles that use it; drawn without",
                            m.name, scene.textures[id].name
                        ));
                        normal_mapped = false;
                        None
                    }
                }
            }
        };
        materials.push(PackedMaterial {
            name: m.name.clone(),
            uniform: bytemuck::bytes_of(&crate::material::material_uniform(m)).to_vec(),
            base_color: m.base_color_texture.map(|id| check(id, m)).transpose()?,
            emission: m.emission_texture.map(|id| check(id, m)).transpose()?,
            normal,
            normal_mapped,
            double_sided: m.double_sided,
        });
    }
    Ok((materials, derived))
}

/// Packs `grids` into `out.grids` and returns, per scene object, the grid
/// it reads (its own or a lent one).
fn pack_grids(
    scene: &Scene,
    grids: &[BakedGrid],
    basis: Option<Basis>,
    out: &mut PackedScene,
) -> Result<Vec<Option<usize>>> {
    let mut own: Vec<Option<usize>> = vec![None; scene.objects.len()];
    for g in grids {
        let name = &g.layout.object;
        let bad = |message: String| RenderError::Grid {
            object: name.clone(),
            message,
        };
        let Some(o) = scene.objects.iter().position(|o| &o.name == name) else {
            return Err(bad("no object of that name in the scene".into()));
        };
        if scene.objects[o].grid.is_none() {
            return Err(bad(
                "the scene gives this object no grid; set one in the scene file".into(),
            ));
        }
        if own[o].is_some() {
            return Err(bad("more than one grid for this object".into()));
        }
        let cpu = CpuGrid::with_basis(g, basis.unwrap_or_else(|| Basis::default_for(g)))?;
        let e = cpu.extent();
        out.grids.push(PackedGrid {
            object: name.clone(),
            basis: cpu.basis,
            kind: cpu.kind,
            uniform: bytemuck::bytes_of(&cpu.params).to_vec(),
            extent: [e.width, e.height, e.depth_or_array_layers],
            texels: cpu.gpu_texels(),
            constants: [
                ("GRID_BASIS", f64::from(crate::grid::basis_code(cpu.basis))),
                ("GRID_PLANAR", f64::from(u8::from(cpu.planar()))),
                ("GRID_EXTRAPOLATE", f64::from(u8::from(cpu.extrapolates()))),
            ],
        });
        own[o] = Some(out.grids.len() - 1);
    }
    if !grids.is_empty()
        && let Some(o) =
            (0..scene.objects.len()).find(|&o| scene.objects[o].grid.is_some() && own[o].is_none())
    {
        return Err(RenderError::Grid {
            object: scene.objects[o].name.clone(),
            message: "the scene asks for a grid and none was given (bake it first?)".into(),
        });
    }
    let objects: Vec<(&str, (Vec3, Vec3))> = scene
        .objects
        .iter()
        .map(|o| {
            let (b, shift) = (o.mesh.bounds(), o.mesh.origin.as_vec3());
            (o.name.as_str(), (b.min + shift, b.max + shift))
        })
        .collect();
    let mut read = own.clone();
    for (o, source) in grid_sources(&objects, grids).into_iter().enumerate() {
        if let GridSource::Borrowed(g) = source {
            let owner = objects
                .iter()
                .position(|(n, _)| *n == grids[g].layout.object);
            read[o] = owner.and_then(|i| own[i]);
        }
    }
    Ok(read)
}

fn pack_object(
    scene: &Scene,
    object: &ivg_scene::Object,
    grid: Option<usize>,
    surface: Option<PackedSurface>,
    detail: Option<&ObjectDetailRef<'_>>,
    out: &mut PackedScene,
) -> Result<PackedObject> {
    let mesh = &object.mesh;
    let invalid = |message: String| RenderError::InvalidScene {
        element: format!("object `{}`", object.name),
        message,
    };
    crate::mesh::validate(mesh, scene.materials.len()).map_err(invalid)?;
    let colors = crate::mesh::vertex_colors(mesh).map_err(invalid)?.is_some();
    let (indices, triangle_order, draws) =
        crate::mesh::sorted_by_material(mesh, scene.materials.len());
    let tangents = draws
        .iter()
        .any(|d| out.materials[d.material].normal_mapped);
    let packed_detail = pack_detail(object, mesh, detail)?;
    let has = |mode: DetailMode| match mode {
        DetailMode::Simplified => true,
        DetailMode::Apo => packed_detail.apo.is_some(),
        DetailMode::Atlas => packed_detail.atlas.is_some(),
    };
    // The pipeline variant's GRID_PLANAR and GRID_EXTRAPOLATE, as
    // `CpuGrid::planar` and `CpuGrid::extrapolates` read them.
    let grid_inputs = grid.map(|g| {
        let g = &out.grids[g];
        let uniform: GpuGrid = bytemuck::pod_read_unaligned(&g.uniform);
        (
            g.basis,
            uniform.resolution[2] == 1.0,
            uniform.axis_n[3] > 0.0,
        )
    });
    let mut packed_draws = Vec::new();
    for d in &draws {
        let m = &out.materials[d.material];
        let mut variants = [[0usize; 3]; 3];
        for (di, detail) in DETAIL_MODES.into_iter().enumerate() {
            let detail = if has(detail) {
                detail
            } else {
                DetailMode::Simplified
            };
            for (li, light) in LIGHT_MODES.into_iter().enumerate() {
                let key = VariantKey::for_draw(
                    DrawInputs {
                        shadows: out.shadow_layers > 0,
                        area_lights: out.area_lights > 0,
                        normal_mapped: m.normal_mapped && tangents,
                        double_sided: m.double_sided,
                        grid: grid_inputs,
                        detail,
                        vertex_colors: colors,
                        surface: surface.as_ref().map(|s| s.basis),
                    },
                    light,
                );
                let variant = Variant::of(key);
                variants[di][li] = match out.variants.iter().position(|v| *v == variant) {
                    Some(i) => i,
                    None => {
                        out.variants.push(variant);
                        out.variants.len() - 1
                    }
                };
            }
        }
        packed_draws.push(PackedDraw {
            material: d.material,
            indices: d.indices.clone(),
            variants,
        });
    }
    let origin = mesh.origin.as_vec3();
    Ok(PackedObject {
        name: object.name.clone(),
        uniform: bytemuck::bytes_of(&GpuObject {
            origin: [origin.x, origin.y, origin.z, 0.0],
        })
        .to_vec(),
        indices,
        triangle_order,
        draws: packed_draws,
        grid,
        tangents,
        colors,
        detail: packed_detail,
        surface,
    })
}

fn pack_detail(
    object: &ivg_scene::Object,
    mesh: &ivg_scene::Mesh,
    detail: Option<&ObjectDetailRef<'_>>,
) -> Result<PackedDetail> {
    let Some(detail) = detail else {
        return Ok(PackedDetail::default());
    };
    let bad = |message: String| RenderError::Detail {
        object: object.name.clone(),
        message,
    };
    let limits = wgpu::Limits::default();
    let mut out = PackedDetail::default();
    if let Some(apo) = detail.apo {
        apo.validate().map_err(&bad)?;
        crate::detail::check_apo_limits(apo.nodes.len(), &limits)?;
        crate::detail_pass::check_apo_fits(apo, crate::mesh::local_bounds(mesh)).map_err(&bad)?;
        out.apo = Some((
            bytemuck::cast_slice(&apo.gpu_uniform()).to_vec(),
            apo.nodes.clone(),
        ));
    }
    if let Some(atlas) = detail.atlas {
        atlas.validate().map_err(&bad)?;
        if atlas.corner_uvs.len() != mesh.triangles.len() {
            return Err(bad(format!(
                "the atlas covers {} triangles, the object's mesh has {} \
                 (built for another mesh or another simplification target?)",
                atlas.corner_uvs.len(),
                mesh.triangles.len()
            )));
        }
        crate::detail::check_atlas_limits(
            atlas.page_size,
            atlas.layers,
            atlas.corner_uvs.len(),
            &limits,
        )?;
        let charts: Vec<GpuAtlasChart> = atlas
            .corner_uvs
            .iter()
            .zip(&atlas.triangle_layers)
            .map(|(&uv, &layer)| GpuAtlasChart { uv, layer, pad: 0 })
            .collect();
        out.atlas = Some((
            atlas.page_size,
            atlas.layers,
            atlas.texels.clone(),
            bytemuck::cast_slice(&charts).to_vec(),
        ));
    }
    Ok(out)
}
