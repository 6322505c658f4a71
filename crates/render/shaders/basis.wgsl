// Reconstruction bases: irradiance at a unit normal n from one grid point's
// coefficients, as crates/bake/src/basis.rs defines them (formulas and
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

const BASIS_PI: f32 = 3.14159265358979;
// Deringing window of sh-l2-windowed (bands 1 and 2).
const SH_WINDOW_L1: f32 = 0.858;
const SH_WINDOW_L2: f32 = 0.908;

// Ambient cube: E = Σ_a n_a² E(s_a·a), E(d) the RGB triple at 3d
// (d in +x, −x, +y, −y, +z, −z).
fn basis_ambient_cube(coefficients: array<f32, 28>, n: vec3<f32>) -> vec3<f32> {
    var f = coefficients;
    let w = n * n;
    let dx = select(1u, 0u, n.x >= 0.0);
    let dy = select(3u, 2u, n.y >= 0.0);
    let dz = select(5u, 4u, n.z >= 0.0);
    let ex = vec3<f32>(f[3u * dx], f[3u * dx + 1u], f[3u * dx + 2u]);
    let ey = vec3<f32>(f[3u * dy], f[3u * dy + 1u], f[3u * dy + 2u]);
    let ez = vec3<f32>(f[3u * dz], f[3u * dz + 1u], f[3u * dz + 2u]);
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

// SH irradiance: E = max(0, Σ_{k<count} Â_l w_l c_k Y_k(n)), c_k the RGB
// triple at 3k, Â = (π, 2π/3, π/4), window w = (1, w1, w2).
fn basis_sh(coefficients: array<f32, 28>, count: u32, w1: f32, w2: f32, n: vec3<f32>) -> vec3<f32> {
    var f = coefficients;
    var y = basis_sh9(n);
    var scale = array<f32, 3>(BASIS_PI, 2.0 * BASIS_PI / 3.0 * w1, BASIS_PI / 4.0 * w2);
    var e = vec3<f32>(0.0);
    for (var k = 0u; k < count; k = k + 1u) {
        let l = select(select(2u, 1u, k < 4u), 0u, k == 0u);
        e = e + vec3<f32>(f[3u * k], f[3u * k + 1u], f[3u * k + 2u]) * (scale[l] * y[k]);
    }
    return max(e, vec3<f32>(0.0));
}
