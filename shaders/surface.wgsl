// Indirect light from a surface bake: per vertex of the simplified mesh,
// the coefficients of one reconstruction basis (crates/grid/src/surface.rs),
// packed as crates/render/src/surface.rs lays them out: vertex v's slab s
// (four coefficients) is words 2·(S·v + s) and 2·(S·v + s) + 1 of
// surface_words, two f16 a word, low half first, S = slabs of the basis
// (surface_slab_count). The vertex stage reads a vertex's slabs
// (surface_coefficients) into varyings, the rasteriser interpolates them
// across the triangle (perspective-correct: the barycentric mix of the three
// vertices' coefficients, as SurfaceBake::irradiance_at mixes them), and the
// fragment stage reconstructs at its shading normal with basis.wgsl
// (prepended), the same code grid lookups use.
//
// This file is prepended to direct.wgsl; only its *_surface entry points
// read binding 17, which exists only in the group-3 layout of objects
// drawn from a surface bake.

// The BASIS_* code (basis.wgsl) of the surface's coefficients: one per
// pipeline variant. Never the paper's (54 coefficients do not fit the
// inter-stage varyings); paper-fit is sh-l2.
override SURFACE_BASIS: u32 = 3u;

@group(3) @binding(17) var<storage, read> surface_words: array<u32>;

// Slabs of four coefficients per vertex: ambient cube 18 → 5, SH L1 12 → 3,
// hemisphere vector 9 → 3, SH L2 27 → 7.
fn surface_slab_count() -> u32 {
    switch SURFACE_BASIS {
        case 1u: {
            return 5u;
        }
        case 2u, 5u: {
            return 3u;
        }
        default: {
            return 7u;
        }
    }
}

// Slab s of vertex v.
fn surface_slab(v: u32, s: u32) -> vec4<f32> {
    let w = 2u * (surface_slab_count() * v + s);
    return vec4<f32>(unpack2x16float(surface_words[w]), unpack2x16float(surface_words[w + 1u]));
}

// Vertex v's coefficient slabs; those past the basis's count stay zero.
fn surface_coefficients(v: u32) -> array<vec4<f32>, 7> {
    let count = surface_slab_count();
    var c: array<vec4<f32>, 7>;
    c[0] = surface_slab(v, 0u);
    c[1] = surface_slab(v, 1u);
    c[2] = surface_slab(v, 2u);
    if count > 3u {
        c[3] = surface_slab(v, 3u);
        c[4] = surface_slab(v, 4u);
    }
    if count > 5u {
        c[5] = surface_slab(v, 5u);
        c[6] = surface_slab(v, 6u);
    }
    return c;
}

// Irradiance (per colour) at the unit normal n from interpolated slabs c.
fn surface_irradiance(c: array<vec4<f32>, 7>, n: vec3<f32>) -> vec3<f32> {
    return basis_irradiance(SURFACE_BASIS, c, n);
}
