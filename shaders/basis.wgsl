// Reconstruction bases: irradiance at a unit normal n from one grid point's
// coefficients, as crates/grid/src/basis.rs defines them (formulas and
// layouts in its module doc; Basis::irradiance is the CPU twin of each
// function here: change both or neither). The paper's own formula lives in
// grid.wgsl (grid_irradiance_paper), which reads its 54 floats slab by slab.
//
// This file is prepended to grid.wgsl; grid.wgsl's override GRID_BASIS picks
// one of these per pipeline variant (the codes below, render::grid::basis_code).

const BASIS_PAPER: u32 = 0u;
const BASIS_AMBIENT_CUBE: u32 = 1u;
const BASIS_SH_L1: u32 = 2u;
const BASIS_SH_L2: u32 = 3u;
const BASIS_SH_L2_WINDOWED: u32 = 4u;
// Surface bakes only (no grid stores it).
const BASIS_HEMISPHERE_VECTOR: u32 = 5u;

const BASIS_PI: f32 = 3.14159265358979;
// Deringing window of sh-l2-windowed (bands 1 and 2).
const SH_WINDOW_L1: f32 = 0.858;
const SH_WINDOW_L2: f32 = 0.908;

// The nine RGB triples of a vertex's coefficients (triple k at floats 3k,
// 3k+1, 3k+2 of the slabs), picked out with constant indices only.
fn basis_triples(c: array<vec4<f32>, 7>) -> array<vec3<f32>, 9> {
    return array<vec3<f32>, 9>(
        c[0].xyz,
        vec3<f32>(c[0].w, c[1].xy),
        vec3<f32>(c[1].zw, c[2].x),
        c[2].yzw,
        c[3].xyz,
        vec3<f32>(c[3].w, c[4].xy),
        vec3<f32>(c[4].zw, c[5].x),
        c[5].yzw,
        c[6].xyz,
    );
}

// Ambient cube: E = Σ_a n_a² E(s_a·a), E(d) the RGB triple d
// (d in +x, −x, +y, −y, +z, −z).
fn basis_ambient_cube(coefficients: array<vec4<f32>, 7>, n: vec3<f32>) -> vec3<f32> {
    let e = basis_triples(coefficients);
    let w = n * n;
    let ex = select(e[1], e[0], n.x >= 0.0);
    let ey = select(e[3], e[2], n.y >= 0.0);
    let ez = select(e[5], e[4], n.z >= 0.0);
    return max(ex * w.x + ey * w.y + ez * w.z, vec3<f32>(0.0));
}

// The nine real SH basis functions at n (k = l² + l + m).
fn basis_sh9(n: vec3<f32>) -> array<f32, 9> {
    return array<f32, 9>(
        0.28209479177387814,
        0.4886025119029199 * n.y,
        0.4886025119029199 * n.z,
        0.4886025119029199 * n.x,
        1.0925484305920792 * n.x * n.y,
        1.0925484305920792 * n.y * n.z,
        0.31539156525252005 * (3.0 * n.z * n.z - 1.0),
        1.0925484305920792 * n.x * n.z,
        0.5462742152960396 * (n.x * n.x - n.y * n.y),
    );
}

// SH irradiance: E = max(0, Σ_k Â_l w_l c_k Y_k(n)) over bands 0 and 1, and
// band 2 when l2 is set; c_k the RGB triple k, Â = (π, 2π/3, π/4), window
// w = (1, w1, w2). Summed in the order k = 0, 1, … like the CPU twin.
fn basis_sh(coefficients: array<vec4<f32>, 7>, l2: bool, w1: f32, w2: f32, n: vec3<f32>) -> vec3<f32> {
    let c = basis_triples(coefficients);
    let y = basis_sh9(n);
    let a0 = BASIS_PI;
    let a1 = 2.0 * BASIS_PI / 3.0 * w1;
    let a2 = BASIS_PI / 4.0 * w2;
    var e = c[0] * (a0 * y[0]);
    e += c[1] * (a1 * y[1]);
    e += c[2] * (a1 * y[2]);
    e += c[3] * (a1 * y[3]);
    if l2 {
        e += c[4] * (a2 * y[4]);
        e += c[5] * (a2 * y[5]);
        e += c[6] * (a2 * y[6]);
        e += c[7] * (a2 * y[7]);
        e += c[8] * (a2 * y[8]);
    }
    return max(e, vec3<f32>(0.0));
}

// Hemisphere vector (surface bakes): E_c = max(0, n · I_c), I_c the RGB
// triple c of irradiance-vector components (floats 3c..3c+2).
fn basis_hemisphere_vector(coefficients: array<vec4<f32>, 7>, n: vec3<f32>) -> vec3<f32> {
    let t = basis_triples(coefficients);
    return max(vec3<f32>(dot(n, t[0]), dot(n, t[1]), dot(n, t[2])), vec3<f32>(0.0));
}

// Irradiance at n from coefficient slabs c in the basis of code (any but
// the paper's, whose 54 values grid.wgsl reads slab by slab): the dispatch
// surface.wgsl uses (grid.wgsl picks per case, reading only the slabs it needs).
fn basis_irradiance(code: u32, c: array<vec4<f32>, 7>, n: vec3<f32>) -> vec3<f32> {
    switch code {
        case 1u: {
            return basis_ambient_cube(c, n);
        }
        case 2u: {
            return basis_sh(c, false, 1.0, 1.0, n);
        }
        case 4u: {
            return basis_sh(c, true, SH_WINDOW_L1, SH_WINDOW_L2, n);
        }
        case 5u: {
            return basis_hemisphere_vector(c, n);
        }
        default: {
            return basis_sh(c, true, 1.0, 1.0, n);
        }
    }
}
