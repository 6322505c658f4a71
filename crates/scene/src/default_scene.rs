//! The built-in default scene: what `ivg` and the viewer open with no arguments.
//!
//! A 6 m × 3 m × 6 m room (floor, ceiling and four walls: six planar objects,
//! each with a 2D grid; one wall red and one blue so colour bleeding shows),
//! a procedural statue of about one million triangles at its centre (see
//! [`crate::shapes::statue`]: relief, deep folds and a narrow throat, with a
//! 8×16×8 3D grid, APO and atlas detail, simplified to 100K triangles for
//! baking and rendering), and one spot light aimed at the back-right corner
//! and away from the statue, so that nearly all light on the statue is
//! indirect — the case irradiance grids exist for. Everything is generated in
//! code (deterministically), so no large file is committed.

use glam::{Mat4, Quat, Vec3};

use crate::camera::Camera;
use crate::light::{Light, LightKind};
use crate::material::Material;
use crate::mesh::Mesh;
use crate::scene::{
    BakeConfig, DetailSpec, GridSize, GridSpec, Object, PlaneFacing, Scene, SimplifyTarget,
};
use crate::shapes::{StatueParams, quad, statue};

/// Room width (X), height (Y) and depth (Z) in metres.
pub const ROOM_SIZE: Vec3 = Vec3::new(6.0, 3.0, 6.0);

/// Options for [`build`]; [`DefaultSceneOptions::default`] is the real scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultSceneOptions {
    /// Triangles of the statue's full-detail mesh.
    pub statue_triangles: usize,
    /// Triangles it is simplified to for baking and rendering.
    pub simplified_triangles: u32,
}

impl Default for DefaultSceneOptions {
    fn default() -> Self {
        DefaultSceneOptions {
            statue_triangles: 1_000_000,
            simplified_triangles: 100_000,
        }
    }
}

/// The default scene at full size.
pub fn default_scene() -> Scene {
    build(DefaultSceneOptions::default())
}

/// The default scene with a statue of the given size (smaller for tests).
pub fn build(options: DefaultSceneOptions) -> Scene {
    let materials = vec![
        material("plaster", Vec3::splat(0.75)),
        material("stone floor", Vec3::new(0.55, 0.50, 0.44)),
        material("red wall", Vec3::new(0.70, 0.18, 0.14)),
        material("blue wall", Vec3::new(0.15, 0.30, 0.65)),
        material("marble", Vec3::new(0.85, 0.83, 0.78)),
    ];
    let mut objects = walls();
    objects.push(statue_object(options));
    Scene {
        name: "default room".into(),
        source: None,
        origin: glam::DVec3::ZERO,
        objects,
        materials,
        textures: Vec::new(),
        lights: vec![corner_spot()],
        cameras: vec![default_camera()],
        bake: BakeConfig::default(),
        warnings: Vec::new(),
        notes: Vec::new(),
        tour: Default::default(),
        credits: Vec::new(),
    }
}

/// The six room quads (materials 0–3), each with its 2D grid.
fn walls() -> Vec<Object> {
    let (w, h, d) = (ROOM_SIZE.x, ROOM_SIZE.y, ROOM_SIZE.z);
    let quarter = std::f32::consts::FRAC_PI_2;
    let walls = [
        ("floor", w, d, 1, Quat::IDENTITY, Vec3::ZERO, [32, 32]),
        (
            "ceiling",
            w,
            d,
            0,
            Quat::from_rotation_x(2.0 * quarter),
            Vec3::new(0.0, h, 0.0),
            [32, 32],
        ),
        (
            "back wall",
            w,
            h,
            0,
            Quat::from_rotation_x(quarter),
            Vec3::new(0.0, 0.5 * h, -0.5 * d),
            [32, 16],
        ),
        (
            "front wall",
            w,
            h,
            0,
            Quat::from_rotation_x(-quarter),
            Vec3::new(0.0, 0.5 * h, 0.5 * d),
            [32, 16],
        ),
        (
            "left wall",
            h,
            d,
            2,
            Quat::from_rotation_z(-quarter),
            Vec3::new(-0.5 * w, 0.5 * h, 0.0),
            [32, 16],
        ),
        (
            "right wall",
            h,
            d,
            3,
            Quat::from_rotation_z(quarter),
            Vec3::new(0.5 * w, 0.5 * h, 0.0),
            [32, 16],
        ),
    ];
    walls
        .into_iter()
        .map(|(name, a, b, mat, rotation, translation, resolution)| {
            let mut mesh = quad(name, a, b);
            mesh.material_ids.fill(mat);
            mesh.transform(Mat4::from_rotation_translation(rotation, translation));
            Object {
                name: name.to_string(),
                source: None,
                mesh,
                grid: Some(GridSpec::Planar {
                    resolution: GridSize::Vertices(resolution),
                    facing: PlaneFacing::Auto,
                    offset: None,
                }),
                detail: DetailSpec::default(),
                simplify: None,
                surface: None,
                scan: None,
            }
        })
        .collect()
}

/// The statue (material 4) with its 3D grid, detail and simplification.
fn statue_object(options: DefaultSceneOptions) -> Object {
    let mut statue_mesh: Mesh = statue(
        "statue",
        StatueParams {
            triangles: options.statue_triangles,
            ..StatueParams::default()
        },
    );
    statue_mesh.material_ids.fill(4);
    Object {
        name: "statue".into(),
        source: None,
        mesh: statue_mesh,
        grid: Some(GridSpec::Volume {
            resolution: GridSize::Vertices([8, 16, 8]),
            margin: 0.1,
        }),
        detail: DetailSpec {
            apo: true,
            atlas: true,
        },
        simplify: Some(SimplifyTarget::Triangles(options.simplified_triangles)),
        surface: None,
        scan: None,
    }
}

/// The spot light aimed at the back-right corner, away from the statue.
fn corner_spot() -> Light {
    let (w, d) = (ROOM_SIZE.x, ROOM_SIZE.z);
    let spot_position = Vec3::new(2.0, 2.7, 1.5);
    let corner = Vec3::new(0.5 * w - 0.1, 1.2, -0.5 * d + 0.1);
    Light {
        name: "corner spot".into(),
        kind: LightKind::Spot {
            inner_cone_angle: 20f32.to_radians(),
            outer_cone_angle: 30f32.to_radians(),
        },
        color: Vec3::new(1.0, 0.95, 0.85),
        intensity: 1500.0,
        range: None,
        position: spot_position,
        direction: (corner - spot_position).normalize(),
    }
}

/// The view from the front wall towards the statue.
fn default_camera() -> Camera {
    Camera::look_at(
        "default view",
        Vec3::new(0.0, 1.5, 2.7),
        Vec3::new(0.0, 0.85, 0.0),
        Vec3::Y,
        55f32.to_radians(),
    )
}

fn material(name: &str, base_color: Vec3) -> Material {
    Material {
        name: name.to_string(),
        base_color,
        ..Material::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Scene {
        build(DefaultSceneOptions {
            statue_triangles: 20_000,
            simplified_triangles: 2_000,
        })
    }

    #[test]
    fn room_walls_face_inward_with_2d_grids() {
        let s = small();
        let centre = Vec3::new(0.0, 1.5, 0.0);
        for o in s
            .objects
            .iter()
            .filter(|o| o.name.contains("wall") || o.name == "floor" || o.name == "ceiling")
        {
            assert!(
                matches!(o.grid, Some(GridSpec::Planar { .. })),
                "{}",
                o.name
            );
            let [a, b, c] = o.mesh.triangle_positions(0);
            let n = (b - a).cross(c - a).normalize();
            assert!(n.dot(centre - a) > 0.0, "{} faces outward", o.name);
            assert!(
                (n - o.mesh.normals[0]).length() < 1e-5,
                "{} normals disagree",
                o.name
            );
        }
    }

    #[test]
    fn spot_misses_the_statue_and_lights_the_corner() {
        let s = small();
        let spot = &s.lights[0];
        let statue = s.objects.iter().find(|o| o.name == "statue").unwrap();
        // No statue vertex receives direct light from the spot's cone.
        let lit = statue
            .mesh
            .positions
            .iter()
            .filter(|&&p| spot.incident(p).0.max_element() > 0.0)
            .count();
        assert_eq!(lit, 0);
        let corner = Vec3::new(2.9, 1.2, -2.9);
        assert!(spot.incident(corner).0.max_element() > 0.0);
    }

    #[test]
    fn full_scene_has_a_million_triangle_statue() {
        let s = default_scene();
        let statue = s.objects.iter().find(|o| o.name == "statue").unwrap();
        let n = statue.mesh.triangle_count();
        assert!((990_000..=1_010_000).contains(&n), "{n}");
        assert_eq!(s.lights.len(), 1);
        assert_eq!(s.objects.len(), 7);
    }
}
