// APO lookup: the detail normal at an object-space position, from the
// appearance-preserving octree of ivg_apo::octree (its module doc has the
// layout). The CPU twin is `Apo::lookup_word` / `Apo::lookup`; this file
// mirrors it line for line, so both follow the same traversal and return the
// same leaf word for the same point.
//
// How to include: this file declares its own bindings in group 3, the
// "detail" group (groups 0..2 belong to direct.wgsl: frame, material,
// object; wgpu's default max_bind_groups is 4, so the direct pass shares
// group 3 with the grid, whose bindings are 0..2). A shader that wants APO
// detail is built from the concatenation `APO + its own source`
// (ivg_render::shaders::APO first) and calls `apo_lookup`; the pipeline
// layout puts `ivg_render::detail::detail_bind_group_layout` at index 3.
// Bindings 8 and 9 are the APO's, 10..12 atlas.wgsl's, so both files can be
// concatenated into one shader (and with grid.wgsl).
//
// Uniform (Apo::gpu_uniform, 32 bytes):
//   words 0..3 = origin.xyz, size (f32 bits), 4 = max_depth D,
//   5 = node count, 6..7 = 0.
// Nodes (one u32 each, root at 0):
//   leaf:  bit 31 set, bits 0..30 = octahedral normal (15 + 15 bits)
//   inner: bits 0..8 = child mask m, bits 8..31 = first child f;
//          child slot c lives at f + popcount(m & ((1 << c) - 1)).

struct ApoUniform {
    origin: vec3<f32>,
    size: f32,
    max_depth: u32,
    node_count: u32,
    pad0: u32,
    pad1: u32,
}

@group(3) @binding(8) var<uniform> apo: ApoUniform;
@group(3) @binding(9) var<storage, read> apo_nodes: array<u32>;

const APO_LEAF_BIT: u32 = 0x80000000u;
const APO_NORMAL_BITS: u32 = 15u;

// The leaf word covering `p`, or 0 (never a leaf: leaves have bit 31) outside
// the cube or in an absent cell. Integer ops only, as on the CPU.
fn apo_lookup_word(p: vec3<f32>) -> u32 {
    // Same expression as the CPU (a true division, then the exact ×2^D), so
    // cell coordinates agree bit for bit.
    let r = (p - apo.origin) / apo.size;
    // NaN fails both comparisons, as on the CPU.
    if !(all(r >= vec3<f32>(0.0)) && all(r <= vec3<f32>(1.0))) {
        return 0u;
    }
    let depth = apo.max_depth;
    let cells = f32(1u << depth);
    let max_cell = (1u << depth) - 1u;
    let q = min(vec3<u32>(r * cells), vec3<u32>(max_cell));
    var index = 0u;
    for (var level = 0u; level <= depth; level += 1u) {
        if index >= apo.node_count {
            return 0u;
        }
        let word = apo_nodes[index];
        if (word & APO_LEAF_BIT) != 0u {
            return word;
        }
        if level == depth {
            return 0u;
        }
        let s = depth - 1u - level;
        let c = ((q.x >> s) & 1u) | (((q.y >> s) & 1u) << 1u) | (((q.z >> s) & 1u) << 2u);
        let mask = word & 0xffu;
        if (mask & (1u << c)) == 0u {
            return 0u;
        }
        let first = (word >> 8u) & 0x7fffffu;
        index = first + countOneBits(mask & ((1u << c) - 1u));
    }
    return 0u;
}

fn apo_sign_not_zero(v: vec2<f32>) -> vec2<f32> {
    return select(vec2<f32>(-1.0), vec2<f32>(1.0), v >= vec2<f32>(0.0));
}

// ivg_apo::octahedral::decode with `bits` = 15 (word without its leaf bit).
fn apo_decode_normal(word: u32) -> vec3<f32> {
    let mask = (1u << APO_NORMAL_BITS) - 1u;
    let max_code = f32(mask);
    let u = f32(word & mask) / max_code * 2.0 - 1.0;
    let v = f32((word >> APO_NORMAL_BITS) & mask) / max_code * 2.0 - 1.0;
    let e = vec2<f32>(u, v);
    let z = 1.0 - abs(e.x) - abs(e.y);
    var xy = e;
    if z < 0.0 {
        xy = (vec2<f32>(1.0) - vec2<f32>(abs(e.y), abs(e.x))) * apo_sign_not_zero(e);
    }
    let n = vec3<f32>(xy, z);
    let len = length(n);
    // glam's normalize_or(Z); unreachable for decoded words (|n|₁ = 1).
    if !(len > 0.0) {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    return n / len;
}

// The detail normal at `p` for a fragment whose interpolated unit normal is
// `interpolated`: the leaf normal, or `interpolated` on a miss or where the
// leaf faces away from it (a thin part's other side). Apo::lookup.
fn apo_lookup(p: vec3<f32>, interpolated: vec3<f32>) -> vec3<f32> {
    let word = apo_lookup_word(p);
    if word != 0u {
        let n = apo_decode_normal(word & ~APO_LEAF_BIT);
        if dot(n, interpolated) >= 0.0 {
            return n;
        }
    }
    return interpolated;
}
