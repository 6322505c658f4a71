// Automatic exposure: the log-average luminance of the HDR frame, smoothed
// over frames, written to a small storage buffer that tonemap.wgsl reads.
// One workgroup; the CPU twin is ivg_render::tonemap::auto_exposure_of.
//
// Samples: an S_x × S_y lattice of pixel centres, S = min(size, 128) per
// axis, sample (i, j) at pixel (⌊(i + ½)·W/S_x⌋, ⌊(j + ½)·H/S_y⌋).
// Luminance Y = 0.2126 R + 0.7152 G + 0.0722 B; samples with Y ≤ 0 (the
// background, unlit surfaces in direct-only views) or not finite are left
// out, log2 Y is clamped to [-20, 20].
//   log_avg = mean(log2 Y),   Y_p = upper edge of the histogram bin (¼ EV
//   bins over [-20, 20]) holding the p-th fraction of the lit samples,
//   target = key / 2^log_avg
// Highlights are not protected by darkening the frame: tonemap.wgsl rolls
// off the luminance above a knee so that Y_p, exposed, lands below white.
//   exposure = 2^(mix(log2 previous, log2 target, blend))   (smoothing in EV)
// A previous exposure ≤ 0 (a fresh buffer) or blend = 1 takes the target
// at once; a frame with no lit sample keeps the previous exposure.

// GpuAutoExposure v2 (crates/render/src/tonemap.rs).
struct Params {
    key: f32,
    blend: f32,
    percentile: f32,
    _pad: f32,
}

// ExposureState v1: written here, read by tonemap.wgsl.
struct State {
    exposure: f32,
    log_average: f32,
    samples: f32,
    highlight: f32,
}

const SAMPLES: u32 = 128u;
const THREADS: u32 = 256u;
const BINS: u32 = 160u;
const BINS_PER_EV: f32 = 4.0;

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: Params;
@group(0) @binding(2) var<storage, read_write> state: State;

var<workgroup> sums: array<f32, THREADS>;
var<workgroup> counts: array<f32, THREADS>;
var<workgroup> histogram: array<atomic<u32>, BINS>;

@compute @workgroup_size(256)
fn cs_main(@builtin(local_invocation_index) t: u32) {
    for (var b = t; b < BINS; b += THREADS) {
        atomicStore(&histogram[b], 0u);
    }
    workgroupBarrier();
    let size = textureDimensions(hdr);
    let n = min(size, vec2<u32>(SAMPLES));
    var sum = 0.0;
    var count = 0.0;
    for (var k = t; k < n.x * n.y; k += THREADS) {
        let ij = vec2<u32>(k % n.x, k / n.x);
        let p = vec2<u32>((vec2<f32>(ij) + vec2<f32>(0.5)) * vec2<f32>(size) / vec2<f32>(n));
        let c = textureLoad(hdr, vec2<i32>(min(p, size - vec2<u32>(1u))), 0).rgb;
        let y = dot(c, vec3<f32>(0.2126, 0.7152, 0.0722));
        // y == y rejects NaN; the upper bound rejects +inf.
        if y > 0.0 && y == y && y < 3.0e38 {
            let ev = clamp(log2(y), -20.0, 20.0);
            sum += ev;
            count += 1.0;
            let bin = min(u32((ev + 20.0) * BINS_PER_EV), BINS - 1u);
            atomicAdd(&histogram[bin], 1u);
        }
    }
    sums[t] = sum;
    counts[t] = count;
    workgroupBarrier();
    for (var stride = THREADS / 2u; stride > 0u; stride /= 2u) {
        if t < stride {
            sums[t] += sums[t + stride];
            counts[t] += counts[t + stride];
        }
        workgroupBarrier();
    }
    if t == 0u {
        let previous = state.exposure;
        var exposure = previous;
        var log_average = state.log_average;
        var highlight = state.highlight;
        if counts[0] > 0.0 {
            log_average = sums[0] / counts[0];
            // Bins are counted in integers, so the percentile is exact.
            let rank = u32(ceil(params.percentile * counts[0]));
            var seen = 0u;
            var bin = 0u;
            for (; bin < BINS; bin++) {
                seen += atomicLoad(&histogram[bin]);
                if seen >= rank {
                    break;
                }
            }
            highlight = exp2(f32(min(bin, BINS - 1u) + 1u) / BINS_PER_EV - 20.0);
            let target_ev = log2(params.key) - log_average;
            if previous > 0.0 && params.blend < 1.0 {
                exposure = exp2(mix(log2(previous), target_ev, params.blend));
            } else {
                exposure = exp2(target_ev);
            }
        } else if previous <= 0.0 {
            exposure = 1.0;
        }
        state.exposure = exposure;
        state.log_average = log_average;
        state.samples = counts[0];
        state.highlight = highlight;
    }
}
