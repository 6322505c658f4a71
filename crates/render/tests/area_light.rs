//! Emissive triangles drawn per frame as area lights (`ivg_scene::area_light`):
//! the GPU's irradiance equals the CPU twin's, occluders cast their shadow,
//! and the grids' header or the scene decides whether they are drawn.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::{Mat4, Vec3};
use ivg_render::{GpuContext, RenderOptions, Renderer, RendererSettings, ShadowSettings};
use ivg_scene::{Camera, EmissiveDirect, EmitterPlan, Material, Scene};
use ivg_testdata::gpu::*;

const PI: f32 = std::f32::consts::PI;
const ALBEDO: f32 = 0.5;
const SIZE: u32 = 64;

/// A 4 m grey floor, a 0.6 m square emitter at height 1.2 facing down
/// (one-sided, radiance (4, 3, 2)) and, with `occluder`, a box on the floor
/// under the emitter's +x edge.
fn lamp_scene(occluder: bool) -> Scene {
    let mut lamp = ivg_scene::shapes::quad("lamp", 0.6, 0.6);
    lamp.transform(Mat4::from_translation(Vec3::new(0.0, 1.2, 0.0)) * Mat4::from_rotation_x(PI));
    lamp.material_ids.fill(1);
    let mut objects = vec![floor(4.0), object("lamp", lamp)];
    if occluder {
        objects.push(box_on_floor("box", 0.9, 0.0, 0.2, 0));
    }
    let glowing = Material {
        name: "glow".into(),
        emission: Vec3::new(4.0, 3.0, 2.0),
        ..grey("glow", 0.0)
    };
    scene(
        objects,
        vec![grey("floor", ALBEDO), glowing],
        vec![],
        vec![],
    )
}

fn settings() -> RendererSettings {
    RendererSettings {
        shadows: ShadowSettings {
            map_size: 512,
            ..ShadowSettings::preview()
        },
    }
}

/// Looking straight down at the floor from above the lamp's side.
fn camera() -> Camera {
    Camera::look_at(
        "above",
        Vec3::new(0.0, 3.0, 0.001),
        Vec3::ZERO,
        Vec3::NEG_Z,
        1.2,
    )
}

/// The floor point pixel (px, py) sees (the lamp is one-sided: from above
/// it is culled), if it is on the floor.
fn floor_point(px: u32, py: u32) -> Option<Vec3> {
    floor_point_at(px, py, SIZE)
}

/// [`floor_point`] in a `size`² image.
fn floor_point_at(px: u32, py: u32, size: u32) -> Option<Vec3> {
    floor_point_from(&camera(), px, py, size)
}

/// [`floor_point_at`] seen from `camera`.
fn floor_point_from(camera: &Camera, px: u32, py: u32, size: u32) -> Option<Vec3> {
    let d = pixel_ray(camera, px, py, size, size);
    let p = camera.position + d * (-camera.position.y / d.y);
    (p.x.abs() < 1.9 && p.z.abs() < 1.9).then_some(p)
}

fn render(gpu: &GpuContext, scene: &Scene) -> (ivg_render::LinearImage, Vec<String>) {
    render_at(gpu, scene, SIZE)
}

/// [`render`] at `size`² pixels.
fn render_at(gpu: &GpuContext, scene: &Scene, size: u32) -> (ivg_render::LinearImage, Vec<String>) {
    render_from(gpu, scene, &camera(), size)
}

/// [`render_at`] seen from `camera`.
fn render_from(
    gpu: &GpuContext,
    scene: &Scene,
    camera: &Camera,
    size: u32,
) -> (ivg_render::LinearImage, Vec<String>) {
    no_wgpu_errors(gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, scene, settings()).unwrap();
        let image = r
            .capture_linear(camera, &RenderOptions::linear(), size, size)
            .unwrap();
        (image, r.report().passes)
    })
}

/// The exact fraction of `lamp_scene`'s lamp irradiance that reaches the
/// floor point `p` past its box (x 0.7..1.1, y 0..0.4, z −0.2..0.2): the
/// lamp's irradiance kernel `cos θ_p cos θ_l / r²` summed over a 64 × 64
/// grid of lamp points, each segment tested against the box.
fn lamp_visibility(p: Vec3) -> f32 {
    let (mut seen, mut all) = (0.0, 0.0);
    for i in 0..64 {
        for j in 0..64 {
            let q = Vec3::new(
                -0.3 + 0.6 * (i as f32 + 0.5) / 64.0,
                1.2,
                -0.3 + 0.6 * (j as f32 + 0.5) / 64.0,
            );
            let d = q - p;
            let w = d.y * d.y / d.length_squared().powi(2);
            all += w;
            if !box_between(p, q) {
                seen += w;
            }
        }
    }
    seen / all
}

/// Whether the segment from `p` to `q` passes through `lamp_scene`'s box
/// (x 0.7..1.1, y 0..0.4, z −0.2..0.2), by the slab test.
fn box_between(p: Vec3, q: Vec3) -> bool {
    let (lo, hi) = (Vec3::new(0.7, 0.0, -0.2), Vec3::new(1.1, 0.4, 0.2));
    let d = q - p;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for a in 0..3 {
        if d[a].abs() < 1e-9 {
            if p[a] < lo[a] || p[a] > hi[a] {
                return false;
            }
            continue;
        }
        let (u, v) = ((lo[a] - p[a]) / d[a], (hi[a] - p[a]) / d[a]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    t0 < t1
}

fn pixel(image: &ivg_render::LinearImage, px: u32, py: u32) -> Vec3 {
    let v = image.get(px, py).unwrap();
    Vec3::new(v[0], v[1], v[2])
}

/// `lamp_scene(false)` and a second lamp on a wall: 0.6 m × 0.8 m at
/// x = −1.5 facing +x, its lower part below the floor, so that floor points
/// see it clipped by their tangent plane.
fn two_lamp_scene() -> Scene {
    let mut scene = lamp_scene(false);
    let mut lamp = ivg_scene::shapes::quad("wall lamp", 0.8, 0.6);
    lamp.transform(
        Mat4::from_translation(Vec3::new(-1.5, 0.1, 0.0)) * Mat4::from_rotation_z(-PI / 2.0),
    );
    lamp.material_ids.fill(2);
    scene.objects.push(object("wall lamp", lamp));
    scene.materials.push(Material {
        name: "blue glow".into(),
        emission: Vec3::new(1.0, 2.0, 3.0),
        ..grey("blue glow", 0.0)
    });
    scene
}

#[test]
fn area_lights_light_the_floor_as_the_cpu_twin_says() {
    let Some(gpu) = gpu() else { return };
    let scene = two_lamp_scene();
    let EmitterPlan::PerFrame(lights) = EmitterPlan::of_scene(&scene) else {
        panic!("the lamps should be drawn per frame");
    };
    assert_eq!(lights.len(), 2);
    let (image, passes) = render(&gpu, &scene);
    assert!(
        passes.iter().any(|p| p.contains("2 area lights")),
        "{passes:?}"
    );
    let mut checked = 0;
    for py in (2..SIZE).step_by(5) {
        for px in (2..SIZE).step_by(5) {
            // Leave out the floor behind the wall lamp (hidden from the
            // camera, and from the ceiling lamp: the CPU twin has no occluders).
            let Some(p) = floor_point(px, py).filter(|p| p.x > -1.45) else {
                continue;
            };
            let want: Vec3 = lights
                .iter()
                .map(|l| l.irradiance(p, Vec3::Y))
                .sum::<Vec3>()
                * (ALBEDO / PI);
            let got = pixel(&image, px, py);
            let err = (got - want).abs().max_element() / want.max_element();
            assert!(err < 0.01, "pixel ({px}, {py}) at {p}: {got}, want {want}");
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked}");
}

#[test]
fn an_occluder_shadows_the_area_light_and_baked_emitters_are_not_drawn() {
    let Some(gpu) = gpu() else { return };
    let (shadowed, _) = render(&gpu, &lamp_scene(true));
    let (open, _) = render(&gpu, &lamp_scene(false));
    // Beyond the box (x = 1.4: the camera sees it past the box's top edge,
    // the lamp's centre does not), the floor is in the box's shadow; on the
    // −x side the same distance out it is lit.
    let find = |x: f32| {
        (0..SIZE)
            .flat_map(|py| (0..SIZE).map(move |px| (px, py)))
            .filter_map(|(px, py)| floor_point(px, py).map(|p| (px, py, p)))
            .min_by(|a, b| {
                let d = |p: Vec3| (p - Vec3::new(x, 0.0, 0.0)).length();
                d(a.2).total_cmp(&d(b.2))
            })
            .unwrap()
    };
    let (bx, by, _) = find(1.4);
    let (lx, ly, _) = find(-1.4);
    let lit = pixel(&open, lx, ly).x;
    assert!(lit > 0.0);
    assert!(pixel(&shadowed, lx, ly).x > 0.95 * lit);
    assert!(
        pixel(&shadowed, bx, by).x < 0.05 * pixel(&open, bx, by).x,
        "{} vs {}",
        pixel(&shadowed, bx, by),
        pixel(&open, bx, by)
    );

    let mut baked = lamp_scene(false);
    baked.bake.emissive_direct = Some(EmissiveDirect::Baked);
    let (image, passes) = render(&gpu, &baked);
    assert!(
        !passes.iter().any(|p| p.contains("area light")),
        "{passes:?}"
    );
    assert_eq!(pixel(&image, lx, ly), Vec3::ZERO);
}

/// The box's shadow has the lamp's penumbra: across it, the floor's light
/// over the unoccluded floor's follows the exact visible fraction of the
/// lamp. A hard shadow from the lamp's centre (a step at x ≈ 1.65) is off
/// by 0.25 on average over the penumbra (x 1.45..1.85) and by up to 0.5.
#[test]
fn an_area_light_casts_a_soft_shadow_as_wide_as_its_penumbra() {
    let Some(gpu) = gpu() else { return };
    let inside = |p: Vec3| p.z.abs() <= 0.05 && (1.25..2.1).contains(&p.x);
    let (mean, worst) = shadow_error(&gpu, &camera(), inside);
    assert!(mean < 0.06 && worst < 0.2, "mean |Δ| {mean}, worst {worst}");
}

/// Up to the box's base the box hides part of the lamp (x 0.7..1.1, z
/// 0.2..0.6 beside it; x 1.1..1.3 behind it, seen from above that side),
/// where the blockers the search finds lie ever nearer the receiver.
#[test]
fn the_floor_at_a_box_s_base_is_as_dark_as_the_box_hides_the_lamp() {
    let Some(gpu) = gpu() else { return };
    let beside = |p: Vec3| (0.8..1.0).contains(&p.x) && (0.2..0.6).contains(&p.z);
    let (mean, worst) = shadow_error(&gpu, &camera(), beside);
    assert!(
        mean < 0.06 && worst < 0.2,
        "beside: mean |Δ| {mean}, worst {worst}"
    );
    let behind_camera = Camera::look_at(
        "behind the box",
        Vec3::new(1.6, 3.0, 0.001),
        Vec3::new(1.6, 0.0, 0.0),
        Vec3::NEG_Z,
        1.2,
    );
    let behind = |p: Vec3| p.z.abs() <= 0.1 && (1.1..1.3).contains(&p.x);
    let (mean, worst) = shadow_error(&gpu, &behind_camera, behind);
    assert!(
        mean < 0.06 && worst < 0.2,
        "behind: mean |Δ| {mean}, worst {worst}"
    );
}

/// Mean and worst |rendered − exact| share of the lamp's light over the
/// floor points of a 160² view of `lamp_scene` from `camera` that `inside`
/// selects (and the camera sees past the box).
fn shadow_error(gpu: &GpuContext, camera: &Camera, inside: impl Fn(Vec3) -> bool) -> (f32, f32) {
    const N: u32 = 160;
    let (shadowed, _) = render_from(gpu, &lamp_scene(true), camera, N);
    let (open, _) = render_from(gpu, &lamp_scene(false), camera, N);
    let (mut sum, mut worst, mut count) = (0.0f32, 0.0f32, 0);
    for py in 0..N {
        for px in 0..N {
            let seen = |p: Vec3| !box_between(p, camera.position);
            let Some(p) = floor_point_from(camera, px, py, N).filter(|&p| inside(p) && seen(p))
            else {
                continue;
            };
            let got = pixel(&shadowed, px, py).x / pixel(&open, px, py).x;
            let want = lamp_visibility(p);
            sum += (got - want).abs();
            worst = worst.max((got - want).abs());
            count += 1;
            eprintln!(
                "({:.3}, {:.3}): rendered {got:.3}, exact {want:.3}",
                p.x, p.z
            );
        }
    }
    assert!(count >= 20, "{count}");
    eprintln!(
        "{count} points: mean |Δ| {}, worst {worst}",
        sum / count as f32
    );
    (sum / count as f32, worst)
}

#[test]
fn the_grids_header_decides_whether_area_lights_are_drawn() {
    let Some(gpu) = gpu() else { return };
    let mut scene = lamp_scene(true);
    for o in &mut scene.objects {
        if o.name != "lamp" {
            o.grid = Some(ivg_scene::GridSpec::Volume {
                resolution: ivg_scene::GridSize::Vertices([3, 3, 3]),
                margin: 0.1,
            });
        }
    }
    let bake_settings = ivg_bake::BakeSettings {
        samples_per_vertex: 16,
        max_bounces: 1,
        ..ivg_bake::BakeSettings::preview()
    };
    let grids = ivg_bake::bake(&scene, &bake_settings).unwrap().grids;
    assert!(
        grids
            .iter()
            .all(|g| g.emissive_direct == EmissiveDirect::PerFrame)
    );
    no_wgpu_errors(&gpu, || {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &scene, settings()).unwrap();
        assert_eq!(r.area_lights().len(), 1, "without grids the scene decides");
        r.set_grids(&grids).unwrap();
        assert_eq!(r.area_lights().len(), 1);
        let old: Vec<_> = grids
            .iter()
            .cloned()
            .map(|mut g| {
                g.emissive_direct = EmissiveDirect::Baked;
                g
            })
            .collect();
        r.set_grids(&old).unwrap();
        assert!(r.area_lights().is_empty());
        let mixed = vec![grids[0].clone(), old[1].clone()];
        let e = r.set_grids(&mixed).unwrap_err().to_string();
        assert!(e.contains("emissive direct light"), "{e}");
        assert!(
            r.area_lights().is_empty(),
            "a failed attach changes nothing"
        );
    });
}
