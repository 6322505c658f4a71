//! The renderer's images against reference images kept in `tests/reference/`
//! (FLIP, with `-actual` and `-difference` images written on failure;
//! `IVG_UPDATE_REFERENCES=1` rewrites them), on whatever adapter wgpu finds
//! (lavapipe here and in CI); each skips with a printed message when the
//! machine has no adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::Vec3;
use ivg_render::{RenderOptions, Renderer, RendererSettings, ShadowSettings};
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

/// Textures, a normal map, a box, a double-sided card and three lights,
/// against a reference image.
#[test]
fn materials_scene_matches_reference() {
    let Some(gpu) = gpu() else { return };
    let mut wall = ivg_scene::shapes::quad("wall", 2.0, 1.2);
    wall.transform(
        glam::Mat4::from_translation(Vec3::new(0.0, 0.6, -1.0))
            * glam::Mat4::from_rotation_x(PI / 2.0),
    );
    wall.material_ids.fill(1);
    let mut card = ivg_scene::shapes::quad("card", 0.5, 0.5);
    card.transform(
        glam::Mat4::from_translation(Vec3::new(0.6, 0.45, 0.1)) * glam::Mat4::from_rotation_z(1.2),
    );
    card.material_ids.fill(3);
    let checker_material = Material {
        base_color_texture: Some(0),
        ..grey("checker", 1.0)
    };
    let bumpy = Material {
        normal_map: Some(NormalMap {
            texture: 1,
            kind: NormalMapKind::TangentSpace,
            scale: 1.0,
        }),
        ..grey("bumpy", 0.7)
    };
    let card_material = Material {
        double_sided: true,
        base_color: Vec3::new(0.2, 0.6, 0.3),
        ..Material::default()
    };
    let lights = vec![
        point(Vec3::new(-0.5, 1.2, 0.6), 1.5),
        spot(
            Vec3::new(0.8, 1.6, 1.0),
            Vec3::new(0.0, 0.3, -0.9),
            15.0,
            25.0,
            6.0,
            None,
        ),
        directional(Vec3::new(0.5, -1.0, -0.3), 0.6),
    ];
    let scene = scene(
        vec![
            floor(2.0),
            object("wall", wall),
            box_on_floor("box", -0.3, -0.2, 0.18, 2),
            object("card", card),
        ],
        vec![checker_material, bumpy, grey("box", 0.8), card_material],
        vec![checker(64, 8, [230, 220, 200], [60, 70, 90]), bumps(128, 4)],
        lights,
    );
    let camera = Camera::look_at(
        "view",
        Vec3::new(0.2, 1.3, 2.0),
        Vec3::new(0.0, 0.3, -0.2),
        Vec3::Y,
        0.9,
    );
    let (image, report) = no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(512)).unwrap();
        let image = r
            .capture_srgb(&camera, &RenderOptions::default(), 160, 120)
            .unwrap();
        (image, r.report())
    });
    eprintln!("{report:#?}");
    assert!(
        report
            .variants
            .contains(&"direct[shadows, normal map, cull back]".to_string())
    );
    assert!(
        report
            .variants
            .contains(&"direct[shadows, double-sided]".to_string())
    );
    compare_with_reference("materials", &image, 0.02);
}

/// The built-in room (small statue), its spot on the back-right corner plus
/// a point light in front of the statue so its shadow shows; direct light only.
#[test]
fn default_scene_matches_reference() {
    let Some(gpu) = gpu() else { return };
    let mut scene =
        ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
            statue_triangles: 20_000,
            simplified_triangles: 2_000,
        });
    scene.lights.push(Light {
        intensity: 40.0,
        color: Vec3::ONE,
        ..point(Vec3::new(-1.2, 2.6, 1.4), 1.0)
    });
    let camera = scene.cameras[0].clone();
    let options = RenderOptions {
        exposure: 0.1,
        ..RenderOptions::default()
    };
    let (image, report) = no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings(512)).unwrap();
        let image = r.capture_srgb(&camera, &options, 160, 160).unwrap();
        (image, r.report())
    });
    assert_eq!(report.passes[0], "shadow (7 layers of 512²)");
    compare_with_reference("default-scene", &image, 0.02);
}
