// Display transform: linear HDR radiance → exposure (manual, or measured by
// exposure.wgsl) → tone map → output encoding. The same pass serves the viewer and headless captures.
//
// Variant (pipeline-overridable constant, chosen by crates/render/src/tonemap.rs):
//   ENCODE_SRGB  apply the sRGB transfer function in the shader, for UNORM
//                targets that are not *Srgb formats. *Srgb targets are encoded
//                by the hardware; float targets receive linear values.

override ENCODE_SRGB: bool = false;

const TONE_MAP_NONE: u32 = 0u;
const TONE_MAP_REINHARD: u32 = 1u;
const TONE_MAP_ACES: u32 = 2u;

// GpuTonemap v3 (crates/render/src/tonemap.rs).
struct Params {
    // Manual: the exposure. Automatic: a multiplier on the measured one.
    exposure: f32,
    tone_map: u32,
    // 1: multiply by the exposure exposure.wgsl measured, and roll off the
    // highlights above it.
    auto_exposure: u32,
    // Exposed luminance the measured percentile luminance is rolled off to
    // (0: no roll-off).
    highlight: f32,
}

// ExposureState v1, written by exposure.wgsl.
struct ExposureState {
    exposure: f32,
    log_average: f32,
    samples: f32,
    highlight: f32,
}

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: Params;
@group(0) @binding(2) var<storage, read> measured: ExposureState;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the screen.
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - vec2<f32>(1.0), 0.0, 1.0);
}

// Narkowicz 2015, "ACES Filmic Tone Mapping Curve".
fn aces(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Highlight roll-off (crates/render/src/tonemap.rs, `rolloff`): the exposed
// luminance Y above the knee k = T/2 is compressed so that w (the exposed
// percentile luminance) lands on T, smoothly (slope 1 at the knee):
//   Y' = k + (Y − k) / (1 + (Y − k)/c),   c = (w − k) / ((w − k)/(T − k) − 1)
// and the colour is scaled by Y'/Y, keeping its hue. Nothing changes when
// w ≤ T (the frame's highlights already fit).
fn rolloff(x: vec3<f32>, w: f32, t: f32) -> vec3<f32> {
    let k = 0.5 * t;
    let y = dot(x, vec3<f32>(0.2126, 0.7152, 0.0722));
    if !(t > 0.0) || !(w > t) || !(y > k) {
        return x;
    }
    let c = (w - k) / ((w - k) / (t - k) - 1.0);
    let rolled = k + (y - k) / (1.0 + (y - k) / c);
    return x * (rolled / y);
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let low = c * 12.92;
    let high = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - vec3<f32>(0.055);
    return select(high, low, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    var exposure = params.exposure;
    var radiance = textureLoad(hdr, vec2<i32>(position.xy), 0).rgb;
    if params.auto_exposure == 1u {
        exposure *= measured.exposure;
        radiance = rolloff(radiance * exposure, exposure * measured.highlight, params.highlight);
    } else {
        radiance *= exposure;
    }
    var mapped = radiance;
    switch params.tone_map {
        case TONE_MAP_REINHARD: {
            mapped = radiance / (vec3<f32>(1.0) + radiance);
        }
        case TONE_MAP_ACES: {
            mapped = aces(radiance);
        }
        default: {}
    }
    if ENCODE_SRGB {
        mapped = linear_to_srgb(clamp(mapped, vec3<f32>(0.0), vec3<f32>(1.0)));
    }
    return vec4<f32>(mapped, 1.0);
}
