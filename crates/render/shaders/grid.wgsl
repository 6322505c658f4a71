// Indirect light from a baked irradiance-vector grid (Pacanowski et al. 2008):
// the paper's reconstruction, read from one Rgba16Float 3D texture per grid
// filtered by the texture hardware. The layout and the formulas are in
// crates/render/src/grid.rs (module doc); its CPU twin, grid::CpuGrid,
// mirrors these functions step for step: change both or neither.
//
// This file is prepended to direct.wgsl (fs_main calls grid_irradiance when
// HAS_GRIDS) and to grid_eval.wgsl (the compute twin that compares it with
// the CPU); basis.wgsl is prepended to it.

// Which reconstruction basis the grid's texels hold (the BASIS_* codes of
// basis.wgsl): one per pipeline variant, so only that basis runs.
override GRID_BASIS: u32 = 0u;

// GpuGrid v2 (crates/render/src/grid.rs).
struct Grid {
    // World position of vertex (0, 0, 0) (origin + n·offset); w: 1 for
    // geometry-aware lookups, 0 for plain trilinear.
    origin: vec4<f32>,
    // basis_i · (res_i − 1) / extent_i (zero for an axis with one vertex):
    // dot(p − origin, axis_i) is p's coordinate in vertex units.
    // axis_u.w: normal offset h of the lookup point; axis_v.w: side ramp ε.
    axis_u: vec4<f32>,
    axis_v: vec4<f32>,
    axis_n: vec4<f32>,
    // (nx, ny, nz, coefficient slabs) as floats; the meta slab follows them.
    resolution: vec4<f32>,
}

@group(3) @binding(0) var<uniform> grid: Grid;
@group(3) @binding(1) var grid_texels: texture_3d<f32>;
@group(3) @binding(2) var grid_sampler: sampler;

// p in vertex units, clamped to the grid: a point outside reads the nearest
// boundary value (and the clamp keeps filtering inside one slab).
fn grid_vertex_coords(p: vec3<f32>) -> vec3<f32> {
    let d = p - grid.origin.xyz;
    let t = vec3<f32>(dot(d, grid.axis_u.xyz), dot(d, grid.axis_v.xyz), dot(d, grid.axis_n.xyz));
    return clamp(t, vec3<f32>(0.0), grid.resolution.xyz - vec3<f32>(1.0));
}

// The lookup in progress (grid_begin): geometry-aware or filtered, and the
// aware lookup's cell corners and weights (corner c: bit 0 x, 1 y, 2 z).
var<private> grid_aware: bool;
var<private> grid_lo: vec3<u32>;
var<private> grid_hi: vec3<u32>;
var<private> grid_weight: array<f32, 8>;

// Texel of vertex v in slab s (no filtering).
fn grid_texel(v: vec3<u32>, slab: u32) -> vec4<f32> {
    let z = slab * u32(grid.resolution.z) + v.z;
    return textureLoad(grid_texels, vec3<i32>(i32(v.x), i32(v.y), i32(z)), 0);
}

fn grid_corner(c: u32) -> vec3<u32> {
    let up = vec3<bool>((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u);
    return select(grid_lo, grid_hi, up);
}

// World step of one vertex along an axis: axis / |axis|² (0 for a zero axis).
fn grid_step(axis: vec3<f32>) -> vec3<f32> {
    let l2 = dot(axis, axis);
    return select(vec3<f32>(0.0), axis / max(l2, 1e-30), l2 > 0.0);
}

// Starts a lookup at p with unit normal n and returns the vertex coordinates
// to filter at (plain) or sets the corner weights (geometry-aware): the
// weights of crates/bake/src/interpolation.rs, fallbacks included.
fn grid_begin(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    grid_aware = grid.origin.w > 0.5;
    if !grid_aware {
        return grid_vertex_coords(p);
    }
    let t = grid_vertex_coords(p + n * grid.axis_u.w);
    let top = vec3<u32>(grid.resolution.xyz) - vec3<u32>(1u);
    let fl = floor(t);
    grid_lo = min(vec3<u32>(fl), top);
    grid_hi = min(grid_lo + vec3<u32>(1u), top);
    let f = t - fl;
    let meta_slab = u32(grid.resolution.w);
    let su = grid_step(grid.axis_u.xyz);
    let sv = grid_step(grid.axis_v.xyz);
    let sn = grid_step(grid.axis_n.xyz);
    let eps = grid.axis_v.w;
    var tri: array<f32, 8>;
    var valid: array<f32, 8>;
    var aware: array<f32, 8>;
    var sum_aware = 0.0;
    var sum_valid = 0.0;
    for (var c = 0u; c < 8u; c = c + 1u) {
        let up = vec3<bool>((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u);
        let v = grid_corner(c);
        let wv = select(vec3<f32>(1.0) - f, f, up);
        let info = grid_texel(v, meta_slab);
        let x = grid.origin.xyz + su * f32(v.x) + sv * f32(v.y) + sn * f32(v.z) + info.yzw;
        let side = clamp(dot(x - p, n) / eps + 1.0, 0.0, 1.0);
        let ok = select(0.0, 1.0, info.x > 0.5);
        tri[c] = wv.x * wv.y * wv.z;
        valid[c] = tri[c] * ok;
        aware[c] = valid[c] * side;
        sum_aware = sum_aware + aware[c];
        sum_valid = sum_valid + valid[c];
    }
    for (var c = 0u; c < 8u; c = c + 1u) {
        if sum_aware > 1e-4 {
            grid_weight[c] = aware[c] / sum_aware;
        } else if sum_valid > 1e-4 {
            grid_weight[c] = valid[c] / sum_valid;
        } else {
            grid_weight[c] = tri[c];
        }
    }
    return t;
}

// Slab s of the texture (floats 4s .. 4s+3 of every vertex) at the lookup
// grid_begin started: filtered at t, or the weighted corners.
fn grid_slab(t: vec3<f32>, slab: u32) -> vec4<f32> {
    if grid_aware {
        var out = vec4<f32>(0.0);
        for (var c = 0u; c < 8u; c = c + 1u) {
            if grid_weight[c] != 0.0 {
                out = out + grid_weight[c] * grid_texel(grid_corner(c), slab);
            }
        }
        return out;
    }
    let r = grid.resolution;
    let uvw = vec3<f32>(
        (t.x + 0.5) / r.x,
        (t.y + 0.5) / r.y,
        (f32(slab) * r.z + t.z + 0.5) / (r.z * (r.w + 1.0)),
    );
    return textureSampleLevel(grid_texels, grid_sampler, uvw, 0.0);
}

// I_d,c · n for c = R, G, B: the 9 floats of direction d start at 9d and
// span three slabs.
fn grid_hemisphere(t: vec3<f32>, d: u32, n: vec3<f32>) -> vec3<f32> {
    let s0 = (9u * d) / 4u;
    let a = grid_slab(t, s0);
    let b = grid_slab(t, s0 + 1u);
    let c = grid_slab(t, s0 + 2u);
    var f = array<f32, 12>(a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w, c.x, c.y, c.z, c.w);
    let o = 9u * d - 4u * s0;
    return vec3<f32>(
        dot(vec3<f32>(f[o], f[o + 1u], f[o + 2u]), n),
        dot(vec3<f32>(f[o + 3u], f[o + 4u], f[o + 5u]), n),
        dot(vec3<f32>(f[o + 6u], f[o + 7u], f[o + 8u]), n),
    );
}

// The paper's formula at vertex coordinates t for the unit normal n:
// E = (I_{sx·x} nx² + I_{sy·y} ny² + I_{sz·z} nz²) · n, clamped at 0.
fn grid_irradiance_paper(t: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let w = n * n;
    let dx = select(1u, 0u, n.x >= 0.0);
    let dy = select(3u, 2u, n.y >= 0.0);
    let dz = select(5u, 4u, n.z >= 0.0);
    let e = grid_hemisphere(t, dx, n) * w.x + grid_hemisphere(t, dy, n) * w.y + grid_hemisphere(t, dz, n) * w.z;
    return max(e, vec3<f32>(0.0));
}

// The coefficients of every slab (at most 7: 28 floats) filtered at t, for
// the bases other than the paper's.
fn grid_coefficients(t: vec3<f32>) -> array<f32, 28> {
    var f: array<f32, 28>;
    let slabs = min(u32(grid.resolution.w), 7u);
    for (var s = 0u; s < slabs; s = s + 1u) {
        let v = grid_slab(t, s);
        f[4u * s] = v.x;
        f[4u * s + 1u] = v.y;
        f[4u * s + 2u] = v.z;
        f[4u * s + 3u] = v.w;
    }
    return f;
}

// Irradiance (per colour) at p for the unit normal n, in the grid's basis.
fn grid_irradiance(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let t = grid_begin(p, n);
    switch GRID_BASIS {
        case 1u: {
            return basis_ambient_cube(grid_coefficients(t), n);
        }
        case 2u: {
            return basis_sh(grid_coefficients(t), 4u, 1.0, 1.0, n);
        }
        case 3u: {
            return basis_sh(grid_coefficients(t), 9u, 1.0, 1.0, n);
        }
        case 4u: {
            return basis_sh(grid_coefficients(t), 9u, SH_WINDOW_L1, SH_WINDOW_L2, n);
        }
        default: {
            return grid_irradiance_paper(t, n);
        }
    }
}
