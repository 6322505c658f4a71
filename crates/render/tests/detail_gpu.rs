//! The GPU's APO and atlas lookups (`shaders/apo.wgsl`, `shaders/atlas.wgsl`,
//! through `ivg_render::detail`'s compute evaluator) against their CPU twins
//! in `ivg_apo`, on a small statue (20K triangles simplified to 1K). Skips
//! with a printed message when the machine has no adapter (IVG_REQUIRE_GPU=1
//! fails instead), like tests/gpu.rs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::sync::OnceLock;

use glam::{Vec2, Vec3};
use ivg_apo::atlas::decode_texel;
use ivg_apo::{
    Apo, ApoParams, Atlas, AtlasParams, NormalSource, Rng, Surface, Transfer, TransferParams,
    build_apo, build_atlas,
};
use ivg_render::detail::{ApoQuery, AtlasQuery, GpuApo, GpuAtlas, evaluate_apo, evaluate_atlas};
use ivg_scene::SimplifyTarget;
use ivg_scene::shapes::{StatueParams, statue};
use ivg_scene::simplify::simplify;
use ivg_testdata::gpu::*;

struct Fixture {
    surface: Surface,
    apo: Apo,
    atlas: Atlas,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let full = statue(
            "statue",
            StatueParams {
                triangles: 20_000,
                ..StatueParams::default()
            },
        );
        let s = simplify(&full, SimplifyTarget::Triangles(1_000));
        let extent = full.bounds().size().max_element();
        let transfer = Transfer::new(&full, TransferParams::from_error(s.error, extent)).unwrap();
        let params = ApoParams {
            max_depth: 7,
            ..ApoParams::default()
        };
        let (apo, _) = build_apo(&transfer, &s.mesh, &params).unwrap();
        let ap = AtlasParams {
            budget_bytes: 1 << 20,
            page_size: 256,
            ..AtlasParams::default()
        };
        let (atlas, _) = build_atlas(NormalSource::Full(&transfer), &s.mesh, &ap).unwrap();
        let surface = Surface::new(&s.mesh, false).unwrap();
        Fixture {
            surface,
            apo,
            atlas,
        }
    })
}

/// APO: 4000 queries — 2000 surface points with their interpolated normal
/// (hits), 1000 with the normal flipped (the leaf faces away: fallback) and
/// 1000 uniform in a box 20% larger than the root cube (misses, outside).
/// The GPU must follow the same traversal (the same leaf word, bit for bit,
/// 0 for a miss) and decode the same normal within 1e-5 per component: the
/// decode is the same f32 arithmetic, differing by at most a few ULPs of the
/// division and normalisation (~1e-7).
#[test]
fn gpu_apo_lookup_equals_the_cpu() {
    let Some(gpu) = gpu() else { return };
    let f = fixture();
    let points = f.surface.random_points(3000, 7);
    let mut queries: Vec<(Vec3, Vec3)> = points
        .iter()
        .enumerate()
        .map(|(i, &(t, b))| {
            let n = f.surface.normal(t, b);
            (f.surface.point(t, b), if i < 2000 { n } else { -n })
        })
        .collect();
    let mut rng = Rng::new(11);
    let (o, size) = (f.apo.origin, f.apo.size);
    for _ in 0..1000 {
        let r = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 1.2 - 0.1;
        queries.push((o + r * size, Vec3::Y));
    }
    let gpu_queries: Vec<ApoQuery> = queries.iter().map(|&(p, n)| ApoQuery::new(p, n)).collect();
    let results = no_wgpu_errors(&gpu, || {
        let apo = GpuApo::upload(&gpu.device, &f.apo).unwrap();
        evaluate_apo(&gpu.device, &gpu.queue, &apo, &gpu_queries).unwrap()
    });
    assert_eq!(results.len(), queries.len());
    let (mut hits, mut misses, mut fallbacks, mut worst) = (0, 0, 0, 0.0f32);
    for (i, (&(p, n), r)) in queries.iter().zip(&results).enumerate() {
        let word = f.apo.lookup_word(p).unwrap_or(0);
        assert_eq!(
            r.word, word,
            "query {i} at {p}: GPU leaf word {:#010x}, CPU {word:#010x}",
            r.word
        );
        let want = f.apo.lookup(p, n);
        let got = Vec3::from_array(r.normal);
        let d = (got - want).abs().max_element();
        worst = worst.max(d);
        assert!(d <= 1e-5, "query {i} at {p}: GPU {got}, CPU {want}");
        match f.apo.lookup_leaf(p) {
            None => misses += 1,
            Some(leaf) if leaf.dot(n) < 0.0 => fallbacks += 1,
            Some(_) => hits += 1,
        }
    }
    eprintln!(
        "APO ({} nodes, depth {}): {} queries, {hits} leaf normals, {fallbacks} facing-away \
         fallbacks, {misses} misses; all leaf words equal, largest normal difference {worst:e}",
        f.apo.nodes.len(),
        f.apo.max_depth,
        queries.len()
    );
    // Every branch of the lookup was exercised.
    assert!(
        hits > 1500 && fallbacks > 700 && misses > 500,
        "{hits} {fallbacks} {misses}"
    );
}

/// The CPU's bilinear tap of `Atlas::sample` taken apart: the four texels
/// and the fractional weights.
fn taps(atlas: &Atlas, layer: u32, uv: Vec2) -> ([Vec3; 4], Vec2) {
    let p = atlas.page_size as i64;
    let t = uv * atlas.page_size as f32 - Vec2::splat(0.5);
    let base = t.floor();
    let fetch = |dx: i64, dy: i64| {
        let x = (base.x as i64 + dx).clamp(0, p - 1);
        let y = (base.y as i64 + dy).clamp(0, p - 1);
        let d = decode_texel(atlas.texels[((i64::from(layer) * p + y) * p + x) as usize]);
        Vec3::new(d[0], d[1], d[2])
    };
    (
        [fetch(0, 0), fetch(1, 0), fetch(0, 1), fetch(1, 1)],
        t - base,
    )
}

/// Atlas: 4000 random surface points. Both sides read the same Rgba8Snorm
/// texels (the GPU's snorm → float conversion is exact to f32), so the only
/// difference is the filter's weights: GPUs compute the fractional position
/// in fixed point, with 8 sub-texel bits on lavapipe and on desktop GPUs
/// (`subTexelPrecisionBits`), i.e. each weight fraction is off by at most
/// ε = 1/256 (truncation; 1/512 when rounded, which leaves room for the
/// f32 uv arithmetic, ~1e-5 texel at P = 256). Moving fx by ε moves the
/// unnormalised sum by ε·((1−fy)|v10 − v00| + fy|v11 − v01|), likewise for
/// fy; a perturbation Δ of a vector of length |a| turns it by at most
/// asin(Δ/|a|). That bound, per query, plus 1e-5 rad for f32 rounding, is the
/// tolerance: tight where neighbouring texels agree (most of the surface),
/// loose only where they differ a lot.
#[test]
fn gpu_atlas_lookup_equals_the_cpu_within_filter_precision() {
    let Some(gpu) = gpu() else { return };
    let f = fixture();
    let points = f.surface.random_points(4000, 13);
    let queries: Vec<AtlasQuery> = points
        .iter()
        .map(|&(t, b)| AtlasQuery::new(t as u32, b))
        .collect();
    let normals = no_wgpu_errors(&gpu, || {
        let atlas = GpuAtlas::upload(&gpu.device, &gpu.queue, &f.atlas).unwrap();
        evaluate_atlas(&gpu.device, &gpu.queue, &atlas, &queries).unwrap()
    });
    assert_eq!(normals.len(), queries.len());
    let eps = 1.0 / 256.0;
    let mut angles = Vec::with_capacity(points.len());
    let mut worst_ratio = 0.0f32;
    let mut bounds = Vec::with_capacity(points.len());
    for (i, (&(t, b), &got)) in points.iter().zip(&normals).enumerate() {
        let want = f.atlas.lookup(t, b).unwrap();
        let c = f.atlas.corner_uvs[t];
        let uv = Vec2::from(c[0]) * b.x + Vec2::from(c[1]) * b.y + Vec2::from(c[2]) * b.z;
        let layer = f.atlas.triangle_layers[t];
        let ([v00, v10, v01, v11], fr) = taps(&f.atlas, layer, uv);
        let acc = v00 * (1.0 - fr.x) * (1.0 - fr.y)
            + v10 * fr.x * (1.0 - fr.y)
            + v01 * (1.0 - fr.x) * fr.y
            + v11 * fr.x * fr.y;
        let delta = eps
            * ((1.0 - fr.y) * (v10 - v00).length()
                + fr.y * (v11 - v01).length()
                + (1.0 - fr.x) * (v01 - v00).length()
                + fr.x * (v11 - v10).length());
        let bound = (delta / acc.length()).min(1.0).asin() + 1e-5;
        let angle = got.dot(want).clamp(-1.0, 1.0).acos();
        // acos loses precision near 1: use the chord for tiny angles.
        let angle = if angle < 1e-3 {
            (got - want).length()
        } else {
            angle
        };
        assert!(
            (got.length() - 1.0).abs() < 1e-5,
            "query {i}: GPU normal {got} not unit"
        );
        assert!(
            angle <= bound,
            "query {i} (triangle {t}, bary {b}, uv {uv}): GPU {got}, CPU {want}, \
             {:.5}° apart, bound {:.5}°",
            angle.to_degrees(),
            bound.to_degrees()
        );
        worst_ratio = worst_ratio.max(angle / bound);
        angles.push(angle.to_degrees());
        bounds.push(bound.to_degrees());
    }
    angles.sort_by(f32::total_cmp);
    bounds.sort_by(f32::total_cmp);
    let q = |v: &[f32], p: f64| v[((v.len() - 1) as f64 * p) as usize];
    let mean = angles.iter().sum::<f32>() / angles.len() as f32;
    eprintln!(
        "atlas ({} pages of {}², {} triangles): {} queries, GPU vs CPU angle mean {mean:.5}°, \
         p99 {:.5}°, max {:.5}°; per-query bound median {:.4}°, p99 {:.4}°; \
         largest angle/bound {worst_ratio:.3}",
        f.atlas.layers,
        f.atlas.page_size,
        f.atlas.corner_uvs.len(),
        angles.len(),
        q(&angles, 0.99),
        q(&angles, 1.0),
        q(&bounds, 0.5),
        q(&bounds, 0.99),
    );
}
