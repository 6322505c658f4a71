//! The direct-light pass: every object drawn once into a linear HDR target,
//! lit by the scene's punctual lights with the formulas of
//! [`ivg_scene::light`] (mirrored in `direct.wgsl`) and their shadow maps.
//!
//! Pipelines are variants of `direct.wgsl` chosen by `VariantKey` and
//! created on first use, so a scene pays only for what it has: shadow lookups
//! only when a light casts a shadow (`HAS_SHADOWS`), area lights only when
//! emitters are drawn per frame (`HAS_AREA_LIGHTS`), the tangent input and
//! normal-map lookup only for normal-mapped materials (`HAS_NORMAL_MAP`,
//! entry point `vs_normal_mapped`), no back-face culling only for
//! double-sided materials, grid lookups only for objects with a grid
//! attached (`HAS_GRIDS`, [`crate::grid`]), APO or atlas lookups only for
//! frames in that [`DetailMode`] and objects that have the structure
//! (`HAS_APO`, `HAS_ATLAS` with entry point `vs_atlas`, [`crate::detail_pass`]),
//! vertex colours only for meshes that have them (`HAS_VERTEX_COLORS`),
//! surface-bake coefficients only for objects drawn from one
//! (`HAS_SURFACE`, entry points `*_surface` and `fs_surface`, the `surface` module).
//!
//! Bind groups: 0 = frame (`GpuFrame`, `GpuLight` array, shadow
//! matrices, shadow array, comparison sampler, area-light triangles), 1 = material, 2 = object,
//! 3 = the object's light inputs: grid and detail (placeholders for what an
//! object lacks, `detail_pass::inputs_layout`), and for surface-baked objects
//! their coefficients (binding 17, a second group-3 layout and pipeline
//! layout made when the first surface bake is attached).

use std::collections::BTreeMap;

use bytemuck::{Pod, Zeroable};
use glam::Mat4;
// wgpu's NDC: y up, depth in [0, 1] (glam's Direct3D convention).
use glam::camera::rh::proj::directx as proj;
use ivg_grid::Basis;
use ivg_scene::{AreaLight, Light, LightKind};

use crate::detail_pass::DetailMode;
use crate::mesh;
use crate::shadow::LightShadow;

/// Format of the HDR target the direct pass writes.
pub(crate) const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Depth format of the direct pass.
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Per-frame uniform, GPU layout v1 (96 bytes; `Frame` in `direct.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct GpuFrame {
    /// World to clip.
    pub view_proj: [[f32; 4]; 4],
    /// Eye position (xyz), w unused.
    pub camera_position: [f32; 4],
    /// Number of valid entries in the light array.
    pub light_count: u32,
    /// Shadow-map texels per side.
    pub shadow_map_size: f32,
    /// Bit 0: direct light (emission, punctual lights); bit 1: indirect (grids).
    pub light_mode: u32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

/// One light, GPU layout v2 (80 bytes; `Light` in `direct.wgsl`). For a
/// punctual light the fields are the scene's [`Light`] fields unchanged,
/// plus the cone cosines and the shadow placement; an area light
/// ([`AreaLight`], kind 3) has its shadow viewpoint as `position`, its
/// radiance as `color` and its triangles in the area-triangle buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuLight {
    /// World position (point, spot).
    pub position: [f32; 3],
    /// 0 point, 1 spot, 2 directional.
    pub kind: u32,
    /// Unit direction the light travels (spot, directional); an area
    /// light's unit normal.
    pub direction: [f32; 3],
    /// Range in scene units, 0 for none.
    pub range: f32,
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Candela (point, spot) or lux (directional).
    pub intensity: f32,
    /// cos(inner cone angle) (spot).
    pub cos_inner: f32,
    /// cos(outer cone angle) (spot).
    pub cos_outer: f32,
    /// First shadow layer, −1 for none.
    pub shadow_layer: i32,
    /// Shadow texel footprint, see [`LightShadow::texel`].
    pub shadow_texel: f32,
    /// Area light: its first triangle in [`area_triangles`].
    pub first_triangle: u32,
    /// Area light: its number of triangles.
    pub triangle_count: u32,
    /// Area light: 1 when it emits from both faces.
    pub two_sided: u32,
    /// Area light: the radius of the disc of its area, which sets the
    /// width of its soft shadows; 0 for the others.
    pub radius: f32,
    /// Near and far planes of its perspective shadow views
    /// ([`LightShadow::depth_range`]).
    pub shadow_depth_range: [f32; 2],
    /// Padding to 16 bytes.
    pub _pad: [u32; 2],
}

impl GpuLight {
    /// The GPU form of `light` with its shadow placement.
    pub fn new(light: &Light, shadow: Option<LightShadow>) -> GpuLight {
        let (kind, cos_inner, cos_outer) = match light.kind {
            LightKind::Point => (0, 1.0, 0.0),
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => (1, inner_cone_angle.cos(), outer_cone_angle.cos()),
            LightKind::Directional => (2, 1.0, 0.0),
        };
        GpuLight {
            position: light.position.to_array(),
            kind,
            direction: light.direction.to_array(),
            range: light.range.filter(|&r| r > 0.0).unwrap_or(0.0),
            color: light.color.to_array(),
            intensity: light.intensity,
            cos_inner,
            cos_outer,
            shadow_layer: shadow.map_or(-1, |s| s.first_layer as i32),
            shadow_texel: shadow.map_or(0.0, |s| s.texel),
            shadow_depth_range: shadow.map_or([0.0; 2], |s| s.depth_range),
            ..GpuLight::default()
        }
    }

    /// The GPU form of `light`, whose triangles start at `first_triangle`
    /// in [`area_triangles`], with the shadow placement of its proxy.
    pub fn area(light: &AreaLight, first_triangle: u32, shadow: Option<LightShadow>) -> GpuLight {
        GpuLight {
            kind: 3,
            first_triangle,
            triangle_count: light.triangles.len() as u32,
            two_sided: u32::from(light.two_sided),
            radius: light.radius(),
            direction: light.normal.to_array(),
            ..GpuLight::new(&light.shadow_proxy(), shadow)
        }
    }
}

/// A scene's lights as the direct pass reads them: the punctual lights,
/// then the area lights, each with its shadow placement, and the shadow
/// layers' view-projection matrices.
#[derive(Clone, Debug, Default)]
pub(crate) struct PackedLights {
    /// Binding 1 of group 0.
    pub gpu: Vec<GpuLight>,
    /// One per shadow layer (binding 2 of group 0, and the shadow pass's views).
    pub matrices: Vec<Mat4>,
    /// Lights left without a shadow.
    pub warnings: Vec<String>,
}

/// Packs `lights` and `area` lights for a scene of world `bounds`
/// ([`crate::shadow::plan`] places their shadows within `max_layers`).
pub(crate) fn pack_lights(
    lights: &[Light],
    area: &[AreaLight],
    bounds: ivg_scene::Aabb,
    settings: &crate::shadow::ShadowSettings,
    max_layers: u32,
) -> PackedLights {
    let casters: Vec<Light> = lights
        .iter()
        .cloned()
        .chain(area.iter().map(AreaLight::shadow_proxy))
        .collect();
    let (shadows, matrices, warnings) = crate::shadow::plan(&casters, bounds, settings, max_layers);
    let mut gpu: Vec<GpuLight> = lights
        .iter()
        .zip(&shadows)
        .map(|(l, s)| GpuLight::new(l, *s))
        .collect();
    let mut first = 0;
    for (a, s) in area.iter().zip(&shadows[lights.len()..]) {
        gpu.push(GpuLight::area(a, first, *s));
        first += a.triangles.len() as u32;
    }
    PackedLights {
        gpu,
        matrices,
        warnings,
    }
}

/// The corners of `lights`' triangles in order, three `[x, y, z, 0]` each
/// (binding 5 of group 0).
pub(crate) fn area_triangles(lights: &[AreaLight]) -> Vec<[f32; 4]> {
    lights
        .iter()
        .flat_map(|l| &l.triangles)
        .flatten()
        .map(|c| c.extend(0.0).to_array())
        .collect()
}

/// Which `direct.wgsl` variant a draw needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct VariantKey {
    /// `HAS_SHADOWS`.
    pub shadows: bool,
    /// `HAS_AREA_LIGHTS`.
    pub area_lights: bool,
    /// `HAS_NORMAL_MAP` (and the tangent vertex buffer).
    pub normal_map: bool,
    /// No back-face culling.
    pub double_sided: bool,
    /// `HAS_GRIDS`: the object has a grid attached.
    pub grid: bool,
    /// `GRID_BASIS`: the basis of its grid (`paper` when it has none).
    pub basis: Basis,
    /// `GRID_PLANAR`: its grid is one vertex deep (2D grids), so a lookup
    /// reads four corners, not eight.
    pub planar: bool,
    /// `GRID_EXTRAPOLATE`: its grid's lookups extrapolate.
    pub extrapolate: bool,
    /// `HAS_APO` / `HAS_ATLAS` (entry point `vs_atlas`); never with `normal_map`.
    pub detail: DetailMode,
    /// `HAS_VERTEX_COLORS`: the mesh has vertex colours (they multiply the albedo).
    pub vertex_colors: bool,
    /// `HAS_SURFACE` with `SURFACE_BASIS`: indirect light from the object's
    /// surface bake in this basis (then `grid` is false).
    pub surface: Option<Basis>,
}

/// What a draw's variant depends on besides the frame's light mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DrawInputs {
    /// The frame has shadow maps (a light casts a shadow).
    pub shadows: bool,
    /// The frame draws area lights.
    pub area_lights: bool,
    /// The draw's material has a normal map and the mesh has tangents.
    pub normal_mapped: bool,
    /// The material is double-sided.
    pub double_sided: bool,
    /// The object's grid (attached or lent): basis, planar, extrapolates.
    pub grid: Option<(Basis, bool, bool)>,
    /// The detail the frame draws this object with (already resolved to
    /// `Simplified` where the object lacks the structure).
    pub detail: DetailMode,
    /// The mesh has vertex colours.
    pub vertex_colors: bool,
    /// The basis of the object's surface bake, if it has one (it replaces
    /// the grid).
    pub surface: Option<Basis>,
}

impl VariantKey {
    /// The variant of a draw with `inputs` in a frame drawing `light`: a
    /// frame without indirect light gets variants without the grid lookup,
    /// one without direct light variants without shadow and area-light
    /// code (a shader skips a branch it cannot prove dead only on some
    /// devices: lavapipe ran the lookup masked, +60% on a direct frame; the
    /// area-light branch doubled frames without area lights).
    pub(crate) fn for_draw(inputs: DrawInputs, light: crate::LightMode) -> VariantKey {
        let indirect = light != crate::LightMode::Direct;
        let direct = light != crate::LightMode::Indirect;
        let surface = inputs.surface.filter(|_| indirect);
        let grid = inputs.grid.filter(|_| indirect && surface.is_none());
        VariantKey {
            shadows: direct && inputs.shadows,
            area_lights: direct && inputs.area_lights,
            normal_map: inputs.normal_mapped && inputs.detail == DetailMode::Simplified,
            double_sided: inputs.double_sided,
            grid: grid.is_some(),
            basis: grid.map_or(Basis::Paper, |g| g.0),
            planar: grid.is_some_and(|g| g.1),
            extrapolate: grid.is_some_and(|g| g.2),
            detail: inputs.detail,
            vertex_colors: inputs.vertex_colors,
            surface,
        }
    }

    /// The override constants that select this variant.
    pub(crate) fn constants(&self) -> [(&'static str, f64); 12] {
        override_constants(*self)
    }

    /// The vertex entry point, and whether it reads the tangent buffer.
    pub(crate) fn vertex_entry(&self) -> (&'static str, bool) {
        let surface = self.surface.is_some();
        if self.detail == DetailMode::Atlas {
            (
                if surface {
                    "vs_atlas_surface"
                } else {
                    "vs_atlas"
                },
                false,
            )
        } else if self.normal_map {
            let entry = if surface {
                "vs_normal_mapped_surface"
            } else {
                "vs_normal_mapped"
            };
            (entry, true)
        } else {
            (
                if surface {
                    "vs_main_surface"
                } else {
                    "vs_main"
                },
                false,
            )
        }
    }

    /// The fragment entry point.
    pub(crate) fn fragment_entry(&self) -> &'static str {
        if self.surface.is_some() {
            "fs_surface"
        } else {
            "fs_main"
        }
    }

    /// A readable name, e.g. `direct[shadows, cull back]`.
    pub fn name(&self) -> String {
        let mut parts = Vec::new();
        if self.shadows {
            parts.push("shadows");
        }
        if self.area_lights {
            parts.push("area lights");
        }
        if self.normal_map {
            parts.push("normal map");
        }
        let grid = format!(
            "grid {}{}{}",
            self.basis,
            if self.planar { " 2D" } else { "" },
            if self.extrapolate {
                ", extrapolated"
            } else {
                ""
            }
        );
        if self.grid {
            parts.push(&grid);
        }
        let surface = self.surface.map(|b| format!("surface {b}"));
        if let Some(surface) = &surface {
            parts.push(surface);
        }
        if self.detail != DetailMode::Simplified {
            parts.push(self.detail.label());
        }
        if self.vertex_colors {
            parts.push("vertex colours");
        }
        parts.push(if self.double_sided {
            "double-sided"
        } else {
            "cull back"
        });
        format!("direct[{}]", parts.join(", "))
    }
}

/// The frame bind group layout (group 0).
pub(crate) fn frame_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ivg frame"),
        entries: &frame_layout_entries(),
    })
}

/// The entries of [`frame_layout`] (also described by [`crate::interface`]).
pub(crate) fn frame_layout_entries() -> [wgpu::BindGroupLayoutEntry; 6] {
    let storage = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    [
        wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<GpuFrame>() as u64),
            },
            count: None,
        },
        storage(1),
        storage(2),
        wgpu::BindGroupLayoutEntry {
            binding: 3,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Depth,
                view_dimension: wgpu::TextureViewDimension::D2Array,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 4,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
            count: None,
        },
        storage(5),
    ]
}

/// How a direct pipeline uses the depth buffer. A frame either draws once
/// with [`DepthUse::Shade`], or first lays down depth with
/// [`DepthUse::Prepass`] (no fragment stage) and then shades with
/// [`DepthUse::AfterPrepass`], so that each pixel is shaded once: the same
/// vertex entry point computes the same positions in both passes, and the
/// `LessEqual` test keeps exactly the nearest surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum DepthUse {
    /// `Less`, depth written: a frame without a pre-pass.
    Shade,
    /// Depth only, `Less`, depth written.
    Prepass,
    /// `LessEqual` against the pre-pass's depth, not written.
    AfterPrepass,
}

/// The `direct.wgsl` module and the pipelines created from it so far.
#[derive(Debug)]
pub(crate) struct DirectPipelines {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    /// Groups 0..2, for the surface variants' pipeline layout.
    groups: [wgpu::BindGroupLayout; 3],
    /// Group 3 with binding 17 and the pipeline layout of the surface
    /// variants, made when the first surface bake is attached.
    surface: Option<(wgpu::BindGroupLayout, wgpu::PipelineLayout)>,
    pipelines: BTreeMap<VariantKey, wgpu::RenderPipeline>,
    /// Pre-pass and after-pre-pass pipelines, created when a frame asks.
    prepass: BTreeMap<(VariantKey, DepthUse), wgpu::RenderPipeline>,
}

impl DirectPipelines {
    /// Compiles `direct.wgsl`; pipelines follow on demand.
    pub fn new(device: &wgpu::Device, layouts: [&wgpu::BindGroupLayout; 4]) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("direct.wgsl"),
            source: wgpu::ShaderSource::Wgsl(ivg_shaders::DIRECT.into()),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ivg direct"),
            bind_group_layouts: &[
                Some(layouts[0]),
                Some(layouts[1]),
                Some(layouts[2]),
                Some(layouts[3]),
            ],
            immediate_size: 0,
        });
        DirectPipelines {
            module,
            layout,
            groups: [layouts[0].clone(), layouts[1].clone(), layouts[2].clone()],
            surface: None,
            pipelines: BTreeMap::new(),
            prepass: BTreeMap::new(),
        }
    }

    /// The group-3 layout of surface-baked objects (the inputs and binding
    /// 17), created with the surface variants' pipeline layout on first use.
    pub fn surface_inputs_layout(&mut self, device: &wgpu::Device) -> &wgpu::BindGroupLayout {
        let groups = &self.groups;
        &self
            .surface
            .get_or_insert_with(|| {
                let inputs = crate::detail_pass::surface_inputs_layout(device);
                let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("ivg direct surface"),
                    bind_group_layouts: &[
                        Some(&groups[0]),
                        Some(&groups[1]),
                        Some(&groups[2]),
                        Some(&inputs),
                    ],
                    immediate_size: 0,
                });
                (inputs, layout)
            })
            .0
    }

    /// The pipeline layout of `key`'s variant.
    fn layout_for(&mut self, device: &wgpu::Device, key: VariantKey) -> wgpu::PipelineLayout {
        if key.surface.is_some() {
            self.surface_inputs_layout(device);
            if let Some((_, layout)) = &self.surface {
                return layout.clone();
            }
        }
        self.layout.clone()
    }

    /// The variants created so far.
    pub fn variants(&self) -> impl Iterator<Item = &VariantKey> {
        self.pipelines.keys()
    }

    /// The pipeline of `key`, if [`DirectPipelines::prepare`] created it.
    pub fn get(&self, key: VariantKey) -> Option<&wgpu::RenderPipeline> {
        self.pipelines.get(&key)
    }

    /// The pipeline of `key` for a depth use, if prepared.
    pub(crate) fn get_for(
        &self,
        key: VariantKey,
        depth: DepthUse,
    ) -> Option<&wgpu::RenderPipeline> {
        match depth {
            DepthUse::Shade => self.get(key),
            _ => self.prepass.get(&(key, depth)),
        }
    }

    /// Creates the pipeline of `key` unless it exists.
    pub fn prepare(&mut self, device: &wgpu::Device, key: VariantKey) {
        if self.pipelines.contains_key(&key) {
            return;
        }
        let layout = self.layout_for(device, key);
        let pipeline = create_pipeline(device, &self.module, &layout, key, DepthUse::Shade);
        self.pipelines.insert(key, pipeline);
    }

    /// Creates the pre-pass and after-pre-pass pipelines of `key` unless they exist.
    pub(crate) fn prepare_prepass(&mut self, device: &wgpu::Device, key: VariantKey) {
        if self.prepass.contains_key(&(key, DepthUse::Prepass)) {
            return;
        }
        let layout = self.layout_for(device, key);
        for depth in [DepthUse::Prepass, DepthUse::AfterPrepass] {
            let pipeline = create_pipeline(device, &self.module, &layout, key, depth);
            self.prepass.insert((key, depth), pipeline);
        }
    }
}

/// The pipeline of variant `key` drawing with `depth`.
fn create_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    key: VariantKey,
    depth: DepthUse,
) -> wgpu::RenderPipeline {
    let constants = override_constants(key);
    let options = wgpu::PipelineCompilationOptions {
        constants: &constants,
        ..Default::default()
    };
    let main = mesh::vertex_layout(&mesh::VERTEX_ATTRIBUTES);
    let with_tangents = [Some(main.clone()), Some(mesh::tangent_layout())];
    let plain = [Some(main)];
    let (entry_point, buffers): (_, &[Option<wgpu::VertexBufferLayout<'_>>]) =
        match key.vertex_entry() {
            (entry, _) if key.detail == DetailMode::Atlas => (entry, &[]),
            (entry, true) => (entry, &with_tangents),
            (entry, false) => (entry, &plain),
        };
    let label = pipeline_label(key, depth);
    let targets = [Some(wgpu::ColorTargetState {
        format: HDR_FORMAT,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(entry_point),
            compilation_options: options.clone(),
            buffers,
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: if key.double_sided {
                None
            } else {
                Some(wgpu::Face::Back)
            },
            ..Default::default()
        },
        depth_stencil: Some(depth_state(depth)),
        multisample: Default::default(),
        fragment: (depth != DepthUse::Prepass).then_some(wgpu::FragmentState {
            module,
            entry_point: Some(key.fragment_entry()),
            compilation_options: options,
            targets: &targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The override constants of `direct.wgsl` that select variant `key`.
fn override_constants(key: VariantKey) -> [(&'static str, f64); 12] {
    let surface = key.surface.map_or(3, crate::grid::basis_code);
    [
        ("HAS_SHADOWS", f64::from(u8::from(key.shadows))),
        ("HAS_AREA_LIGHTS", f64::from(u8::from(key.area_lights))),
        ("HAS_NORMAL_MAP", f64::from(u8::from(key.normal_map))),
        ("HAS_GRIDS", f64::from(u8::from(key.grid))),
        ("GRID_BASIS", f64::from(crate::grid::basis_code(key.basis))),
        ("GRID_PLANAR", f64::from(u8::from(key.planar))),
        ("GRID_EXTRAPOLATE", f64::from(u8::from(key.extrapolate))),
        (
            "HAS_APO",
            f64::from(u8::from(key.detail == DetailMode::Apo)),
        ),
        (
            "HAS_ATLAS",
            f64::from(u8::from(key.detail == DetailMode::Atlas)),
        ),
        ("HAS_VERTEX_COLORS", f64::from(u8::from(key.vertex_colors))),
        ("HAS_SURFACE", f64::from(u8::from(key.surface.is_some()))),
        ("SURFACE_BASIS", f64::from(surface)),
    ]
}

/// The label of the pipeline of `key` drawing with `depth`.
fn pipeline_label(key: VariantKey, depth: DepthUse) -> String {
    match depth {
        DepthUse::Shade => key.name(),
        DepthUse::Prepass => format!("{} depth pre-pass", key.name()),
        DepthUse::AfterPrepass => format!("{} after pre-pass", key.name()),
    }
}

/// The depth test of `depth`: `Less` and written, or `LessEqual` and
/// read only after the pre-pass.
fn depth_state(depth: DepthUse) -> wgpu::DepthStencilState {
    let (depth_write, compare) = match depth {
        DepthUse::Shade | DepthUse::Prepass => (true, wgpu::CompareFunction::Less),
        DepthUse::AfterPrepass => (false, wgpu::CompareFunction::LessEqual),
    };
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(depth_write),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// Camera view-projection for a target of `aspect` (width / height):
/// right-handed, depth in [0, 1], infinite far plane when the camera has none.
pub fn camera_view_proj(camera: &ivg_scene::Camera, aspect: f32) -> Mat4 {
    let near = camera.znear.max(1e-5);
    let projection = match camera.zfar {
        Some(far) if far > near => proj::perspective(camera.yfov, aspect, near, far),
        _ => proj::perspective_infinite(camera.yfov, aspect, near),
    };
    projection * camera.view_matrix()
}
