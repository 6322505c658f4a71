//! Drawing the scene inside egui: an `egui_wgpu` paint callback.
//!
//! In [`CallbackTrait::prepare`] the scene is drawn by [`ivg_render::Renderer`]
//! — the same renderer as headless renders and image tests, on the device
//! and queue the window's painter created — into an offscreen texture the
//! size of the viewport in physical pixels. In [`CallbackTrait::paint`] a
//! one-triangle blit (`blit.wgsl` in the shader home, [`ivg_shaders::BLIT`])
//! copies that texture into egui's render pass, inside the
//! viewport rectangle and clip egui set. The offscreen texture is also what
//! `--screenshot` reads back ([`ViewportGpu::read_image`]): the scene image
//! exactly as drawn, without the panels.
//!
//! The offscreen texture has the sRGB-ness of egui's target format, so the
//! renderer's tone-map pass writes display-encoded values that pass through
//! the blit unchanged (egui prefers a non-sRGB target and blends in gamma
//! space).
//!
//! The APO and atlas modes draw the simplified renderer with
//! [`RenderOptions::detail`] set; the structures are attached to it with
//! [`Renderer::set_detail`] when the background detail job delivers them,
//! and until then (or for objects without them) it draws interpolated
//! normals and says so in its report's warnings.
//!
//! All GPU state lives in egui's callback resources as one [`ViewportGpu`],
//! which the app reaches through the painter's render state to swap grids,
//! lights or renderers.

use std::time::{Duration, Instant};

use egui_wgpu::{CallbackResources, CallbackTrait, ScreenDescriptor};
use ivg_render::gpu::{sampler_entry, texture_entry};
use ivg_render::{RenderOptions, RenderTarget, Renderer};
use ivg_scene::Camera;

use crate::error::{Result, ViewerError};
use crate::settings::Detail;

/// The blit shader.
/// The scene's GPU side: one renderer per detail mode built so far, the
/// blit, and the offscreen image.
#[derive(Debug)]
pub struct ViewportGpu {
    /// The simplified scene (always present).
    pub simplified: Renderer,
    /// The full scene, built the first time it is asked for.
    pub full: Option<Renderer>,
    blit: Blit,
    offscreen: Option<Offscreen>,
    /// The last frame's render error, shown by the UI.
    pub error: Option<String>,
    /// Frames drawn.
    pub frames: u64,
    /// CPU time of the last `Renderer::render` call (encoding and submit).
    pub last_render: Duration,
}

#[derive(Debug)]
struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    format: wgpu::TextureFormat,
}

#[derive(Debug)]
struct Offscreen {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
    drawn: bool,
}

impl ViewportGpu {
    /// GPU state for a window whose egui target format is `target_format`.
    pub fn new(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
        simplified: Renderer,
    ) -> ViewportGpu {
        ViewportGpu {
            simplified,
            full: None,
            blit: Blit::new(device, target_format),
            offscreen: None,
            error: None,
            frames: 0,
            last_render: Duration::ZERO,
        }
    }

    /// The renderer of `detail`; the simplified one while another is not built.
    pub fn renderer(&self, detail: Detail) -> &Renderer {
        match detail {
            Detail::Simplified | Detail::Apo | Detail::Atlas => &self.simplified,
            Detail::Full => self.full.as_ref().unwrap_or(&self.simplified),
        }
    }

    /// The renderer drawing `detail`, mutably.
    pub fn renderer_mut(&mut self, detail: Detail) -> &mut Renderer {
        match detail {
            Detail::Simplified | Detail::Apo | Detail::Atlas => &mut self.simplified,
            Detail::Full => self.full.as_mut().unwrap_or(&mut self.simplified),
        }
    }

    /// Every renderer built, for changes that apply to all (lights, grids).
    pub fn renderers_mut(&mut self) -> impl Iterator<Item = &mut Renderer> {
        std::iter::once(&mut self.simplified).chain(self.full.as_mut())
    }

    /// The offscreen format for the window's target format.
    fn image_format(&self) -> wgpu::TextureFormat {
        if self.blit.format.is_srgb() {
            wgpu::TextureFormat::Rgba8UnormSrgb
        } else {
            wgpu::TextureFormat::Rgba8Unorm
        }
    }

    fn ensure_offscreen(&mut self, device: &wgpu::Device, width: u32, height: u32) {
        if self
            .offscreen
            .as_ref()
            .is_some_and(|o| o.texture.width() == width && o.texture.height() == height)
        {
            return;
        }
        let texture = ivg_render::gpu::texture_2d(
            device,
            "ivg viewer scene image",
            (width, height),
            self.image_format(),
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        );
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ivg viewer blit"),
            layout: &self.blit.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.blit.sampler),
                },
            ],
        });
        self.offscreen = Some(Offscreen {
            texture,
            view,
            bind_group,
            drawn: false,
        });
    }

    /// Draws one frame into the offscreen image (resized to `size` first),
    /// with the renderer and normal source of `detail` (which overrides
    /// `options.detail`).
    pub fn draw(
        &mut self,
        device: &wgpu::Device,
        [width, height]: [u32; 2],
        camera: &Camera,
        options: &RenderOptions,
        detail: Detail,
    ) {
        self.ensure_offscreen(device, width, height);
        let format = self.image_format();
        let Some(offscreen) = self.offscreen.take() else {
            return;
        };
        let target = RenderTarget {
            view: &offscreen.view,
            format,
            width,
            height,
        };
        let options = RenderOptions {
            detail: detail.detail_mode(),
            ..*options
        };
        let start = Instant::now();
        let result = self.renderer_mut(detail).render(&target, camera, &options);
        self.last_render = start.elapsed();
        let drawn = result.is_ok();
        self.error = result.err().map(|e| e.to_string());
        if drawn {
            self.frames += 1;
        }
        self.offscreen = Some(Offscreen { drawn, ..offscreen });
    }

    /// Size of the offscreen scene image, once one exists.
    pub fn image_size(&self) -> Option<(u32, u32)> {
        self.offscreen
            .as_ref()
            .map(|o| (o.texture.width(), o.texture.height()))
    }

    /// The last scene image drawn, as RGBA8 (display-encoded sRGB).
    pub fn read_image(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<image::RgbaImage> {
        let o = self
            .offscreen
            .as_ref()
            .filter(|o| o.drawn)
            .ok_or(ViewerError::NoImage)?;
        let bytes = ivg_render::gpu::read_texture(device, queue, &o.texture, 4)?;
        image::RgbaImage::from_raw(o.texture.width(), o.texture.height(), bytes)
            .ok_or(ViewerError::ShortImage)
    }
}

impl Blit {
    fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Blit {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ivg viewer blit"),
            source: wgpu::ShaderSource::Wgsl(ivg_shaders::BLIT.into()),
        });
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ivg viewer blit"),
            entries: &[
                texture_entry(0, fragment, wgpu::TextureViewDimension::D2),
                sampler_entry(1, fragment),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ivg viewer blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ivg viewer blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        // The image is the viewport's size: nearest sampling copies texels 1:1.
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("ivg viewer blit"),
            ..Default::default()
        });
        Blit {
            pipeline,
            layout,
            sampler,
            format,
        }
    }
}

/// One frame of the scene viewport: what to draw and at what size.
#[derive(Clone, Debug)]
pub struct SceneCallback {
    /// The view.
    pub camera: Camera,
    /// Exposure, tone map, light mode.
    pub options: RenderOptions,
    /// Which renderer draws.
    pub detail: Detail,
    /// Viewport size in physical pixels.
    pub size: [u32; 2],
}

impl CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        _queue: &wgpu::Queue,
        _screen: &ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(gpu) = resources.get_mut::<ViewportGpu>() {
            // The renderer submits its own commands, before egui's.
            gpu.draw(device, self.size, &self.camera, &self.options, self.detail);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(gpu) = resources.get::<ViewportGpu>() else {
            return;
        };
        if let Some(o) = gpu.offscreen.as_ref().filter(|o| o.drawn) {
            render_pass.set_pipeline(&gpu.blit.pipeline);
            render_pass.set_bind_group(0, &o.bind_group, &[]);
            render_pass.draw(0..3, 0..1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blit_shader_validates_with_naga() {
        let module = ivg_shaders::check_wgsl(ivg_shaders::BLIT).unwrap();
        let entries: Vec<_> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(entries, ["vs_main", "fs_main"]);
    }

    /// The blit on a real device (lavapipe in CI): a renderer's image drawn
    /// offscreen and copied by the blit pipeline into a target of egui's
    /// preferred format arrives unchanged.
    #[test]
    fn blit_copies_the_scene_image_unchanged() {
        let gpu = match ivg_render::GpuContext::headless() {
            Ok(gpu) => gpu,
            Err(e) if std::env::var_os("IVG_REQUIRE_GPU").is_none() => {
                eprintln!("skipping: no GPU adapter ({e})");
                return;
            }
            Err(e) => panic!("IVG_REQUIRE_GPU is set but there is no adapter: {e}"),
        };
        let scene = ivg_scene::default_scene();
        let (scene, _) = ivg_scene::simplify::simplify_scene(&scene);
        let renderer = Renderer::new(&gpu.device, &gpu.queue, &scene, Default::default()).unwrap();
        let format = wgpu::TextureFormat::Rgba8Unorm;
        let mut view = ViewportGpu::new(&gpu.device, format, renderer);
        let camera = Camera::framing(&scene.bounds());
        let (w, h) = (64, 48);
        view.draw(
            &gpu.device,
            [w, h],
            &camera,
            &RenderOptions::default(),
            Detail::Simplified,
        );
        assert_eq!(view.error, None);
        let source = view.read_image(&gpu.device, &gpu.queue).unwrap();

        let target = ivg_render::gpu::texture_2d(
            &gpu.device,
            "blit target",
            (w, h),
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let target_view = target.create_view(&Default::default());
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: None,
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            let mut pass = pass.forget_lifetime();
            let callback = SceneCallback {
                camera,
                options: RenderOptions::default(),
                detail: Detail::Simplified,
                size: [w, h],
            };
            let mut resources = CallbackResources::default();
            resources.insert(view);
            let info = egui::PaintCallbackInfo {
                viewport: egui::Rect::from_min_size(
                    egui::Pos2::ZERO,
                    egui::vec2(w as f32, h as f32),
                ),
                clip_rect: egui::Rect::from_min_size(
                    egui::Pos2::ZERO,
                    egui::vec2(w as f32, h as f32),
                ),
                pixels_per_point: 1.0,
                screen_size_px: [w, h],
            };
            callback.paint(info, &mut pass, &resources);
            drop(pass);
            gpu.queue.submit([encoder.finish()]);
        }
        let copied = ivg_render::gpu::read_texture(&gpu.device, &gpu.queue, &target, 4).unwrap();
        assert_eq!(copied, source.into_raw());
        // And the image is a scene, not a clear colour.
        let distinct: std::collections::HashSet<_> =
            copied.chunks(4).map(|p| [p[0], p[1], p[2]]).collect();
        assert!(distinct.len() > 10, "{} colours", distinct.len());
    }
}
