// Indirect light from a baked irradiance-vector grid (Pacanowski et al. 2008):
// the paper's reconstruction, read from one Rgba32Uint 3D texture per grid
// (two f16 a word, two slabs a texel: every fetch brings eight values, the
// metadata first) and interpolated from the cell's eight corners, trilinear
// or geometry-aware. The layout and the formulas are in
// crates/render/src/grid/mod.rs (module doc); its CPU twin, grid::CpuGrid,
// mirrors these functions step for step: change both or neither.
//
// This file is prepended to direct.wgsl (fs_main calls grid_irradiance when
// HAS_GRIDS) and to grid_eval.wgsl (the compute twin that compares it with
// the CPU); basis.wgsl is prepended to it.

// Which reconstruction basis the grid's texels hold (the BASIS_* codes of
// basis.wgsl): one per pipeline variant, so only that basis runs.
override GRID_BASIS: u32 = 0u;
// Whether the grid is one vertex deep (2D): the upper four corners of its
// cell are the lower four with weight 0, so lookups leave them out.
override GRID_PLANAR: bool = false;
// Whether the grid's lookups extrapolate (axis_n.w > 0): the code is left
// out of grids that do not, since lavapipe runs it masked even where no
// fragment needs it (it doubled the indirect frame).
override GRID_EXTRAPOLATE: bool = false;

// GpuGrid v2 (crates/render/src/grid/mod.rs).
struct Grid {
    // World position of vertex (0, 0, 0) (origin + n·offset); w: 1 for
    // geometry-aware lookups, 0 for plain trilinear.
    origin: vec4<f32>,
    // basis_i · (res_i − 1) / extent_i (zero for an axis with one vertex):
    // dot(p − origin, axis_i) is p's coordinate in vertex units.
    // axis_u.w: normal offset h of the lookup point; axis_v.w: side ramp ε;
    // axis_n.w: extrapolation α (0: none).
    axis_u: vec4<f32>,
    axis_v: vec4<f32>,
    axis_n: vec4<f32>,
    // (nx, ny, nz, coefficient slabs) as floats; the meta slab follows them.
    resolution: vec4<f32>,
}

@group(3) @binding(0) var<uniform> grid: Grid;
@group(3) @binding(1) var grid_texels: texture_3d<u32>;

// p in vertex units, clamped to the grid: a point outside reads the nearest
// boundary value (and the clamp keeps filtering inside one slab).
fn grid_vertex_coords(p: vec3<f32>) -> vec3<f32> {
    let d = p - grid.origin.xyz;
    let t = vec3<f32>(dot(d, grid.axis_u.xyz), dot(d, grid.axis_v.xyz), dot(d, grid.axis_n.xyz));
    return clamp(t, vec3<f32>(0.0), grid.resolution.xyz - vec3<f32>(1.0));
}

// The lookup in progress (grid_begin): the cell's corners and their
// weights (trilinear, or geometry-aware). Corner c has bit 0 for x, 1 for y,
// 2 for z; grid_w_lo holds corners 0..3 (z low), grid_w_hi corners 4..7.
// Vectors rather than arrays, and every loop over corners written out: a
// shader compiler keeps those in registers, while a dynamically indexed
// array goes to memory (on lavapipe that tripled the cost of a frame).
var<private> grid_lo: vec3<u32>;
var<private> grid_hi: vec3<u32>;
var<private> grid_w_lo: vec4<f32>;
var<private> grid_w_hi: vec4<f32>;
// Layer 0 (the meta slab and slab 0) of each corner, read once in
// grid_begin: the side test and the coefficients both need it.
var<private> grid_first: array<mat2x4<f32>, 8>;
// Extrapolation (grid_extrapolate): the lattice axis it runs along, the
// index one step beyond the cell on that axis's front side and the weights
// of the four vertices there (slot k: the other two axes' corner bits are
// k's bits, lower axis first).
var<private> grid_far_a: u32;
var<private> grid_beyond: u32;
var<private> grid_far_w: vec4<f32>;
// Layer 0 of the four far vertices, read once: the side test and the
// coefficients both need it (as grid_first for the corners).
var<private> grid_far_first: array<mat2x4<f32>, 4>;

// Texture layer t of vertex v: slabs 2t − 1 and 2t as the two columns
// (slab −1 is the meta slab), eight f16 values unpacked.
fn grid_layer(v: vec3<u32>, t: u32) -> mat2x4<f32> {
    let z = t * u32(grid.resolution.z) + v.z;
    let w = textureLoad(grid_texels, vec3<i32>(i32(v.x), i32(v.y), i32(z)), 0);
    return mat2x4<f32>(
        vec4<f32>(unpack2x16float(w.x), unpack2x16float(w.y)),
        vec4<f32>(unpack2x16float(w.z), unpack2x16float(w.w)),
    );
}

// The vertex of corner (x, y, z) of the cell, each 0 (lo) or 1 (hi).
fn grid_corner(x: u32, y: u32, z: u32) -> vec3<u32> {
    return select(grid_lo, grid_hi, vec3<bool>(x == 1u, y == 1u, z == 1u));
}

// World step of one vertex along an axis: axis / |axis|² (0 for a zero axis).
fn grid_step(axis: vec3<f32>) -> vec3<f32> {
    let l2 = dot(axis, axis);
    return select(vec3<f32>(0.0), axis / max(l2, 1e-30), l2 > 0.0);
}

// (valid, valid · side) of vertex v, whose meta slab is info, for the
// shading point p with normal n:
// side ramps from 0 to 1 as the vertex's baked position (vertex plus its
// virtual offset) comes within eps of p's side of the tangent plane.
fn grid_accept(v: vec3<u32>, info: vec4<f32>, p: vec3<f32>, n: vec3<f32>) -> vec2<f32> {
    let su = grid_step(grid.axis_u.xyz);
    let sv = grid_step(grid.axis_v.xyz);
    let sn = grid_step(grid.axis_n.xyz);
    let x = grid.origin.xyz + su * f32(v.x) + sv * f32(v.y) + sn * f32(v.z) + info.yzw;
    let side = clamp(dot(x - p, n) / grid.axis_v.w + 1.0, 0.0, 1.0);
    let ok = select(0.0, 1.0, info.x > 0.5);
    return vec2<f32>(ok, ok * side);
}

// Starts a lookup at p with unit normal n: the cell around p (plain
// trilinear) or around p + h·n (geometry-aware) and its corner weights, the
// weights of crates/grid/src/interpolation.rs, fallbacks included.
fn grid_begin(p: vec3<f32>, n: vec3<f32>) {
    let aware = grid.origin.w > 0.5;
    let t = grid_vertex_coords(select(p, p + n * grid.axis_u.w, aware));
    let top = vec3<u32>(grid.resolution.xyz) - vec3<u32>(1u);
    let fl = floor(t);
    grid_lo = min(vec3<u32>(fl), top);
    grid_hi = min(grid_lo + vec3<u32>(1u), top);
    let f = t - fl;
    let g = vec3<f32>(1.0) - f;
    // Trilinear weights wx·wy·wz, corners in the order of grid_w_lo/hi.
    let xy = vec4<f32>(g.x * g.y, f.x * g.y, g.x * f.y, f.x * f.y);
    grid_w_lo = xy * g.z;
    grid_w_hi = xy * f.z;
    grid_far_w = vec4<f32>(0.0);
    grid_first[0] = grid_layer(grid_corner(0u, 0u, 0u), 0u);
    grid_first[1] = grid_layer(grid_corner(1u, 0u, 0u), 0u);
    grid_first[2] = grid_layer(grid_corner(0u, 1u, 0u), 0u);
    grid_first[3] = grid_layer(grid_corner(1u, 1u, 0u), 0u);
    if !GRID_PLANAR {
        grid_first[4] = grid_layer(grid_corner(0u, 0u, 1u), 0u);
        grid_first[5] = grid_layer(grid_corner(1u, 0u, 1u), 0u);
        grid_first[6] = grid_layer(grid_corner(0u, 1u, 1u), 0u);
        grid_first[7] = grid_layer(grid_corner(1u, 1u, 1u), 0u);
    }
    if aware {
        grid_weigh(p, n);
    }
}

// Reweighs the trilinear corner weights by validity and side, renormalised.
fn grid_weigh(p: vec3<f32>, n: vec3<f32>) {
    let tri_lo = grid_w_lo;
    let tri_hi = grid_w_hi;
    let a0 = grid_accept(grid_corner(0u, 0u, 0u), grid_first[0][0], p, n);
    let a1 = grid_accept(grid_corner(1u, 0u, 0u), grid_first[1][0], p, n);
    let a2 = grid_accept(grid_corner(0u, 1u, 0u), grid_first[2][0], p, n);
    let a3 = grid_accept(grid_corner(1u, 1u, 0u), grid_first[3][0], p, n);
    // (valid, valid · side) of the upper corners, x: valid, y: side-weighted.
    var ok_hi = vec4<f32>(0.0);
    var side_hi = vec4<f32>(0.0);
    if !GRID_PLANAR {
        let a4 = grid_accept(grid_corner(0u, 0u, 1u), grid_first[4][0], p, n);
        let a5 = grid_accept(grid_corner(1u, 0u, 1u), grid_first[5][0], p, n);
        let a6 = grid_accept(grid_corner(0u, 1u, 1u), grid_first[6][0], p, n);
        let a7 = grid_accept(grid_corner(1u, 1u, 1u), grid_first[7][0], p, n);
        ok_hi = vec4<f32>(a4.x, a5.x, a6.x, a7.x);
        side_hi = vec4<f32>(a4.y, a5.y, a6.y, a7.y);
    }
    let valid_lo = tri_lo * vec4<f32>(a0.x, a1.x, a2.x, a3.x);
    let valid_hi = tri_hi * ok_hi;
    let aware_lo = tri_lo * vec4<f32>(a0.y, a1.y, a2.y, a3.y);
    let aware_hi = tri_hi * side_hi;
    var sum_aware = grid_sum(aware_lo, aware_hi);
    let sum_valid = grid_sum(valid_lo, valid_hi);
    var w_lo = aware_lo;
    var w_hi = aware_hi;
    if GRID_EXTRAPOLATE && sum_aware < grid_sum(tri_lo, tri_hi) {
        let acc = mat2x4<f32>(vec4<f32>(a0.y, a1.y, a2.y, a3.y), side_hi);
        let rejected = mat2x4<f32>(tri_lo - aware_lo, tri_hi - aware_hi);
        let e = grid_extrapolate(p, n, acc, rejected);
        w_lo += e[0];
        w_hi += e[1];
        grid_far_w = e[3];
        sum_aware += e[2].x;
    }
    if sum_aware > 1e-4 {
        grid_w_lo = w_lo / sum_aware;
        grid_w_hi = w_hi / sum_aware;
        grid_far_w /= sum_aware;
    } else {
        grid_far_w = vec4<f32>(0.0);
        if sum_valid > 1e-4 {
            grid_w_lo = valid_lo / sum_valid;
            grid_w_hi = valid_hi / sum_valid;
        }
    }
}

// Component a (0, 1, 2) of v.
fn grid_pick(v: vec3<u32>, a: u32) -> u32 {
    return select(select(v.x, v.y, a == 1u), v.z, a == 2u);
}

// The four corners whose bit of axis a is b, in slot order, from the
// corner values (lo: corners 0..3, hi: 4..7).
fn grid_face(a: u32, b: u32, c: mat2x4<f32>) -> vec4<f32> {
    let lo = c[0];
    let hi = c[1];
    let x = select(vec4<f32>(lo.x, lo.z, hi.x, hi.z), vec4<f32>(lo.y, lo.w, hi.y, hi.w), b == 1u);
    let y = select(vec4<f32>(lo.xy, hi.xy), vec4<f32>(lo.zw, hi.zw), b == 1u);
    let z = select(lo, hi, b == 1u);
    return select(select(x, y, a == 1u), z, a == 2u);
}

// grid_face's inverse: slot values m placed at the corners whose bit of
// axis a is b, zero elsewhere, as (lo, hi).
fn grid_unface(a: u32, b: u32, m: vec4<f32>) -> mat2x4<f32> {
    let o = vec4<f32>(0.0);
    let one = b == 1u;
    let x_lo = select(vec4<f32>(m.x, 0.0, m.y, 0.0), vec4<f32>(0.0, m.x, 0.0, m.y), one);
    let x_hi = select(vec4<f32>(m.z, 0.0, m.w, 0.0), vec4<f32>(0.0, m.z, 0.0, m.w), one);
    let y_lo = select(vec4<f32>(m.xy, 0.0, 0.0), vec4<f32>(0.0, 0.0, m.xy), one);
    let y_hi = select(vec4<f32>(m.zw, 0.0, 0.0), vec4<f32>(0.0, 0.0, m.zw), one);
    let z_lo = select(m, o, one);
    let z_hi = select(o, m, one);
    let lo = select(select(x_lo, y_lo, a == 1u), z_lo, a == 2u);
    let hi = select(select(x_hi, y_hi, a == 1u), z_hi, a == 2u);
    return mat2x4<f32>(lo, hi);
}

// The vertex one step beyond the cell along the extrapolation's axis, in
// slot k.
fn grid_far(k: u32) -> vec3<u32> {
    let a = grid_far_a;
    let b0 = k & 1u;
    let b1 = k >> 1u;
    let bits = select(select(vec3<u32>(0u, b0, b1), vec3<u32>(b0, 0u, b1), a == 1u), vec3<u32>(b0, b1, 0u), a == 2u);
    let v = select(grid_lo, grid_hi, bits == vec3<u32>(1u));
    return select(v, vec3<u32>(grid_beyond), vec3<u32>(a) == vec3<u32>(0u, 1u, 2u));
}

// v / |v|, or 0 for a zero vector (normalize_or_zero).
fn grid_unit(v: vec3<f32>) -> vec3<f32> {
    let l2 = dot(v, v);
    return select(vec3<f32>(0.0), v * inverseSqrt(max(l2, 1e-30)), l2 > 0.0);
}

// The grid's unit lattice axes as columns; a 2D grid's third axis (zero in
// the uniform) is u × v, as its layout's basis.
fn grid_unit_axes() -> mat3x3<f32> {
    let u = grid_unit(grid.axis_u.xyz);
    let v = grid_unit(grid.axis_v.xyz);
    let w = grid.axis_n.xyz;
    return mat3x3<f32>(u, v, select(cross(u, v), grid_unit(w), dot(w, w) > 0.0));
}

// Extrapolation (crates/grid/src/interpolation.rs, extrapolation_axis and
// extrapolate_axis): along the lattice axis nearest n, α of each back-face
// corner's rejected weight, times the strength s = 1 − n₂²/n₁² and how far
// the corner in front of it and the vertex beyond the cell are accepted,
// moves to that corner (1 + α) and that vertex (−α). acc: the corners'
// valid · side, rejected: their trilinear weight not accepted. Sets
// grid_far_a and grid_beyond; returns the corners' added weights (columns
// 0, 1), the weight added (column 2, x) and the far vertices' weights
// (column 3).
fn grid_extrapolate(p: vec3<f32>, n: vec3<f32>, acc: mat2x4<f32>, rejected: mat2x4<f32>) -> mat4x4<f32> {
    let o = vec4<f32>(0.0);
    let none = mat4x4<f32>(o, o, o, o);
    let axes = grid_unit_axes();
    let c = n * axes;
    let sq = c * c;
    var a = 0u;
    if sq.y > sq[a] {
        a = 1u;
    }
    if sq.z > sq[a] {
        a = 2u;
    }
    let largest = sq[a];
    let second = max(min(sq.x, sq.y), min(max(sq.x, sq.y), sq.z));
    let strength = clamp(1.0 - second / max(largest, 1e-12), 0.0, 1.0);
    grid_far_a = a;
    let lo = grid_pick(grid_lo, a);
    let hi = grid_pick(grid_hi, a);
    if hi <= lo {
        return none;
    }
    let forward = c[a] > 0.0;
    let top = u32(grid.resolution[a]) - 1u;
    if (forward && hi + 1u > top) || (!forward && lo == 0u) {
        return none;
    }
    grid_beyond = select(lo - 1u, hi + 1u, forward);
    let back = select(1u, 0u, forward);
    let r = grid_face(a, back, rejected);
    if all(r <= o) {
        return none;
    }
    grid_far_first[0] = grid_layer(grid_far(0u), 0u);
    grid_far_first[1] = grid_layer(grid_far(1u), 0u);
    grid_far_first[2] = grid_layer(grid_far(2u), 0u);
    grid_far_first[3] = grid_layer(grid_far(3u), 0u);
    let far_acc = vec4<f32>(
        grid_accept(grid_far(0u), grid_far_first[0][0], p, n).y,
        grid_accept(grid_far(1u), grid_far_first[1][0], p, n).y,
        grid_accept(grid_far(2u), grid_far_first[2][0], p, n).y,
        grid_accept(grid_far(3u), grid_far_first[3][0], p, n).y,
    );
    let moved = max(r, o) * strength * grid_face(a, 1u - back, acc) * far_acc;
    let alpha = grid.axis_n.w;
    let add = grid_unface(a, 1u - back, (1.0 + alpha) * moved);
    let total = moved.x + moved.y + moved.z + moved.w;
    return mat4x4<f32>(add[0], add[1], vec4<f32>(total, 0.0, 0.0, 0.0), -alpha * moved);
}

// The far vertices' layer 0 (from grid_far_first), weighted.
fn grid_far_first_layer() -> mat2x4<f32> {
    var out = mat2x4<f32>(vec4<f32>(0.0), vec4<f32>(0.0));
    if !GRID_EXTRAPOLATE {
        return out;
    }
    out += grid_far_w.x * grid_far_first[0];
    out += grid_far_w.y * grid_far_first[1];
    out += grid_far_w.z * grid_far_first[2];
    out += grid_far_w.w * grid_far_first[3];
    return out;
}

// The far vertices' layer t ≥ 1, weighted (nothing read where no weight).
fn grid_far_layer(t: u32) -> mat2x4<f32> {
    var out = mat2x4<f32>(vec4<f32>(0.0), vec4<f32>(0.0));
    if !GRID_EXTRAPOLATE || all(grid_far_w == vec4<f32>(0.0)) {
        return out;
    }
    out += grid_far_w.x * grid_layer(grid_far(0u), t);
    out += grid_far_w.y * grid_layer(grid_far(1u), t);
    out += grid_far_w.z * grid_layer(grid_far(2u), t);
    out += grid_far_w.w * grid_layer(grid_far(3u), t);
    return out;
}

// The sum of eight corner values, corner 0 first (the CPU twin's order).
fn grid_sum(lo: vec4<f32>, hi: vec4<f32>) -> f32 {
    return lo.x + lo.y + lo.z + lo.w + hi.x + hi.y + hi.z + hi.w;
}

// Layer 0 of the lookup grid_begin started (from grid_first), weighted as
// grid_layer_at weighs the others. Column 0 is the (unused) meta slab.
fn grid_first_layer() -> mat2x4<f32> {
    var out = grid_w_lo.x * grid_first[0];
    out += grid_w_lo.y * grid_first[1];
    out += grid_w_lo.z * grid_first[2];
    out += grid_w_lo.w * grid_first[3];
    if !GRID_PLANAR {
        out += grid_w_hi.x * grid_first[4];
        out += grid_w_hi.y * grid_first[5];
        out += grid_w_hi.z * grid_first[6];
        out += grid_w_hi.w * grid_first[7];
    }
    return out + grid_far_first_layer();
}

// Layer t ≥ 1 of the lookup grid_begin started: the corners' layers
// weighted, corner 0 first.
fn grid_layer_at(t: u32) -> mat2x4<f32> {
    var out = grid_w_lo.x * grid_layer(grid_corner(0u, 0u, 0u), t);
    out += grid_w_lo.y * grid_layer(grid_corner(1u, 0u, 0u), t);
    out += grid_w_lo.z * grid_layer(grid_corner(0u, 1u, 0u), t);
    out += grid_w_lo.w * grid_layer(grid_corner(1u, 1u, 0u), t);
    if !GRID_PLANAR {
        out += grid_w_hi.x * grid_layer(grid_corner(0u, 0u, 1u), t);
        out += grid_w_hi.y * grid_layer(grid_corner(1u, 0u, 1u), t);
        out += grid_w_hi.z * grid_layer(grid_corner(0u, 1u, 1u), t);
        out += grid_w_hi.w * grid_layer(grid_corner(1u, 1u, 1u), t);
    }
    return out + grid_far_layer(t);
}

// The four floats starting at float o (0..3) of the eight in x then y.
fn grid_shift(x: vec4<f32>, y: vec4<f32>, o: u32) -> vec4<f32> {
    var r = x;
    r = select(r, vec4<f32>(x.yzw, y.x), o == 1u);
    r = select(r, vec4<f32>(x.zw, y.xy), o == 2u);
    r = select(r, vec4<f32>(x.w, y.xyz), o == 3u);
    return r;
}

// I_d,c · n for c = R, G, B from the three slabs a, b, c holding direction
// d's nine floats from float o = 9d − 4·⌊9d/4⌋ of a.
fn grid_hemisphere(a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, o: u32, n: vec3<f32>) -> vec3<f32> {
    let f0 = grid_shift(a, b, o);
    let f1 = grid_shift(b, c, o);
    let f8 = grid_shift(c, vec4<f32>(0.0), o).x;
    return vec3<f32>(
        dot(f0.xyz, n),
        dot(vec3<f32>(f0.w, f1.xy), n),
        dot(vec3<f32>(f1.zw, f8), n),
    );
}

// The paper's formula for the unit normal n at the lookup in progress:
// E = (I_{sx·x} nx² + I_{sy·y} ny² + I_{sz·z} nz²) · n, clamped at 0.
// Slab s is column (s + 1) % 2 of layer (s + 1) / 2; direction d's slabs
// start at ⌊9d/4⌋: 0 or 2 (x), 4 or 6 (y), 9 or 11 (z), picked by the sign.
fn grid_irradiance_paper(n: vec3<f32>) -> vec3<f32> {
    let l0 = grid_first_layer();
    let l1 = grid_layer_at(1u);
    let l2 = grid_layer_at(2u);
    let l3 = grid_layer_at(3u);
    let l4 = grid_layer_at(4u);
    let l5 = grid_layer_at(5u);
    let l6 = grid_layer_at(6u);
    let l7 = grid_layer_at(7u);
    let hx = select(
        grid_hemisphere(l1[1], l2[0], l2[1], 1u, n),
        grid_hemisphere(l0[1], l1[0], l1[1], 0u, n),
        n.x >= 0.0,
    );
    let hy = select(
        grid_hemisphere(l3[1], l4[0], l4[1], 3u, n),
        grid_hemisphere(l2[1], l3[0], l3[1], 2u, n),
        n.y >= 0.0,
    );
    let hz = select(
        grid_hemisphere(l6[0], l6[1], l7[0], 1u, n),
        grid_hemisphere(l5[0], l5[1], l6[0], 0u, n),
        n.z >= 0.0,
    );
    let w = n * n;
    return max(hx * w.x + hy * w.y + hz * w.z, vec3<f32>(0.0));
}

// The coefficient slabs (at most 7: 28 floats) at the lookup in progress,
// for the bases other than the paper's, read from `layers` texture layers
// (a constant of the pipeline variant: each read below is kept or dropped
// when the shader is compiled); the rest stay zero.
fn grid_coefficients(layers: u32) -> array<vec4<f32>, 7> {
    var c: array<vec4<f32>, 7>;
    c[0] = grid_first_layer()[1];
    let l1 = grid_layer_at(1u);
    c[1] = l1[0];
    c[2] = l1[1];
    if layers > 2u {
        let l2 = grid_layer_at(2u);
        c[3] = l2[0];
        c[4] = l2[1];
    }
    if layers > 3u {
        let l3 = grid_layer_at(3u);
        c[5] = l3[0];
        c[6] = l3[1];
    }
    return c;
}

// Irradiance (per colour) at p for the unit normal n, in the grid's basis.
fn grid_irradiance(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    grid_begin(p, n);
    // Layers: ⌈(slabs + 1)/2⌉ with 5, 3 and 7 coefficient slabs.
    switch GRID_BASIS {
        case 1u: {
            return basis_ambient_cube(grid_coefficients(3u), n);
        }
        case 2u: {
            return basis_sh(grid_coefficients(2u), false, 1.0, 1.0, n);
        }
        case 3u: {
            return basis_sh(grid_coefficients(4u), true, 1.0, 1.0, n);
        }
        case 4u: {
            return basis_sh(grid_coefficients(4u), true, SH_WINDOW_L1, SH_WINDOW_L2, n);
        }
        default: {
            return grid_irradiance_paper(n);
        }
    }
}
