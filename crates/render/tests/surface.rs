//! GPU tests of surface bakes: the direct pass's per-vertex reconstruction
//! (rasteriser-interpolated coefficients, reconstructed at the shading
//! normal) against its CPU twin `SurfaceBake::irradiance_at` at each pixel's
//! barycentrics, and the errors for bakes that do not fit the mesh drawn.
//! Each skips with a printed message when the machine has no adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::{DVec3, Vec3};
use half::f16;
use ivg_grid::{Basis, SurfaceBake, VertexState};
use ivg_render::{GpuContext, LightMode, RenderError, RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, EmissiveDirect, Mesh, MeshGroup};
use ivg_testdata::gpu::*;

/// Small deterministic generator (SplitMix64).
struct Rand(u64);
impl Rand {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Vertices per side of the patch.
const SIDE: u32 = 5;

/// A 4 m × 4 m patch facing up with gentle bumps, `SIDE²` vertices whose
/// normals lean up to ~35° away from the surface's (so the shading normal
/// varies across every triangle), centred on `origin`.
fn patch(rand: &mut Rand, origin: DVec3) -> Mesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for j in 0..SIDE {
        for i in 0..SIDE {
            let x = -2.0 + 4.0 * i as f32 / (SIDE - 1) as f32;
            let z = -2.0 + 4.0 * j as f32 / (SIDE - 1) as f32;
            positions.push(Vec3::new(x, 0.15 * rand.next(), z));
            let lean = Vec3::new(rand.next() - 0.5, 0.0, rand.next() - 0.5) * 1.4;
            normals.push((Vec3::Y + lean).normalize());
        }
    }
    let mut triangles = Vec::new();
    for j in 0..SIDE - 1 {
        for i in 0..SIDE - 1 {
            let a = j * SIDE + i;
            let (b, c, d) = (a + 1, a + SIDE + 1, a + SIDE);
            triangles.push([a, c, b]);
            triangles.push([a, d, c]);
        }
    }
    let n = triangles.len() as u32;
    Mesh {
        name: "patch".into(),
        origin,
        positions,
        normals,
        material_ids: vec![0; n as usize],
        groups: vec![MeshGroup {
            name: "patch".into(),
            triangles: 0..n,
        }],
        triangles,
        ..Mesh::default()
    }
}

/// A bake of `mesh` in `basis` (paper-fit, SH L2, or hemisphere vectors)
/// with distinct coefficients per vertex: a leading term of 2–5 per colour
/// (SH: the constant; vectors: the +y component, the patch's up) and the
/// other terms ±0.6, so that the irradiance varies with the vertex and the
/// normal and stays positive.
fn synthetic_bake_in(basis: Basis, object: &str, mesh: &Mesh, rand: &mut Rand) -> SurfaceBake {
    let k = basis.coefficients_per_vertex();
    let n = mesh.positions.len();
    let leading = |i: usize| match basis {
        Basis::HemisphereVector => i % 3 == 1,
        _ => i < 3,
    };
    let coefficients = (0..n * k)
        .map(|i| {
            if leading(i % k) {
                2.0 + 3.0 * rand.next()
            } else {
                1.2 * (rand.next() - 0.5)
            }
        })
        .collect();
    let origin = mesh.origin.as_vec3();
    SurfaceBake {
        object: object.into(),
        basis,
        positions: mesh.positions.iter().map(|&p| p + origin).collect(),
        coefficients,
        std_error: vec![0.01; n],
        state: vec![VertexState::Valid; n],
        triangles: mesh.triangles.len() as u32,
        points: 4 * n as u64,
        paths_per_point: 16,
        emissive_direct: EmissiveDirect::PerFrame,
    }
}

/// [`synthetic_bake_in`] paper-fit.
fn synthetic_bake(object: &str, mesh: &Mesh, rand: &mut Rand) -> SurfaceBake {
    synthetic_bake_in(Basis::PaperFit, object, mesh, rand)
}

/// The ray's first hit on `mesh` (scene frame): triangle and barycentrics.
fn hit(mesh: &Mesh, eye: Vec3, dir: Vec3) -> Option<(usize, Vec3)> {
    let origin = mesh.origin.as_vec3();
    let mut best: Option<(f32, usize, Vec3)> = None;
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|v| mesh.positions[v as usize] + origin);
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let s = eye - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = dir.dot(q) / det;
        let d = e2.dot(q) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && d > 0.0 && best.is_none_or(|b| d < b.0) {
            best = Some((d, t, Vec3::new(1.0 - u - v, u, v)));
        }
    }
    best.map(|(_, t, b)| (t, b))
}

/// The direct pass's indirect radiance at barycentrics `bary` of triangle
/// `t` with albedo 1: E/π at the interpolated normal, from `bake`.
fn cpu_radiance(bake: &SurfaceBake, mesh: &Mesh, t: usize, bary: Vec3) -> Vec3 {
    let corners = mesh.triangles[t];
    let n = corners
        .iter()
        .zip(bary.to_array())
        .map(|(&v, w)| mesh.normals[v as usize] * w)
        .sum::<Vec3>()
        .normalize();
    bake.irradiance_at(corners, bary, n) / std::f32::consts::PI
}

/// `bake` with its coefficients rounded to f16, as the GPU holds them.
fn at_f16(bake: &SurfaceBake) -> SurfaceBake {
    let mut b = bake.clone();
    for c in &mut b.coefficients {
        *c = f16::from_f32(*c).to_f32();
    }
    b
}

fn indirect() -> RenderOptions {
    RenderOptions {
        light: LightMode::Indirect,
        ..RenderOptions::linear()
    }
}

/// The GPU twin of the per-vertex reconstruction equals the CPU twin: every
/// pixel of an indirect-only frame of a bumpy patch (perspective, leaning
/// vertex normals, distinct SH L2 coefficients per vertex) is
/// `SurfaceBake::irradiance_at` at that pixel's barycentrics and
/// interpolated normal, within f16 rounding; and the frame is far from what
/// either a constant normal or one vertex's coefficients would give, so
/// interpolation and the normal both matter to the comparison.
#[test]
fn surface_reconstruction_matches_the_cpu_twin() {
    let Some(gpu) = gpu() else { return };
    for basis in Basis::SURFACE {
        twin(&gpu, basis);
    }
}

/// The GPU's surface reconstruction in `basis` against the CPU twin.
fn twin(gpu: &GpuContext, basis: Basis) {
    let mut rand = Rand(17);
    // Far from the scene origin: the bake's positions are in the scene frame.
    let mesh = patch(&mut rand, DVec3::new(3.0, -1.0, 2.0));
    let scene = scene(
        vec![object("patch", mesh.clone())],
        vec![grey("white", 1.0)],
        vec![],
        vec![],
    );
    let bake = synthetic_bake_in(basis, "patch", &mesh, &mut rand);
    let target = mesh.origin.as_vec3();
    let camera = Camera::look_at("c", target + Vec3::new(0.2, 1.5, 1.0), target, Vec3::Y, 0.8);
    let (w, h) = (48, 40);
    let image = no_wgpu_errors(gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        r.set_surfaces(std::slice::from_ref(&bake)).unwrap();
        let image = r.capture_linear(&camera, &indirect(), w, h).unwrap();
        let report = r.report();
        assert!(
            report
                .passes
                .iter()
                .any(|p| p.contains("surface indirect on 1 draws (patch)")),
            "{:?}",
            report.passes
        );
        image
    });
    let exact = at_f16(&bake);
    // One vertex's coefficients everywhere, and the surface's normal: what
    // a lookup without interpolation, or without the normal, would draw.
    let mut flat = exact.clone();
    let first = exact.vertex(0).to_vec();
    for v in 0..flat.vertex_count() {
        let k = flat.stride();
        flat.coefficients[v * k..(v + 1) * k].copy_from_slice(&first);
    }
    let (mut worst, mut far_flat, mut far_normal) = (0.0f32, 0, 0);
    for py in 0..h {
        for px in 0..w {
            let ray = pixel_ray(&camera, px, py, w, h);
            let (t, bary) = hit(&mesh, camera.position, ray).expect("the patch fills the view");
            let want = cpu_radiance(&exact, &mesh, t, bary);
            let got = Vec3::from_array(image.pixels[(py * w + px) as usize]);
            // The rasteriser snaps vertices to 1/16 pixel or finer (Vulkan's
            // least subpixel precision), which moves the barycentrics by as
            // much: bound that by the radiance's change over 1/16 pixel.
            let step = |dx: f32, dy: f32| {
                let x = ((px as f32 + dx).max(0.0) as u32).min(w - 1);
                let y = ((py as f32 + dy).max(0.0) as u32).min(h - 1);
                let (t, b) = hit(&mesh, camera.position, pixel_ray(&camera, x, y, w, h)).unwrap();
                (cpu_radiance(&exact, &mesh, t, b) - want)
                    .abs()
                    .max_element()
            };
            let slope = step(1.0, 0.0)
                .max(step(-1.0, 0.0))
                .max(step(0.0, 1.0))
                .max(step(0.0, -1.0));
            // The HDR target is Rgba16Float: 2⁻¹¹ relative, and f32
            // arithmetic on both sides well below that.
            let tolerance = 2f32.powi(-10) * want.max_element() + slope / 16.0 + 1e-5;
            let err = (got - want).abs().max_element();
            worst = worst.max(err / tolerance);
            assert!(
                err <= tolerance,
                "pixel ({px}, {py}), triangle {t} at {bary}: GPU {got}, CPU {want} (tolerance {tolerance:.2e})"
            );
            let flat_err = (cpu_radiance(&flat, &mesh, t, bary) - want)
                .abs()
                .max_element();
            far_flat += usize::from(flat_err > 10.0 * tolerance);
            let up = exact.irradiance_at(mesh.triangles[t], bary, Vec3::Y) / std::f32::consts::PI;
            far_normal += usize::from((up - want).abs().max_element() > 10.0 * tolerance);
        }
    }
    let pixels = (w * h) as usize;
    eprintln!(
        "surface twin ({basis}): {pixels} pixels, worst |GPU − CPU| {worst:.2} of its tolerance; \
         {far_flat} pixels off by > 10× tolerance with one vertex's coefficients, \
         {far_normal} with the surface's normal"
    );
    // Measured on lavapipe (paper-fit): all pixels and 72% of them.
    assert!(
        far_flat > pixels * 9 / 10,
        "{basis}: {far_flat} of {pixels}"
    );
    assert!(far_normal > pixels / 4, "{basis}: {far_normal} of {pixels}");
}

/// Surface bakes that do not fit the mesh drawn are clear errors naming the
/// object, leaving the renderer as it was; a scene without them creates no
/// surface variant; with one, the object is drawn from it and its bytes are
/// counted.
#[test]
fn mismatched_surface_bakes_are_refused_naming_the_object() {
    let Some(gpu) = gpu() else { return };
    let mut rand = Rand(23);
    let mesh = patch(&mut rand, DVec3::ZERO);
    let scene = scene(
        vec![object("statue", mesh.clone()), floor(8.0)],
        vec![grey("white", 1.0)],
        vec![],
        vec![],
    );
    let good = synthetic_bake("statue", &mesh, &mut rand);
    let camera = Camera::look_at("c", Vec3::new(0.0, 1.5, 1.0), Vec3::ZERO, Vec3::Y, 0.8);
    no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        let before = r.capture_linear(&camera, &indirect(), 16, 16).unwrap();
        let bytes = r.report().gpu_bytes;
        assert!(!r.report().variants.iter().any(|v| v.contains("surface")));
        let mut expect = |bakes: &[SurfaceBake], object: &str, words: &str| {
            let message = match r.set_surfaces(bakes) {
                Err(e @ RenderError::Surface { .. }) => e.to_string(),
                other => panic!("expected a surface error, got {other:?}"),
            };
            assert!(
                message.contains(&format!("`{object}`")) && message.contains(words),
                "{message}"
            );
        };
        let mut fewer = good.clone();
        fewer.positions.pop();
        fewer.std_error.pop();
        fewer.state.pop();
        fewer
            .coefficients
            .truncate(fewer.positions.len() * fewer.stride());
        expect(
            &[fewer],
            "statue",
            "24 vertices in the surface bake, 25 in the mesh",
        );
        let mut moved = good.clone();
        moved.positions[7].y += 0.05;
        expect(&[moved], "statue", "vertex 7");
        let mut stranger = good.clone();
        stranger.object = "lucy".into();
        expect(&[stranger], "lucy", "no object of that name");
        expect(&[good.clone(), good.clone()], "statue", "more than one");
        assert!(
            r.surface_objects().is_empty(),
            "a refused bake was attached"
        );
        let still = r.capture_linear(&camera, &indirect(), 16, 16).unwrap();
        assert_eq!(still.pixels, before.pixels);

        r.set_surfaces(std::slice::from_ref(&good)).unwrap();
        assert_eq!(r.surface_objects(), [("statue", Basis::PaperFit)]);
        let lit = r.capture_linear(&camera, &indirect(), 16, 16).unwrap();
        assert!(
            lit.pixels.iter().any(|p| p[1] > 0.1),
            "the bake lights the statue"
        );
        let report = r.report();
        assert!(
            report
                .variants
                .iter()
                .any(|v| v.contains("surface paper-fit")),
            "{:?}",
            report.variants
        );
        // 7 slabs of 4 f16 per vertex.
        assert_eq!(report.gpu_bytes, bytes + 25 * 7 * 8);
        r.set_surfaces(&[]).unwrap();
        let off = r.capture_linear(&camera, &indirect(), 16, 16).unwrap();
        assert_eq!(
            off.pixels, before.pixels,
            "removing the bake restores the frame"
        );
    });
}

/// A frame without indirect light draws a surface-baked object with the
/// plain variants (no `*_surface` entry point, no binding 17) and its
/// group-3 bind group: without a validation error, and lit (a second
/// client, ivg-publish's viewer, binds the same way).
#[test]
fn direct_frames_draw_surface_baked_objects() {
    let Some(gpu) = gpu() else { return };
    let mut rand = Rand(5);
    let mesh = patch(&mut rand, DVec3::ZERO);
    let mut scene = scene(
        vec![object("patch", mesh.clone())],
        vec![grey("white", 1.0)],
        vec![],
        vec![],
    );
    scene.lights.push(ivg_scene::Light {
        name: "lamp".into(),
        kind: ivg_scene::LightKind::Point,
        color: Vec3::ONE,
        intensity: 20.0,
        range: None,
        position: Vec3::new(0.0, 3.0, 0.0),
        direction: Vec3::NEG_Y,
    });
    let bake = synthetic_bake("patch", &mesh, &mut rand);
    let camera = Camera::look_at("c", Vec3::new(0.2, 1.5, 1.0), Vec3::ZERO, Vec3::Y, 0.8);
    let options = RenderOptions {
        light: LightMode::Direct,
        ..RenderOptions::linear()
    };
    let image = no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        r.set_surfaces(std::slice::from_ref(&bake)).unwrap();
        r.capture_linear(&camera, &options, 24, 20).unwrap()
    });
    assert!(image.pixels.iter().any(|p| p[0] > 0.0), "a black frame");
}
