//! The display transform, one pass from the HDR target to any colour target:
//! linear radiance × exposure → tone map ([`ToneMap`]) → output encoding.
//!
//! The exposure is manual ([`crate::RenderOptions::exposure`]) or measured
//! from the frame ([`AutoExposure`], scene-referred): a compute pass
//! (`exposure.wgsl`, one workgroup) takes the log-average luminance
//! `ℓ = mean log2 Y` over a lattice of at most 128 × 128 pixels, leaving out
//! pixels with `Y ≤ 0` (background, unlit surfaces), and the luminance
//! `Y_p` at a high percentile p of the same samples (from a histogram of ¼
//! EV bins), and sets `exposure = key / 2^ℓ` (middle grey for the
//! log-average), blended with the previous frame's in EV
//! (`log2 e ← mix(log2 e_prev, log2 e_target, blend)`), into an
//! [`ExposureState`] buffer that the tone-map pass reads on the GPU — no
//! readback, no frame of latency. The manual exposure then multiplies the
//! measured one (a compensation). `blend = 1` makes the exposure a function
//! of this frame alone, so a headless capture is reproducible;
//! [`auto_exposure_of`] is the CPU twin the tests compare with.
//!
//! Highlights are kept off white without darkening the rest: with automatic
//! exposure the tone-map pass rolls off the exposed luminance above a knee
//! ([`rolloff`]) so that the exposed percentile luminance `e·Y_p` lands on
//! [`AutoExposure::headroom`], just below the tone curve's white. The rule:
//! at most `1 − p` (2%) of the lit view may come out at 240 of 255 or more,
//! and no pixel below the knee changes (a spot lighting a quarter of the
//! built-in room at 40× the average luminance was flat white over 11% of
//! the viewer's first image; darkening the frame until it fitted made the
//! rest of the room dim).
//!
//! The encoding follows the target format, so the viewer and headless
//! captures get identical pixels for the same format: `*Srgb` formats are
//! encoded by the hardware, other UNORM formats by the shader
//! (`ENCODE_SRGB`), float formats receive linear values (with
//! [`ToneMap::None`] and exposure 1 that is the raw HDR radiance, the
//! renderer's linear readback mode).

use std::collections::BTreeMap;

use bytemuck::{Pod, Zeroable};

use crate::error::{RenderError, Result};

/// Tone-mapping operator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ToneMap {
    /// Identity (values above 1 clip on UNORM targets).
    None,
    /// `x / (1 + x)` per channel.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve.
    #[default]
    AcesFitted,
}

impl ToneMap {
    pub(crate) fn code(self) -> u32 {
        match self {
            ToneMap::None => 0,
            ToneMap::Reinhard => 1,
            ToneMap::AcesFitted => 2,
        }
    }
}

impl ToneMap {
    /// The CPU twin of `tonemap.wgsl` for one pixel: `radiance × exposure`,
    /// this operator, clamped to [0, 1] and sRGB-encoded. Reports compare
    /// path-traced references with renders through this same transform.
    pub fn display_srgb(self, radiance: [f32; 3], exposure: f32) -> [f32; 3] {
        radiance.map(|c| {
            let x = (c * exposure).max(0.0);
            let mapped = match self {
                ToneMap::None => x,
                ToneMap::Reinhard => x / (1.0 + x),
                ToneMap::AcesFitted => (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14),
            };
            crate::material::linear_to_srgb(mapped.clamp(0.0, 1.0))
        })
    }
}

/// The highlight roll-off of automatic exposure, the CPU twin of
/// `tonemap.wgsl`'s `rolloff`: an exposed colour `x` whose luminance `Y`
/// exceeds the knee `k = t/2` is scaled to the luminance
///
/// ```text
/// Y' = k + (Y − k) / (1 + (Y − k)/c),   c = (w − k) / ((w − k)/(t − k) − 1)
/// ```
///
/// which has slope 1 at the knee and maps `w` (the exposed percentile
/// luminance) to `t`; nothing changes when `w ≤ t` or `t ≤ 0`.
pub fn rolloff(x: [f32; 3], w: f32, t: f32) -> [f32; 3] {
    let k = 0.5 * t;
    let y = 0.2126 * x[0] + 0.7152 * x[1] + 0.0722 * x[2];
    if !(t > 0.0 && w > t && y > k) {
        return x;
    }
    let c = (w - k) / ((w - k) / (t - k) - 1.0);
    let rolled = k + (y - k) / (1.0 + (y - k) / c);
    x.map(|v| v * (rolled / y))
}

impl ToneMap {
    /// The CPU twin of the tone-map pass under automatic exposure: the
    /// measured `state`'s exposure times `compensation`, the highlight
    /// roll-off to `auto.headroom`, this operator, sRGB-encoded.
    pub fn display_srgb_auto(
        self,
        radiance: [f32; 3],
        state: &ExposureState,
        auto: &AutoExposure,
        compensation: f32,
    ) -> [f32; 3] {
        let e = state.exposure * compensation;
        let exposed = rolloff(radiance.map(|c| c * e), e * state.highlight, auto.headroom);
        self.display_srgb(exposed, 1.0)
    }
}

/// Tone-map uniform, GPU layout v3 (16 bytes; `Params` in `tonemap.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuTonemap {
    /// Linear multiplier applied to the radiance (with automatic exposure,
    /// to the measured exposure).
    pub exposure: f32,
    /// 0 none, 1 Reinhard, 2 ACES fit.
    pub tone_map: u32,
    /// 1: multiply by the measured [`ExposureState::exposure`] and roll off
    /// the highlights ([`rolloff`]).
    pub auto_exposure: u32,
    /// [`AutoExposure::headroom`] (0: no roll-off).
    pub highlight: f32,
}

impl GpuTonemap {
    /// The uniform for `exposure` and `tone_map`, manual exposure.
    pub fn new(exposure: f32, tone_map: ToneMap) -> Self {
        GpuTonemap {
            exposure,
            tone_map: tone_map.code(),
            auto_exposure: 0,
            highlight: 0.0,
        }
    }
}

/// Automatic exposure: what a frame's exposure is measured to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoExposure {
    /// Display value the log-average luminance maps to (0.18: middle grey).
    pub key: f32,
    /// Weight of this frame's measurement in EV, in (0, 1]: 1 takes it at
    /// once, smaller values smooth over frames ([`AutoExposure::smoothed`]).
    pub blend: f32,
    /// Fraction of the lit samples kept below `headroom` (0.98).
    pub percentile: f32,
    /// Exposed luminance the percentile luminance is rolled off to (1.4:
    /// ACES maps it to 0.866, sRGB 239 of 255, just below the 240 the
    /// burnt-out rule counts from; [`rolloff`]).
    pub headroom: f32,
}

impl AutoExposure {
    /// Middle grey; the exposure of this frame alone (reproducible captures).
    pub const fn snap() -> Self {
        AutoExposure {
            key: 0.18,
            blend: 1.0,
            percentile: 0.98,
            headroom: 1.4,
        }
    }

    /// Middle grey, adapting with time constant `tau` seconds over a frame
    /// interval of `dt` seconds (`blend = 1 − e^(−dt/τ)`; 1 for `τ ≤ 0`).
    pub fn smoothed(dt: f32, tau: f32) -> Self {
        let blend = if tau > 0.0 && dt.is_finite() {
            (1.0 - (-dt.max(0.0) / tau).exp()).clamp(1e-4, 1.0)
        } else {
            1.0
        };
        AutoExposure {
            blend,
            ..Self::snap()
        }
    }
}

/// Automatic-exposure uniform, GPU layout v2 (`Params` in `exposure.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuAutoExposure {
    /// [`AutoExposure::key`].
    pub key: f32,
    /// [`AutoExposure::blend`].
    pub blend: f32,
    /// [`AutoExposure::percentile`].
    pub percentile: f32,
    /// Padding to 16 bytes.
    pub _pad: f32,
}

/// The measured exposure, GPU layout v1 (`State` in `exposure.wgsl`,
/// `ExposureState` in `tonemap.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ExposureState {
    /// The exposure the last frame used (0 before the first measurement).
    pub exposure: f32,
    /// Its log-average luminance, `mean log2 Y` over the lit samples.
    pub log_average: f32,
    /// Lit samples it was measured over.
    pub samples: f32,
    /// The percentile luminance `Y_p` (upper edge of its histogram bin).
    pub highlight: f32,
}

/// Side of the sample lattice of automatic exposure (per axis, at most).
pub(crate) const EXPOSURE_SAMPLES: u32 = 128;
/// Histogram of automatic exposure: bins per EV, over log2 Y in [-20, 20].
pub(crate) const EXPOSURE_BINS_PER_EV: f32 = 4.0;
const EXPOSURE_BINS: usize = 160;

/// The CPU twin of `exposure.wgsl` for one frame with `blend = 1`: the
/// measured state of the `width × height` linear image `radiance`
/// (row-major) under `auto`, `None` when no sample is lit.
pub fn auto_exposure_of(
    radiance: &[[f32; 3]],
    width: u32,
    height: u32,
    auto: &AutoExposure,
) -> Option<ExposureState> {
    let (nx, ny) = (width.min(EXPOSURE_SAMPLES), height.min(EXPOSURE_SAMPLES));
    let (mut sum, mut count) = (0.0f64, 0u32);
    let mut histogram = [0u32; EXPOSURE_BINS];
    for j in 0..ny {
        for i in 0..nx {
            let px = ((i as f32 + 0.5) * width as f32 / nx as f32) as u32;
            let py = ((j as f32 + 0.5) * height as f32 / ny as f32) as u32;
            let index = (py.min(height - 1) * width + px.min(width - 1)) as usize;
            let [r, g, b] = *radiance.get(index)?;
            let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
            if y > 0.0 && y.is_finite() {
                let ev = y.log2().clamp(-20.0, 20.0);
                sum += f64::from(ev);
                count += 1;
                let bin = (((ev + 20.0) * EXPOSURE_BINS_PER_EV) as usize).min(EXPOSURE_BINS - 1);
                histogram[bin] += 1;
            }
        }
    }
    if count == 0 {
        return None;
    }
    let rank = (auto.percentile * count as f32).ceil() as u32;
    let mut seen = 0;
    let bin = histogram
        .iter()
        .position(|&n| {
            seen += n;
            seen >= rank
        })
        .unwrap_or(EXPOSURE_BINS - 1);
    let highlight = ((bin + 1) as f32 / EXPOSURE_BINS_PER_EV - 20.0).exp2();
    let log_average = (sum / f64::from(count)) as f32;
    let ev = auto.key.log2() - log_average;
    Some(ExposureState {
        exposure: ev.exp2(),
        log_average,
        samples: count as f32,
        highlight,
    })
}

/// How a target format is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Encoding {
    /// Linear values written as they are (float formats).
    Linear,
    /// The hardware applies the sRGB curve (`*Srgb` formats).
    HardwareSrgb,
    /// The shader applies the sRGB curve (other UNORM formats).
    ShaderSrgb,
}

/// The encoding the tone-map pass uses for `format`, or an error for formats
/// it cannot render to.
pub(crate) fn encoding(format: wgpu::TextureFormat) -> Result<Encoding> {
    use wgpu::TextureFormat as F;
    Ok(match format {
        F::Rgba16Float | F::Rgba32Float | F::Rg11b10Ufloat => Encoding::Linear,
        F::Rgba8UnormSrgb | F::Bgra8UnormSrgb => Encoding::HardwareSrgb,
        F::Rgba8Unorm | F::Bgra8Unorm | F::Rgb10a2Unorm | F::Rgba16Unorm => Encoding::ShaderSrgb,
        other => {
            return Err(RenderError::Unsupported(format!(
                "render target format {other:?}: expected an RGBA float, UNORM or sRGB colour format"
            )));
        }
    })
}

/// The tone-map pipelines (one per target format used) and their layout,
/// and the automatic-exposure pass with its state.
#[derive(Debug)]
pub(crate) struct Tonemap {
    module: wgpu::ShaderModule,
    /// Group 0: HDR texture, [`GpuTonemap`] and [`ExposureState`].
    pub layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: BTreeMap<String, wgpu::RenderPipeline>,
    exposure: ExposurePass,
}

/// `exposure.wgsl`: its pipeline (created on first use), uniform and state.
#[derive(Debug)]
struct ExposurePass {
    layout: wgpu::BindGroupLayout,
    pipeline: Option<wgpu::ComputePipeline>,
    params: wgpu::Buffer,
    state: wgpu::Buffer,
}

fn layout_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty,
        count: None,
    }
}

fn hdr_texture_binding() -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: false },
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    }
}

fn buffer_binding(ty: wgpu::BufferBindingType) -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty,
        has_dynamic_offset: false,
        min_binding_size: wgpu::BufferSize::new(16),
    }
}

/// The entries of the exposure pass's group 0 (also described by
/// [`crate::interface`]).
pub(crate) fn exposure_layout_entries() -> [wgpu::BindGroupLayoutEntry; 3] {
    use wgpu::{BufferBindingType as B, ShaderStages as S};
    [
        layout_entry(0, S::COMPUTE, hdr_texture_binding()),
        layout_entry(1, S::COMPUTE, buffer_binding(B::Uniform)),
        layout_entry(
            2,
            S::COMPUTE,
            buffer_binding(B::Storage { read_only: false }),
        ),
    ]
}

/// The entries of the tone-map pass's group 0 (also described by
/// [`crate::interface`]).
pub(crate) fn tonemap_layout_entries() -> [wgpu::BindGroupLayoutEntry; 3] {
    [
        layout_entry(0, wgpu::ShaderStages::FRAGMENT, hdr_texture_binding()),
        layout_entry(
            1,
            wgpu::ShaderStages::FRAGMENT,
            buffer_binding(wgpu::BufferBindingType::Uniform),
        ),
        layout_entry(
            2,
            wgpu::ShaderStages::FRAGMENT,
            buffer_binding(wgpu::BufferBindingType::Storage { read_only: true }),
        ),
    ]
}

impl ExposurePass {
    fn new(device: &wgpu::Device) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ivg exposure"),
            entries: &exposure_layout_entries(),
        });
        let buffer = |label, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        ExposurePass {
            layout,
            pipeline: None,
            params: buffer("ivg exposure params", U::UNIFORM | U::COPY_DST),
            // Zeroed at creation: exposure 0 means "not measured yet".
            state: buffer("ivg exposure state", U::STORAGE | U::COPY_SRC | U::COPY_DST),
        }
    }

    fn pipeline(&mut self, device: &wgpu::Device) -> &wgpu::ComputePipeline {
        let layout = &self.layout;
        self.pipeline.get_or_insert_with(|| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("exposure.wgsl"),
                source: wgpu::ShaderSource::Wgsl(ivg_shaders::EXPOSURE.into()),
            });
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("ivg exposure"),
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("ivg exposure"),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some("cs_main"),
                compilation_options: Default::default(),
                cache: None,
            })
        })
    }
}

/// The bind groups of one HDR target: tone map and exposure measurement.
#[derive(Debug)]
pub(crate) struct TonemapBindGroups {
    /// Group 0 of the tone-map pass.
    pub tonemap: wgpu::BindGroup,
    /// Group 0 of the exposure pass.
    pub exposure: wgpu::BindGroup,
}

impl Tonemap {
    /// Compiles `tonemap.wgsl`.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("tonemap.wgsl"),
            source: wgpu::ShaderSource::Wgsl(ivg_shaders::TONEMAP.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ivg tonemap"),
            entries: &tonemap_layout_entries(),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ivg tonemap"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        Tonemap {
            module,
            layout,
            pipeline_layout,
            pipelines: BTreeMap::new(),
            exposure: ExposurePass::new(device),
        }
    }

    /// The bind groups for the HDR target `hdr` and the tone-map uniform
    /// `uniform` ([`GpuTonemap`]).
    pub(crate) fn bind_groups(
        &self,
        device: &wgpu::Device,
        hdr: &wgpu::TextureView,
        uniform: &wgpu::Buffer,
    ) -> TonemapBindGroups {
        let group = |label, layout, entries: [wgpu::BindingResource<'_>; 3]| {
            let entries: Vec<wgpu::BindGroupEntry<'_>> = entries
                .into_iter()
                .enumerate()
                .map(|(i, resource)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource,
                })
                .collect();
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout,
                entries: &entries,
            })
        };
        let state = &self.exposure.state;
        TonemapBindGroups {
            tonemap: group(
                "ivg tonemap",
                &self.layout,
                [
                    wgpu::BindingResource::TextureView(hdr),
                    uniform.as_entire_binding(),
                    state.as_entire_binding(),
                ],
            ),
            exposure: group(
                "ivg exposure",
                &self.exposure.layout,
                [
                    wgpu::BindingResource::TextureView(hdr),
                    self.exposure.params.as_entire_binding(),
                    state.as_entire_binding(),
                ],
            ),
        }
    }

    /// Records the exposure measurement of the HDR target bound in `groups`
    /// (to run after the frame is drawn and before the tone-map pass).
    pub(crate) fn encode_auto_exposure(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        groups: &TonemapBindGroups,
        auto: AutoExposure,
    ) {
        let params = GpuAutoExposure {
            key: auto.key,
            blend: auto.blend,
            percentile: auto.percentile,
            _pad: 0.0,
        };
        queue.write_buffer(&self.exposure.params, 0, bytemuck::bytes_of(&params));
        let pipeline = self.exposure.pipeline(device);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("ivg exposure"),
            timestamp_writes: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &groups.exposure, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// Reads the measured exposure back (waits for the GPU).
    pub fn read_exposure(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<ExposureState> {
        let failed = |message: String| RenderError::Readback {
            what: "exposure state".into(),
            message,
        };
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ivg exposure readback"),
            size: 16,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("ivg exposure readback"),
        });
        encoder.copy_buffer_to_buffer(&self.exposure.state, 0, &staging, 0, 16);
        queue.submit([encoder.finish()]);
        let bytes = crate::gpu::read_mapped(device, &staging, "exposure state")?;
        bytemuck::try_pod_read_unaligned(&bytes).map_err(|e| failed(e.to_string()))
    }

    /// Names of the variants created so far, e.g. `tonemap[Rgba8UnormSrgb, hardware sRGB]`.
    pub fn variants(&self) -> impl Iterator<Item = &String> {
        self.pipelines.keys()
    }

    /// The pipeline for `format`, created on first use.
    pub fn get(
        &mut self,
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
    ) -> Result<&wgpu::RenderPipeline> {
        let encoding = encoding(format)?;
        let name = format!(
            "tonemap[{format:?}, {}]",
            match encoding {
                Encoding::Linear => "linear",
                Encoding::HardwareSrgb => "hardware sRGB",
                Encoding::ShaderSrgb => "shader sRGB",
            }
        );
        let (module, pipeline_layout) = (&self.module, &self.pipeline_layout);
        Ok(self.pipelines.entry(name).or_insert_with_key(|name| {
            let constants = [(
                "ENCODE_SRGB",
                f64::from(u8::from(encoding == Encoding::ShaderSrgb)),
            )];
            let options = wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(name),
                layout: Some(pipeline_layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    compilation_options: options.clone(),
                    buffers: &[],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs_main"),
                    compilation_options: options,
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        }))
    }
}
