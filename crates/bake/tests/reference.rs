//! Reference renderer: known answers with punctual lights included.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f32::consts::PI;

use glam::Vec3;
use ivg_bake::render_reference;
use ivg_measure::{read_image, write_image};
use ivg_scene::Camera;
use ivg_testdata::scenes::*;

#[test]
fn point_light_on_a_facing_plane_gives_rho_i_over_pi_d2() {
    // Camera and light at distance d from a plane facing them, a narrow view:
    // every pixel sees L = ρ/π · I cos θ/r² with θ < 0.3 mrad, and nothing else
    // (the continuation escapes into a black sky), so no noise at all.
    let (rho, intensity, d) = (0.5f32, 20.0f32, 2.0f32);
    let plane = box_mesh(
        Vec3::new(-5.0, -5.0, -0.1),
        Vec3::new(5.0, 5.0, 0.0),
        2,
        false,
    );
    let mut s = scene(
        vec![object("wall", plane, 0, None)],
        vec![diffuse(Vec3::splat(rho))],
        vec![point_light(Vec3::new(0.0, 0.0, d), intensity)],
    );
    s.bake.max_bounces = Some(3);
    let cam = Camera::look_at("c", Vec3::new(0.0, 0.0, d), Vec3::ZERO, Vec3::Y, 0.001);
    let r = render_reference(&s, &cam, 4, 3, 4, 7).unwrap();
    let expect = rho / PI * intensity / (d * d);
    for p in &r.image.pixels {
        for &c in p {
            assert!((c - expect).abs() < 1e-4 * expect, "{c} vs {expect}");
        }
    }
    assert_eq!(r.nan_samples, 0);
    let path = std::env::temp_dir().join(format!("ivg-ref-{}.exr", std::process::id()));
    write_image(&path, &r.image).unwrap();
    assert_eq!(read_image(&path).unwrap(), r.image);
}

#[test]
fn furnace_enclosure_renders_le_over_one_minus_rho() {
    let room = box_mesh(Vec3::splat(-1.0), Vec3::splat(1.0), 3, true);
    let mut s = scene(
        vec![object("room", room, 0, None)],
        vec![emissive(Vec3::splat(0.5), Vec3::splat(1.0))],
        Vec::new(),
    );
    s.bake.max_bounces = Some(1000);
    let cam = Camera::look_at(
        "c",
        Vec3::new(0.2, 0.1, 0.5),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::Y,
        1.2,
    );
    let (w, h, spp) = (8u32, 6u32, 64u32);
    let img = render_reference(&s, &cam, w, h, spp, 3).unwrap().image;
    let n = img.pixels.len() as f64;
    let values: Vec<f64> = img.pixels.iter().map(|p| f64::from(p[0])).collect();
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Pixel means scatter by σ/√spp; their grand mean by sd/√n.
    assert!(
        (mean - 2.0).abs() < 5.0 * sd / n.sqrt() + 1e-3,
        "{mean} ± {sd}"
    );
    assert!(values.iter().all(|v| (v - 2.0).abs() < 6.0 * sd + 1e-3));
    // Same seed, same image; bad sizes are errors.
    assert_eq!(render_reference(&s, &cam, w, h, spp, 3).unwrap().image, img);
    assert!(render_reference(&s, &cam, 0, h, spp, 3).is_err());
    assert!(render_reference(&s, &cam, w, h, 0, 3).is_err());
}

#[test]
fn spot_and_directional_lights_follow_khr_lights_punctual_units() {
    // Spot (candela) on its axis, inside the inner cone: E = I/d². A sun
    // (lux) at 60° from the normal: E = I cos 60°. L = ρ/π · E, noise-free.
    let rho = 0.8f32;
    let plane = box_mesh(
        Vec3::new(-50.0, -50.0, -0.1),
        Vec3::new(50.0, 50.0, 0.0),
        2,
        false,
    );
    let cam = Camera::look_at("c", Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 0.001);
    let mut spot = point_light(Vec3::new(0.0, 0.0, 2.5), 30.0);
    spot.kind = ivg_scene::LightKind::Spot {
        inner_cone_angle: 0.2,
        outer_cone_angle: 0.4,
    };
    spot.direction = Vec3::NEG_Z;
    let mut sun = point_light(Vec3::ZERO, 5.0);
    sun.kind = ivg_scene::LightKind::Directional;
    sun.direction = Vec3::new(
        0.0,
        (60.0f32).to_radians().sin(),
        -(60.0f32).to_radians().cos(),
    );
    for (light, e) in [(spot, 30.0 / (2.5 * 2.5)), (sun, 5.0 * 0.5)] {
        let mut s = scene(
            vec![object("wall", plane.clone(), 0, None)],
            vec![diffuse(Vec3::splat(rho))],
            vec![light],
        );
        s.bake.max_bounces = Some(2);
        let img = render_reference(&s, &cam, 3, 3, 2, 1).unwrap().image;
        let expect = rho / PI * e;
        for p in &img.pixels {
            assert!(
                (p[0] - expect).abs() < 1e-3 * expect,
                "{} vs {expect}",
                p[0]
            );
        }
    }
}
