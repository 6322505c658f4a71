//! Frame timing for benchmarks (`ivg bench render`): wall-clock milliseconds
//! per frame, rendering into one offscreen sRGB texture, so readback never
//! enters the figure. Warm-up frames (pipeline creation, shadow maps) are
//! run first and not counted. [`frame_milliseconds`] waits for the GPU once
//! at the end (throughput); [`frame_times`] waits after every frame, for a
//! median and a spread, measured by GPU timestamps where the device has
//! `TIMESTAMP_QUERY` ([`GpuContext`](crate::GpuContext) requests it when the
//! adapter offers it) and by the wall clock otherwise; [`FrameTimes::method`]
//! says which.
//!
//! GPU timestamps ([`GpuTimer`]): each timed pass writes one query at its
//! beginning and one at its end, `[direct begin, direct end, tone-map begin,
//! tone-map end, pre-pass begin, pre-pass end]` ([`DIRECT_QUERIES`],
//! [`TONEMAP_QUERIES`], [`PREPASS_QUERIES`]), so a frame's figure is
//! `t₃ − t₀` (`t₃ − t₄` with a depth pre-pass), the GPU time of one steady
//! frame (the shadow pass runs only when lights change, in the warm-up),
//! and each pass's is its pair's difference. All six are resolved into a
//! 48-byte buffer (u64 ticks) and copied to a mappable one in the frame's
//! encoder; ticks × `Queue::get_timestamp_period()` are nanoseconds.
//!
//! Overdraw: where the device has `PIPELINE_STATISTICS_QUERY`, a pipeline
//! statistics query counts the direct pass's fragment-shader invocations
//! (one u64, resolved the same way); invocations / (width × height) is the
//! number of times each pixel was shaded, 1 at best for a frame the scene
//! covers.

use std::time::Instant;

use ivg_scene::Camera;

use crate::error::{RenderError, Result};
use crate::renderer::{RenderOptions, RenderTarget, Renderer};

/// Milliseconds per frame over `frames` frames at `width × height`, after
/// `warmup` uncounted ones.
pub fn frame_milliseconds(
    renderer: &mut Renderer,
    camera: &Camera,
    options: &RenderOptions,
    (width, height): (u32, u32),
    warmup: u32,
    frames: u32,
) -> Result<f64> {
    let timed = warmed_up(renderer, camera, options, (width, height), warmup, frames)?;
    let target = timed.target();
    let start = Instant::now();
    for _ in 0..frames {
        renderer.render(&target, camera, options)?;
    }
    wait(renderer)?;
    Ok(start.elapsed().as_secs_f64() * 1e3 / f64::from(frames))
}

/// A `width × height` target after `warmup` frames of `options` with the
/// GPU idle again: where both timers start (zero `frames` is an error).
fn warmed_up(
    renderer: &mut Renderer,
    camera: &Camera,
    options: &RenderOptions,
    (width, height): (u32, u32),
    warmup: u32,
    frames: u32,
) -> Result<TimedTarget> {
    if frames == 0 {
        return Err(RenderError::Unsupported(
            "timing needs at least one frame".into(),
        ));
    }
    let timed = TimedTarget::new(renderer, width, height);
    let target = timed.target();
    for _ in 0..warmup {
        renderer.render(&target, camera, options)?;
    }
    wait(renderer)?;
    Ok(timed)
}

/// How [`FrameTimes`] were measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimingMethod {
    /// CPU wall clock from submit to the GPU going idle, per frame.
    WallClock,
    /// GPU timestamps around the frame's passes ([`GpuTimer`]).
    GpuTimestamps,
}

impl TimingMethod {
    /// A phrase for tables.
    pub fn label(self) -> &'static str {
        match self {
            TimingMethod::WallClock => "wall clock, submit to idle",
            TimingMethod::GpuTimestamps => "GPU timestamp queries",
        }
    }
}

/// Timestamp queries written at the beginning and end of the direct pass.
pub const DIRECT_QUERIES: (u32, u32) = (0, 1);
/// Timestamp queries written at the beginning and end of the tone-map pass.
pub const TONEMAP_QUERIES: (u32, u32) = (2, 3);
/// Timestamp queries written at the beginning and end of the depth pre-pass.
pub const PREPASS_QUERIES: (u32, u32) = (4, 5);
const TIMESTAMPS: u32 = 6;

/// A query set resolved into a buffer and copied to a mappable one.
#[derive(Debug)]
struct Resolved {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    count: u32,
}

impl Resolved {
    fn new(device: &wgpu::Device, label: &str, ty: wgpu::QueryType, count: u32) -> Resolved {
        let buffer = |usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 8 * u64::from(count),
                usage,
                mapped_at_creation: false,
            })
        };
        Resolved {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some(label),
                ty,
                count,
            }),
            resolve: buffer(wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            readback: buffer(wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST),
            count,
        }
    }

    fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.set, 0..self.count, &self.resolve, 0);
        let bytes = 8 * u64::from(self.count);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, bytes);
    }

    /// Starts mapping the readback buffer; the result arrives on the channel.
    fn map(&self) -> std::sync::mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>> {
        let (sender, receiver) = std::sync::mpsc::channel();
        self.readback
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                // The receiver outlives the poll; a failed send only means it gave up.
                let _ = sender.send(r);
            });
        receiver
    }

    /// The mapped values (after [`Resolved::map`] and a poll), unmapped again.
    fn values(&self) -> std::result::Result<Vec<u64>, String> {
        let mapped = self
            .readback
            .get_mapped_range(..)
            .map_err(|e| e.to_string())?;
        let values = mapped
            .chunks_exact(8)
            .map(bytemuck::pod_read_unaligned::<u64>)
            .collect();
        drop(mapped);
        self.readback.unmap();
        Ok(values)
    }
}

/// GPU figures of one frame ([`GpuTimer::read`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuFrame {
    /// Beginning of the first pass (pre-pass or direct) to the end of the
    /// tone-map pass.
    pub total_ms: f64,
    /// The depth pre-pass, if the frame had one.
    pub prepass_ms: Option<f64>,
    /// The direct pass.
    pub direct_ms: f64,
    /// The tone-map pass.
    pub tonemap_ms: f64,
    /// Fragment-shader invocations of the direct pass, where the device
    /// counts them.
    pub fragments: Option<u64>,
}

/// Timestamp queries around each pass of a frame, and the direct pass's
/// fragment count where the device has statistics queries (module doc);
/// owned by the renderer.
#[derive(Debug)]
pub struct GpuTimer {
    timestamps: Resolved,
    statistics: Option<Resolved>,
}

impl GpuTimer {
    /// A timer, or `None` when `device` lacks `TIMESTAMP_QUERY`.
    pub fn new(device: &wgpu::Device) -> Option<GpuTimer> {
        let features = device.features();
        if !features.contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let statistics = features
            .contains(wgpu::Features::PIPELINE_STATISTICS_QUERY)
            .then(|| {
                Resolved::new(
                    device,
                    "ivg fragment statistics",
                    wgpu::QueryType::PipelineStatistics(
                        wgpu::PipelineStatisticsTypes::FRAGMENT_SHADER_INVOCATIONS,
                    ),
                    1,
                )
            });
        Some(GpuTimer {
            timestamps: Resolved::new(
                device,
                "ivg frame timestamps",
                wgpu::QueryType::Timestamp,
                TIMESTAMPS,
            ),
            statistics,
        })
    }

    /// The timestamp writes of a pass whose queries are `(begin, end)`.
    pub fn pass_writes(&self, (begin, end): (u32, u32)) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.timestamps.set,
            beginning_of_pass_write_index: Some(begin),
            end_of_pass_write_index: Some(end),
        }
    }

    /// The fragment-statistics query set (one query), if the device has one.
    pub fn statistics(&self) -> Option<&wgpu::QuerySet> {
        self.statistics.as_ref().map(|s| &s.set)
    }

    /// Resolves every query into the readback buffers (end of a frame's encoder).
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        self.timestamps.resolve(encoder);
        if let Some(s) = &self.statistics {
            s.resolve(encoder);
        }
    }

    /// Milliseconds between the first and last timestamp of the last
    /// submitted frame (waits for the GPU).
    pub fn read_milliseconds(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        prepass: bool,
    ) -> Result<f64> {
        Ok(self.read(device, queue, prepass)?.total_ms)
    }

    /// The figures of the last submitted frame, which had a depth pre-pass
    /// or not (waits for the GPU).
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        prepass: bool,
    ) -> Result<GpuFrame> {
        let failed = |message: String| RenderError::Readback {
            what: "frame timestamps".into(),
            message,
        };
        let receivers: Vec<_> = std::iter::once(&self.timestamps)
            .chain(&self.statistics)
            .map(Resolved::map)
            .collect();
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| failed(e.to_string()))?;
        for r in receivers {
            r.recv()
                .map_err(|e| failed(e.to_string()))?
                .map_err(|e| failed(e.to_string()))?;
        }
        let t = self.timestamps.values().map_err(failed)?;
        let fragments = match &self.statistics {
            Some(s) => s.values().map_err(failed)?.first().copied(),
            None => None,
        };
        let period = f64::from(queue.get_timestamp_period());
        let ms = |(a, b): (u32, u32)| {
            let (a, b) = (t[a as usize], t[b as usize]);
            b.wrapping_sub(a) as f64 * period * 1e-6
        };
        let first = if prepass {
            PREPASS_QUERIES.0
        } else {
            DIRECT_QUERIES.0
        };
        Ok(GpuFrame {
            total_ms: ms((first, TONEMAP_QUERIES.1)),
            prepass_ms: prepass.then(|| ms(PREPASS_QUERIES)),
            direct_ms: ms(DIRECT_QUERIES),
            tonemap_ms: ms(TONEMAP_QUERIES),
            fragments,
        })
    }
}

/// Per-frame milliseconds of a run of frames.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTimes {
    /// One entry per timed frame, in order, by [`FrameTimes::method`].
    pub milliseconds: Vec<f64>,
    /// The same frames by the wall clock, submit to idle (equal to
    /// `milliseconds` for [`TimingMethod::WallClock`]). Worth printing
    /// beside GPU timestamps: on a software rasteriser such as llvmpipe the
    /// timestamps may not cover all deferred rasterisation work.
    pub wall_milliseconds: Vec<f64>,
    /// How they were measured.
    pub method: TimingMethod,
    /// Per timed frame, GPU milliseconds of the direct and the tone-map
    /// pass (empty when timed by the wall clock).
    pub pass_milliseconds: Vec<(f64, f64)>,
    /// Per timed frame, GPU milliseconds of the depth pre-pass (empty
    /// without one or without timestamps).
    pub prepass_milliseconds: Vec<f64>,
    /// Fragment-shader invocations of the last frame's direct pass, where
    /// the device counts them.
    pub fragments: Option<u64>,
}

impl FrameTimes {
    /// The `q`-quantile (0 = fastest, 0.5 = median, 1 = slowest) of
    /// `milliseconds`, nearest rank.
    pub fn quantile(&self, q: f64) -> f64 {
        quantile(&self.milliseconds, q)
    }

    /// The median.
    pub fn median(&self) -> f64 {
        self.quantile(0.5)
    }

    /// The median of `wall_milliseconds`.
    pub fn wall_median(&self) -> f64 {
        quantile(&self.wall_milliseconds, 0.5)
    }

    /// Median GPU milliseconds of the direct and the tone-map pass, if timed
    /// by timestamps.
    pub fn pass_medians(&self) -> Option<(f64, f64)> {
        if self.pass_milliseconds.is_empty() {
            return None;
        }
        let (d, t): (Vec<f64>, Vec<f64>) = self.pass_milliseconds.iter().copied().unzip();
        Some((quantile(&d, 0.5), quantile(&t, 0.5)))
    }

    /// Median GPU milliseconds of the depth pre-pass, if frames had one.
    pub fn prepass_median(&self) -> Option<f64> {
        (!self.prepass_milliseconds.is_empty()).then(|| quantile(&self.prepass_milliseconds, 0.5))
    }

    /// Fragments shaded per pixel of a `width × height` frame (overdraw,
    /// with the uncovered pixels counted as 0), if the device counts them.
    pub fn fragments_per_pixel(&self, (width, height): (u32, u32)) -> Option<f64> {
        self.fragments
            .map(|f| f as f64 / (f64::from(width) * f64::from(height)))
    }
}

fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    v[i]
}

/// Milliseconds of each of `frames` frames at `width × height`, after
/// `warmup` uncounted ones, waiting for the GPU after each: GPU timestamps
/// when the renderer's device has `TIMESTAMP_QUERY`, else the wall clock.
pub fn frame_times(
    renderer: &mut Renderer,
    camera: &Camera,
    options: &RenderOptions,
    (width, height): (u32, u32),
    warmup: u32,
    frames: u32,
) -> Result<FrameTimes> {
    let timed = warmed_up(renderer, camera, options, (width, height), warmup, frames)?;
    let target = timed.target();
    let gpu = renderer.enable_gpu_timer();
    let mut milliseconds = Vec::with_capacity(frames as usize);
    let mut wall_milliseconds = Vec::with_capacity(frames as usize);
    let mut pass_milliseconds = Vec::new();
    let mut prepass_milliseconds = Vec::new();
    let mut fragments = None;
    for _ in 0..frames {
        let start = Instant::now();
        renderer.render(&target, camera, options)?;
        wait(renderer)?;
        let wall = start.elapsed().as_secs_f64() * 1e3;
        milliseconds.push(match renderer.gpu_frame() {
            Some(frame) => {
                let frame = frame?;
                pass_milliseconds.push((frame.direct_ms, frame.tonemap_ms));
                prepass_milliseconds.extend(frame.prepass_ms);
                fragments = frame.fragments;
                frame.total_ms
            }
            None => wall,
        });
        wall_milliseconds.push(wall);
    }
    Ok(FrameTimes {
        milliseconds,
        wall_milliseconds,
        pass_milliseconds,
        prepass_milliseconds,
        fragments,
        method: if gpu {
            TimingMethod::GpuTimestamps
        } else {
            TimingMethod::WallClock
        },
    })
}

fn wait(renderer: &Renderer) -> Result<()> {
    renderer
        .device()
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| RenderError::Wgpu {
            during: "waiting for timed frames".into(),
            message: e.to_string(),
        })
}

/// The offscreen sRGB texture frames are timed into.
struct TimedTarget {
    view: wgpu::TextureView,
    width: u32,
    height: u32,
}

const TIMED_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

impl TimedTarget {
    fn new(renderer: &Renderer, width: u32, height: u32) -> TimedTarget {
        let format = TIMED_FORMAT;
        let texture = renderer.device().create_texture(&wgpu::TextureDescriptor {
            label: Some("timed frames"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        TimedTarget {
            view: texture.create_view(&Default::default()),
            width,
            height,
        }
    }

    fn target(&self) -> RenderTarget<'_> {
        RenderTarget {
            view: &self.view,
            format: TIMED_FORMAT,
            width: self.width,
            height: self.height,
        }
    }
}
