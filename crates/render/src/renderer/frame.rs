//! Drawing one frame: the frame's uniforms, the pipeline variants it needs,
//! the shadow, pre-pass, direct, sky and tone-map passes encoded and
//! submitted, and what the frame reports.

use glam::Vec3;
use ivg_scene::Camera;

use super::{FrameTile, RenderOptions, RenderReport, RenderTarget, Renderer, Targets};
use crate::detail_pass::{DetailMode, ObjectDetail};
use crate::direct::{self, DepthUse, DrawInputs, GpuFrame, VariantKey};
use crate::error::{RenderError, Result};
use crate::tonemap::GpuTonemap;

impl Renderer {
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
        self.render_part(target, camera, options, None)
    }

    /// [`Renderer::render`] of one tile of a larger frame: the target holds
    /// the frame's pixels from `tile`'s origin on. The camera passes keep
    /// the whole frame's projection and viewport (shifted by the tile's
    /// origin, a whole number of pixels), so every pixel is computed as in
    /// an untiled frame of that size (but for rounding in the viewport
    /// transform, which moves a few triangle-edge pixels). The automatic exposure is not
    /// measured here: the tiles tone-map with the exposure the last
    /// untiled frame measured ([`crate::capture`]).
    pub fn render_tile(
        &mut self,
        target: &RenderTarget<'_>,
        camera: &Camera,
        options: &RenderOptions,
        tile: FrameTile,
    ) -> Result<()> {
        let max = self.device.limits().max_texture_dimension_2d;
        if tile.frame_width > max || tile.frame_height > max {
            return Err(RenderError::Unsupported(format!(
                "frame size {}×{}: expected 1..={max} pixels per side (this device's largest viewport)",
                tile.frame_width, tile.frame_height
            )));
        }
        self.render_part(target, camera, options, Some(tile))
    }

    fn render_part(
        &mut self,
        target: &RenderTarget<'_>,
        camera: &Camera,
        options: &RenderOptions,
        tile: Option<FrameTile>,
    ) -> Result<()> {
        self.check_target(target)?;
        self.ensure_targets(target.width, target.height);
        self.targets.as_ref().ok_or_else(missing_targets)?;
        self.tile = tile;
        let frame = match tile {
            Some(t) => (t.frame_width, t.frame_height),
            None => (target.width, target.height),
        };
        self.write_frame_uniforms(frame, camera, options);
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
        if let Some(auto) = options.auto_exposure.filter(|_| tile.is_none()) {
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
        (width, height): (u32, u32),
        camera: &Camera,
        options: &RenderOptions,
    ) {
        let aspect = width as f32 / height as f32;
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
                highlight: options.auto_exposure.map_or(0.0, |a| a.headroom),
                ..GpuTonemap::new(options.exposure, options.tone_map)
            }),
        );
    }

    /// The pipeline variant of every draw, in draw order, created where
    /// missing, and the objects that lack the detail `options` asks for.
    fn prepare_variants(&mut self, options: &RenderOptions) -> (Vec<VariantKey>, Vec<String>) {
        let shadows = !self.shadow_maps.placeholder;
        let area_lights = !self.area_lights().is_empty();
        let mut keys = Vec::new();
        let mut fallbacks = Vec::new();
        let objects = self.meshes.iter().zip(&self.grids).zip(&self.details);
        for (((mesh, grid), detail), surface) in objects.zip(&self.surfaces) {
            let grid = grid.as_ref();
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
                let inputs = DrawInputs {
                    shadows,
                    area_lights,
                    normal_mapped: m.normal_mapped && mesh.tangents.is_some(),
                    double_sided: m.double_sided,
                    grid: grid.map(|g| (g.basis, g.planar, g.extrapolates)),
                    detail,
                    vertex_colors: mesh.colors.is_some(),
                    surface: surface.as_ref().map(|s| s.basis),
                };
                let key = VariantKey::for_draw(inputs, options.light);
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

    /// In a tile of a larger frame, the whole frame's viewport, shifted so
    /// that the tile's origin lands on the target's (see
    /// [`Renderer::render_tile`]).
    fn set_tile_viewport(&self, pass: &mut wgpu::RenderPass<'_>) {
        if let Some(t) = self.tile {
            pass.set_viewport(
                -(t.x as f32),
                -(t.y as f32),
                t.frame_width as f32,
                t.frame_height as f32,
                0.0,
                1.0,
            );
        }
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
        self.set_tile_viewport(&mut pass);
        let draws = self.encode_draws(&mut pass, keys, DepthUse::Prepass).draws;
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
    ) -> DrawCounts {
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
        self.set_tile_viewport(&mut pass);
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
        counts: DrawCounts,
        options: &RenderOptions,
        fallbacks: &[String],
    ) -> String {
        let DrawCounts {
            draws,
            grid: grid_draws,
            surface: surface_draws,
            detail: detail_draws,
        } = counts;
        let mut line = format!("direct ({draws} draws, {} lights", self.lights.len());
        let area = self.area_lights().len();
        if area > 0 {
            line += &format!(", {area} area lights");
        }
        if grid_draws > 0 {
            line += &format!(", grid indirect on {grid_draws} draws, {:?}", options.light);
        }
        if surface_draws > 0 {
            let names: Vec<&str> = self.surface_objects().iter().map(|(n, _)| *n).collect();
            line += &format!(
                ", surface indirect on {surface_draws} draws ({})",
                names.join(", ")
            );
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
    /// draw, in order) for `depth`; returns what it drew.
    fn encode_draws(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        keys: &[VariantKey],
        depth: DepthUse,
    ) -> DrawCounts {
        pass.set_bind_group(0, &self.frame_bind_group, &[]);
        let mut keys = keys.iter();
        let mut counts = DrawCounts::default();
        let objects = self.meshes.iter().zip(&self.inputs);
        for ((mesh, inputs), surface_inputs) in objects.zip(&self.surface_inputs) {
            pass.set_bind_group(2, &mesh.bind_group, &[]);
            // Group 3 follows the variant: a surface-baked object's
            // `*_surface` variants bind its coefficients, its plain ones
            // (direct-only frames) the plain layout.
            let mut bound: Option<bool> = None;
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
                let surface = key.surface.is_some();
                if bound != Some(surface) {
                    let group = match surface_inputs {
                        Some(g) if surface => g,
                        _ => inputs,
                    };
                    pass.set_bind_group(3, group, &[]);
                    bound = Some(surface);
                }
                pass.set_bind_group(1, &self.materials.materials[draw.material].bind_group, &[]);
                if key.detail == DetailMode::Atlas {
                    // vs_atlas pulls vertices through the index buffer itself.
                    pass.draw(draw.indices.clone(), 0..1);
                } else {
                    pass.draw_indexed(draw.indices.clone(), 0, 0..1);
                }
                counts.draws += 1;
                counts.grid += usize::from(key.grid);
                counts.surface += usize::from(key.surface.is_some());
                counts.detail += usize::from(key.detail != DetailMode::Simplified);
            }
        }
        counts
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
                + self.surfaces.iter().flatten().map(|s| s.bytes).sum::<u64>()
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

/// What a pass drew: draws, those with grid indirect, with surface
/// indirect and with detail.
#[derive(Clone, Copy, Debug, Default)]
struct DrawCounts {
    draws: usize,
    grid: usize,
    surface: usize,
    detail: usize,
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
