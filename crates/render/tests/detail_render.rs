//! The direct pass's detail modes ([`DetailMode::Apo`], [`DetailMode::Atlas`])
//! on a small analytic case: the full mesh is a corrugated sheet
//! `y = A sin(kx)` (8K triangles) whose normal field is known in closed
//! form, the simplified mesh is the flat 4×4-cell plane under it (32
//! triangles, two materials on alternate triangles so that the index
//! buffer's order is not the mesh's), both recentred on a non-zero origin
//! (the APO lives in the mesh's local frame), and a directional light
//! grazes along x so that the shading follows the x-component of the normal. Renders are linear (no tone map)
//! at 64×64 from straight above; each sampled pixel's surface point comes
//! from the test's own camera ray, independent of the renderer.
//!
//! Checked: the simplified render is flat; the APO and atlas renders follow
//! the CPU lookups (`Apo::lookup`, `Atlas::lookup`) pixel by pixel and the
//! analytic field on average; unused variants are never created; objects
//! without the structure fall back and are named; mismatched structures
//! are clear errors. Skips without an adapter (IVG_REQUIRE_GPU=1 fails).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::f32::consts::{PI, TAU};
use std::sync::OnceLock;

use glam::Vec3;
use ivg_apo::{
    Apo, ApoParams, Atlas, AtlasParams, NormalSource, Transfer, TransferParams, build_apo,
    build_atlas,
};
use ivg_render::{DetailMode, RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, Mesh, MeshGroup, Scene};
use ivg_testdata::gpu::*;

const AMPLITUDE: f32 = 0.02;
const WAVES: f32 = 4.0;
const SIZE: usize = 64;
const LUX: f32 = 3.0;
const ALBEDO: f32 = 0.8;
/// World position of both meshes' local origin.
const ORIGIN: Vec3 = Vec3::new(3.0, 0.5, -2.0);

/// A 1×1 sheet in XZ centred on the origin, `cells`² quads, facing +Y,
/// displaced to `y = height(x)` with normals `normal(x)`.
fn sheet(
    name: &str,
    cells: usize,
    height: impl Fn(f32) -> f32,
    normal: impl Fn(f32) -> Vec3,
) -> Mesh {
    let n = cells + 1;
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let x = i as f32 / cells as f32 - 0.5;
            let z = j as f32 / cells as f32 - 0.5;
            positions.push(Vec3::new(x, height(x), z));
            normals.push(normal(x));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..cells {
        for i in 0..cells {
            let a = (j * n + i) as u32;
            let (b, c, d) = (a + 1, a + 1 + n as u32, a + n as u32);
            triangles.push([a, c, b]);
            triangles.push([a, d, c]);
        }
    }
    let t = triangles.len();
    Mesh {
        name: name.into(),
        origin: ORIGIN.as_dvec3(),
        positions,
        normals,
        triangles,
        material_ids: (0..t as u32).map(|i| i % 2).collect(),
        groups: vec![MeshGroup {
            name: name.into(),
            triangles: 0..t as u32,
        }],
        ..Mesh::default()
    }
}

fn k() -> f32 {
    TAU * WAVES
}

/// The full sheet's exact normal at x.
fn analytic_normal(x: f32) -> Vec3 {
    Vec3::new(-AMPLITUDE * k() * (k() * x).cos(), 1.0, 0.0).normalize()
}

fn flat() -> Mesh {
    sheet("sheet", 4, |_| 0.0, |_| Vec3::Y)
}

struct Fixture {
    apo: Apo,
    atlas: Atlas,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let full = sheet(
            "sheet",
            64,
            |x| AMPLITUDE * (k() * x).sin(),
            analytic_normal,
        );
        let transfer = Transfer::new(&full, TransferParams::from_error(AMPLITUDE, 1.0)).unwrap();
        let simple = flat();
        let (apo, _) = build_apo(
            &transfer,
            &simple,
            &ApoParams {
                max_depth: 7,
                ..ApoParams::default()
            },
        )
        .unwrap();
        let (atlas, _) = build_atlas(
            NormalSource::Full(&transfer),
            &simple,
            &AtlasParams {
                budget_bytes: 1 << 20,
                page_size: 256,
                ..AtlasParams::default()
            },
        )
        .unwrap();
        Fixture { apo, atlas }
    })
}

/// Light travelling along (−1, −1, 0): to the light is (1, 1, 0)/√2.
fn to_light() -> Vec3 {
    Vec3::new(1.0, 1.0, 0.0).normalize()
}

fn test_scene(with_wall: bool) -> Scene {
    let mut objects = vec![object("sheet", flat())];
    if with_wall {
        // A second object far behind the camera: never visible, never has detail.
        let mut wall = ivg_scene::shapes::quad("wall", 0.2, 0.2);
        wall.transform(glam::Mat4::from_translation(
            ORIGIN + Vec3::new(0.0, 5.0, 0.0),
        ));
        objects.push(object("wall", wall));
    }
    scene(
        objects,
        vec![grey("grey", ALBEDO), grey("grey too", ALBEDO)],
        vec![],
        vec![directional(-to_light(), LUX)],
    )
}

fn camera() -> Camera {
    Camera::look_at(
        "top",
        ORIGIN + Vec3::new(0.0, 1.2, 0.0),
        ORIGIN,
        Vec3::NEG_Z,
        0.7,
    )
}

/// Radiance the direct pass gives a normal `n` (the light's colour included).
fn shade(n: Vec3) -> f32 {
    let light = directional(-to_light(), LUX);
    ALBEDO / PI * LUX * light.color.x * n.dot(to_light()).max(0.0)
}

/// Pixels whose surface point lies inside the sheet, away from its rim:
/// (pixel x, y, point on the sheet relative to ORIGIN).
fn sampled_pixels() -> Vec<(u32, u32, Vec3)> {
    let cam = camera();
    let mut out = Vec::new();
    for py in 0..SIZE as u32 {
        for px in 0..SIZE as u32 {
            let d = pixel_ray(&cam, px, py, SIZE as u32, SIZE as u32);
            let t = (ORIGIN.y - cam.position.y) / d.y;
            let p = cam.position + d * t - ORIGIN;
            if p.x.abs() < 0.45 && p.z.abs() < 0.45 {
                out.push((px, py, Vec3::new(p.x, 0.0, p.z)));
            }
        }
    }
    out
}

/// The flat mesh's triangle containing `p` and its barycentric coordinates.
fn locate(mesh: &Mesh, p: Vec3) -> (usize, Vec3) {
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
        let area = |u: Vec3, v: Vec3, w: Vec3| (v - u).cross(w - u).y;
        let total = area(a, b, c);
        let bary = Vec3::new(area(p, b, c), area(a, p, c), area(a, b, p)) / total;
        if bary.min_element() >= -1e-6 {
            return (t, bary);
        }
    }
    panic!("{p} is outside the sheet");
}

fn render(renderer: &mut Renderer, mode: DetailMode) -> ivg_render::LinearImage {
    let options = RenderOptions {
        detail: mode,
        ..RenderOptions::linear()
    };
    renderer
        .capture_linear(&camera(), &options, SIZE as u32, SIZE as u32)
        .unwrap()
}

/// A renderer of [`test_scene`] with no detail attached.
fn test_renderer(gpu: &ivg_render::GpuContext, with_wall: bool) -> Renderer {
    let scene = test_scene(with_wall);
    Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap()
}

fn renderer_with_detail(gpu: &ivg_render::GpuContext, with_wall: bool) -> Renderer {
    let f = fixture();
    let mut r = test_renderer(gpu, with_wall);
    r.set_detail("sheet", Some(&f.apo), Some(&f.atlas)).unwrap();
    r
}

/// Per sampled pixel: (rendered, CPU lookup's shading, analytic shading).
fn compare(image: &ivg_render::LinearImage, cpu: impl Fn(Vec3) -> Vec3) -> Vec<(f32, f32, f32)> {
    sampled_pixels()
        .into_iter()
        .map(|(px, py, p)| {
            let got = image.get(px, py).unwrap()[0];
            (got, shade(cpu(p)), shade(analytic_normal(p.x)))
        })
        .collect()
}

fn mean(v: impl Iterator<Item = f32> + Clone) -> f32 {
    let n = v.clone().count() as f32;
    v.sum::<f32>() / n
}

/// Checks one detail mode: the frame matches the CPU lookup at ≥ 97% of the
/// pixels within 2% of the flat shading (the rest: pixels whose point sits
/// on an APO cell edge, where a sub-texel difference picks the neighbour;
/// the HDR target's f16 adds ~0.05%), and follows the analytic field on
/// average far better than the flat render does.
fn check_mode(name: &str, samples: &[(f32, f32, f32)], flat_samples: &[(f32, f32, f32)]) {
    let flat = shade(Vec3::Y);
    let close = samples
        .iter()
        .filter(|(got, cpu, _)| (got - cpu).abs() <= 0.02 * flat)
        .count();
    let fraction = close as f32 / samples.len() as f32;
    assert!(
        fraction >= 0.97,
        "{name}: {close} of {} pixels match the CPU lookup within 2%",
        samples.len()
    );
    let err = mean(samples.iter().map(|(got, _, exact)| (got - exact).abs())) / flat;
    let flat_err = mean(
        flat_samples
            .iter()
            .map(|(got, _, exact)| (got - exact).abs()),
    ) / flat;
    // The corrugation swings n·l by ±40% of the flat value (mean |Δ| ≈ 25%);
    eprintln!(
        "{name}: {close}/{} pixels match the CPU lookup; mean error vs the analytic field {err:.4} (flat {flat_err:.4})",
        samples.len()
    );
    // the filtered detail normal tracks it to a few percent.
    assert!(flat_err > 0.15, "flat render error {flat_err}");
    assert!(
        err < 0.05 && err < flat_err / 4.0,
        "{name}: mean error against the analytic field {err} (flat render {flat_err})"
    );
}

#[test]
fn apo_and_atlas_renders_follow_the_cpu_lookups_and_the_full_normal_field() {
    let Some(gpu) = gpu() else { return };
    let f = fixture();
    let simple = flat();
    no_wgpu_errors(&gpu, || {
        let mut r = renderer_with_detail(&gpu, false);
        let flat_image = render(&mut r, DetailMode::Simplified);
        let flat_samples = compare(&flat_image, |_| Vec3::Y);
        let flat = shade(Vec3::Y);
        for (got, cpu, _) in &flat_samples {
            assert!((got - cpu).abs() < 0.01 * flat, "flat: {got} vs {cpu}");
        }
        let apo_image = render(&mut r, DetailMode::Apo);
        let apo = compare(&apo_image, |p| f.apo.lookup(p, Vec3::Y));
        check_mode("APO", &apo, &flat_samples);
        let atlas_image = render(&mut r, DetailMode::Atlas);
        let atlas = compare(&atlas_image, |p| {
            let (t, bary) = locate(&simple, p);
            f.atlas.lookup(t, bary).unwrap()
        });
        check_mode("atlas", &atlas, &flat_samples);
        let report = r.report();
        assert!(
            report
                .passes
                .iter()
                .any(|p| p.contains("atlas detail on 2 draws")),
            "{:?}",
            report.passes
        );
    });
}

#[test]
fn detail_variants_exist_only_when_drawn_and_missing_detail_falls_back() {
    let Some(gpu) = gpu() else { return };
    let f = fixture();
    no_wgpu_errors(&gpu, || {
        let mut r = test_renderer(&gpu, true);
        r.set_detail("sheet", Some(&f.apo), None).unwrap();
        render(&mut r, DetailMode::Simplified);
        let has = |r: &Renderer, what: &str| r.report().variants.iter().any(|v| v.contains(what));
        assert!(
            !has(&r, "APO") && !has(&r, "atlas"),
            "{:?}",
            r.report().variants
        );
        assert!(r.report().warnings.is_empty(), "{:?}", r.report().warnings);

        render(&mut r, DetailMode::Apo);
        assert!(
            has(&r, "APO") && !has(&r, "atlas"),
            "{:?}",
            r.report().variants
        );
        let warnings = r.report().warnings;
        assert!(
            warnings
                .iter()
                .any(|w| w.contains("wall") && !w.contains("sheet")),
            "{warnings:?}"
        );

        // No object has an atlas: every draw falls back, no atlas pipeline.
        let before = r.report().variants.len();
        render(&mut r, DetailMode::Atlas);
        assert!(!has(&r, "atlas"), "{:?}", r.report().variants);
        assert_eq!(r.report().variants.len(), before);
        let warnings = r.report().warnings;
        assert!(
            warnings
                .iter()
                .any(|w| w.contains("sheet") && w.contains("wall")),
            "{warnings:?}"
        );
        assert_eq!(r.detail_objects(DetailMode::Apo), vec!["sheet"]);
        assert!(r.detail_objects(DetailMode::Atlas).is_empty());
    });
}

#[test]
fn mismatched_detail_is_a_clear_error() {
    let Some(gpu) = gpu() else { return };
    let f = fixture();
    let mut r = test_renderer(&gpu, true);
    // The sheet's atlas on the 2-triangle wall.
    let e = r
        .set_detail("wall", None, Some(&f.atlas))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("wall") && e.contains("32 triangles") && e.contains("has 2"),
        "{e}"
    );
    // The sheet's APO on the wall: another cube.
    let e = r
        .set_detail("wall", Some(&f.apo), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("wall") && e.contains("cube"), "{e}");
    let e = r
        .set_detail("statue", Some(&f.apo), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("statue") && e.contains("sheet, wall"), "{e}");
    assert!(r.detail_objects(DetailMode::Apo).is_empty());

    // Files: a missing folder, a folder without files for these objects,
    // then the files `ivg detail` would write, read back and attached.
    let dir = std::env::temp_dir().join(format!("ivg-detail-render-{}", std::process::id()));
    let names: Vec<String> = r.object_names().into_iter().map(String::from).collect();
    let read =
        |dir: &std::path::Path| ivg_apo::read_detail_folder(dir, names.iter().map(String::as_str));
    let attach = |r: &mut Renderer, found: &[ivg_apo::DetailStructures]| {
        found
            .iter()
            .filter(|f| f.apo.is_some() || f.atlas.is_some())
            .try_for_each(|f| r.set_detail(&f.object, f.apo.as_ref(), f.atlas.as_ref()))
    };
    let e = read(&dir).unwrap_err().to_string();
    assert!(e.contains("no such folder"), "{e}");
    std::fs::create_dir_all(&dir).unwrap();
    let found = read(&dir).unwrap();
    assert!(found.iter().all(|f| f.apo.is_none() && f.atlas.is_none()));
    ivg_apo::write_apo(&ivg_apo::detail_file(&dir, "sheet", "apo"), &f.apo).unwrap();
    ivg_apo::write_atlas(&ivg_apo::detail_file(&dir, "sheet", "atlas"), &f.atlas).unwrap();
    attach(&mut r, &read(&dir).unwrap()).unwrap();
    assert_eq!(r.detail_objects(DetailMode::Apo), vec!["sheet"]);
    assert_eq!(r.detail_objects(DetailMode::Atlas), vec!["sheet"]);
    // An atlas file for the wall built over another mesh.
    ivg_apo::write_atlas(&ivg_apo::detail_file(&dir, "wall", "atlas"), &f.atlas).unwrap();
    let e = attach(&mut r, &read(&dir).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("wall") && e.contains("triangles"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
