//! GPU timestamps and pass statistics around a frame's passes, for the
//! renderer to write and [`crate::timing`] to report. In a module of its own
//! so that the renderer (which writes the queries) and the frame timers
//! (which drive the renderer) do not import each other.
//!
//! Layout (`GpuTimer`): each timed pass writes one query at its
//! beginning and one at its end, `[direct begin, direct end, tone-map begin,
//! tone-map end, pre-pass begin, pre-pass end]` (`DIRECT_QUERIES`,
//! `TONEMAP_QUERIES`, `PREPASS_QUERIES`), so a frame's figure is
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

use crate::error::Result;

/// Timestamp queries written at the beginning and end of the direct pass.
pub(crate) const DIRECT_QUERIES: (u32, u32) = (0, 1);
/// Timestamp queries written at the beginning and end of the tone-map pass.
pub(crate) const TONEMAP_QUERIES: (u32, u32) = (2, 3);
/// Timestamp queries written at the beginning and end of the depth pre-pass.
pub(crate) const PREPASS_QUERIES: (u32, u32) = (4, 5);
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

    /// The resolved values of the last submitted frame (waits for the GPU).
    fn values(&self, device: &wgpu::Device, what: &str) -> Result<Vec<u64>> {
        let bytes = crate::gpu::read_mapped(device, &self.readback, what)?;
        Ok(bytes
            .chunks_exact(8)
            .map(bytemuck::pod_read_unaligned::<u64>)
            .collect())
    }
}

/// GPU figures of one frame ([`GpuTimer::read`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GpuFrame {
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
pub(crate) struct GpuTimer {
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
    pub(crate) fn pass_writes(
        &self,
        (begin, end): (u32, u32),
    ) -> wgpu::RenderPassTimestampWrites<'_> {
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

    /// The figures of the last submitted frame, which had a depth pre-pass
    /// or not (waits for the GPU).
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        prepass: bool,
    ) -> Result<GpuFrame> {
        let t = self.timestamps.values(device, "frame timestamps")?;
        let fragments = match &self.statistics {
            Some(s) => s.values(device, "pass statistics")?.first().copied(),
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
