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
//   HAS_SURFACE     indirect light from the object's surface bake instead of a grid
//                   (surface.wgsl, prepended; entry points *_surface and fs_surface
//                   carry its coefficients as varyings)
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
// Indirect light from the surface coefficients of fs_surface (surface_c).
override HAS_SURFACE: bool = false;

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

// GpuLight v3 (crates/render/src/direct.rs).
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
    // Area lights: radius of the disc of their area (soft shadows), else 0.
    radius: f32,
    // Near and far planes of the perspective shadow views.
    shadow_depth_range: vec2<f32>,
    _pad: vec2<u32>,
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

// VertexOut and the vertex's surface coefficient slabs (surface.wgsl): 15
// of wgpu's 16 default inter-stage locations, in the surface variants only.
struct SurfaceVertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
    @location(4) local: vec3<f32>,
    @location(5) bary: vec3<f32>,
    @location(6) @interpolate(flat) triangle: u32,
    @location(7) color: vec3<f32>,
    @location(8) s0: vec4<f32>,
    @location(9) s1: vec4<f32>,
    @location(10) s2: vec4<f32>,
    @location(11) s3: vec4<f32>,
    @location(12) s4: vec4<f32>,
    @location(13) s5: vec4<f32>,
    @location(14) s6: vec4<f32>,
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
    return atlas_vertex(slot);
}

fn atlas_vertex(slot: u32) -> VertexOut {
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

// out with mesh vertex index's surface coefficients.
fn with_surface(out: VertexOut, index: u32) -> SurfaceVertexOut {
    let c = surface_coefficients(index);
    return SurfaceVertexOut(
        out.clip, out.world, out.normal, out.uv, out.tangent, out.local, out.bary, out.triangle,
        out.color, c[0], c[1], c[2], c[3], c[4], c[5], c[6],
    );
}

// The entry points above, each with the surface coefficients (HAS_SURFACE).
@vertex
fn vs_main_surface(v: VertexIn, @builtin(vertex_index) index: u32) -> SurfaceVertexOut {
    return with_surface(transform(v, vec4<f32>(0.0), index), index);
}

@vertex
fn vs_normal_mapped_surface(
    v: VertexIn,
    @location(3) tangent: vec4<f32>,
    @builtin(vertex_index) index: u32,
) -> SurfaceVertexOut {
    return with_surface(transform(v, tangent, index), index);
}

@vertex
fn vs_atlas_surface(@builtin(vertex_index) slot: u32) -> SurfaceVertexOut {
    return with_surface(atlas_vertex(slot), draw_indices[slot]);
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

// Fraction of the light reaching p (1 = lit): an area light's soft shadow
// (area_visibility), else 3×3 PCF over 2×2 hardware comparisons. Receivers
// outside the light's shadow frustum are lit.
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
    if HAS_AREA_LIGHTS && light.kind == LIGHT_AREA && light.radius > 0.0 {
        return area_visibility(light, layer, receiver, n);
    }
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

// Samples of the soft shadow's blocker search and filter.
const SOFT_SAMPLES: u32 = 16u;
// The least cosine of the light's direction to the receiver's normal that
// the filter's layout on the receiver's plane uses: below it the plane
// points would reach past the light itself, whose own surface then shadows
// them.
const GRAZING: f32 = 0.3;
// The golden angle's cosine and sine: sample i of a disc lies at radius
// sqrt((i + ½) / SOFT_SAMPLES), turned by i golden angles (a spiral that
// covers the disc evenly without a table).
const GOLDEN_COS: f32 = -0.7373688;
const GOLDEN_SIN: f32 = 0.6754903;
// Depth bias of the soft shadow's comparisons, in shadow texels of depth,
// times 1 + tan θ (θ between the receiver's normal and the light): a texel
// seen at a slant spans that much more depth.
const SOFT_BIAS_TEXELS: f32 = 1.0;

// Depth along the view axis of a stored perspective depth z (the inverse of
// far·(d − near) / (d·(far − near))).
fn shadow_linear_depth(light: Light, z: f32) -> f32 {
    let near = light.shadow_depth_range.x;
    let far = light.shadow_depth_range.y;
    return near * far / max(far - z * (far - near), 1e-30);
}

// Two unit vectors spanning the plane normal to the unit vector n.
fn plane_basis(n: vec3<f32>) -> mat2x3<f32> {
    let e1 = normalize(cross(n, select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(n.x) > 0.9)));
    return mat2x3<f32>(e1, cross(n, e1));
}

// The next point of the spiral: v turned by the golden angle.
fn golden_turn(v: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(v.x * GOLDEN_COS - v.y * GOLDEN_SIN, v.x * GOLDEN_SIN + v.y * GOLDEN_COS);
}

// Where the receiver plane point q lies in layer's view: (uv, stored depth
// it would have, depth along the view axis).
fn shadow_view_point(layer: u32, q: vec3<f32>) -> vec4<f32> {
    let c = shadow_matrices[layer] * vec4<f32>(q, 1.0);
    let ndc = c.xyz / max(c.w, 1e-30);
    return vec4<f32>(clamp(ndc.xy * vec2<f32>(0.5, -0.5) + vec2<f32>(0.5), vec2<f32>(0.0), vec2<f32>(1.0)), ndc.z, c.w);
}

// An area light's soft shadow at the receiver point p (normal n), after
// percentage-closer soft shadows (Fernando 2005) on the cube map seen from
// the light's centre, with the filter laid out on the receiver's plane:
// light point L + l (l in its disc of radius R) casts a blocker's edge at
// depth ratio s = (d_r − d_b)/d_b onto the plane displaced by
// −s·(l − ω (l·n)/(ω·n)) (ω the unit direction to the light), so the
// lookups run along the rays to those plane points. First the blockers
// within the reach of s ≤ 1 (blockers at least half-way) give their mean s,
// then the fraction of the plane points at that s the map sees lit. (ω·n is
// taken as at least GRAZING for the layout; the depth bias grows with the
// true slant.)
fn area_visibility(light: Light, layer: u32, p: vec3<f32>, n: vec3<f32>) -> f32 {
    let to_light = light.position - p;
    let omega = normalize(to_light);
    let cosine = max(dot(omega, n), 1e-3);
    let along = max(cosine, GRAZING);
    let disc = plane_basis(light.direction) * light.radius;
    // v − ω (v·n)/(ω·n), kept on the plane where ω·n is clamped.
    let slide = (omega - n * dot(omega, n)) * (1.0 / along) + n;
    let transport = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0))
        - mat3x3<f32>(slide * n.x, slide * n.y, slide * n.z);
    let spread = transport * disc;
    let size = frame.shadow_map_size;
    let near = light.shadow_depth_range.x;
    let far = light.shadow_depth_range.y;
    let slant = 1.0 + sqrt(max(1.0 - cosine * cosine, 0.0)) / cosine;
    let texel_bias = SOFT_BIAS_TEXELS * slant * light.shadow_texel * far * near / (far - near);
    var blockers = 0.0;
    var ratio = 0.0;
    var turn = vec2<f32>(1.0, 0.0);
    // Plane points on the other side of the light's own plane than p are
    // left out: there the light's own flat surface stands in the map (seen
    // edge-on from its centre), and it never shadows its own light.
    let side = dot(p - light.position, light.direction);
    for (var i = 0u; i < SOFT_SAMPLES; i++) {
        let offset = turn * sqrt((f32(i) + 0.5) / f32(SOFT_SAMPLES));
        turn = golden_turn(turn);
        let q = p - spread * offset;
        if dot(q - light.position, light.direction) * side <= 0.0 {
            continue;
        }
        let v = shadow_view_point(layer, q);
        let texel = min(vec2<i32>(v.xy * size), vec2<i32>(i32(size) - 1));
        let z = textureLoad(shadow_maps, texel, layer, 0);
        if z < v.z - texel_bias / v.w {
            let d_b = shadow_linear_depth(light, z);
            ratio += max(v.w - d_b, 0.0) / d_b;
            blockers += 1.0;
        }
    }
    if blockers == 0.0 {
        return 1.0;
    }
    let s = ratio / blockers;
    var lit = 0.0;
    var used = 0.0;
    turn = vec2<f32>(1.0, 0.0);
    for (var i = 0u; i < SOFT_SAMPLES; i++) {
        let offset = turn * sqrt((f32(i) + 0.5) / f32(SOFT_SAMPLES));
        turn = golden_turn(turn);
        let q = p - spread * (offset * s);
        if dot(q - light.position, light.direction) * side <= 0.0 {
            continue;
        }
        let v = shadow_view_point(layer, q);
        lit += textureSampleCompareLevel(shadow_maps, shadow_sampler, v.xy, layer, v.z - texel_bias / v.w);
        used += 1.0;
    }
    return select(1.0, lit / used, used > 0.0);
}

// The interpolated surface coefficients of the fragment (fs_surface).
var<private> surface_c: array<vec4<f32>, 7>;

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    return shade(in, front_facing);
}

// fs_main of an object drawn from its surface bake (HAS_SURFACE).
@fragment
fn fs_surface(in: SurfaceVertexOut, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    surface_c = array<vec4<f32>, 7>(in.s0, in.s1, in.s2, in.s3, in.s4, in.s5, in.s6);
    let v = VertexOut(in.clip, in.world, in.normal, in.uv, in.tangent, in.local, in.bary, in.triangle, in.color);
    return shade(v, front_facing);
}

// The fragment's radiance: indirect light (surface or grid) and direct light.
fn shade(in: VertexOut, front_facing: bool) -> vec4<f32> {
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
    if HAS_SURFACE && (frame.light_mode & MODE_INDIRECT) != 0u {
        radiance += albedo / PI * surface_irradiance(surface_c, n);
    } else if HAS_GRIDS && (frame.light_mode & MODE_INDIRECT) != 0u {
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
