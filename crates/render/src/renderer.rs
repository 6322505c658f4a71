//! [`Renderer`]: a scene uploaded to a device, drawn into any texture view.

use glam::Vec3;
use ivg_grid::{BakedGrid, Basis, GridKind, GridSource, grid_sources};
use ivg_scene::{Aabb, AreaLight, Camera, EmissiveDirect, EmitterPlan, GridSpec, Light, Scene};

use crate::detail_pass::{self, DetailMode, Dummies, ObjectDetail};
use crate::direct::{self, DepthUse, DirectPipelines, GpuFrame, GpuLight, VariantKey};
use crate::error::{RenderError, Result};
use crate::grid::{CpuGrid, GridTexture};
use crate::material::{self, GpuMaterials};
use crate::mesh::{self, GpuMesh};
use crate::shadow::{self, ShadowMaps, ShadowPipeline, ShadowSettings};
use crate::tonemap::{AutoExposure, GpuTonemap, ToneMap, Tonemap, TonemapBindGroups};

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
    fn bits(self) -> u32 {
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
    /// Per mesh: its group-3 bind group (grid + detail).
    inputs: Vec<wgpu::BindGroup>,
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
    /// them. wgpu validation errors come back as [`RenderError::Wgpu`].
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
                let grid = no_grid.entries();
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
            last_passes: Vec::new(),
            inputs_layout,
            no_grid,
            dummies,
            grids: (0..grid_specs.len()).map(|_| None).collect(),
            basis: None,
            grid_specs,
            object_bounds,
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
        let casters: Vec<Light> = lights
            .iter()
            .cloned()
            .chain(area.iter().map(AreaLight::shadow_proxy))
            .collect();
        let (shadows, matrices, warnings) =
            shadow::plan(&casters, self.bounds, &self.settings.shadows, max_layers);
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

    /// Attaches baked grids, matched to objects by name, replacing any
    /// attached before. Every object whose scene entry asks for a grid must
    /// get exactly one of the kind it asks for; a grid naming no object, an
    /// object without a grid spec, a second grid for one object, the wrong
    /// kind, a missing grid or data that does not fit is a
    /// [`RenderError::Grid`] and leaves the attached grids unchanged.
    /// Grids are drawn in the basis [`Renderer::grid_basis`] names. An object
    /// whose scene entry asks for no grid reads the smallest 3D grid that
    /// encloses it ([`ivg_grid::enclosing_grid`]), if any, instead of no indirect
    /// light; give it a grid in the scene file for one of its own.
    pub fn set_grids(&mut self, grids: &[BakedGrid]) -> Result<()> {
        let device = self.device.clone();
        crate::gpu::checked(&device, "uploading grids", || self.attach_grids(grids))
    }

    /// Sets the reconstruction basis of the grids attached from now on
    /// (`None`, the start: [`Basis::default_for`] each grid — `paper-fit` for
    /// grids baked as version 2, `paper` for grids of version-1 files); attach
    /// the grids again ([`Renderer::set_grids`]) to redraw those already
    /// attached. A basis a grid has no data for makes `set_grids` an error.
    pub fn set_grid_basis(&mut self, basis: Option<Basis>) {
        self.basis = basis;
    }

    /// The basis asked for, if any.
    pub fn grid_basis(&self) -> Option<Basis> {
        self.basis
    }

    /// The bases of the attached grids, by object name.
    pub fn grid_bases(&self) -> Vec<(&str, Basis)> {
        self.meshes
            .iter()
            .zip(&self.grids)
            .filter_map(|(m, g)| g.as_ref().map(|g| (m.name.as_str(), g.basis)))
            .collect()
    }

    fn attach_grids(&mut self, grids: &[BakedGrid]) -> Result<()> {
        let emissive = grids_emissive_direct(grids)?;
        let mut attached: Vec<Option<GridTexture>> = (0..self.meshes.len()).map(|_| None).collect();
        for g in grids {
            let name = &g.layout.object;
            let bad = |message: String| RenderError::Grid {
                object: name.clone(),
                message,
            };
            let Some(m) = self.meshes.iter().position(|m| &m.name == name) else {
                let names: Vec<&str> = self.meshes.iter().map(|m| m.name.as_str()).collect();
                return Err(bad(format!(
                    "no object of that name in the scene (objects: {})",
                    names.join(", ")
                )));
            };
            let kind_name = |k: GridKind| match k {
                GridKind::Volume => "3D",
                GridKind::Planar => "2D",
            };
            match self.grid_specs[m] {
                None => {
                    return Err(bad(
                        "the scene gives this object no grid; set one in the scene file".into(),
                    ));
                }
                Some(k) if k != g.layout.kind => {
                    return Err(bad(format!(
                        "the scene asks for a {} grid, the file holds a {} grid",
                        kind_name(k),
                        kind_name(g.layout.kind)
                    )));
                }
                Some(_) => {}
            }
            if attached[m].is_some() {
                return Err(bad("more than one grid for this object".into()));
            }
            attached[m] = Some(GridTexture::upload(
                &self.device,
                &self.queue,
                &CpuGrid::with_basis(g, self.basis.unwrap_or_else(|| Basis::default_for(g)))?,
            )?);
        }
        if let Some(m) =
            (0..self.meshes.len()).find(|&m| self.grid_specs[m].is_some() && attached[m].is_none())
        {
            return Err(RenderError::Grid {
                object: self.meshes[m].name.clone(),
                message: "the scene asks for a grid and none was given (bake it first?)".into(),
            });
        }
        self.lend_grids(grids, &mut attached);
        self.grids = attached;
        for m in 0..self.meshes.len() {
            self.rebuild_inputs(m);
        }
        if emissive != self.grids_emissive_direct {
            self.grids_emissive_direct = emissive;
            self.set_lights(&self.lights.clone());
        }
        Ok(())
    }

    /// Objects without a grid of their own read the grid the object→grid
    /// rule lends them ([`ivg_grid::assign`]), sharing its texture.
    fn lend_grids(&self, grids: &[BakedGrid], attached: &mut [Option<GridTexture>]) {
        let objects: Vec<(&str, (glam::Vec3, glam::Vec3))> = self
            .meshes
            .iter()
            .zip(&self.object_bounds)
            .map(|(m, b)| (m.name.as_str(), *b))
            .collect();
        for (m, source) in grid_sources(&objects, grids).into_iter().enumerate() {
            if let GridSource::Borrowed(g) = source {
                let owner = objects
                    .iter()
                    .position(|(n, _)| *n == grids[g].layout.object);
                attached[m] = owner.and_then(|o| attached[o].clone()).map(|mut t| {
                    t.bytes = 0;
                    t
                });
            }
        }
    }

    fn rebuild_inputs(&mut self, m: usize) {
        let grid = self.grids[m].as_ref().unwrap_or(&self.no_grid);
        self.inputs[m] = detail_pass::inputs_bind_group(
            &self.device,
            &self.inputs_layout,
            &self.meshes[m],
            grid.entries(),
            &self.details[m],
            &self.dummies,
        );
    }

    /// Gives object `object` (by name) an APO and/or an atlas for frames in
    /// [`DetailMode::Apo`] / [`DetailMode::Atlas`], replacing what it had
    /// (`None, None` removes both). Both must have been built over this
    /// renderer's mesh of the object (the simplified one): an atlas must
    /// cover exactly its triangles and an APO's cube must be the one around
    /// its bounds, else [`RenderError::Detail`]; an unknown name is one too.
    /// On error the object's detail is unchanged. Objects without the
    /// structure a frame asks for are drawn without detail (interpolated
    /// normals, or their material's normal map).
    pub fn set_detail(
        &mut self,
        object: &str,
        apo: Option<&ivg_apo::Apo>,
        atlas: Option<&ivg_apo::Atlas>,
    ) -> Result<()> {
        let (m, detail) = self.upload_detail(object, apo, atlas)?;
        self.details[m] = detail;
        self.rebuild_inputs(m);
        Ok(())
    }

    fn upload_detail(
        &self,
        object: &str,
        apo: Option<&ivg_apo::Apo>,
        atlas: Option<&ivg_apo::Atlas>,
    ) -> Result<(usize, ObjectDetail)> {
        let Some(m) = self.meshes.iter().position(|m| m.name == object) else {
            let names: Vec<&str> = self.meshes.iter().map(|m| m.name.as_str()).collect();
            return Err(RenderError::Detail {
                object: object.to_string(),
                message: format!(
                    "no object of that name in the scene (objects: {})",
                    names.join(", ")
                ),
            });
        };
        let detail = crate::gpu::checked(&self.device, "uploading detail structures", || {
            ObjectDetail::upload(&self.device, &self.queue, &self.meshes[m], apo, atlas)
        })?;
        Ok((m, detail))
    }

    /// Names of the objects that have the structure `mode` draws with.
    pub fn detail_objects(&self, mode: DetailMode) -> Vec<&str> {
        self.meshes
            .iter()
            .zip(&self.details)
            .filter(|(_, d)| d.has(mode))
            .map(|(m, _)| m.name.as_str())
            .collect()
    }

    /// Writes GPU timestamps around every following frame (read with
    /// [`Renderer::gpu_frame`]); false, and nothing changes,
    /// when the device lacks `TIMESTAMP_QUERY`.
    pub(crate) fn enable_gpu_timer(&mut self) -> bool {
        if self.timer.is_none() {
            self.timer = crate::gpu_timer::GpuTimer::new(&self.device);
        }
        self.timer.is_some()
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
    /// grids (or, with none attached, the scene's `[bake] emissive_direct`)
    /// leave their direct light to the renderer and they qualify
    /// ([`ivg_scene::area_light`]); none otherwise.
    pub fn area_lights(&self) -> &[AreaLight] {
        match self
            .grids_emissive_direct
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

    /// Draws one frame from `camera` into `target` and submits it: the shadow
    /// pass (when lights changed and one casts a shadow), the direct pass
    /// into the HDR target, and the tone-map pass into `target`. The
    /// projection's aspect ratio is the target's.
    pub fn render(
        &mut self,
        target: &RenderTarget<'_>,
        camera: &Camera,
        options: &RenderOptions,
    ) -> Result<()> {
        self.check_target(target)?;
        self.ensure_targets(target.width, target.height);
        self.targets.as_ref().ok_or_else(missing_targets)?;
        self.write_frame_uniforms(target, camera, options);
        let (keys, fallbacks) = self.prepare_variants(options);
        self.tonemap.get(&self.device, target.format)?;

        let mut passes = Vec::new();
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("ivg frame"),
            });
        let targets = self.targets.as_ref().ok_or_else(missing_targets)?;
        self.encode_frame_passes(
            &mut encoder,
            targets,
            &keys,
            options,
            &fallbacks,
            &mut passes,
        );
        if let Some(auto) = options.auto_exposure {
            let groups = &targets.tonemap_bind_groups;
            self.tonemap.encode_auto_exposure(
                &self.device,
                &self.queue,
                &mut encoder,
                groups,
                auto,
            );
            passes.push(format!("exposure (log-average, key {})", auto.key));
        }
        let tonemap_pipeline = self.tonemap.get(&self.device, target.format)?;
        encode_tonemap(
            &mut encoder,
            tonemap_pipeline,
            self.timer.as_ref(),
            target,
            &targets.tonemap_bind_groups.tonemap,
        );
        passes.push(format!(
            "tonemap ({:?}, {:?})",
            options.tone_map, target.format
        ));
        if let Some(t) = &self.timer {
            t.resolve(&mut encoder);
        }
        self.queue.submit([encoder.finish()]);
        self.finish_frame(passes, options.detail, &fallbacks);
        Ok(())
    }

    /// Errors when `target` is empty, larger than the device allows, or of a
    /// format the tone-map pass cannot write.
    fn check_target(&self, target: &RenderTarget<'_>) -> Result<()> {
        let max = self.device.limits().max_texture_dimension_2d;
        if target.width == 0 || target.height == 0 || target.width > max || target.height > max {
            return Err(RenderError::Unsupported(format!(
                "target size {}×{}: expected 1..={max} pixels per side",
                target.width, target.height
            )));
        }
        crate::tonemap::encoding(target.format)?;
        Ok(())
    }

    /// Writes the frame uniforms (camera, light count, light mode) and the
    /// tone-map uniforms of this frame.
    fn write_frame_uniforms(
        &self,
        target: &RenderTarget<'_>,
        camera: &Camera,
        options: &RenderOptions,
    ) {
        let aspect = target.width as f32 / target.height as f32;
        let frame = GpuFrame {
            view_proj: direct::camera_view_proj(camera, aspect).to_cols_array_2d(),
            camera_position: camera.position.extend(1.0).to_array(),
            light_count: self.gpu_light_count,
            shadow_map_size: self.shadow_maps.size as f32,
            light_mode: options.light.bits(),
            _pad: 0,
        };
        self.queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&frame));
        if let Some(sky) = &self.sky {
            sky.write(&self.queue, camera, aspect);
        }
        self.queue.write_buffer(
            &self.tonemap_buffer,
            0,
            bytemuck::bytes_of(&GpuTonemap {
                auto_exposure: u32::from(options.auto_exposure.is_some()),
                ..GpuTonemap::new(options.exposure, options.tone_map)
            }),
        );
    }

    /// The pipeline variant of every draw, in draw order, created where
    /// missing, and the objects that lack the detail `options` asks for.
    fn prepare_variants(&mut self, options: &RenderOptions) -> (Vec<VariantKey>, Vec<String>) {
        // A frame without indirect light gets variants without the grid
        // lookup, one without direct light variants without shadow and
        // area-light code: a shader skips a branch it cannot prove dead only
        // on some devices (lavapipe ran the lookup masked, +60% on a direct
        // frame; the area-light branch doubled frames without area lights).
        let indirect = options.light != LightMode::Direct;
        let direct = options.light != LightMode::Indirect;
        let shadows = direct && !self.shadow_maps.placeholder;
        let area_lights = direct && !self.area_lights().is_empty();
        let mut keys = Vec::new();
        let mut fallbacks = Vec::new();
        for ((mesh, grid), detail) in self.meshes.iter().zip(&self.grids).zip(&self.details) {
            let grid = grid.as_ref().filter(|_| indirect);
            let detail = if detail.has(options.detail) {
                options.detail
            } else {
                if options.detail != DetailMode::Simplified {
                    fallbacks.push(mesh.name.clone());
                }
                DetailMode::Simplified
            };
            for draw in &mesh.draws {
                let m = &self.materials.materials[draw.material];
                let key = VariantKey {
                    shadows,
                    area_lights,
                    normal_map: m.normal_mapped
                        && mesh.tangents.is_some()
                        && detail == DetailMode::Simplified,
                    double_sided: m.double_sided,
                    grid: grid.is_some(),
                    basis: grid.map_or(Basis::Paper, |g| g.basis),
                    planar: grid.is_some_and(|g| g.planar),
                    extrapolate: grid.is_some_and(|g| g.extrapolates),
                    detail,
                    vertex_colors: mesh.colors.is_some(),
                };
                keys.push(key);
                self.direct.prepare(&self.device, key);
                if self.depth_prepass {
                    self.direct.prepare_prepass(&self.device, key);
                }
            }
        }
        (keys, fallbacks)
    }

    /// Records the shadow pass (when due), the depth pre-pass (when on) and
    /// the direct pass into `encoder`, naming each in `passes`.
    fn encode_frame_passes(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        keys: &[VariantKey],
        options: &RenderOptions,
        fallbacks: &[String],
        passes: &mut Vec<String>,
    ) {
        if self.shadows_dirty
            && let Some(pipeline) = &self.shadow_pipeline
        {
            self.shadow_maps.encode(encoder, pipeline, &self.meshes);
            passes.push(format!(
                "shadow ({} layers of {}²)",
                self.shadow_maps.layers, self.shadow_maps.size
            ));
        }
        if self.depth_prepass {
            passes.push(self.encode_prepass(encoder, targets, keys));
        }
        let counts = self.encode_direct(encoder, targets, keys, options.background);
        passes.push(self.direct_line(counts, options, fallbacks));
    }

    /// Records the depth pre-pass; returns its line of the report.
    fn encode_prepass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        keys: &[VariantKey],
    ) -> String {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ivg depth pre-pass"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps(self.timer.as_ref(), crate::gpu_timer::PREPASS_QUERIES),
            ..Default::default()
        });
        let (draws, _, _) = self.encode_draws(&mut pass, keys, DepthUse::Prepass);
        format!("depth pre-pass ({draws} draws)")
    }

    /// Records the direct pass into the HDR target, cleared to `bg`;
    /// returns the counts of [`Renderer::encode_draws`].
    fn encode_direct(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &Targets,
        keys: &[VariantKey],
        bg: Vec3,
    ) -> (usize, usize, usize) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ivg direct"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.hdr_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: f64::from(bg.x),
                        g: f64::from(bg.y),
                        b: f64::from(bg.z),
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: if self.depth_prepass {
                        wgpu::LoadOp::Load
                    } else {
                        wgpu::LoadOp::Clear(1.0)
                    },
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps(self.timer.as_ref(), crate::gpu_timer::DIRECT_QUERIES),
            ..Default::default()
        });
        // Before the statistics: the overdraw they measure is the geometry's.
        if let Some(sky) = &self.sky {
            sky.draw(&mut pass);
        }
        let statistics = self.timer.as_ref().and_then(|t| t.statistics());
        if let Some(set) = statistics {
            pass.begin_pipeline_statistics_query(set, 0);
        }
        let depth = if self.depth_prepass {
            DepthUse::AfterPrepass
        } else {
            DepthUse::Shade
        };
        let counts = self.encode_draws(&mut pass, keys, depth);
        if statistics.is_some() {
            pass.end_pipeline_statistics_query();
        }
        counts
    }

    /// The direct pass's line of the report, from the counts of
    /// [`Renderer::encode_draws`].
    fn direct_line(
        &self,
        (draws, grid_draws, detail_draws): (usize, usize, usize),
        options: &RenderOptions,
        fallbacks: &[String],
    ) -> String {
        let mut line = format!("direct ({draws} draws, {} lights", self.lights.len());
        let area = self.area_lights().len();
        if area > 0 {
            line += &format!(", {area} area lights");
        }
        if grid_draws > 0 {
            line += &format!(", grid indirect on {grid_draws} draws, {:?}", options.light);
        }
        if options.detail != DetailMode::Simplified {
            line += &format!(
                ", {} detail on {detail_draws} draws",
                options.detail.label()
            );
            if !fallbacks.is_empty() {
                line += &format!(", no detail on {}", fallbacks.join(", "));
            }
        }
        line.push(')');
        line
    }

    /// Keeps what the report says of the frame just submitted.
    fn finish_frame(&mut self, passes: Vec<String>, detail: DetailMode, fallbacks: &[String]) {
        self.shadows_dirty = false;
        self.last_prepass = self.depth_prepass;
        self.last_passes = passes;
        self.detail_fallbacks = if fallbacks.is_empty() {
            Vec::new()
        } else {
            vec![format!(
                "{} detail: no {} for {}, drawn without detail (interpolated or normal-mapped normals)",
                detail.label(),
                detail.label(),
                fallbacks.join(", ")
            )]
        };
    }

    /// Draws every object into `pass` with the pipelines of `keys` (one per
    /// draw, in order) for `depth`; returns the draws, those with a grid and
    /// those with detail.
    fn encode_draws(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        keys: &[VariantKey],
        depth: DepthUse,
    ) -> (usize, usize, usize) {
        pass.set_bind_group(0, &self.frame_bind_group, &[]);
        let mut keys = keys.iter();
        let mut draws = 0;
        let mut grid_draws = 0;
        let mut detail_draws = 0;
        for ((mesh, grid), inputs) in self.meshes.iter().zip(&self.grids).zip(&self.inputs) {
            pass.set_bind_group(2, &mesh.bind_group, &[]);
            pass.set_bind_group(3, inputs, &[]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            if let Some(t) = &mesh.tangents {
                pass.set_vertex_buffer(1, t.slice(..));
            }
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            for draw in &mesh.draws {
                let Some(key) = keys.next() else { continue };
                let Some(pipeline) = self.direct.get_for(*key, depth) else {
                    continue;
                };
                pass.set_pipeline(pipeline);
                pass.set_bind_group(1, &self.materials.materials[draw.material].bind_group, &[]);
                if key.detail == DetailMode::Atlas {
                    // vs_atlas pulls vertices through the index buffer itself.
                    pass.draw(draw.indices.clone(), 0..1);
                } else {
                    pass.draw_indexed(draw.indices.clone(), 0, 0..1);
                }
                draws += 1;
                grid_draws += usize::from(grid.is_some());
                detail_draws += usize::from(key.detail != DetailMode::Simplified);
            }
        }
        (draws, grid_draws, detail_draws)
    }

    /// The exposure automatic exposure last measured (waits for the GPU);
    /// `exposure` is 0 before any frame with automatic exposure.
    pub fn measured_exposure(&self) -> Result<crate::tonemap::ExposureState> {
        self.tonemap.read_exposure(&self.device, &self.queue)
    }

    /// Passes of the last frame, variants created, memory and warnings.
    pub fn report(&self) -> RenderReport {
        let mut variants: Vec<String> = Vec::new();
        if self.shadow_pipeline.is_some() {
            variants.push("shadow[depth only]".into());
        }
        variants.extend(self.direct.variants().map(VariantKey::name));
        variants.extend(self.tonemap.variants().cloned());
        let mut warnings = self.materials.warnings.clone();
        warnings.extend(self.light_warnings.iter().cloned());
        warnings.extend(self.detail_fallbacks.iter().cloned());
        RenderReport {
            passes: self.last_passes.clone(),
            variants,
            gpu_bytes: self.meshes.iter().map(|m| m.bytes).sum::<u64>()
                + self.materials.texture_bytes
                + if self.shadow_maps.placeholder {
                    0
                } else {
                    self.shadow_maps.bytes()
                }
                + self.grids.iter().flatten().map(|g| g.bytes).sum::<u64>()
                + self.details.iter().map(ObjectDetail::bytes).sum::<u64>(),
            warnings,
        }
    }

    fn ensure_targets(&mut self, width: u32, height: u32) {
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height)
        {
            return;
        }
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let texture = |label, format| {
            crate::gpu::texture_2d(&self.device, label, (width, height), format, usage)
        };
        let hdr_view = texture("ivg hdr", direct::HDR_FORMAT).create_view(&Default::default());
        let depth_view =
            texture("ivg depth", direct::DEPTH_FORMAT).create_view(&Default::default());
        let tonemap_bind_groups =
            self.tonemap
                .bind_groups(&self.device, &hdr_view, &self.tonemap_buffer);
        self.targets = Some(Targets {
            width,
            height,
            hdr_view,
            depth_view,
            tonemap_bind_groups,
        });
    }
}

/// The error of a frame without the targets [`Renderer::ensure_targets`]
/// makes.
fn missing_targets() -> RenderError {
    RenderError::Unsupported("render targets missing".into())
}

/// The timestamp writes of a pass at `queries` when frames are timed.
fn timestamps(
    timer: Option<&crate::gpu_timer::GpuTimer>,
    queries: (u32, u32),
) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
    timer.map(|t| t.pass_writes(queries))
}

/// Records the tone-map pass: `pipeline` reads the HDR target through
/// `bind_group` and writes `target`.
fn encode_tonemap(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::RenderPipeline,
    timer: Option<&crate::gpu_timer::GpuTimer>,
    target: &RenderTarget<'_>,
    bind_group: &wgpu::BindGroup,
) {
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("ivg tonemap"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target.view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                store: wgpu::StoreOp::Store,
            },
        })],
        timestamp_writes: timestamps(timer, crate::gpu_timer::TONEMAP_QUERIES),
        ..Default::default()
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind_group, &[]);
    pass.draw(0..3, 0..1);
}

/// The uploaded meshes of `scene` (objects without triangles are skipped)
/// with, per mesh, the grid kind its object asks for and its world bounds.
#[allow(clippy::type_complexity)]
fn upload_meshes(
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
struct FrameResources {
    frame_buffer: wgpu::Buffer,
    tonemap_buffer: wgpu::Buffer,
    shadow_sampler: wgpu::Sampler,
    shadow_maps: ShadowMaps,
    light_buffer: wgpu::Buffer,
    area_triangle_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
}

impl FrameResources {
    /// The uniform buffers, the shadow sampler, and placeholder shadow maps
    /// and lights (until [`Renderer::set_lights`] runs).
    fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> FrameResources {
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
fn uniform_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The comparison sampler the shadow maps are read with.
fn shadow_sampler(device: &wgpu::Device) -> wgpu::Sampler {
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
fn storage_buffer<T: bytemuck::Pod + Default>(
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

/// What the attached `grids` hold of the emitters' direct light (`None`
/// for no grids); grids of different bakes that disagree are an error.
fn grids_emissive_direct(grids: &[BakedGrid]) -> Result<Option<EmissiveDirect>> {
    let Some(first) = grids.first() else {
        return Ok(None);
    };
    match grids
        .iter()
        .find(|g| g.emissive_direct != first.emissive_direct)
    {
        None => Ok(Some(first.emissive_direct)),
        Some(other) => Err(RenderError::Grid {
            object: other.layout.object.clone(),
            message: format!(
                "its emissive direct light is {} but `{}`'s is {}: grids of one bake agree",
                other.emissive_direct, first.layout.object, first.emissive_direct
            ),
        }),
    }
}

/// Group 0 of the direct pass; `buffers` are the lights and the area-light
/// triangles.
fn frame_bind_group(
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
