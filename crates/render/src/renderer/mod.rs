//! [`Renderer`]: a scene uploaded to a device, drawn into any texture view.
//!
//! This file holds the renderer's settings, its state and its build; the
//! other files each add one concern to it: `grids.rs` (attaching grids and
//! detail), `surfaces.rs` (attaching surface bakes), `frame.rs` (drawing a frame) and `resources.rs` (the GPU
//! resources the build makes).

mod frame;
pub(crate) mod grids;
mod resources;
mod surfaces;

use resources::{FrameResources, frame_bind_group, storage_buffer, upload_meshes};

use glam::Vec3;
use ivg_grid::{Basis, GridKind};
use ivg_scene::{Aabb, AreaLight, EmissiveDirect, EmitterPlan, Light, Scene};

use crate::detail_pass::{self, DetailMode, Dummies, ObjectDetail};
use crate::direct::{self, DirectPipelines};
use crate::error::Result;
use crate::grid::{CpuGrid, GridTexture};
use crate::material::{self, GpuMaterials};
use crate::mesh::{self, GpuMesh};
use crate::shadow::{ShadowMaps, ShadowPipeline, ShadowSettings};
use crate::tonemap::{AutoExposure, ToneMap, Tonemap, TonemapBindGroups};

/// What a renderer is built with (fixed for its lifetime).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RendererSettings {
    /// Shadow maps.
    pub shadows: ShadowSettings,
}

/// Which light a frame draws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightMode {
    /// Emission, punctual lights and area lights only.
    Direct,
    /// Indirect light from the grids only (black where an object has no grid).
    Indirect,
    /// Both (the default).
    #[default]
    Both,
}

impl LightMode {
    /// `Frame.light_mode` bits of `direct.wgsl`.
    pub(crate) fn bits(self) -> u32 {
        match self {
            LightMode::Direct => 1,
            LightMode::Indirect => 2,
            LightMode::Both => 3,
        }
    }
}

/// Per-frame choices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Linear multiplier on the HDR radiance before tone mapping (1 = none);
    /// with `auto_exposure`, a multiplier on the measured exposure.
    pub exposure: f32,
    /// Measure the exposure from the frame ([`crate::tonemap`]); `None`:
    /// `exposure` alone.
    pub auto_exposure: Option<AutoExposure>,
    /// Tone-mapping operator.
    pub tone_map: ToneMap,
    /// Radiance where no geometry is drawn (linear RGB), in a scene without
    /// an environment map (a map is drawn there instead).
    pub background: Vec3,
    /// Direct, indirect (grids) or both.
    pub light: LightMode,
    /// Interpolated normals, or detail normals from each object's APO or
    /// atlas where it has one ([`Renderer::set_detail`]).
    pub detail: DetailMode,
}

impl Default for RenderOptions {
    /// Exposure 1, ACES fit, black background, direct and indirect light.
    fn default() -> Self {
        RenderOptions {
            exposure: 1.0,
            auto_exposure: None,
            tone_map: ToneMap::AcesFitted,
            background: Vec3::ZERO,
            light: LightMode::Both,
            detail: DetailMode::Simplified,
        }
    }
}

impl RenderOptions {
    /// Identity display transform: exposure 1, no tone map. On a float
    /// target this reads back the linear HDR radiance.
    pub const fn linear() -> Self {
        RenderOptions {
            exposure: 1.0,
            auto_exposure: None,
            tone_map: ToneMap::None,
            background: Vec3::ZERO,
            light: LightMode::Both,
            detail: DetailMode::Simplified,
        }
    }
}

/// Where a frame goes: any 2D colour view of one of the formats
/// `tonemap::encoding` accepts.
#[derive(Clone, Copy, Debug)]
pub struct RenderTarget<'a> {
    /// The view drawn into.
    pub view: &'a wgpu::TextureView,
    /// Its format.
    pub format: wgpu::TextureFormat,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// Where a target lies in a larger frame, for tiled captures
/// ([`Renderer::render_tile`]): the tile's origin in the frame's pixels
/// (from the top left) and the frame's size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameTile {
    /// Column of the tile's first pixel.
    pub x: u32,
    /// Row of the tile's first pixel.
    pub y: u32,
    /// The whole frame's width in pixels.
    pub frame_width: u32,
    /// The whole frame's height in pixels.
    pub frame_height: u32,
}

/// What the renderer created and ran.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderReport {
    /// Passes of the last frame, in order, e.g. `shadow (6 layers of 1024²)`.
    pub passes: Vec<String>,
    /// Pipeline variants created so far, e.g. `direct[shadows, cull back]`.
    pub variants: Vec<String>,
    /// Bytes of GPU memory in meshes, textures and shadow maps.
    pub gpu_bytes: u64,
    /// Things in the scene the renderer skipped.
    pub warnings: Vec<String>,
}

#[derive(Debug)]
struct Targets {
    width: u32,
    height: u32,
    hdr_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    tonemap_bind_groups: TonemapBindGroups,
}

/// A scene on the GPU, ready to draw from any camera.
#[derive(Debug)]
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    settings: RendererSettings,
    object_layout: wgpu::BindGroupLayout,
    frame_layout: wgpu::BindGroupLayout,
    meshes: Vec<GpuMesh>,
    materials: GpuMaterials,
    lights: Vec<Light>,
    /// The scene's emitters as area lights, drawn when the attached grids
    /// (or, with none, the scene) leave their direct light to the renderer.
    area_plan: EmitterPlan,
    /// The scene's `[bake] emissive_direct`, for frames without grids.
    scene_emissive_direct: EmissiveDirect,
    /// What the attached grids hold (`None`: no grids attached).
    grids_emissive_direct: Option<EmissiveDirect>,
    /// Punctual lights and area lights on the GPU.
    gpu_light_count: u32,
    bounds: Aabb,
    /// The scene's world origin: grid files are moved into its frame.
    scene_origin: glam::DVec3,
    shadow_pipeline: Option<ShadowPipeline>,
    shadow_maps: ShadowMaps,
    shadows_dirty: bool,
    light_warnings: Vec<String>,
    direct: DirectPipelines,
    frame_buffer: wgpu::Buffer,
    light_buffer: wgpu::Buffer,
    area_triangle_buffer: wgpu::Buffer,
    shadow_sampler: wgpu::Sampler,
    frame_bind_group: wgpu::BindGroup,
    tonemap: Tonemap,
    tonemap_buffer: wgpu::Buffer,
    targets: Option<Targets>,
    /// The tile of a larger frame being drawn, if any.
    tile: Option<FrameTile>,
    /// The largest tile edge of captures ([`Renderer::set_capture_tile`]).
    pub(crate) capture_tile: Option<u32>,
    last_passes: Vec<String>,
    /// Group 3: grid and detail ([`detail_pass::inputs_layout`]).
    inputs_layout: wgpu::BindGroupLayout,
    /// Bound for objects without a grid (never sampled: `HAS_GRIDS = false`).
    no_grid: GridTexture,
    /// Bound for what an object's detail lacks.
    dummies: Dummies,
    /// Per mesh: the grid kind its scene object asks for.
    grid_specs: Vec<Option<GridKind>>,
    /// Per mesh: world bounds, to find the grid an object without one reads.
    object_bounds: Vec<(glam::Vec3, glam::Vec3)>,
    /// Per mesh: its attached grid.
    grids: Vec<Option<GridTexture>>,
    /// The basis grids are uploaded in ([`Renderer::set_grid_basis`]);
    /// `None`: [`Basis::default_for`] each grid.
    basis: Option<Basis>,
    /// Per mesh: its APO and atlas.
    details: Vec<ObjectDetail>,
    /// Per mesh: its surface bake, drawn instead of any grid.
    surfaces: Vec<Option<crate::surface::GpuSurface>>,
    /// What the attached surface bakes hold of the emitters' direct light
    /// (`None`: none attached).
    surfaces_emissive_direct: Option<EmissiveDirect>,
    /// Per mesh: its group-3 bind group (grid + detail) for the variants
    /// without a surface bake.
    inputs: Vec<wgpu::BindGroup>,
    /// Per surface-baked mesh: its group-3 bind group with binding 17, for
    /// the `*_surface` variants (frames with indirect light; a direct-only
    /// frame draws the object with `inputs`, whose layout its pipeline has).
    surface_inputs: Vec<Option<wgpu::BindGroup>>,
    /// Objects the last frame drew without the detail it asked for.
    detail_fallbacks: Vec<String>,
    /// Timestamps around each frame, once [`Renderer::enable_gpu_timer`] ran.
    timer: Option<crate::gpu_timer::GpuTimer>,
    /// Whether frames lay down depth first ([`Renderer::set_depth_prepass`]).
    depth_prepass: bool,
    /// Whether the last frame had a pre-pass (for its timestamps).
    last_prepass: bool,
    /// The environment map drawn where no geometry is, when the scene has one.
    sky: Option<crate::sky::Sky>,
}

impl Renderer {
    /// Uploads `scene` (meshes, materials, textures, lights) to `device`.
    /// Shadow and normal-map resources are created only if the scene needs
    /// them. wgpu validation errors come back as [`RenderError::Wgpu`](crate::RenderError::Wgpu).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        settings: RendererSettings,
    ) -> Result<Renderer> {
        crate::gpu::checked(device, "uploading the scene", || {
            Self::build(device, queue, scene, settings)
        })
    }

    fn build(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        settings: RendererSettings,
    ) -> Result<Renderer> {
        let object_layout = mesh::object_layout(device);
        let material_layout = material::material_layout(device);
        let frame_layout = direct::frame_layout(device);
        let materials = material::upload(device, queue, &material_layout, scene)?;
        let (meshes, grid_specs, object_bounds) =
            upload_meshes(device, &object_layout, scene, &materials)?;
        let inputs_layout = detail_pass::inputs_layout(device);
        let no_grid = GridTexture::upload(device, queue, &CpuGrid::placeholder())?;
        let dummies = Dummies::new(device);
        let details: Vec<ObjectDetail> = meshes.iter().map(|_| ObjectDetail::default()).collect();
        let inputs = meshes
            .iter()
            .zip(&details)
            .map(|(m, d)| {
                let grid = (no_grid.entries(), None);
                detail_pass::inputs_bind_group(device, &inputs_layout, m, grid, d, &dummies)
            })
            .collect();
        let layouts = [
            &frame_layout,
            &material_layout,
            &object_layout,
            &inputs_layout,
        ];
        let direct = DirectPipelines::new(device, layouts);
        let frame = FrameResources::new(device, &frame_layout);
        let mut renderer = Renderer {
            device: device.clone(),
            queue: queue.clone(),
            settings,
            object_layout,
            frame_layout,
            meshes,
            materials,
            lights: Vec::new(),
            area_plan: EmitterPlan::new(scene, EmissiveDirect::PerFrame),
            scene_emissive_direct: scene.bake.emissive_direct.unwrap_or_default(),
            grids_emissive_direct: None,
            gpu_light_count: 0,
            bounds: scene.bounds(),
            scene_origin: scene.origin,
            shadow_pipeline: None,
            shadow_maps: frame.shadow_maps,
            shadows_dirty: false,
            light_warnings: Vec::new(),
            direct,
            frame_buffer: frame.frame_buffer,
            light_buffer: frame.light_buffer,
            area_triangle_buffer: frame.area_triangle_buffer,
            shadow_sampler: frame.shadow_sampler,
            frame_bind_group: frame.frame_bind_group,
            tonemap: Tonemap::new(device),
            tonemap_buffer: frame.tonemap_buffer,
            targets: None,
            tile: None,
            capture_tile: None,
            last_passes: Vec::new(),
            inputs_layout,
            no_grid,
            dummies,
            grids: (0..grid_specs.len()).map(|_| None).collect(),
            basis: None,
            grid_specs,
            object_bounds,
            surfaces: (0..details.len()).map(|_| None).collect(),
            surfaces_emissive_direct: None,
            surface_inputs: (0..details.len()).map(|_| None).collect(),
            details,
            inputs,
            detail_fallbacks: Vec::new(),
            timer: None,
            depth_prepass: true,
            last_prepass: false,
            sky: scene
                .bake
                .environment_map
                .as_ref()
                .map(|map| crate::sky::Sky::new(device, queue, map)),
        };
        renderer.set_lights(&scene.lights);
        Ok(renderer)
    }

    /// Replaces the punctual lights (the viewer's light editor); the area
    /// lights stay. Shadow maps are re-rendered on the next frame, and only
    /// then.
    pub fn set_lights(&mut self, lights: &[Light]) {
        let max_layers = self.device.limits().max_texture_array_layers;
        let area = self.area_lights().to_vec();
        let direct::PackedLights {
            gpu,
            matrices,
            warnings,
        } = direct::pack_lights(
            lights,
            &area,
            self.bounds,
            &self.settings.shadows,
            max_layers,
        );
        if !matrices.is_empty() && self.shadow_pipeline.is_none() {
            self.shadow_pipeline = Some(ShadowPipeline::new(
                &self.device,
                &self.object_layout,
                &self.settings.shadows,
            ));
        }
        self.shadow_maps = ShadowMaps::new(
            &self.device,
            self.shadow_pipeline.as_ref(),
            &matrices,
            self.settings.shadows.map_size,
        );
        self.gpu_light_count = gpu.len() as u32;
        self.light_buffer = storage_buffer(&self.device, "ivg lights", &gpu);
        self.area_triangle_buffer = storage_buffer(
            &self.device,
            "ivg area triangles",
            &direct::area_triangles(&area),
        );
        self.frame_bind_group = frame_bind_group(
            &self.device,
            &self.frame_layout,
            &self.frame_buffer,
            [&self.light_buffer, &self.area_triangle_buffer],
            &self.shadow_maps,
            &self.shadow_sampler,
        );
        self.lights = lights.to_vec();
        self.light_warnings = warnings;
        self.shadows_dirty = !self.shadow_maps.placeholder;
    }

    /// Whether every following frame draws a depth-only pre-pass of all
    /// objects before the direct pass, which then shades only the nearest
    /// surface of each pixel (`DepthUse`): fewer fragments shaded, every
    /// vertex processed twice. On by default: with about two fragments per
    /// pixel in the heritage rooms it saved a median 17% of the frame on
    /// lavapipe (0.62–1.02× over six runs); `ivg bench render --prepass`
    /// times both ways side by side. It changes a pixel only where two
    /// surfaces have exactly the same depth, which of them is drawn (2 of
    /// the 640,000 pixels of the built-in room at 800×800).
    pub fn set_depth_prepass(&mut self, on: bool) {
        self.depth_prepass = on;
    }

    /// Whether frames draw the depth pre-pass ([`Renderer::set_depth_prepass`]).
    pub fn depth_prepass(&self) -> bool {
        self.depth_prepass
    }

    /// GPU milliseconds of the last frame and of each pass, and the direct
    /// pass's fragment count where the device has statistics queries
    /// ([`crate::gpu_timer::GpuTimer::read`]); `None` without
    /// [`Renderer::enable_gpu_timer`].
    pub(crate) fn gpu_frame(&self) -> Option<Result<crate::gpu_timer::GpuFrame>> {
        self.timer
            .as_ref()
            .map(|t| t.read(&self.device, &self.queue, self.last_prepass))
    }

    /// Triangles drawn per frame.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangle_order.len()).sum()
    }

    /// The world origin of the scene this renderer draws (survey frame):
    /// what grid folders are read into ([`ivg_grid::read_grid_folder`]).
    pub fn scene_origin(&self) -> glam::DVec3 {
        self.scene_origin
    }

    /// The names of the objects drawn, in scene order.
    pub fn object_names(&self) -> Vec<&str> {
        self.meshes.iter().map(|m| m.name.as_str()).collect()
    }

    /// Names of the objects with a grid attached.
    pub fn grid_objects(&self) -> Vec<&str> {
        self.meshes
            .iter()
            .zip(&self.grids)
            .filter(|(_, g)| g.is_some())
            .map(|(m, _)| m.name.as_str())
            .collect()
    }

    /// The punctual lights being drawn.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// The area lights being drawn: the scene's emitters when the attached
    /// grids (or surface bakes; with none attached, the scene's `[bake] emissive_direct`)
    /// leave their direct light to the renderer and they qualify
    /// ([`ivg_scene::area_light`]); none otherwise.
    pub fn area_lights(&self) -> &[AreaLight] {
        match self
            .grids_emissive_direct
            .or(self.surfaces_emissive_direct)
            .unwrap_or(self.scene_emissive_direct)
        {
            EmissiveDirect::PerFrame => self.area_plan.lights(),
            EmissiveDirect::Baked => &[],
        }
    }

    /// The device this renderer draws with.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// Its queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }
}
