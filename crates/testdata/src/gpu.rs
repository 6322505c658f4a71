//! The harness of the GPU tests (feature `gpu`): adapter discovery
//! (skipping cleanly without one), wgpu error scopes, reference-image
//! comparison with FLIP against `tests/reference/` at the workspace root,
//! and small scenes with known answers. Used by ivg-render's tests and the
//! workspace's end-to-end tests (`tests/`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use glam::{Mat4, Vec2, Vec3};
use ivg_render::{GpuContext, RenderError};
use ivg_scene::{Light, LightKind, Material, Mesh, Object, Scene, Texture};

/// The GPU context, or `None` (with a printed reason) when the machine has no
/// adapter at all. `IVG_REQUIRE_GPU=1` (set in CI) turns the skip into a failure.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::headless() {
        Ok(gpu) => {
            eprintln!("GPU tests on adapter: {}", gpu.adapter_name());
            Some(gpu)
        }
        Err(RenderError::NoAdapter(why)) => {
            if std::env::var_os("IVG_REQUIRE_GPU").is_some_and(|v| v == "1") {
                panic!("IVG_REQUIRE_GPU=1 but no graphics adapter was found: {why}");
            }
            eprintln!(
                "SKIPPED: no graphics adapter ({why}). Install Mesa's lavapipe \
                 (apt-get install mesa-vulkan-drivers libvulkan1) to run the GPU tests."
            );
            None
        }
        Err(e) => panic!("creating the GPU context: {e}"),
    }
}

/// Runs `f` inside validation and out-of-memory error scopes and fails the
/// test on any wgpu error.
pub fn no_wgpu_errors<T>(gpu: &GpuContext, f: impl FnOnce() -> T) -> T {
    let oom = gpu.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let value = f();
    let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
    if let Some(e) = pollster::block_on(validation.pop()) {
        panic!("wgpu validation error: {e}");
    }
    if let Some(e) = pollster::block_on(oom.pop()) {
        panic!("wgpu out-of-memory error: {e}");
    }
    value
}

/// `<workspace>/tests/reference`, where the reference images are kept.
pub fn references_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/reference")
}

/// Compares `image` with `tests/reference/<name>.png` by FLIP. Fails when
/// the reference is missing (`IVG_UPDATE_REFERENCES=1` writes it) or the
/// mean FLIP error exceeds `max_mean`, writing `<name>-actual.png` and
/// `<name>-difference.png` beside the reference. Returns the mean error.
pub fn compare_with_reference(name: &str, image: &image::RgbaImage, max_mean: f32) -> f32 {
    let dir = references_dir();
    let reference_path = dir.join(format!("{name}.png"));
    let actual_path = dir.join(format!("{name}-actual.png"));
    let difference_path = dir.join(format!("{name}-difference.png"));
    if std::env::var_os("IVG_UPDATE_REFERENCES").is_some_and(|v| v == "1") {
        image.save(&reference_path).unwrap();
        eprintln!("wrote reference {}", reference_path.display());
        return 0.0;
    }
    if !reference_path.exists() {
        image.save(&actual_path).unwrap();
        panic!(
            "reference image {} is missing (wrote {}); run with IVG_UPDATE_REFERENCES=1 to create it",
            reference_path.display(),
            actual_path.display()
        );
    }
    let reference = image::open(&reference_path).unwrap().to_rgba8();
    if reference.dimensions() != image.dimensions() {
        image.save(&actual_path).unwrap();
        panic!(
            "{name}: reference is {:?}, rendered {:?}",
            reference.dimensions(),
            image.dimensions()
        );
    }
    let (w, h) = image.dimensions();
    let rgb = |img: &image::RgbaImage| -> Vec<u8> {
        img.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect()
    };
    let flip = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, &rgb(&reference)),
        nv_flip::FlipImageRgb8::with_data(w, h, &rgb(image)),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mean = nv_flip::FlipPool::from_image(&flip).mean();
    eprintln!("{name}: mean FLIP error {mean:.5} (limit {max_mean})");
    if mean > max_mean || mean.is_nan() {
        image.save(&actual_path).unwrap();
        let heat = flip.apply_color_lut(&nv_flip::magma_lut());
        image::RgbImage::from_raw(w, h, heat.to_vec())
            .unwrap()
            .save(&difference_path)
            .unwrap();
        panic!(
            "{name}: mean FLIP error {mean} > {max_mean}; see {} and {}",
            actual_path.display(),
            difference_path.display()
        );
    }
    mean
}

/// An object of `mesh` named `name`, no grid or detail.
pub fn object(name: &str, mesh: Mesh) -> Object {
    Object {
        name: name.into(),
        source: None,
        mesh,
        grid: None,
        detail: Default::default(),
        simplify: None,
        surface: None,
        scan: None,
    }
}

/// A grey Lambertian material of `albedo`.
pub fn grey(name: &str, albedo: f32) -> Material {
    Material {
        name: name.into(),
        base_color: Vec3::splat(albedo),
        ..Material::default()
    }
}

/// A warm-white point light of `intensity` candela at `position`.
pub fn point(position: Vec3, intensity: f32) -> Light {
    Light {
        name: "point".into(),
        kind: LightKind::Point,
        color: Vec3::new(1.0, 0.9, 0.8),
        intensity,
        range: None,
        position,
        direction: Vec3::NEG_Y,
    }
}

/// A cool-white spot light from `position` towards `target`, cone angles in degrees.
pub fn spot(
    position: Vec3,
    target: Vec3,
    inner_deg: f32,
    outer_deg: f32,
    intensity: f32,
    range: Option<f32>,
) -> Light {
    Light {
        name: "spot".into(),
        kind: LightKind::Spot {
            inner_cone_angle: inner_deg.to_radians(),
            outer_cone_angle: outer_deg.to_radians(),
        },
        color: Vec3::new(0.8, 0.9, 1.0),
        intensity,
        range,
        position,
        direction: (target - position).normalize(),
    }
}

/// A directional light of `lux` shining along `direction`.
pub fn directional(direction: Vec3, lux: f32) -> Light {
    Light {
        name: "sun".into(),
        kind: LightKind::Directional,
        color: Vec3::new(1.0, 1.0, 0.9),
        intensity: lux,
        range: None,
        position: Vec3::ZERO,
        direction: direction.normalize(),
    }
}

/// A `size`-metre floor quad at y = 0 facing +Y, material 0.
pub fn floor(size: f32) -> Object {
    object("floor", ivg_scene::shapes::quad("floor", size, size))
}

/// An axis-aligned box of half-extent `h` resting on the floor at (x, z), outward faces.
pub fn box_on_floor(name: &str, x: f32, z: f32, h: f32, material: u32) -> Object {
    let faces = [
        (Vec3::Y, Mat4::from_translation(Vec3::new(0.0, h, 0.0))),
        (
            Vec3::NEG_Y,
            Mat4::from_translation(Vec3::new(0.0, -h, 0.0))
                * Mat4::from_rotation_x(std::f32::consts::PI),
        ),
        (
            Vec3::X,
            Mat4::from_translation(Vec3::new(h, 0.0, 0.0))
                * Mat4::from_rotation_z(-std::f32::consts::FRAC_PI_2),
        ),
        (
            Vec3::NEG_X,
            Mat4::from_translation(Vec3::new(-h, 0.0, 0.0))
                * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2),
        ),
        (
            Vec3::Z,
            Mat4::from_translation(Vec3::new(0.0, 0.0, h))
                * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
        ),
        (
            Vec3::NEG_Z,
            Mat4::from_translation(Vec3::new(0.0, 0.0, -h))
                * Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2),
        ),
    ];
    let meshes = faces
        .into_iter()
        .map(|(n, m)| {
            let mut q = ivg_scene::shapes::quad(name, 2.0 * h, 2.0 * h);
            q.transform(Mat4::from_translation(Vec3::new(x, h, z)) * m);
            assert!((q.normals[0] - n).length() < 1e-5, "{n} {}", q.normals[0]);
            q
        })
        .collect();
    let mut mesh = Mesh::merge(name, meshes);
    mesh.material_ids.fill(material);
    object(name, mesh)
}

/// The unit ray direction through the centre of pixel (px, py) of a
/// `w × h` image taken by `camera` (its own basis, independent of the renderer's matrices).
pub fn pixel_ray(camera: &ivg_scene::Camera, px: u32, py: u32, w: u32, h: u32) -> Vec3 {
    let aspect = w as f32 / h as f32;
    let t = (0.5 * camera.yfov).tan();
    let x = (2.0 * (px as f32 + 0.5) / w as f32 - 1.0) * t * aspect;
    let y = (1.0 - 2.0 * (py as f32 + 0.5) / h as f32) * t;
    (camera.rotation * Vec3::new(x, y, -1.0)).normalize()
}

/// A `n × n` RGBA8 checkerboard of two sRGB colours, `cells` squares per side.
pub fn checker(n: u32, cells: u32, a: [u8; 3], b: [u8; 3]) -> Texture {
    let mut rgba8 = Vec::with_capacity((4 * n * n) as usize);
    for y in 0..n {
        for x in 0..n {
            let c = if ((x * cells / n) + (y * cells / n)).is_multiple_of(2) {
                a
            } else {
                b
            };
            rgba8.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    Texture {
        name: "checker".into(),
        source: PathBuf::new(),
        width: n,
        height: n,
        rgba8,
        color_space: ivg_scene::ColorSpace::Srgb,
    }
}

/// A glTF tangent-space normal map of round domes (`cells` per side), RGB = n·0.5 + 0.5.
pub fn bumps(n: u32, cells: u32) -> Texture {
    let mut rgba8 = Vec::with_capacity((4 * n * n) as usize);
    let cell = n as f32 / cells as f32;
    for y in 0..n {
        for x in 0..n {
            let p = Vec2::new((x as f32 + 0.5) % cell, (y as f32 + 0.5) % cell) / cell
                - Vec2::splat(0.5);
            let r = p.length();
            let nrm = if r < 0.4 {
                let s = p / 0.4;
                // glTF: +Y points up the image, rows run down it.
                Vec3::new(s.x, -s.y, 0.8).normalize()
            } else {
                Vec3::Z
            };
            rgba8.extend_from_slice(&ivg_render::bump::normal_texel(nrm));
        }
    }
    Texture {
        name: "bumps".into(),
        source: PathBuf::new(),
        width: n,
        height: n,
        rgba8,
        color_space: ivg_scene::ColorSpace::Linear,
    }
}

/// Wraps objects, materials and lights into a scene.
pub fn scene(
    objects: Vec<Object>,
    materials: Vec<Material>,
    textures: Vec<Texture>,
    lights: Vec<Light>,
) -> Scene {
    Scene {
        name: "test".into(),
        objects,
        materials,
        textures,
        lights,
        ..Scene::default()
    }
}
