//! Shadow maps for punctual lights.
//!
//! All shadow maps of a frame live in one `Depth32Float` 2D array texture,
//! `map_size²` texels per layer:
//!
//! - a point light takes six layers, one 90° perspective view per cube face in
//!   the order +x, −x, +y, −y, +z, −z; `direct.wgsl` picks the face from the
//!   major axis of the light-to-receiver vector;
//! - a spot light takes one perspective layer covering its outer cone
//!   (field of view `2·outer + 2°`, at most 170°; receivers outside are lit);
//! - a directional light takes one orthographic layer fitted to the scene's
//!   bounds in light space.
//!
//! Biases: the depth pass uses a slope-scaled rasteriser bias
//! ([`ShadowSettings::depth_bias`], [`ShadowSettings::slope_bias`]), and the
//! receiver is pushed along its geometric normal by 1.5 shadow texels of its
//! own footprint (`NORMAL_OFFSET_TEXELS` in `direct.wgsl`) before the lookup,
//! so acne is gone on flat floors and walls at grazing angles while shadows
//! still touch the objects that cast them (peter-panning under 2 texels; see
//! the GPU tests). Filtering is 3×3 PCF over hardware 2×2 comparisons.
//!
//! Only lights with non-zero intensity cast shadows; with none, no shadow
//! texture beyond a 1×1 placeholder is created and no shadow pass runs.

use bytemuck::{Pod, Zeroable};
use glam::camera::rh::proj::directx as proj;
use glam::camera::rh::view;
use glam::{Mat4, Vec3};
use ivg_scene::{Aabb, Light, LightKind};

use crate::mesh::{self, GpuMesh};

/// Shadow-map parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowSettings {
    /// Cast shadows at all.
    pub enabled: bool,
    /// Texels per side of each shadow-map layer.
    pub map_size: u32,
    /// Constant rasteriser depth bias (in units of the depth format's resolution).
    pub depth_bias: i32,
    /// Slope-scaled rasteriser depth bias.
    pub slope_bias: f32,
}

impl ShadowSettings {
    /// 2048² maps: for figures and the viewer.
    pub const fn high() -> Self {
        ShadowSettings {
            enabled: true,
            map_size: 2048,
            depth_bias: 2,
            slope_bias: 2.0,
        }
    }

    /// 512² maps: for tests on software rasterisers.
    pub const fn preview() -> Self {
        ShadowSettings {
            enabled: true,
            map_size: 512,
            depth_bias: 2,
            slope_bias: 2.0,
        }
    }
}

impl Default for ShadowSettings {
    /// 1024² maps.
    fn default() -> Self {
        ShadowSettings {
            map_size: 1024,
            ..ShadowSettings::high()
        }
    }
}

/// One shadow view's uniform, GPU layout v1 (`ShadowView` in `shadow.wgsl`),
/// padded to wgpu's 256-byte dynamic-offset alignment.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct GpuShadowView {
    /// World to light clip space, depth in [0, 1].
    pub view_proj: [[f32; 4]; 4],
    /// Padding to 256 bytes.
    pub _pad: [[f32; 4]; 12],
}

/// Where a light's shadow lives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LightShadow {
    /// First layer in the shadow array.
    pub first_layer: u32,
    /// World size of one texel per unit of depth (perspective) or absolute (directional).
    pub texel: f32,
    /// Near and far planes of a perspective view (depth `d` along the view
    /// axis is stored as `far·(d − near) / (d·(far − near))`); zero for a
    /// directional light's orthographic view.
    pub depth_range: [f32; 2],
}

/// Shadow layers for `lights` over a scene with world `bounds`: one entry per
/// light (`None` when it casts none) and the view-projection matrix of every
/// layer. Lights beyond `max_layers` get no shadow (returned in the warnings).
pub(crate) fn plan(
    lights: &[Light],
    bounds: Aabb,
    settings: &ShadowSettings,
    max_layers: u32,
) -> (Vec<Option<LightShadow>>, Vec<Mat4>, Vec<String>) {
    let mut shadows = Vec::with_capacity(lights.len());
    let mut matrices = Vec::new();
    let mut warnings = Vec::new();
    let fit = SceneFit::new(bounds, settings);
    for light in lights {
        if !settings.enabled || light.intensity <= 0.0 || light.color.max_element() <= 0.0 {
            shadows.push(None);
            continue;
        }
        let layers = if matches!(light.kind, LightKind::Point) {
            6
        } else {
            1
        };
        if matrices.len() as u32 + layers > max_layers {
            warnings.push(format!(
                "light `{}`: no shadow, the {max_layers} shadow-map layers are in use",
                light.name
            ));
            shadows.push(None);
            continue;
        }
        shadows.push(Some(fit.light_layers(light, &mut matrices)));
    }
    (shadows, matrices, warnings)
}

/// The scene box the shadow views are fitted to, and the map resolution.
struct SceneFit {
    /// World bounds (a 2 m cube around the origin for an empty scene).
    bounds: Aabb,
    /// Its eight corners.
    corners: Vec<Vec3>,
    /// Its diagonal, at least 1 mm.
    diagonal: f32,
    /// Texels per side of a layer.
    res: f32,
}

impl SceneFit {
    /// The fit of `bounds` for maps of `settings`.
    fn new(bounds: Aabb, settings: &ShadowSettings) -> SceneFit {
        let res = settings.map_size.max(1) as f32;
        let bounds = if bounds.is_empty() {
            Aabb {
                min: Vec3::splat(-1.0),
                max: Vec3::splat(1.0),
            }
        } else {
            bounds
        };
        let corners: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 {
                        bounds.min.x
                    } else {
                        bounds.max.x
                    },
                    if i & 2 == 0 {
                        bounds.min.y
                    } else {
                        bounds.max.y
                    },
                    if i & 4 == 0 {
                        bounds.min.z
                    } else {
                        bounds.max.z
                    },
                )
            })
            .collect();
        let diagonal = bounds.size().length().max(1e-3);
        SceneFit {
            bounds,
            corners,
            diagonal,
            res,
        }
    }

    /// The far plane of a perspective view from `from`: just beyond the
    /// farthest corner.
    fn far_of(&self, from: Vec3) -> f32 {
        self.corners
            .iter()
            .map(|c| c.distance(from))
            .fold(0.0f32, f32::max)
            * 1.01
            + 1e-3
    }

    /// Appends the view-projection matrices of `light`'s layers to
    /// `matrices`; returns where its shadow lives.
    fn light_layers(&self, light: &Light, matrices: &mut Vec<Mat4>) -> LightShadow {
        let first_layer = matrices.len() as u32;
        let near = (self.diagonal * 2e-3).max(1e-3);
        let (texel, depth_range) = match light.kind {
            LightKind::Point => {
                let far = self.far_of(light.position).max(2.0 * near);
                let proj = proj::perspective(std::f32::consts::FRAC_PI_2, 1.0, near, far);
                for (dir, up) in cube_face_views() {
                    matrices.push(proj * view::look_to_mat4(light.position, dir, up));
                }
                (2.0 / self.res, [near, far])
            }
            LightKind::Spot {
                outer_cone_angle, ..
            } => {
                let fov = (2.0 * outer_cone_angle + 2f32.to_radians()).min(170f32.to_radians());
                let far = self.far_of(light.position).max(2.0 * near);
                let proj = proj::perspective(fov, 1.0, near, far);
                matrices.push(
                    proj * view::look_to_mat4(
                        light.position,
                        light.direction,
                        any_up(light.direction),
                    ),
                );
                (2.0 * (0.5 * fov).tan() / self.res, [near, far])
            }
            LightKind::Directional => {
                let (matrix, extent) = self.directional_view(light);
                matrices.push(matrix);
                (extent / self.res, [0.0; 2])
            }
        };
        LightShadow {
            first_layer,
            texel,
            depth_range,
        }
    }

    /// The orthographic view of a directional light fitted to the scene box
    /// in light space, and its larger side.
    fn directional_view(&self, light: &Light) -> (Mat4, f32) {
        let diagonal = self.diagonal;
        let dir = light.direction.try_normalize().unwrap_or(Vec3::NEG_Y);
        let centre = self.bounds.center();
        let view = view::look_to_mat4(centre - dir * diagonal, dir, any_up(dir));
        let local = Aabb::from_points(
            &self
                .corners
                .iter()
                .map(|&c| view.transform_point3(c))
                .collect::<Vec<_>>(),
        );
        let margin = diagonal * 1e-3;
        let proj = proj::orthographic(
            local.min.x - margin,
            local.max.x + margin,
            local.min.y - margin,
            local.max.y + margin,
            (-local.max.z - margin).max(0.0),
            -local.min.z + margin,
        );
        let extent = (local.max.x - local.min.x).max(local.max.y - local.min.y) + 2.0 * margin;
        (proj * view, extent)
    }
}

/// Cube-face view directions and up vectors, in the layer order `direct.wgsl` expects.
pub(crate) fn cube_face_views() -> [(Vec3, Vec3); 6] {
    [
        (Vec3::X, Vec3::NEG_Y),
        (Vec3::NEG_X, Vec3::NEG_Y),
        (Vec3::Y, Vec3::Z),
        (Vec3::NEG_Y, Vec3::NEG_Z),
        (Vec3::Z, Vec3::NEG_Y),
        (Vec3::NEG_Z, Vec3::NEG_Y),
    ]
}

fn any_up(dir: Vec3) -> Vec3 {
    if dir.y.abs() < 0.99 { Vec3::Y } else { Vec3::Z }
}

/// The shadow-map texture, its views, and the depth-only pipeline.
#[derive(Debug)]
pub(crate) struct ShadowMaps {
    /// Layers in the array (1 for the placeholder).
    pub layers: u32,
    /// Texels per side.
    pub size: u32,
    /// Whether this is the 1×1 placeholder bound when nothing casts shadows.
    pub placeholder: bool,
    /// The array view sampled by `direct.wgsl`.
    pub array_view: wgpu::TextureView,
    layer_views: Vec<wgpu::TextureView>,
    views_bind_group: Option<wgpu::BindGroup>,
    /// The layer matrices, also bound to the direct pass.
    pub matrices: wgpu::Buffer,
}

/// The entries of the shadow pass's group 0: one layer's [`GpuShadowView`]
/// (64 bytes read at a dynamic offset). Also described by [`crate::interface`].
pub(crate) fn shadow_view_layout_entries() -> [wgpu::BindGroupLayoutEntry; 1] {
    [wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(64),
        },
        count: None,
    }]
}

/// The pipeline and layouts of the shadow pass (created only when needed).
#[derive(Debug)]
pub(crate) struct ShadowPipeline {
    pipeline: wgpu::RenderPipeline,
    view_layout: wgpu::BindGroupLayout,
}

impl ShadowPipeline {
    /// Builds the depth-only pipeline from `shadow.wgsl`.
    pub fn new(
        device: &wgpu::Device,
        object_layout: &wgpu::BindGroupLayout,
        settings: &ShadowSettings,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadow.wgsl"),
            source: wgpu::ShaderSource::Wgsl(ivg_shaders::SHADOW.into()),
        });
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ivg shadow view"),
            entries: &shadow_view_layout_entries(),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ivg shadow"),
            bind_group_layouts: &[Some(&view_layout), Some(object_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ivg shadow"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(mesh::vertex_layout(&mesh::POSITION_ATTRIBUTES))],
            },
            primitive: wgpu::PrimitiveState {
                // Both faces cast: single-sided walls must still block light.
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: wgpu::DepthBiasState {
                    constant: settings.depth_bias,
                    slope_scale: settings.slope_bias,
                    clamp: 0.0,
                },
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        ShadowPipeline {
            pipeline,
            view_layout,
        }
    }
}

impl ShadowMaps {
    /// Allocates `matrices.len()` layers (a 1×1 placeholder when empty) and uploads the matrices.
    pub fn new(
        device: &wgpu::Device,
        pipeline: Option<&ShadowPipeline>,
        matrices: &[Mat4],
        size: u32,
    ) -> Self {
        let placeholder = matrices.is_empty() || pipeline.is_none();
        let (layers, size) = if placeholder {
            (1, 1)
        } else {
            (matrices.len() as u32, size)
        };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("ivg shadow maps"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let array_view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("ivg shadow array"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let layer_views = if placeholder {
            Vec::new()
        } else {
            layer_views(&texture, layers)
        };
        let (views, matrices_buffer) = matrix_buffers(device, matrices);
        let views_bind_group = pipeline
            .filter(|_| !placeholder)
            .map(|p| views_bind_group(device, p, &views));
        ShadowMaps {
            layers,
            size,
            placeholder,
            array_view,
            layer_views,
            views_bind_group,
            matrices: matrices_buffer,
        }
    }

    /// Bytes of the depth array.
    pub fn bytes(&self) -> u64 {
        4 * u64::from(self.size) * u64::from(self.size) * u64::from(self.layers)
    }

    /// Records one depth pass per layer drawing every mesh.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &ShadowPipeline,
        meshes: &[GpuMesh],
    ) {
        let Some(views_bind_group) = &self.views_bind_group else {
            return;
        };
        for (layer, view) in self.layer_views.iter().enumerate() {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("ivg shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&pipeline.pipeline);
            let offset = (layer * std::mem::size_of::<GpuShadowView>()) as u32;
            pass.set_bind_group(0, views_bind_group, &[offset]);
            for mesh in meshes {
                pass.set_bind_group(1, &mesh.bind_group, &[]);
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                if let (Some(first), Some(last)) = (mesh.draws.first(), mesh.draws.last()) {
                    pass.draw_indexed(first.indices.start..last.indices.end, 0, 0..1);
                }
            }
        }
    }
}

/// One 2D view per layer of the shadow array (the depth pass's targets).
fn layer_views(texture: &wgpu::Texture, layers: u32) -> Vec<wgpu::TextureView> {
    (0..layers)
        .map(|layer| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("ivg shadow layer"),
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_array_layer: layer,
                array_layer_count: Some(1),
                ..Default::default()
            })
        })
        .collect()
}

/// The per-layer view uniforms ([`GpuShadowView`], read by the depth pass
/// at dynamic offsets) and the matrices storage buffer the direct pass
/// reads; one zero or identity entry when there are no layers.
fn matrix_buffers(device: &wgpu::Device, matrices: &[Mat4]) -> (wgpu::Buffer, wgpu::Buffer) {
    let mut gpu_views: Vec<GpuShadowView> = matrices
        .iter()
        .map(|m| GpuShadowView {
            view_proj: m.to_cols_array_2d(),
            _pad: [[0.0; 4]; 12],
        })
        .collect();
    if gpu_views.is_empty() {
        gpu_views.push(GpuShadowView::zeroed());
    }
    use wgpu::util::DeviceExt;
    let views = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ivg shadow views"),
        contents: bytemuck::cast_slice(&gpu_views),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let mut plain: Vec<[[f32; 4]; 4]> = matrices.iter().map(Mat4::to_cols_array_2d).collect();
    if plain.is_empty() {
        plain.push(Mat4::IDENTITY.to_cols_array_2d());
    }
    let matrices_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ivg shadow matrices"),
        contents: bytemuck::cast_slice(&plain),
        usage: wgpu::BufferUsages::STORAGE,
    });
    (views, matrices_buffer)
}

/// The depth pass's bind group: 64 bytes of `views` at a dynamic offset.
fn views_bind_group(
    device: &wgpu::Device,
    pipeline: &ShadowPipeline,
    views: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ivg shadow view"),
        layout: &pipeline.view_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: views,
                offset: 0,
                size: wgpu::BufferSize::new(64),
            }),
        }],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(kind: LightKind, position: Vec3, direction: Vec3) -> Light {
        Light {
            name: "l".into(),
            kind,
            color: Vec3::ONE,
            intensity: 1.0,
            range: None,
            position,
            direction,
        }
    }

    fn room() -> Aabb {
        Aabb {
            min: Vec3::new(-3.0, 0.0, -3.0),
            max: Vec3::new(3.0, 3.0, 3.0),
        }
    }

    fn inside(m: Mat4, p: Vec3) -> bool {
        let clip = m * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        clip.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z)
    }

    /// The face direct.wgsl picks for `v` (major axis), as a layer offset.
    fn face(v: Vec3) -> usize {
        let a = v.abs();
        if a.x >= a.y && a.x >= a.z {
            if v.x > 0.0 { 0 } else { 1 }
        } else if a.y >= a.z {
            if v.y > 0.0 { 2 } else { 3 }
        } else if v.z > 0.0 {
            4
        } else {
            5
        }
    }

    #[test]
    fn point_light_faces_cover_the_room_in_the_shader_order() {
        let pos = Vec3::new(0.5, 2.0, -1.0);
        let (shadows, matrices, warnings) = plan(
            &[light(LightKind::Point, pos, Vec3::NEG_Y)],
            room(),
            &ShadowSettings::default(),
            256,
        );
        assert!(warnings.is_empty());
        assert_eq!(matrices.len(), 6);
        assert_eq!(shadows[0].map(|s| s.first_layer), Some(0));
        // Every room point lands inside the face the shader picks for it.
        let mut n = 0;
        for i in 0..11 {
            for j in 0..11 {
                for k in 0..11 {
                    let p =
                        room().min + room().size() * Vec3::new(i as f32, j as f32, k as f32) / 10.0;
                    if p.distance(pos) < 0.05 {
                        continue;
                    }
                    assert!(
                        inside(matrices[face(p - pos)], p),
                        "{p} outside face {}",
                        face(p - pos)
                    );
                    n += 1;
                }
            }
        }
        assert!(n > 1000);
    }

    #[test]
    fn spot_and_directional_maps_cover_what_they_light() {
        let spot = light(
            LightKind::Spot {
                inner_cone_angle: 0.3,
                outer_cone_angle: 0.5,
            },
            Vec3::new(0.0, 2.9, 0.0),
            Vec3::NEG_Y,
        );
        let sun = light(
            LightKind::Directional,
            Vec3::ZERO,
            Vec3::new(0.3, -1.0, 0.2).normalize(),
        );
        let (shadows, matrices, _) = plan(
            &[spot.clone(), sun],
            room(),
            &ShadowSettings::default(),
            256,
        );
        assert_eq!(matrices.len(), 2);
        assert_eq!(shadows[1].map(|s| s.first_layer), Some(1));
        for i in 0..21 {
            for k in 0..21 {
                let p = Vec3::new(-3.0 + 0.3 * i as f32, 0.0, -3.0 + 0.3 * k as f32);
                if spot.incident(p).0.max_element() > 0.0 {
                    assert!(
                        inside(matrices[0], p),
                        "lit floor point {p} outside the spot map"
                    );
                }
                // The fitted directional map holds every point of the bounds.
                assert!(inside(matrices[1], p), "{p} outside the directional map");
                assert!(
                    inside(matrices[1], p + Vec3::Y * 3.0),
                    "{p} + 3y outside the directional map"
                );
            }
        }
    }

    #[test]
    fn dark_lights_and_full_arrays_cast_no_shadow() {
        let mut dark = light(LightKind::Point, Vec3::ONE, Vec3::NEG_Y);
        dark.intensity = 0.0;
        let bright = light(LightKind::Point, Vec3::ONE, Vec3::NEG_Y);
        let (shadows, matrices, warnings) = plan(
            &[dark, bright.clone(), bright],
            room(),
            &ShadowSettings::default(),
            8,
        );
        assert_eq!(shadows[0], None);
        assert!(shadows[1].is_some());
        assert_eq!(
            shadows[2], None,
            "only 8 layers: the second point light gets none"
        );
        assert_eq!(matrices.len(), 6);
        assert_eq!(warnings.len(), 1);
        let off = ShadowSettings {
            enabled: false,
            ..ShadowSettings::default()
        };
        let (shadows, matrices, _) = plan(
            &[light(LightKind::Point, Vec3::ONE, Vec3::Y)],
            room(),
            &off,
            256,
        );
        assert_eq!((shadows, matrices.len()), (vec![None], 0));
    }
}
