//! Accuracy of the APO and the atlas against the full mesh's normals, on the
//! procedural statue (200K triangles, detail down to ~7 mm wavelengths)
//! simplified to 5K, plus the thin-part, degenerate-input and file checks.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ivg_testdata::temp_dir;
use std::sync::OnceLock;

use glam::{Vec2, Vec3};
use ivg_apo::atlas_bake::texels_to_edge;
use ivg_apo::{
    AngularError, Apo, ApoError, ApoParams, Atlas, AtlasParams, NormalSource, Surface, Transfer,
    TransferParams, angle_deg, build_apo, build_atlas,
};
use ivg_scene::{Mesh, SimplifyTarget};
use ivg_testdata::detail::{StatueDetail, apo_params, atlas_params, simplified_statue, transfer};

struct Fixture {
    transfer: Transfer,
    simple: Mesh,
    surface: Surface,
    apo: Apo,
    atlas: Atlas,
    atlas_from_apo: Atlas,
    /// (triangle, barycentric, point, interpolated normal, full normal)
    points: Vec<(usize, Vec3, Vec3, Vec3, Vec3)>,
}

const APO_DEPTH: u32 = 8;

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let StatueDetail {
            simplified: s,
            transfer,
            apo,
            atlas,
            ..
        } = StatueDetail::new(200_000, 5_000, APO_DEPTH, 4 << 20, 1024);
        let ap = atlas_params(4 << 20, 1024);
        let (atlas_from_apo, _) = build_atlas(NormalSource::Apo(&apo), &s.mesh, &ap).unwrap();
        let surface = Surface::new(&s.mesh, false).unwrap();
        let points = surface
            .random_points(20_000, 1)
            .into_iter()
            .filter_map(|(t, b)| {
                let p = surface.point(t, b);
                let n = surface.normal(t, b);
                Some((t, b, p, n, transfer.normal_at(p, n)?))
            })
            .collect();
        Fixture {
            transfer,
            simple: s.mesh,
            surface,
            apo,
            atlas,
            atlas_from_apo,
            points,
        }
    })
}

fn stats(errors: impl Iterator<Item = f32>) -> AngularError {
    AngularError::from_degrees(errors.collect())
}

/// The reference is the transfer's ray hit at the exact point; the
/// simplified mesh's own normals miss all detail finer than its ~3 cm
/// triangles, about 7° on average on this statue (17° p95). The APO's
/// leaves are 6.25 mm (depth 8) and split until every sample is within 3°
/// of the leaf mean, except at depth 8, where the box filter over 6 mm
/// leaves what the full mesh varies within a leaf (a few degrees); the atlas at 4 MiB has ~5 texels per leaf side and should do
/// better still. Asking for at most half the baseline's mean, p95 and p99
/// leaves margin for the box filter at the deepest level while failing
/// loudly if the transfer, the lookup or the packing lose detail.
#[test]
fn apo_and_atlas_beat_the_simplified_normals() {
    let f = fixture();
    assert!(
        f.points.len() > 19_000,
        "{} of 20000 points found the full mesh",
        f.points.len()
    );
    let base = stats(f.points.iter().map(|q| angle_deg(q.3, q.4)));
    let apo = stats(
        f.points
            .iter()
            .map(|q| angle_deg(f.apo.lookup(q.2, q.3), q.4)),
    );
    let atlas = stats(
        f.points
            .iter()
            .map(|q| angle_deg(f.atlas.lookup(q.0, q.1).unwrap(), q.4)),
    );
    let via_apo = stats(
        f.points
            .iter()
            .map(|q| angle_deg(f.atlas_from_apo.lookup(q.0, q.1).unwrap(), q.4)),
    );
    println!("simplified: {base}\nAPO:        {apo}\natlas:      {atlas}\natlas(APO): {via_apo}");
    assert!(
        base.mean > 5.0 && base.p95 > 12.0,
        "the test mesh lost its detail: {base}"
    );
    for (name, s) in [("APO", apo), ("atlas", atlas), ("atlas from APO", via_apo)] {
        assert!(s.mean < 0.5 * base.mean, "{name} mean: {s} vs {base}");
        assert!(s.p95 < 0.5 * base.p95, "{name} p95: {s} vs {base}");
        assert!(s.p99 < 0.5 * base.p99, "{name} p99: {s} vs {base}");
    }
    // The atlas samples the transfer at ~1.3 mm texels; only the 8-bit
    // quantisation (≤ 0.45°) and bilinear blur remain.
    assert!(atlas.mean < 1.0 && atlas.p95 < 2.5, "atlas: {atlas}");
    // Baked from the APO, the atlas carries the APO's leaf error (the texel
    // blur smooths a little of its blockiness): it must be clearly worse
    // than the atlas baked from the full mesh, or the source was ignored.
    assert!(via_apo.mean > 2.0 * atlas.mean, "{via_apo} vs {atlas}");
    assert!(via_apo.mean > 0.6 * apo.mean, "{via_apo} vs {apo}");
}

/// Bilinear taps within a texel of an edge read gutter texels; filled from
/// the extended plane (or clamped to the edge) those continue the
/// triangle's own normal field, so the error there stays within 1.5× of
/// the interior's (the remaining excess: gutter texels sample the full
/// surface a little off the simplified triangle, where it curves away).
/// The control overwrites the gutters with one unrelated normal (what
/// packing without gutters gives: a neighbour's texels) and must show the
/// seams (the paper's Figure 1) at several times the error, or this test
/// could not fail.
#[test]
fn atlas_has_no_seams() {
    let f = fixture();
    let split = |atlas: &Atlas| {
        let (mut near, mut far) = (Vec::new(), Vec::new());
        for q in &f.points {
            let e = angle_deg(atlas.lookup(q.0, q.1).unwrap(), q.4);
            if texels_to_edge(atlas, f.surface.corners(q.0), q.1) < 1.0 {
                near.push(e);
            } else {
                far.push(e);
            }
        }
        (
            AngularError::from_degrees(near),
            AngularError::from_degrees(far),
        )
    };
    let (near, far) = split(&f.atlas);
    println!("within a texel of an edge: {near}\nelsewhere:                 {far}");
    assert!(near.count > 1_000, "too few edge samples: {near}");
    assert!(near.mean < 1.5 * far.mean + 0.1, "seams: {near} vs {far}");
    assert!(near.p95 < 1.5 * far.p95 + 0.2, "seams: {near} vs {far}");

    let mut bare = f.atlas.clone();
    let p = bare.page_size as f32;
    for t in 0..bare.corner_uvs.len() {
        let c = bare.corner_uvs[t].map(|uv| Vec2::from(uv) * p);
        let (lo, hi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
        let base = (bare.triangle_layers[t] * bare.page_size) as usize;
        for y in (lo.y.floor() as i64 - 2).max(0)..(hi.y.ceil() as i64 + 2).min(p as i64) {
            for x in (lo.x.floor() as i64 - 2).max(0)..(hi.x.ceil() as i64 + 2).min(p as i64) {
                let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let cross = |a: Vec2, b: Vec2| (b - a).perp_dot(q - a);
                let s = [cross(c[0], c[1]), cross(c[1], c[2]), cross(c[2], c[0])];
                let inside = s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0);
                if !inside && ivg_apo::atlas::texel_owned(&c, x as u32, y as u32, bare.gutter) {
                    // Only this triangle's own gutter texels.
                    bare.texels[(base + y as usize) * bare.page_size as usize + x as usize] =
                        ivg_apo::atlas::encode_texel(Vec3::X);
                }
            }
        }
    }
    let (near_bare, _) = split(&bare);
    println!("neighbour in the gutters, near an edge: {near_bare}");
    assert!(
        near_bare.mean > 5.0 * near.mean,
        "control shows no seams: {near_bare}"
    );
}

/// Two sheets 2 mm apart (a thin plate) in every depth-5 cell (6 mm): the
/// leaves must not hand one side the other side's normal.
#[test]
fn thin_parts_keep_their_side() {
    let plate = |n: u32| {
        // A 0.2 × 0.002 × 0.2 box, each big face an n×n grid with a gentle bump.
        let mut m = Mesh {
            name: format!("plate{n}"),
            ..Mesh::default()
        };
        let bump = |x: f32, z: f32| 0.0004 * (40.0 * x).sin() * (30.0 * z).cos();
        for (y, up) in [(0.001f32, true), (-0.001, false)] {
            let base = m.positions.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    let (x, z) = (
                        0.2 * i as f32 / n as f32 - 0.1,
                        0.2 * j as f32 / n as f32 - 0.1,
                    );
                    let b = if n > 1 { bump(x, z) } else { 0.0 };
                    m.positions
                        .push(Vec3::new(x, y + if up { b } else { -b }, z));
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let v = base + j * (n + 1) + i;
                    let (a, b, c, d) = (v, v + 1, v + n + 1, v + n + 2);
                    if up {
                        m.triangles.extend([[a, c, b], [b, c, d]]);
                    } else {
                        m.triangles.extend([[a, b, c], [b, d, c]]);
                    }
                }
            }
        }
        // A tab that shifts the root cube so a cell boundary does not fall
        // between the sheets: the cube's centre is then 3.125 mm (half a
        // depth-5 cell) off y = 0, and both sheets share cells.
        let t = m.positions.len() as u32;
        m.positions.extend([
            Vec3::new(0.0, 0.04475, 0.0),
            Vec3::new(0.01, 0.04475, 0.0),
            Vec3::new(0.0, 0.04475, 0.01),
        ]);
        m.triangles.push([t, t + 2, t + 1]);
        m.normals = m.face_weighted_normals();
        m
    };
    let full = plate(64);
    let simple = plate(1);
    let transfer = Transfer::new(&full, TransferParams::from_error(0.0005, 0.2)).unwrap();
    let params = apo_params(5);
    let (apo, stats) = build_apo(&transfer, &simple, &params).unwrap();
    assert!(
        stats.leaves_per_depth[5] > 500,
        "thin cells must split to the bottom: {stats:?}"
    );
    let surface = Surface::new(&simple, false).unwrap();
    let mut worst = 1.0f32;
    for (t, b) in surface.random_points(5_000, 2) {
        let (p, n) = (surface.point(t, b), surface.normal(t, b));
        worst = worst.min(apo.lookup(p, n).dot(n));
        // Without the lookup's facing test, half the points would read the
        // other sheet's leaf.
    }
    assert!(
        worst > 0.9,
        "a normal points to the wrong side (cos {worst})"
    );
    let flipped = surface
        .random_points(5_000, 3)
        .into_iter()
        .filter(|&(t, b)| {
            let (p, n) = (surface.point(t, b), surface.normal(t, b));
            apo.lookup_leaf(p).is_some_and(|l| l.dot(n) < 0.0)
        })
        .count();
    assert!(
        flipped > 1_000,
        "the plate should share cells between sheets ({flipped})"
    );
}

fn err_string(e: ApoError) -> String {
    e.to_string()
}

#[test]
fn degenerate_inputs_give_clear_errors() {
    let (full, s) = simplified_statue("full", 5_000, 500);
    let s = s.mesh;
    let tp = TransferParams::from_error(0.01, 1.6);
    let transfer = Transfer::new(&full, tp).unwrap();
    let params = apo_params(5);

    let empty = Mesh {
        name: "nothing".into(),
        ..Mesh::default()
    };
    let e = err_string(Transfer::new(&empty, tp).unwrap_err());
    assert!(e.contains("`nothing`") && e.contains("no triangles"), "{e}");
    let e = err_string(build_apo(&transfer, &empty, &params).unwrap_err());
    assert!(e.contains("`nothing`"), "{e}");
    let e = err_string(
        build_atlas(
            NormalSource::Full(&transfer),
            &empty,
            &AtlasParams::default(),
        )
        .unwrap_err(),
    );
    assert!(e.contains("`nothing`"), "{e}");

    let mut zero = s.clone();
    let [a, b, _] = zero.triangles[7];
    zero.triangles[7] = [a, b, a];
    let e = build_apo(&transfer, &zero, &params).unwrap_err();
    assert!(
        matches!(e, ApoError::DegenerateTriangle { triangle: 7, .. }),
        "{e}"
    );

    let mut fin = s.clone();
    let [a, b, _] = fin.triangles[0];
    fin.positions.push(Vec3::new(0.0, 3.0, 0.0));
    let extra = fin.positions.len() as u32 - 1;
    fin.normals.push(Vec3::Y);
    fin.triangles.push([a, b, extra]);
    let strict = ApoParams {
        reject_non_manifold: true,
        ..params
    };
    let e = build_apo(&transfer, &fin, &strict).unwrap_err();
    assert!(
        matches!(e, ApoError::NonManifoldEdge { count: 3, .. }),
        "{e}"
    );
    let strict_atlas = AtlasParams {
        reject_non_manifold: true,
        budget_bytes: 1 << 20,
        page_size: 256,
        ..AtlasParams::default()
    };
    let e2 = build_atlas(NormalSource::Full(&transfer), &fin, &strict_atlas).unwrap_err();
    assert!(
        matches!(e2, ApoError::NonManifoldEdge { count: 3, .. }),
        "{e2}"
    );
    // Accepted by default: the fin's triangle simply gets its own samples.
    build_apo(&transfer, &fin, &params).unwrap();
    assert!(e.to_string().contains("non-manifold"), "{e}");

    let mut far = s.clone();
    for p in &mut far.positions {
        *p += Vec3::new(10.0, 0.0, 0.0);
    }
    let e = build_apo(&transfer, &far, &params).unwrap_err();
    assert!(matches!(e, ApoError::NoTransfer { found: 0, .. }), "{e}");
    assert!(e.to_string().contains("match"), "{e}");
    let ap = atlas_params(1 << 20, 256);
    let e = build_atlas(NormalSource::Full(&transfer), &far, &ap).unwrap_err();
    assert!(matches!(e, ApoError::NoTransfer { .. }), "{e}");

    let mut nan = s.clone();
    nan.positions[3].y = f32::NAN;
    let e = build_apo(&transfer, &nan, &params).unwrap_err();
    assert!(matches!(e, ApoError::NonFinite { vertex: 3, .. }), "{e}");

    let e = build_apo(
        &transfer,
        &s,
        &ApoParams {
            max_depth: 0,
            ..params
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("max_depth"), "{e}");
    let tiny = AtlasParams {
        budget_bytes: 1000,
        page_size: 256,
        ..AtlasParams::default()
    };
    let e = build_atlas(NormalSource::Full(&transfer), &s, &tiny).unwrap_err();
    assert!(matches!(e, ApoError::AtlasDoesNotFit { .. }), "{e}");
    assert!(
        Transfer::new(
            &full,
            TransferParams {
                max_distance: -1.0,
                ..tp
            }
        )
        .is_err()
    );
}

#[test]
fn files_round_trip_and_reject_damage() {
    let f = fixture();
    let dir = temp_dir("files");
    let (apo_path, atlas_path) = (dir.join("s.apo"), dir.join("s.atlas"));
    ivg_apo::write_apo(&apo_path, &f.apo).unwrap();
    ivg_apo::write_atlas(&atlas_path, &f.atlas).unwrap();
    assert_eq!(ivg_apo::read_apo(&apo_path).unwrap(), f.apo);
    assert_eq!(ivg_apo::read_atlas(&atlas_path).unwrap(), f.atlas);
    assert!(!dir.join("s.apo.tmp").exists() && !dir.join("s.atlas.tmp").exists());

    let bytes = std::fs::read(&apo_path).unwrap();
    let damaged = |name: &str, b: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    let check = |r: Result<(), ApoError>, name: &str, what: &str| {
        let e = r.unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(what), "{e}");
    };
    let p = damaged("cut.apo", &bytes[..bytes.len() - 5]);
    check(ivg_apo::read_apo(&p).map(|_| ()), "cut.apo", "truncated");
    let p = damaged("short.apo", &bytes[..20]);
    check(ivg_apo::read_apo(&p).map(|_| ()), "short.apo", "header");
    let mut flip = bytes.clone();
    flip[100] ^= 0x10;
    let p = damaged("flip.apo", &flip);
    check(ivg_apo::read_apo(&p).map(|_| ()), "flip.apo", "checksum");
    let mut v2 = bytes.clone();
    v2[8] = 2;
    let p = damaged("v2.apo", &v2);
    check(ivg_apo::read_apo(&p).map(|_| ()), "v2.apo", "version 2");
    check(ivg_apo::read_atlas(&apo_path).map(|_| ()), "s.apo", "magic");
    check(
        ivg_apo::read_apo(&atlas_path).map(|_| ()),
        "s.atlas",
        "magic",
    );
    let abytes = std::fs::read(&atlas_path).unwrap();
    let p = damaged("cut.atlas", &abytes[..abytes.len() - 4]);
    check(
        ivg_apo::read_atlas(&p).map(|_| ()),
        "cut.atlas",
        "truncated",
    );
    let mut big = abytes.clone();
    big[16] = 200; // 200 layers claimed
    let p = damaged("big.atlas", &big);
    check(
        ivg_apo::read_atlas(&p).map(|_| ()),
        "big.atlas",
        "truncated",
    );
    check(
        ivg_apo::read_apo(&dir.join("missing.apo")).map(|_| ()),
        "missing.apo",
        "No such file",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn structures_fit_wgpu_default_limits_and_their_mesh() {
    let f = fixture();
    assert!(f.apo.bytes() <= 128 << 20 && f.apo.nodes.len() <= ivg_apo::octree::MAX_NODES);
    assert!(f.atlas.page_size <= 8192 && f.atlas.layers <= ivg_apo::atlas::MAX_LAYERS);
    assert!(
        f.atlas.bytes() <= 4 << 20,
        "over its budget: {}",
        f.atlas.bytes()
    );
    // An APO baked into the atlas of another (far away) mesh covers nothing.
    let mut far = f.simple.clone();
    for p in &mut far.positions {
        *p += Vec3::new(10.0, 0.0, 0.0);
    }
    let ap = atlas_params(1 << 20, 256);
    let e = build_atlas(NormalSource::Apo(&f.apo), &far, &ap).unwrap_err();
    assert!(
        matches!(e, ApoError::ApoDoesNotCover { found: 0, .. }),
        "{e}"
    );
}

/// A simplified mesh recentred on another origin describes the same
/// surface: the build must give the same octree, shifted.
#[test]
fn origins_are_respected() {
    let (full, s) = simplified_statue("full", 5_000, 500);
    let s = s.mesh;
    let transfer = Transfer::new(&full, TransferParams::from_error(0.01, 1.6)).unwrap();
    let params = apo_params(6);
    let (apo, _) = build_apo(&transfer, &s, &params).unwrap();
    let mut moved = s.clone();
    moved.origin += glam::DVec3::new(1.0, 2.0, 0.5);
    for p in &mut moved.positions {
        *p -= Vec3::new(1.0, 2.0, 0.5);
    }
    let (apo2, _) = build_apo(&transfer, &moved, &params).unwrap();
    assert!((apo2.origin + Vec3::new(1.0, 2.0, 0.5) - apo.origin).length() < 1e-5);
    let same = apo
        .nodes
        .iter()
        .zip(&apo2.nodes)
        .filter(|(a, b)| a == b)
        .count();
    assert!(
        apo.nodes.len() == apo2.nodes.len() && same * 100 > apo.nodes.len() * 99,
        "{same}"
    );
}

#[test]
fn builds_report_progress() {
    let (full, s) = simplified_statue("full", 5_000, 500);
    let s = s.mesh;
    let transfer = Transfer::new(&full, TransferParams::from_error(0.01, 1.6)).unwrap();
    let seen = std::sync::Mutex::new(Vec::new());
    let record = |p: ivg_apo::Progress| seen.lock().unwrap().push(p);
    let params = apo_params(6);
    ivg_apo::build_apo_with_progress(&transfer, &s, &params, &record).unwrap();
    let ap = atlas_params(1 << 20, 256);
    ivg_apo::build_atlas_with_progress(NormalSource::Full(&transfer), &s, &ap, &record).unwrap();
    let seen = seen.into_inner().unwrap();
    for stage in ["apo transfer", "atlas bake"] {
        let f: Vec<f32> = seen
            .iter()
            .filter(|p| p.stage == stage)
            .map(|p| p.fraction)
            .collect();
        assert!(f.len() >= 50, "{stage}: {} reports", f.len());
        assert!(f.iter().all(|&x| x > 0.0 && x <= 1.0), "{stage}: {f:?}");
        assert_eq!(
            f.iter().cloned().fold(0.0, f32::max),
            1.0,
            "{stage} never finished"
        );
    }
}

#[test]
fn builds_are_deterministic() {
    let f = fixture();
    let params = apo_params(APO_DEPTH);
    let (again, _) = build_apo(&f.transfer, &f.simple, &params).unwrap();
    assert_eq!(again, f.apo);
}

/// The one build sequence gives what the stage-by-stage builds give (bit for
/// bit), reports both structures, stops on cancel, and its folder round-trips
/// with objects that have only one structure or none.
#[test]
fn object_detail_builds_as_the_stages_do_and_its_folder_round_trips() {
    use std::sync::atomic::AtomicBool;
    let (full, s) = simplified_statue("relief / 1", 20_000, 1_000);
    let object = ivg_scene::Object {
        name: full.name.clone(),
        source: None,
        mesh: full.clone(),
        grid: None,
        detail: ivg_scene::DetailSpec {
            apo: true,
            atlas: true,
        },
        simplify: Some(SimplifyTarget::Triangles(1_000)),
        surface: None,
        scan: None,
    };
    let apo_params = apo_params(6);
    let atlas_params = atlas_params(1 << 20, 512);
    let heard = std::sync::Mutex::new(std::collections::BTreeSet::new());
    let progress = |structure: &str, _: ivg_apo::Progress| {
        heard.lock().unwrap().insert(structure.to_string());
    };
    let params = (&apo_params, &atlas_params);
    let built = ivg_apo::build_object_detail(
        &object,
        &s.mesh,
        s.error,
        params,
        &progress,
        &AtomicBool::new(false),
    )
    .unwrap();
    let transfer = transfer(&full, s.error);
    let (apo, _) = build_apo(&transfer, &s.mesh, &apo_params).unwrap();
    let (atlas, _) = build_atlas(NormalSource::Full(&transfer), &s.mesh, &atlas_params).unwrap();
    assert_eq!(built.apo.as_ref().map(|(a, _)| a), Some(&apo));
    assert_eq!(built.atlas.as_ref().map(|(a, ..)| a), Some(&atlas));
    assert_eq!(
        heard.into_inner().unwrap().into_iter().collect::<Vec<_>>(),
        ["APO", "atlas"]
    );

    let cancelled = ivg_apo::build_object_detail(
        &object,
        &s.mesh,
        s.error,
        params,
        &|_, _| {},
        &AtomicBool::new(true),
    );
    assert!(matches!(cancelled, Err(ApoError::Cancelled)));

    let dir = temp_dir("folder");
    let only_atlas = ivg_apo::DetailStructures {
        object: "wall".into(),
        apo: None,
        atlas: Some(atlas),
    };
    let objects = [built.into_structures(&object.name), only_atlas];
    let written = ivg_apo::write_detail_folder(&dir, &objects).unwrap();
    assert_eq!(written.len(), 3, "{written:?}");
    assert!(written.iter().all(|(p, bytes)| p.is_file() && *bytes > 40));
    let names = ["relief / 1", "wall", "floor"];
    let back = ivg_apo::read_detail_folder(&dir, names).unwrap();
    assert_eq!(back[..2], objects);
    assert_eq!(
        (back[2].apo.is_none(), back[2].atlas.is_none()),
        (true, true)
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let e = ivg_apo::read_detail_folder(&dir, names)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no such folder"), "{e}");
}
