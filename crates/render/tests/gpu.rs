//! GPU tests on whatever adapter wgpu finds (lavapipe here and in CI); each
//! skips with a printed message when the machine has no adapter at all.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::Vec3;
use ivg_render::{RenderOptions, Renderer, RendererSettings, ShadowSettings, ToneMap};
use ivg_scene::{Camera, Light, Material, NormalMap, NormalMapKind};
use ivg_testdata::gpu::*;

const PI: f32 = std::f32::consts::PI;

fn settings(map_size: u32) -> RendererSettings {
    RendererSettings {
        shadows: ShadowSettings {
            map_size,
            ..ShadowSettings::preview()
        },
    }
}

/// Expected linear radiance of a Lambertian floor point lit by `lights`
/// (no occluders): Σ Light::incident × max(n·l, 0) × albedo/π.
fn expected_floor(lights: &[Light], p: Vec3, albedo: f32) -> Vec3 {
    lights
        .iter()
        .map(|l| {
            let (e, to_light, _) = l.incident(p);
            e * to_light.dot(Vec3::Y).max(0.0)
        })
        .sum::<Vec3>()
        * (albedo / PI)
}

/// A floor lit by a point light, a spot with a range and a directional
/// light, all casting shadows, read back linear: every floor pixel must equal
/// the CPU's Light::incident × albedo/π (this also catches shadow acne, since
/// nothing occludes the floor).
#[test]
fn floor_radiance_matches_light_incident_on_the_cpu() {
    let Some(gpu) = gpu() else { return };
    let lights = vec![
        point(Vec3::new(0.3, 1.5, -0.2), 4.0),
        spot(
            Vec3::new(-0.4, 2.0, 0.3),
            Vec3::new(-0.6, 0.0, 0.5),
            15.0,
            35.0,
            10.0,
            Some(2.6),
        ),
        directional(Vec3::new(0.3, -1.0, 0.2), 0.4),
    ];
    let albedo = 0.5;
    let scene = scene(
        vec![floor(4.0)],
        vec![grey("floor", albedo)],
        vec![],
        lights.clone(),
    );
    let camera = Camera::look_at("top", Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Y, 1.0);
    let (w, h) = (96, 96);
    let image = no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(512)).unwrap();
        r.capture_linear(&camera, &RenderOptions::linear(), w, h)
            .unwrap()
    });
    let mut checked = 0;
    let mut worst = 0.0f32;
    for py in 0..h {
        for px in 0..w {
            let d = pixel_ray(&camera, px, py, w, h);
            let t = -camera.position.y / d.y;
            let p = camera.position + d * t;
            if p.x.abs() > 1.95 || p.z.abs() > 1.95 {
                continue;
            }
            let want = expected_floor(&lights, p, albedo);
            let got = image.get(px, py).unwrap();
            let got = Vec3::new(got[0], got[1], got[2]);
            let err = (got - want).abs().max_element() / want.max_element().max(1e-3);
            worst = worst.max(err);
            assert!(
                err < 0.01,
                "pixel ({px}, {py}) at {p}: GPU {got}, CPU {want} (relative error {err})"
            );
            checked += 1;
        }
    }
    eprintln!("{checked} floor pixels within {worst:.5} relative error of the CPU");
    assert!(checked > 4000, "{checked}");
}

/// A box on the floor under a point, a spot and a directional light: the
/// floor 3 cm behind the box's base is in shadow (no peter-panning), 5 cm in
/// front of its lit face it is fully lit (no acne or over-darkening).
#[test]
fn shadows_touch_their_casters_without_acne() {
    let Some(gpu) = gpu() else { return };
    let light_at = Vec3::new(1.0, 1.5, 0.0);
    let cases = [
        point(light_at, 5.0),
        spot(light_at, Vec3::ZERO, 40.0, 60.0, 5.0, None),
        directional(-light_at, 2.0),
    ];
    // Nearly orthographic view from high above, so the floor next to the box is visible.
    let camera = Camera::look_at("high", Vec3::new(0.0, 20.0, 0.0), Vec3::ZERO, Vec3::Y, 0.12);
    let (w, h) = (160, 160);
    for light in cases {
        let scene = scene(
            vec![floor(4.0), box_on_floor("box", 0.0, 0.0, 0.2, 1)],
            vec![grey("floor", 0.5), grey("box", 0.5)],
            vec![],
            vec![light.clone()],
        );
        let image = no_wgpu_errors(&gpu, || {
            let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(1024)).unwrap();
            r.capture_linear(&camera, &RenderOptions::linear(), w, h)
                .unwrap()
        });
        let view_proj = ivg_render::direct::camera_view_proj(&camera, 1.0);
        let sample = |p: Vec3| {
            let ndc = view_proj.project_point3(p);
            let px = ((ndc.x * 0.5 + 0.5) * w as f32) as u32;
            let py = ((0.5 - ndc.y * 0.5) * h as f32) as u32;
            let v = image.get(px, py).unwrap();
            // The world point at that pixel's centre, for the CPU value.
            let d = pixel_ray(&camera, px, py, w, h);
            let q = camera.position + d * (-camera.position.y / d.y);
            (
                Vec3::new(v[0], v[1], v[2]),
                expected_floor(std::slice::from_ref(&light), q, 0.5),
            )
        };
        let kind = format!("{:?}", light.kind);
        for z in [-0.1, 0.0, 0.1] {
            let (got, lit) = sample(Vec3::new(-0.23, 0.0, z));
            assert!(
                got.max_element() < 0.1 * lit.max_element(),
                "{kind}: floor 3 cm behind the box at z={z} is not in shadow: {got} (lit {lit})"
            );
            let (got, want) = sample(Vec3::new(0.25, 0.0, z));
            let err = (got - want).abs().max_element() / want.max_element();
            assert!(
                err < 0.02,
                "{kind}: floor 5 cm in front of the box at z={z}: {got}, want {want}"
            );
        }
        // Far from the box the floor is lit everywhere the CPU says so.
        for p in [
            Vec3::new(0.9, 0.0, 0.7),
            Vec3::new(-0.8, 0.0, -0.9),
            Vec3::new(0.6, 0.0, -0.8),
        ] {
            let (got, want) = sample(p);
            let err = (got - want).abs().max_element() / want.max_element().max(1e-4);
            assert!(err < 0.02, "{kind}: open floor at {p}: {got}, want {want}");
        }
    }
}

/// A normal-mapped floor with one constant tilted normal under a
/// directional light: the radiance follows the tilted normal through the
/// tangent frame (tangents generated by the renderer, B = cross(N, T)·w as
/// glTF says, +Y of the map pointing up the image).
#[test]
fn constant_normal_map_tilts_the_shading_normal() {
    let Some(gpu) = gpu() else { return };
    let tilt = Vec3::new(0.5, 0.3, 0.812).normalize();
    let enc = tilt * 0.5 + Vec3::splat(0.5);
    let texel = [
        (enc.x * 255.0).round() as u8,
        (enc.y * 255.0).round() as u8,
        (enc.z * 255.0).round() as u8,
        255,
    ];
    let map = ivg_scene::Texture {
        name: "tilt".into(),
        source: Default::default(),
        width: 4,
        height: 4,
        rgba8: texel.repeat(16),
        color_space: ivg_scene::ColorSpace::Linear,
    };
    let decoded =
        Vec3::new(texel[0] as f32, texel[1] as f32, texel[2] as f32) / 255.0 * 2.0 - Vec3::ONE;
    let material = Material {
        normal_map: Some(NormalMap {
            texture: 0,
            kind: NormalMapKind::TangentSpace,
            scale: 1.0,
        }),
        ..grey("tilted", 0.6)
    };
    let light = directional(Vec3::new(0.5, -1.0, 0.3), 1.0);
    // No tangents in the mesh: the renderer generates them (ivg_scene::scene::tangents_from_uvs).
    let scene = scene(
        vec![floor(2.0)],
        vec![material],
        vec![map],
        vec![light.clone()],
    );
    assert!(scene.objects[0].mesh.tangents.is_none());
    // glTF: tangent-space +X points along +u, +Y up the image (along −v).
    // The floor quad has u along +X and v along +Z, so the tilt maps to:
    let n = Vec3::new(decoded.x, decoded.z, -decoded.y).normalize();
    let tangent = ivg_scene::scene::tangents_from_uvs(&scene.objects[0].mesh)[0];
    let t = tangent.truncate();
    let b = Vec3::Y.cross(t) * tangent.w;
    let from_frame = (t * decoded.x + b * decoded.y + Vec3::Y * decoded.z).normalize();
    assert!((from_frame - n).length() < 1e-5, "{from_frame} vs {n}");
    let (e, l, _) = light.incident(Vec3::ZERO);
    let want = e * n.dot(l).max(0.0) * (0.6 / PI);
    let flat = e * Vec3::Y.dot(l) * (0.6 / PI);
    assert!(
        (want - flat).length() > 0.05 * flat.length(),
        "the tilt must change the answer"
    );

    let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, Vec3::Y, 0.8);
    let (image, _) = normal_mapped_capture(&gpu, &scene, &camera);
    let pixels = [(8, 8), (16, 16), (24, 10)];
    assert_radiance_at(&image, &pixels, (want, flat), 0.01, "");
}

/// A 32×32 linear capture of `scene` from `camera` (256² shadow maps) and
/// the renderer's report, checked to have drawn with a normal map.
fn normal_mapped_capture(
    gpu: &ivg_render::GpuContext,
    scene: &ivg_scene::Scene,
    camera: &Camera,
) -> (ivg_render::LinearImage, ivg_render::RenderReport) {
    let (image, report) = no_wgpu_errors(gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, scene, settings(256)).unwrap();
        let image = r
            .capture_linear(camera, &RenderOptions::linear(), 32, 32)
            .unwrap();
        (image, r.report())
    });
    assert!(
        report.variants.iter().any(|v| v.contains("normal map")),
        "{:?}",
        report.variants
    );
    (image, report)
}

/// Asserts that the radiance at each of `pixels` is `want` within
/// `tolerance` of its largest channel; `flat` (the answer without the
/// normal map) and `what` go into the message.
fn assert_radiance_at(
    image: &ivg_render::LinearImage,
    pixels: &[(u32, u32)],
    (want, flat): (Vec3, Vec3),
    tolerance: f32,
    what: &str,
) {
    for &(px, py) in pixels {
        let v = image.get(px, py).unwrap();
        let got = Vec3::new(v[0], v[1], v[2]);
        let err = (got - want).abs().max_element() / want.max_element();
        assert!(
            err < tolerance,
            "{what}pixel ({px}, {py}): {got}, want {want} (flat would be {flat})"
        );
    }
}

/// The same frame on an sRGB target (hardware encoding) and a UNORM target
/// (shader encoding) gives the same bytes within one step, and both match
/// the CPU twin [`ToneMap::display_srgb`] of exposure × linear.
#[test]
fn display_transform_is_the_same_for_every_target() {
    let Some(gpu) = gpu() else { return };
    let scene = scene(
        vec![floor(4.0)],
        vec![grey("floor", 0.7)],
        vec![],
        vec![point(Vec3::new(0.0, 1.0, 0.0), 3.0)],
    );
    let camera = Camera::look_at("top", Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Y, 1.0);
    let options = RenderOptions {
        exposure: 2.0,
        tone_map: ToneMap::AcesFitted,
        ..RenderOptions::default()
    };
    let (w, h) = (48, 48);
    let (srgb, linear, unorm) = no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(256)).unwrap();
        let srgb = r.capture_srgb(&camera, &options, w, h).unwrap();
        let linear = r
            .capture_linear(&camera, &RenderOptions::linear(), w, h)
            .unwrap();
        // A plain UNORM target, as a viewer surface might be.
        let texture = ivg_render::gpu::texture_2d(
            &gpu.device,
            "unorm target",
            (w, h),
            wgpu::TextureFormat::Rgba8Unorm,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let view = texture.create_view(&Default::default());
        r.render(
            &ivg_render::RenderTarget {
                view: &view,
                format: wgpu::TextureFormat::Rgba8Unorm,
                width: w,
                height: h,
            },
            &camera,
            &options,
        )
        .unwrap();
        let unorm = ivg_render::gpu::read_texture(&gpu.device, &gpu.queue, &texture, 4).unwrap();
        (srgb, linear, unorm)
    });
    let mut max_diff = 0;
    for y in 0..h {
        for x in 0..w {
            let a = srgb.get_pixel(x, y);
            let i = (4 * (y * w + x)) as usize;
            let lin = linear.get(x, y).unwrap();
            for c in 0..3 {
                let d = (i32::from(a[c]) - i32::from(unorm[i + c])).abs();
                max_diff = max_diff.max(d);
                let cpu = ToneMap::AcesFitted.display_srgb([lin[0], lin[1], lin[2]], 2.0);
                let want = (cpu[c] * 255.0).round() as i32;
                assert!(
                    (i32::from(a[c]) - want).abs() <= 2,
                    "({x}, {y}) channel {c}: {} vs CPU {want}",
                    a[c]
                );
            }
        }
    }
    assert!(max_diff <= 1, "sRGB and UNORM targets differ by {max_diff}");
    assert!(srgb.get_pixel(24, 24)[0] > 100, "the centre is lit");
}

/// Only what a scene needs runs: no lights → no shadow pass and no shadow
/// variant; lights → one shadow pass, and none on the next frame until the
/// lights change.
#[test]
fn passes_and_variants_follow_the_scene() {
    let Some(gpu) = gpu() else { return };
    let camera = Camera::look_at("top", Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Y, 1.0);
    let dark = scene(vec![floor(4.0)], vec![grey("floor", 0.5)], vec![], vec![]);
    no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &dark, settings(128)).unwrap();
        // The lights decide the passes here; the depth pre-pass has its own test.
        r.set_depth_prepass(false);
        let image = r
            .capture_linear(&camera, &RenderOptions::linear(), 16, 16)
            .unwrap();
        assert!(
            image
                .pixels
                .iter()
                .all(|p| p[0] == 0.0 && p[1] == 0.0 && p[2] == 0.0)
        );
        let report = r.report();
        assert!(
            !report.passes.iter().any(|p| p.starts_with("shadow")),
            "{:?}",
            report.passes
        );
        assert_eq!(
            report.variants,
            ["direct[cull back]", "tonemap[Rgba32Float, linear]"]
        );

        r.set_lights(&[point(Vec3::new(0.0, 1.0, 0.0), 1.0)]);
        r.capture_linear(&camera, &RenderOptions::linear(), 16, 16)
            .unwrap();
        let report = r.report();
        assert_eq!(report.passes.len(), 3, "{:?}", report.passes);
        assert!(
            report.passes[0].starts_with("shadow (6 layers"),
            "{:?}",
            report.passes
        );
        assert!(report.variants.contains(&"shadow[depth only]".to_string()));
        assert!(
            report
                .variants
                .contains(&"direct[shadows, cull back]".to_string())
        );
        assert!(!report.variants.iter().any(|v| v.contains("normal map")));

        r.capture_linear(&camera, &RenderOptions::linear(), 16, 16)
            .unwrap();
        assert_eq!(
            r.report().passes.len(),
            2,
            "static lights: no second shadow pass"
        );

        let mut spot_only = vec![spot(
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::ZERO,
            20.0,
            30.0,
            1.0,
            None,
        )];
        r.set_lights(&spot_only);
        r.capture_linear(&camera, &RenderOptions::linear(), 16, 16)
            .unwrap();
        assert!(
            r.report().passes[0].starts_with("shadow (1 layers"),
            "{:?}",
            r.report().passes
        );
        spot_only[0].intensity = 0.0;
        r.set_lights(&spot_only);
        r.capture_linear(&camera, &RenderOptions::linear(), 16, 16)
            .unwrap();
        assert_eq!(r.report().passes.len(), 2, "a dark light casts no shadow");
    });
}

/// PNG and EXR captures hold what the renderer read back.
#[test]
fn captures_write_png_and_exr() {
    let Some(gpu) = gpu() else { return };
    let scene = scene(
        vec![floor(4.0)],
        vec![grey("floor", 0.5)],
        vec![],
        vec![point(Vec3::new(0.0, 1.0, 0.0), 2.0)],
    );
    let camera = Camera::look_at("top", Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, Vec3::Y, 1.0);
    let dir = std::env::temp_dir().join(format!("ivg-render-capture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (png, exr) = (dir.join("frame.png"), dir.join("frame.exr"));
    let options = RenderOptions::default();
    let (srgb, linear) = no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(128)).unwrap();
        r.capture_to_file(&png, &camera, &options, 40, 30).unwrap();
        r.capture_to_file(&exr, &camera, &options, 40, 30).unwrap();
        assert!(
            r.capture_to_file(&dir.join("frame.bmp"), &camera, &options, 4, 4)
                .is_err()
        );
        assert!(r.capture_srgb(&camera, &options, 0, 4).is_err());
        (
            r.capture_srgb(&camera, &options, 40, 30).unwrap(),
            r.capture_linear(&camera, &RenderOptions::linear(), 40, 30)
                .unwrap(),
        )
    });
    assert_eq!(image::open(&png).unwrap().to_rgba8(), srgb);
    let read = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |size, _| vec![[0.0f32; 4]; size.width() * size.height()],
        |pixels, pos, (r, g, b, a): (f32, f32, f32, f32)| {
            pixels[pos.y() * 40 + pos.x()] = [r, g, b, a]
        },
    )
    .unwrap();
    assert_eq!(read.layer_data.size.width(), 40);
    let pixels = &read.layer_data.channel_data.pixels;
    assert!(pixels.iter().all(|p| p[3] == 1.0), "alpha 1 everywhere");
    let rgb: Vec<[f32; 3]> = pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
    assert_eq!(rgb, linear.pixels);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Emission is added as it is; a double-sided floor seen and lit from below
/// shades its back face with the flipped normal; a single-sided one is culled.
#[test]
fn emission_and_double_sided_back_faces() {
    let Some(gpu) = gpu() else { return };
    let light = point(Vec3::new(0.2, -1.5, 0.1), 4.0);
    let below = Camera::look_at("below", Vec3::new(0.0, -3.0, 0.0), Vec3::ZERO, Vec3::Y, 1.0);
    let glowing = Material {
        emission: Vec3::new(0.25, 0.5, 1.0),
        double_sided: true,
        ..grey("glow", 0.5)
    };
    let (w, h) = (32, 32);
    for (material, seen) in [(glowing, true), (grey("single", 0.5), false)] {
        let double_sided = material.double_sided;
        let emission = material.emission;
        let scene = scene(
            vec![floor(4.0)],
            vec![material],
            vec![],
            vec![light.clone()],
        );
        let image = no_wgpu_errors(&gpu, || {
            let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(256)).unwrap();
            r.capture_linear(&below, &RenderOptions::linear(), w, h)
                .unwrap()
        });
        for (px, py) in [(16, 16), (6, 9), (25, 20)] {
            let d = pixel_ray(&below, px, py, w, h);
            let p = below.position + d * (-below.position.y / d.y);
            let (e, l, _) = light.incident(p);
            let want = if seen {
                emission + e * l.dot(Vec3::NEG_Y).max(0.0) * (0.5 / PI)
            } else {
                Vec3::ZERO
            };
            let v = image.get(px, py).unwrap();
            let got = Vec3::new(v[0], v[1], v[2]);
            let err = (got - want).abs().max_element() / want.max_element().max(1e-3);
            assert!(
                err < 0.01,
                "double-sided {double_sided}, pixel ({px}, {py}): {got}, want {want}"
            );
        }
    }
}

/// What a user's scene or call can get wrong comes back as an error, not a panic.
#[test]
fn bad_scenes_and_targets_are_errors() {
    let Some(gpu) = gpu() else { return };
    let mut bad_material = scene(vec![floor(1.0)], vec![grey("only", 0.5)], vec![], vec![]);
    bad_material.objects[0].mesh.material_ids[1] = 3;
    let err = Renderer::new(&gpu.device, &gpu.queue, &bad_material, settings(64)).unwrap_err();
    assert!(
        err.to_string().contains("object `floor`") && err.to_string().contains("material 3"),
        "{err}"
    );

    let missing_texture = Material {
        base_color_texture: Some(5),
        ..grey("textured", 0.5)
    };
    let bad_texture = scene(vec![floor(1.0)], vec![missing_texture], vec![], vec![]);
    let err = Renderer::new(&gpu.device, &gpu.queue, &bad_texture, settings(64)).unwrap_err();
    assert!(
        err.to_string().contains("material `textured`") && err.to_string().contains("texture 5"),
        "{err}"
    );

    let mut short = checker(4, 2, [0; 3], [255; 3]);
    short.rgba8.truncate(10);
    let with_short = scene(
        vec![floor(1.0)],
        vec![Material {
            base_color_texture: Some(0),
            ..grey("short", 0.5)
        }],
        vec![short],
        vec![],
    );
    let err = Renderer::new(&gpu.device, &gpu.queue, &with_short, settings(64)).unwrap_err();
    assert!(err.to_string().contains("texture `checker`"), "{err}");

    let ok = scene(vec![floor(1.0)], vec![grey("ok", 0.5)], vec![], vec![]);
    let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, Vec3::Y, 1.0);
    no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &ok, settings(64)).unwrap();
        let texture = ivg_render::gpu::texture_2d(
            &gpu.device,
            "r8 target",
            (8, 8),
            wgpu::TextureFormat::R8Unorm,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let view = texture.create_view(&Default::default());
        let target = ivg_render::RenderTarget {
            view: &view,
            format: wgpu::TextureFormat::R8Unorm,
            width: 8,
            height: 8,
        };
        let err = r
            .render(&target, &camera, &RenderOptions::default())
            .unwrap_err();
        assert!(err.to_string().contains("R8Unorm"), "{err}");
        let huge = r
            .capture_srgb(&camera, &RenderOptions::default(), 100_000, 8)
            .unwrap_err();
        assert!(huge.to_string().contains("100000"), "{huge}");
    });
}

/// The built-in room lit by its own spot, with the renderer's default
/// shadow settings: every wall, floor and ceiling pixel the camera sees
/// (statue excluded) equals the CPU's unshadowed answer, so the spot's
/// shadow map causes no acne, even at grazing angles on the side wall.
#[test]
fn default_room_has_no_shadow_acne() {
    let Some(gpu) = gpu() else { return };
    let scene = ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
        statue_triangles: 20_000,
        simplified_triangles: 2_000,
    });
    let camera = scene.cameras[0].clone();
    let (w, h) = (128, 128);
    let image = no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        r.capture_linear(&camera, &RenderOptions::linear(), w, h)
            .unwrap()
    });
    let statue = scene
        .objects
        .iter()
        .find(|o| o.name == "statue")
        .unwrap()
        .mesh
        .bounds();
    let planes: Vec<(Vec3, Vec3, Vec3)> = scene
        .objects
        .iter()
        .filter(|o| o.name != "statue")
        .map(|o| {
            let m = &o.mesh;
            (
                m.normals[0],
                m.positions[0],
                scene.materials[m.material_ids[0] as usize].base_color,
            )
        })
        .collect();
    let (mut lit, mut worst) = (0, 0.0f32);
    for py in 0..h {
        for px in 0..w {
            let d = pixel_ray(&camera, px, py, w, h);
            let o = camera.position;
            // Skip rays that could meet the statue (slab test on its bounds).
            let t0 = (statue.min - o) / d;
            let t1 = (statue.max - o) / d;
            if t0.min(t1).max_element() <= t0.max(t1).min_element() {
                continue;
            }
            // The nearest room plane facing the camera.
            let hit = planes
                .iter()
                .filter(|(n, _, _)| n.dot(d) < 0.0)
                .map(|&(n, p0, albedo)| ((p0 - o).dot(n) / d.dot(n), n, albedo))
                .filter(|(t, _, _)| *t > 0.0)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((t, n, albedo)) = hit else { continue };
            let p = o + d * t;
            let want: Vec3 = scene
                .lights
                .iter()
                .map(|l| {
                    let (e, to_light, _) = l.incident(p);
                    e * n.dot(to_light).max(0.0)
                })
                .sum::<Vec3>()
                * albedo
                / PI;
            let v = image.get(px, py).unwrap();
            let got = Vec3::new(v[0], v[1], v[2]);
            // Pixels on an edge between two planes may show either: skip those
            // whose neighbourhood straddles the edge (1 px tolerance).
            if want.max_element() < 0.05 {
                continue;
            }
            let err = (got - want).abs().max_element() / want.max_element();
            if err > 0.02 {
                let d2 = pixel_ray(&camera, px + 1, py + 1, w, h);
                let t2 = planes
                    .iter()
                    .filter(|(n2, _, _)| n2.dot(d2) < 0.0)
                    .map(|&(n2, p0, _)| ((p0 - o).dot(n2) / d2.dot(n2), n2))
                    .filter(|(t, _)| *t > 0.0)
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if t2.is_some_and(|(_, n2)| n2 != n) {
                    continue;
                }
            }
            worst = worst.max(err);
            assert!(
                err < 0.02,
                "pixel ({px}, {py}) at {p} (normal {n}): GPU {got}, CPU {want}"
            );
            lit += 1;
        }
    }
    eprintln!("{lit} spot-lit room pixels within {worst:.4} of the CPU");
    assert!(lit > 2000, "{lit}");
}

/// `frame_times` uses GPU timestamps exactly when the device has
/// `TIMESTAMP_QUERY` (GpuContext requests it where the adapter offers it),
/// and every figure is a positive time no longer than the wall clock of the
/// whole timed run.
#[test]
fn frame_times_use_gpu_timestamps_when_the_device_has_them() {
    let Some(gpu) = gpu() else { return };
    let offered = gpu
        .adapter
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY);
    assert_eq!(
        gpu.device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY),
        offered
    );
    let scene = scene(
        vec![floor(2.0)],
        vec![grey("floor", 0.5)],
        vec![],
        vec![point(Vec3::new(0.0, 1.0, 0.0), 2.0)],
    );
    let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.01), Vec3::ZERO, Vec3::Y, 1.0);
    no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        let start = std::time::Instant::now();
        let times = ivg_render::timing::frame_times(
            &mut r,
            &ivg_render::timing::FrameRun {
                camera: &camera,
                options: &RenderOptions::default(),
                size: (64, 64),
                warmup: 1,
                frames: 5,
            },
        )
        .unwrap();
        let total = start.elapsed().as_secs_f64() * 1e3;
        eprintln!(
            "{:?}: {:?} ms (total {total:.2} ms)",
            times.method, times.milliseconds
        );
        let expected = if offered {
            ivg_render::timing::TimingMethod::GpuTimestamps
        } else {
            ivg_render::timing::TimingMethod::WallClock
        };
        assert_eq!(times.method, expected);
        assert_eq!(times.milliseconds.len(), 5);
        assert_eq!(times.wall_milliseconds.len(), 5);
        for &ms in times.milliseconds.iter().chain(&times.wall_milliseconds) {
            assert!(ms > 0.0 && ms < total, "{ms} ms of a {total} ms run");
        }
        assert!(times.quantile(0.0) <= times.median() && times.median() <= times.quantile(1.0));
    });
}

/// Vertex colours multiply the albedo: a floor whose vertices are all
/// (1, 0.5, 0.25) is that fraction of the plain floor's radiance per
/// channel, and interpolates between differing corners; only the
/// coloured scene creates the `vertex colours` variant.
#[test]
fn vertex_colors_multiply_the_albedo() {
    let Some(gpu) = gpu() else { return };
    let lights = vec![point(Vec3::new(0.0, 1.5, 0.0), 4.0)];
    let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.01), Vec3::ZERO, Vec3::Y, 0.9);
    let render = |colors: Option<Vec<Vec3>>| {
        let mut f = floor(2.0);
        f.mesh.colors = colors;
        let scene = scene(vec![f], vec![grey("floor", 0.5)], vec![], lights.clone());
        no_wgpu_errors(&gpu, || {
            let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(256)).unwrap();
            let image = r
                .capture_linear(&camera, &RenderOptions::linear(), 32, 32)
                .unwrap();
            (image, r.report().variants)
        })
    };
    let tint = Vec3::new(1.0, 0.5, 0.25);
    let (plain, plain_variants) = render(None);
    let (tinted, tinted_variants) = render(Some(vec![tint; 4]));
    assert!(
        !plain_variants.iter().any(|v| v.contains("vertex colours")),
        "{plain_variants:?}"
    );
    assert!(
        tinted_variants.iter().any(|v| v.contains("vertex colours")),
        "{tinted_variants:?}"
    );
    let mut checked = 0;
    for y in 4..28 {
        for x in 4..28 {
            let a = plain.get(x, y).unwrap();
            let b = tinted.get(x, y).unwrap();
            if a[0] < 1e-3 {
                continue;
            }
            for c in 0..3 {
                let ratio = b[c] / a[c];
                assert!(
                    (ratio - tint[c]).abs() < 0.01,
                    "pixel ({x}, {y}) channel {c}: ratio {ratio}, expected {}",
                    tint[c]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 400, "{checked} lit pixels");
    // Black at two corners, white at the others: the centre is half the
    // plain floor's radiance, the corners' neighbourhoods near 0 and 1.
    let (ramp, _) = render(Some(vec![Vec3::ZERO, Vec3::ZERO, Vec3::ONE, Vec3::ONE]));
    let centre = ramp.get(16, 16).unwrap()[0] / plain.get(16, 16).unwrap()[0];
    assert!((centre - 0.5).abs() < 0.05, "centre ratio {centre}");
}

/// A bump map (height field) leans the shading normal by its slope: a ramp
/// rising `scale` across the texture (one value per texel, 256 texels) on
/// a 2 m floor whose UVs span [0, 1] rises scale/2 per metre (·256/255),
/// along +u (+X) or down the image (+v, +Z), through the generated normal
/// map and tangents. The report no longer warns about it.
#[test]
fn bump_maps_lean_the_normal_by_their_slope() {
    let Some(gpu) = gpu() else { return };
    // Grazing from −X and −Z: both leans brighten the floor by a third.
    let light = directional(Vec3::new(1.0, -1.0, 1.0), 1.0);
    let (e, l, _) = light.incident(Vec3::ZERO);
    let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, Vec3::Y, 0.8);
    for along_rows in [false, true] {
        let mut rgba8 = Vec::new();
        for y in 0..256u32 {
            for x in 0..256u32 {
                let v = if along_rows { y } else { x } as u8;
                rgba8.extend_from_slice(&[v, v, v, 255]);
            }
        }
        let heights = ivg_scene::Texture {
            name: "ramp".into(),
            source: Default::default(),
            width: 256,
            height: 256,
            rgba8,
            color_space: ivg_scene::ColorSpace::Linear,
        };
        let scale = 1.0;
        let material = Material {
            normal_map: Some(NormalMap {
                texture: 0,
                kind: NormalMapKind::Bump,
                scale,
            }),
            ..grey("bumpy", 0.6)
        };
        let scene = scene(
            vec![floor(2.0)],
            vec![material],
            vec![heights],
            vec![light.clone()],
        );
        let slope = scale / 255.0 / (2.0 / 256.0);
        let n = if along_rows {
            Vec3::new(0.0, 1.0, -slope)
        } else {
            Vec3::new(-slope, 1.0, 0.0)
        }
        .normalize();
        let want = e * n.dot(l).max(0.0) * (0.6 / PI);
        let flat = e * Vec3::Y.dot(l) * (0.6 / PI);
        assert!((want - flat).length() > 0.25 * flat.length());
        let (image, report) = normal_mapped_capture(&gpu, &scene, &camera);
        assert!(report.warnings.is_empty(), "{:?}", report.warnings);
        let pixels = [(16, 16), (12, 20), (20, 12)];
        let what = format!("ramp along rows {along_rows}, ");
        assert_radiance_at(&image, &pixels, (want, flat), 0.02, &what);
    }
}

/// A bump map on triangles without texture coordinates cannot be applied:
/// the material draws without it, with a warning naming it.
#[test]
fn bump_map_without_uvs_warns() {
    let Some(gpu) = gpu() else { return };
    let mut f = floor(2.0);
    f.mesh.uvs = None;
    let heights = ivg_scene::Texture {
        name: "ramp".into(),
        source: Default::default(),
        width: 2,
        height: 2,
        rgba8: vec![
            0, 0, 0, 255, 255, 255, 255, 255, 0, 0, 0, 255, 255, 255, 255, 255,
        ],
        color_space: ivg_scene::ColorSpace::Linear,
    };
    let material = Material {
        normal_map: Some(NormalMap {
            texture: 0,
            kind: NormalMapKind::Bump,
            scale: 1.0,
        }),
        ..grey("bumpy", 0.6)
    };
    let scene = scene(
        vec![f],
        vec![material],
        vec![heights],
        vec![point(Vec3::new(0.0, 1.0, 0.0), 2.0)],
    );
    let camera = Camera::look_at("top", Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, Vec3::Y, 0.8);
    let report = no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(256)).unwrap();
        r.capture_linear(&camera, &RenderOptions::linear(), 8, 8)
            .unwrap();
        r.report()
    });
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("bumpy") && w.contains("texture coordinates")),
        "{:?}",
        report.warnings
    );
    assert!(
        !report.variants.iter().any(|v| v.contains("normal map")),
        "{:?}",
        report.variants
    );
}

/// A depth pre-pass changes no pixel: the built-in room (statue in front of
/// the walls, so depth decides) is bit-identical with and without one, and
/// the pre-pass is named among the passes and timed where timestamps are.
#[test]
fn depth_prepass_changes_no_pixel() {
    let Some(gpu) = gpu() else { return };
    let scene = ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
        statue_triangles: 20_000,
        simplified_triangles: 2_000,
    });
    let camera = scene.cameras[0].clone();
    let options = RenderOptions::linear();
    no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(256)).unwrap();
        assert!(r.depth_prepass(), "the pre-pass is on by default");
        r.set_depth_prepass(false);
        let plain = r.capture_linear(&camera, &options, 96, 96).unwrap();
        r.set_depth_prepass(true);
        let prepassed = r.capture_linear(&camera, &options, 96, 96).unwrap();
        let passes = r.report().passes;
        assert!(
            passes.iter().any(|p| p.starts_with("depth pre-pass")),
            "{passes:?}"
        );
        assert!(plain == prepassed, "the pre-pass changed pixels");
        let times = ivg_render::timing::frame_times(
            &mut r,
            &ivg_render::timing::FrameRun {
                camera: &camera,
                options: &options,
                size: (64, 64),
                warmup: 1,
                frames: 3,
            },
        )
        .unwrap();
        if times.method == ivg_render::timing::TimingMethod::GpuTimestamps {
            assert_eq!(times.prepass_milliseconds.len(), 3);
            assert!(times.prepass_median().is_some_and(|ms| ms >= 0.0));
            let (direct, tonemap) = times.pass_medians().unwrap();
            assert!(direct > 0.0 && tonemap >= 0.0 && direct <= times.median());
        }
        if let Some(f) = times.fragments_per_pixel((64, 64)) {
            // The camera sees the room everywhere: every pixel is shaded at least once.
            assert!(f >= 1.0, "{f} fragments per pixel");
        }
    });
}

/// A capture drawn in tiles has the pixels of the same capture drawn in
/// one piece, but for a few on triangle edges (the shifted viewport's
/// transform rounds differently: 3 of 6912 on lavapipe): the built-in
/// room at 96×72 in 32-pixel tiles (3 × 3, the last row and column
/// partial), linear and sRGB, and with the depth pre-pass on and off.
#[test]
fn tiled_captures_have_the_pixels_of_untiled_ones() {
    let Some(gpu) = gpu() else { return };
    let scene = ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
        statue_triangles: 20_000,
        simplified_triangles: 2_000,
    });
    let camera = scene.cameras[0].clone();
    let (w, h) = (96, 72);
    no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(256)).unwrap();
        for prepass in [true, false] {
            r.set_depth_prepass(prepass);
            r.set_capture_tile(None);
            let linear = RenderOptions::linear();
            let whole = r.capture_linear(&camera, &linear, w, h).unwrap();
            let srgb = r
                .capture_srgb(&camera, &RenderOptions::default(), w, h)
                .unwrap();
            r.set_capture_tile(Some(32));
            let tiled = r.capture_linear(&camera, &linear, w, h).unwrap();
            let tiled_srgb = r
                .capture_srgb(&camera, &RenderOptions::default(), w, h)
                .unwrap();
            // At most one pixel in 500: edge pixels, not a shifted tile
            // (which would differ along whole rows or columns).
            let most = (w * h / 500) as usize;
            let differ = whole
                .pixels
                .iter()
                .zip(&tiled.pixels)
                .filter(|(a, b)| a != b)
                .count();
            assert!(
                differ <= most,
                "{differ} linear pixels differ (pre-pass {prepass})"
            );
            let differ = srgb
                .pixels()
                .zip(tiled_srgb.pixels())
                .filter(|(a, b)| a != b)
                .count();
            assert!(
                differ <= most,
                "{differ} sRGB pixels differ (pre-pass {prepass})"
            );
            println!("pre-pass {prepass}: tiled = untiled but for ≤ {most} pixels");
        }
        // Larger than the device's largest frame: refused, saying so.
        let max = gpu.device.limits().max_texture_dimension_2d;
        let e = r
            .capture_srgb(&camera, &RenderOptions::default(), max + 1, 8)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("1..={max}")), "{e}");
    });
}
