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
//! The GPU's own clocks are `gpu_timer`'s.

use std::time::Instant;

use ivg_scene::Camera;

use crate::error::{RenderError, Result};
use crate::renderer::{RenderOptions, RenderTarget, Renderer};

/// What is timed: frames from `camera` with `options` at `size` (width,
/// height), `frames` counted after `warmup` uncounted ones (≥ 1 counted).
#[derive(Clone, Copy, Debug)]
pub struct FrameRun<'a> {
    /// The view.
    pub camera: &'a Camera,
    /// How each frame is drawn.
    pub options: &'a RenderOptions,
    /// Width and height in pixels.
    pub size: (u32, u32),
    /// Frames drawn first and not counted (pipelines, shadow maps).
    pub warmup: u32,
    /// Frames counted.
    pub frames: u32,
}

/// Milliseconds per frame over the run's counted frames.
pub fn frame_milliseconds(renderer: &mut Renderer, run: &FrameRun<'_>) -> Result<f64> {
    let timed = warmed_up(renderer, run)?;
    let target = timed.target();
    let start = Instant::now();
    for _ in 0..run.frames {
        renderer.render(&target, run.camera, run.options)?;
    }
    wait(renderer)?;
    Ok(start.elapsed().as_secs_f64() * 1e3 / f64::from(run.frames))
}

/// A `width × height` target after `warmup` frames of `options` with the
/// GPU idle again: where both timers start (zero `frames` is an error).
fn warmed_up(renderer: &mut Renderer, run: &FrameRun<'_>) -> Result<TimedTarget> {
    let FrameRun {
        camera,
        options,
        size: (width, height),
        warmup,
        frames,
    } = *run;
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
    /// GPU timestamps around the frame's passes (`GpuTimer`).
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

/// Milliseconds of each of the run's counted frames, waiting for the GPU
/// after each: GPU timestamps when the renderer's device has
/// `TIMESTAMP_QUERY`, else the wall clock.
pub fn frame_times(renderer: &mut Renderer, run: &FrameRun<'_>) -> Result<FrameTimes> {
    let FrameRun {
        camera,
        options,
        frames,
        ..
    } = *run;
    let timed = warmed_up(renderer, run)?;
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
        let texture = crate::gpu::texture_2d(
            renderer.device(),
            "timed frames",
            (width, height),
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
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
