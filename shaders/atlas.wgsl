// Atlas lookup: the detail normal at (triangle, barycentric) from the
// triangle-packed normal atlas of ivg_apo::atlas (its module doc has the
// layout). The CPU twin is `Atlas::lookup` / `Atlas::sample`.
//
// How to include: like apo.wgsl, this file declares its bindings in group 3
// (the detail group; bindings 10..12 here, 8..9 are the APO's, 0..2 the grid's) and is
// concatenated before the including shader's source
// (ivg_render::shaders::ATLAS first); the pipeline layout puts
// `ivg_render::detail::detail_bind_group_layout` at index 3.
//
// Pages: a 2D array texture, Rgba8Snorm, P × P texels, one layer per page;
// texel (x, y) of layer l is `texels[(l · P + y) · P + x]` of the CPU atlas,
// (x, y, z) = the unit normal · 127, alpha = 127 where baked. Sampled with
// clamp-to-edge addressing and linear min/mag filtering at level 0, which
// is what `Atlas::sample` computes (up to the sampler's fixed-point weights).
// Charts: one 32-byte record per triangle, `corner_uvs[t]` (normalised texel
// coordinates, 3 × vec2) then `triangle_layers[t]` and a pad word.

struct AtlasChart {
    uv0: vec2<f32>,
    uv1: vec2<f32>,
    uv2: vec2<f32>,
    layer: u32,
    pad: u32,
}

@group(3) @binding(10) var atlas_pages: texture_2d_array<f32>;
@group(3) @binding(11) var atlas_sampler: sampler;
@group(3) @binding(12) var<storage, read> atlas_charts: array<AtlasChart>;

// Bilinear sample of page `layer` at normalised `uv`, normalised
// (Atlas::sample; a zero vector, e.g. between unbaked texels, gives +z).
fn atlas_sample(layer: u32, uv: vec2<f32>) -> vec3<f32> {
    let v = textureSampleLevel(atlas_pages, atlas_sampler, uv, i32(layer), 0.0).xyz;
    let len = length(v);
    if !(len > 0.0) {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    return v / len;
}

// The normal at barycentric `bary` of triangle `t`: the corner UVs
// interpolated (what the rasteriser would do) and sampled (Atlas::lookup).
// A triangle out of range gives +z (the CPU returns None).
fn atlas_lookup(t: u32, bary: vec3<f32>) -> vec3<f32> {
    if t >= arrayLength(&atlas_charts) {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    let c = atlas_charts[t];
    let uv = c.uv0 * bary.x + c.uv1 * bary.y + c.uv2 * bary.z;
    return atlas_sample(c.layer, uv);
}
