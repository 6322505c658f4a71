// Direct light from punctual lights (point, spot, directional) and area
// lights (emissive triangles) with shadow maps, base colour and emission
// textures and optional tangent-space normal maps. Writes linear HDR
// radiance; tonemap.wgsl turns it into display values.
//
// The light formulas mirror ivg_scene::light (Light::incident, spot_falloff,
// range_window) and ivg_scene::area_light (triangle_irradiance) step for
// step: change both or neither.
//
// Variants (pipeline-overridable constants, chosen by crates/render/src/direct.rs):
//   HAS_SHADOWS     shadow-map lookups (false when no light casts shadows)
//   HAS_AREA_LIGHTS emitters drawn as area lights (false when there are none, or
//                   no direct light is drawn: lavapipe runs an untaken branch masked)
//   HAS_NORMAL_MAP  tangent-space normal map (entry point vs_normal_mapped feeds tangents)
//   HAS_GRIDS       indirect light from the object's grid (grid.wgsl, prepended to this file)
//   HAS_APO         detail normal from the object's APO at its object-space position
//                   (apo.wgsl, prepended)
//   HAS_ATLAS       detail normal from the object's atlas at (triangle, barycentric)
//                   (atlas.wgsl, prepended; entry point vs_atlas pulls the vertices)
// The detail normal replaces the interpolated normal for direct light and the
// grid lookup; the shadow receiver offset keeps the interpolated one.

override HAS_SHADOWS: bool = true;
override HAS_AREA_LIGHTS: bool = false;
override HAS_NORMAL_MAP: bool = false;
override HAS_GRIDS: bool = false;
override HAS_APO: bool = false;
override HAS_ATLAS: bool = false;
// Linear RGB vertex colours multiply the albedo (binding 16 of group 3).
override HAS_VERTEX_COLORS: bool = false;

const PI: f32 = 3.14159265358979;
const LIGHT_POINT: u32 = 0u;
const LIGHT_SPOT: u32 = 1u;
const LIGHT_DIRECTIONAL: u32 = 2u;
const LIGHT_AREA: u32 = 3u;
// Receiver offset along the normal, in shadow-map texels at the receiver.
const NORMAL_OFFSET_TEXELS: f32 = 1.5;
// Frame.light_mode bits (RenderOptions::light).
const MODE_DIRECT: u32 = 1u;
const MODE_INDIRECT: u32 = 2u;

// GpuFrame v1 (crates/render/src/direct.rs).
struct Frame {
    view_proj: mat4x4<f32>,
    camera_position: vec4<f32>,
    light_count: u32,
    shadow_map_size: f32,
    // MODE_DIRECT (emission and punctual lights) | MODE_INDIRECT (grids).
    light_mode: u32,
    _pad1: u32,
}

// GpuLight v2 (crates/render/src/direct.rs).
struct Light {
    position: vec3<f32>,
    kind: u32,
    direction: vec3<f32>,
    // 0 = no range.
    range: f32,
    color: vec3<f32>,
    intensity: f32,
    cos_inner: f32,
    cos_outer: f32,
    // First shadow-map layer (six for a point light), -1 = no shadow.
    shadow_layer: i32,
    // World size of one shadow texel: per unit of depth (perspective) or absolute (directional).
    shadow_texel: f32,
    // Area lights: triangles first_triangle.. of area_triangles (3 corners each).
    first_triangle: u32,
    triangle_count: u32,
    // Area lights: 1 = emits from both faces.
    two_sided: u32,
    _pad: u32,
}

// GpuMaterial v1 (crates/render/src/material.rs).
struct Material {
    base_color: vec4<f32>,
    emission: vec4<f32>,
    normal_scale: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// GpuObject v1 (crates/render/src/mesh.rs).
struct Object {
    origin: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> lights: array<Light>;
@group(0) @binding(2) var<storage, read> shadow_matrices: array<mat4x4<f32>>;
@group(0) @binding(3) var shadow_maps: texture_depth_2d_array;
@group(0) @binding(4) var shadow_sampler: sampler_comparison;
// Corners of the area lights' triangles (xyz, w unused), three per triangle.
@group(0) @binding(5) var<storage, read> area_triangles: array<vec4<f32>>;

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var base_color_texture: texture_2d<f32>;
@group(1) @binding(2) var emission_texture: texture_2d<f32>;
@group(1) @binding(3) var normal_texture: texture_2d<f32>;
@group(1) @binding(4) var material_sampler: sampler;

@group(2) @binding(0) var<uniform> object: Object;

// Group 3 is shared: grid.wgsl (0..2), apo.wgsl (8..9), atlas.wgsl (10..12)
// and the atlas variant's vertex pulling (13..15, crates/render/src/detail_pass.rs):
// the mesh's GpuVertex array as floats (8 per vertex), its index buffer (sorted
// by material) and, per triangle slot of that buffer, the mesh triangle index
// the atlas is keyed by.
@group(3) @binding(13) var<storage, read> draw_vertices: array<f32>;
@group(3) @binding(14) var<storage, read> draw_indices: array<u32>;
@group(3) @binding(15) var<storage, read> draw_triangles: array<u32>;
// Linear RGB per vertex, 3 floats each (HAS_VERTEX_COLORS only).
@group(3) @binding(16) var<storage, read> vertex_colors: array<f32>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
    // Position relative to the mesh origin (the APO's frame).
    @location(4) local: vec3<f32>,
    // Barycentric coordinates in the mesh triangle (vs_atlas only).
    @location(5) bary: vec3<f32>,
    // Mesh triangle index (vs_atlas only).
    @location(6) @interpolate(flat) triangle: u32,
    // Vertex colour (1 without HAS_VERTEX_COLORS).
    @location(7) color: vec3<f32>,
}

// `index` is the vertex's index in the mesh (its colour's).
fn transform(v: VertexIn, tangent: vec4<f32>, index: u32) -> VertexOut {
    var out: VertexOut;
    out.color = vec3<f32>(1.0);
    if HAS_VERTEX_COLORS {
        let c = index * 3u;
        out.color = vec3<f32>(vertex_colors[c], vertex_colors[c + 1u], vertex_colors[c + 2u]);
    }
    let world = v.position + object.origin.xyz;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = v.normal;
    out.uv = v.uv;
    out.tangent = tangent;
    out.local = v.position;
    out.bary = vec3<f32>(0.0);
    out.triangle = 0u;
    return out;
}

// In an indexed draw (base vertex 0) vertex_index is the mesh's vertex index.
@vertex
fn vs_main(v: VertexIn, @builtin(vertex_index) index: u32) -> VertexOut {
    return transform(v, vec4<f32>(0.0), index);
}

@vertex
fn vs_normal_mapped(
    v: VertexIn,
    @location(3) tangent: vec4<f32>,
    @builtin(vertex_index) index: u32,
) -> VertexOut {
    return transform(v, tangent, index);
}

// Non-indexed draw over the index buffer's range: vertex `slot` is corner
// slot % 3 of triangle slot / 3, so its barycentric coordinate is one-hot and
// the rasteriser interpolates it (perspective-correct) to the fragment's.
@vertex
fn vs_atlas(@builtin(vertex_index) slot: u32) -> VertexOut {
    let index = draw_indices[slot];
    let i = index * 8u;
    var v: VertexIn;
    v.position = vec3<f32>(draw_vertices[i], draw_vertices[i + 1u], draw_vertices[i + 2u]);
    v.normal = vec3<f32>(draw_vertices[i + 3u], draw_vertices[i + 4u], draw_vertices[i + 5u]);
    v.uv = vec2<f32>(draw_vertices[i + 6u], draw_vertices[i + 7u]);
    var out = transform(v, vec4<f32>(0.0), index);
    let corner = slot % 3u;
    out.bary = vec3<f32>(f32(corner == 0u), f32(corner == 1u), f32(corner == 2u));
    out.triangle = draw_triangles[slot / 3u];
    return out;
}

// Light::spot_falloff.
fn spot_falloff(light: Light, from_light: vec3<f32>) -> f32 {
    if light.kind != LIGHT_SPOT {
        return 1.0;
    }
    let scale = 1.0 / max(light.cos_inner - light.cos_outer, 0.001);
    let offset = -light.cos_outer * scale;
    let t = clamp(dot(light.direction, from_light) * scale + offset, 0.0, 1.0);
    return t * t;
}

// Light::range_window.
fn range_window(light: Light, distance: f32) -> f32 {
    if light.range > 0.0 {
        let x = distance / light.range;
        let w = clamp(1.0 - x * x * x * x, 0.0, 1.0);
        return w * w;
    }
    return 1.0;
}

struct Incident {
    irradiance: vec3<f32>,
    to_light: vec3<f32>,
    distance: f32,
}

// Light::incident: irradiance per unit cosine, direction to the light, distance.
fn incident(light: Light, p: vec3<f32>) -> Incident {
    if light.kind == LIGHT_DIRECTIONAL {
        return Incident(light.color * light.intensity, -light.direction, 3.4e38);
    }
    let to_light = light.position - p;
    let d2 = dot(to_light, to_light);
    if d2 == 0.0 {
        return Incident(vec3<f32>(0.0), vec3<f32>(0.0, 1.0, 0.0), 0.0);
    }
    let d = sqrt(d2);
    let l = to_light / d;
    let scale = light.intensity * spot_falloff(light, -l) * range_window(light, d) / d2;
    return Incident(light.color * scale, l, d);
}

// area_light::triangle_irradiance: irradiance at p (unit normal n) from a
// triangle of unit radiance, clipped to the hemisphere of n (Lambert's
// polygon formula); zero behind a one-sided emitter. The clipping is
// unrolled by the number of corners above the tangent plane (no local
// arrays: software rasterisers spill dynamically indexed ones to memory).
fn triangle_irradiance(p: vec3<f32>, n: vec3<f32>, t: u32, two_sided: bool) -> f32 {
    let a = area_triangles[3u * t].xyz - p;
    let b = area_triangles[3u * t + 1u].xyz - p;
    let c = area_triangles[3u * t + 2u].xyz - p;
    let facing = dot(cross(b - a, c - a), -a);
    if !(facing > 0.0 || (two_sided && facing < 0.0)) {
        return 0.0;
    }
    let da = dot(n, a);
    let db = dot(n, b);
    let dc = dot(n, c);
    let above = u32(da >= 0.0) + u32(db >= 0.0) + u32(dc >= 0.0);
    if above == 0u {
        return 0.0;
    }
    if above == 3u {
        return 0.5 * abs(triangle_sum(a, b, c, n));
    }
    // Rotate (keeping the winding) so that x is the corner alone on its side.
    let x_is_a = (da >= 0.0) == (above == 1u);
    let x_is_b = !x_is_a && (db >= 0.0) == (above == 1u);
    let x = select(select(c, b, x_is_b), a, x_is_a);
    let y = select(select(a, c, x_is_b), b, x_is_a);
    let z = select(select(b, a, x_is_b), c, x_is_a);
    let dx = select(select(dc, db, x_is_b), da, x_is_a);
    let dy = select(select(da, dc, x_is_b), db, x_is_a);
    let dz = select(select(db, da, x_is_b), dc, x_is_a);
    let xy = x + (y - x) * (dx / (dx - dy));
    let zx = z + (x - z) * (dz / (dz - dx));
    if above == 1u {
        // x above: the triangle x, xy, zx.
        return 0.5 * abs(triangle_sum(x, xy, zx, n));
    }
    // x below: the quad xy, y, z, zx.
    return 0.5 * abs(quad_sum(xy, y, z, zx, n));
}

// Σ θ_i (n · Γ_i) over the closed triangle q0 q1 q2.
fn triangle_sum(q0: vec3<f32>, q1: vec3<f32>, q2: vec3<f32>, n: vec3<f32>) -> f32 {
    let u0 = normalize_or_zero(q0);
    let u1 = normalize_or_zero(q1);
    let u2 = normalize_or_zero(q2);
    return edge_term(u0, u1, n) + edge_term(u1, u2, n) + edge_term(u2, u0, n);
}

// Σ θ_i (n · Γ_i) over the closed quad q0 q1 q2 q3.
fn quad_sum(q0: vec3<f32>, q1: vec3<f32>, q2: vec3<f32>, q3: vec3<f32>, n: vec3<f32>) -> f32 {
    let u0 = normalize_or_zero(q0);
    let u1 = normalize_or_zero(q1);
    let u2 = normalize_or_zero(q2);
    let u3 = normalize_or_zero(q3);
    return edge_term(u0, u1, n) + edge_term(u1, u2, n) + edge_term(u2, u3, n) + edge_term(u3, u0, n);
}

// θ·(n · Γ) for the edge between unit directions u and v: (u × v)·θ/sin θ,
// with θ/sin θ → 1 as the edge shrinks.
fn edge_term(u: vec3<f32>, v: vec3<f32>, n: vec3<f32>) -> f32 {
    let c = cross(u, v);
    let s = length(c);
    let theta = atan2(s, dot(u, v));
    return dot(n, c) * select(1.0, theta / s, s > 1e-7);
}

fn normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    return select(vec3<f32>(0.0), v / l, l > 0.0);
}

// Irradiance (cosine included) at p with normal n from an area light, unoccluded.
fn area_irradiance(light: Light, p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var sum = 0.0;
    for (var t = 0u; t < light.triangle_count; t++) {
        sum += triangle_irradiance(p, n, light.first_triangle + t, light.two_sided != 0u);
    }
    return light.color * (light.intensity * sum);
}

// Fraction of the light reaching p (1 = lit), 3×3 PCF over 2×2 hardware
// comparisons. Receivers outside the light's shadow frustum are lit.
fn shadow_visibility(light: Light, p: vec3<f32>, n: vec3<f32>) -> f32 {
    if light.shadow_layer < 0 {
        return 1.0;
    }
    var layer = u32(light.shadow_layer);
    var depth = 1.0;
    if light.kind == LIGHT_POINT || light.kind == LIGHT_AREA {
        // Face order +x, -x, +y, -y, +z, -z (shadow.rs::cube_face_views).
        let v = p - light.position;
        let a = abs(v);
        if a.x >= a.y && a.x >= a.z {
            layer += select(1u, 0u, v.x > 0.0);
            depth = a.x;
        } else if a.y >= a.z {
            layer += select(3u, 2u, v.y > 0.0);
            depth = a.y;
        } else {
            layer += select(5u, 4u, v.z > 0.0);
            depth = a.z;
        }
    } else if light.kind == LIGHT_SPOT {
        depth = max(dot(p - light.position, light.direction), 0.0);
    }
    let texel = light.shadow_texel * depth;
    let receiver = p + n * (texel * NORMAL_OFFSET_TEXELS);
    let clip = shadow_matrices[layer] * vec4<f32>(receiver, 1.0);
    if clip.w <= 0.0 {
        return 1.0;
    }
    let ndc = clip.xyz / clip.w;
    if abs(ndc.x) > 1.0 || abs(ndc.y) > 1.0 || ndc.z > 1.0 || ndc.z < 0.0 {
        return 1.0;
    }
    let uv = ndc.xy * vec2<f32>(0.5, -0.5) + vec2<f32>(0.5);
    let step = 1.0 / frame.shadow_map_size;
    var sum = 0.0;
    for (var y = -1; y <= 1; y++) {
        for (var x = -1; x <= 1; x++) {
            let offset = vec2<f32>(f32(x), f32(y)) * step;
            sum += textureSampleCompareLevel(shadow_maps, shadow_sampler, uv + offset, layer, ndc.z);
        }
    }
    return sum / 9.0;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let base = textureSample(base_color_texture, material_sampler, in.uv);
    let emitted = textureSample(emission_texture, material_sampler, in.uv);
    let albedo = material.base_color.rgb * base.rgb * in.color;
    // Back faces are only drawn for double-sided materials: light them as fronts.
    let facing = select(-1.0, 1.0, front_facing);
    let interpolated = normalize(in.normal);
    let geometric = interpolated * facing;
    var n = geometric;
    if HAS_APO {
        n = apo_lookup(in.local, interpolated) * facing;
    } else if HAS_ATLAS {
        n = atlas_lookup(in.triangle, in.bary) * facing;
    } else if HAS_NORMAL_MAP {
        let texel = textureSample(normal_texture, material_sampler, in.uv).xyz * 2.0 - vec3<f32>(1.0);
        let scaled = vec3<f32>(texel.xy * material.normal_scale, texel.z);
        let t = normalize(in.tangent.xyz - geometric * dot(geometric, in.tangent.xyz)) * facing;
        let b = cross(geometric, t) * in.tangent.w;
        n = normalize(t * scaled.x + b * scaled.y + geometric * scaled.z);
    }
    var radiance = vec3<f32>(0.0);
    if HAS_GRIDS && (frame.light_mode & MODE_INDIRECT) != 0u {
        radiance += albedo / PI * grid_irradiance(in.world, n);
    }
    if (frame.light_mode & MODE_DIRECT) == 0u {
        return vec4<f32>(radiance, 1.0);
    }
    radiance += material.emission.rgb * emitted.rgb;
    for (var i = 0u; i < frame.light_count; i++) {
        let light = lights[i];
        if HAS_AREA_LIGHTS && light.kind == LIGHT_AREA {
            let e = area_irradiance(light, in.world, n);
            if all(e == vec3<f32>(0.0)) {
                continue;
            }
            var visibility = 1.0;
            if HAS_SHADOWS {
                visibility = shadow_visibility(light, in.world, geometric);
            }
            radiance += albedo / PI * e * visibility;
            continue;
        }
        let e = incident(light, in.world);
        let cosine = max(dot(n, e.to_light), 0.0);
        if cosine <= 0.0 || all(e.irradiance == vec3<f32>(0.0)) {
            continue;
        }
        var visibility = 1.0;
        if HAS_SHADOWS {
            visibility = shadow_visibility(light, in.world, geometric);
        }
        radiance += albedo / PI * e.irradiance * (cosine * visibility);
    }
    return vec4<f32>(radiance, 1.0);
}
