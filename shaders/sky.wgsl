// The environment map seen where no geometry is (sky.rs): a full-screen
// triangle drawn first in the direct pass; geometry drawn after covers it.

const SKY_PI: f32 = 3.14159265358979;
const SKY_TAU: f32 = 6.28318530717959;

struct Sky {
    // Camera right × tan(yfov/2) × aspect, up × tan(yfov/2), forward.
    right: vec4<f32>,
    up: vec4<f32>,
    forward: vec4<f32>,
    // (cos α, sin α) of the map's rotation α about +Y.
    rotation: vec2<f32>,
    intensity: f32,
    _pad: f32,
};

@group(0) @binding(0) var<uniform> sky: Sky;
@group(0) @binding(1) var sky_map: texture_2d<f32>;

struct SkyOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) ndc: vec2<f32>,
};

@vertex
fn vs_sky(@builtin(vertex_index) i: u32) -> SkyOut {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    var out: SkyOut;
    out.clip = vec4<f32>(xy, 1.0, 1.0);
    out.ndc = xy;
    return out;
}

@fragment
fn fs_sky(in: SkyOut) -> @location(0) vec4<f32> {
    let d = normalize(sky.forward.xyz + in.ndc.x * sky.right.xyz + in.ndc.y * sky.up.xyz);
    // The inverse rotation R_y(−α), then (u, v) = (φ / 2π, θ / π) as in
    // EnvironmentMap::coordinates: θ from +Y, φ = atan2(z, x) in [0, 2π).
    let c = sky.rotation.x;
    let s = sky.rotation.y;
    let m = vec3<f32>(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
    var phi = atan2(m.z, m.x);
    if phi < 0.0 {
        phi += SKY_TAU;
    }
    let size = textureDimensions(sky_map);
    let u = phi / SKY_TAU;
    let v = acos(clamp(m.y, -1.0, 1.0)) / SKY_PI;
    let x = min(u32(u * f32(size.x)), size.x - 1u);
    let y = min(u32(v * f32(size.y)), size.y - 1u);
    return vec4<f32>(textureLoad(sky_map, vec2<u32>(x, y), 0).rgb * sky.intensity, 1.0);
}
