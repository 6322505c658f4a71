//! Scenes built in code for the bake tests (feature `scenes`): meshes with
//! shared vertices (boxes, icospheres), objects, materials and lights, the
//! scene wrapper, and the bake settings and scene-file text they are baked
//! with.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashMap;

use glam::{DVec3, Vec3};
use ivg_bake::BakeSettings;
use ivg_scene::{DetailSpec, GridSpec, Light, LightKind, Material, Mesh, Object, Scene};

/// An axis-aligned box, each face split into `n × n` quads whose shared
/// vertices are bit-identical, normals outward (or inward).
pub fn box_mesh(lo: Vec3, hi: Vec3, n: u32, inward: bool) -> Mesh {
    let coord = |axis: usize, i: u32| -> f32 {
        if i == n {
            hi[axis]
        } else {
            lo[axis] + (hi[axis] - lo[axis]) * (i as f32 / n as f32)
        }
    };
    let mut index = HashMap::new();
    let mut positions = Vec::new();
    let mut vertex = |c: [u32; 3]| -> u32 {
        *index.entry(c).or_insert_with(|| {
            positions.push(Vec3::new(coord(0, c[0]), coord(1, c[1]), coord(2, c[2])));
            positions.len() as u32 - 1
        })
    };
    let mut triangles = Vec::new();
    for axis in 0..3 {
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let at = |di: u32, dj: u32| {
                        let mut c = [0; 3];
                        c[axis] = side;
                        c[a1] = i + di;
                        c[a2] = j + dj;
                        c
                    };
                    let (p00, p10, p11, p01) = (
                        vertex(at(0, 0)),
                        vertex(at(1, 0)),
                        vertex(at(1, 1)),
                        vertex(at(0, 1)),
                    );
                    // (a1 × a2) = +axis: counter-clockwise in (a1, a2) faces +axis.
                    let outward_positive = side == n;
                    let flip = outward_positive == inward;
                    if flip {
                        triangles.push([p00, p11, p10]);
                        triangles.push([p00, p01, p11]);
                    } else {
                        triangles.push([p00, p10, p11]);
                        triangles.push([p00, p11, p01]);
                    }
                }
            }
        }
    }
    finish("box", positions, triangles)
}

/// A `size × size` square plate at height `y`, centred on the y axis,
/// split into `n × n` quads, facing +y when `up` (else −y).
pub fn plate(y: f32, size: f32, n: u32, up: bool) -> Mesh {
    let at = |i: u32| size * (i as f32 / n as f32 - 0.5);
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(at(i), y, at(j)));
        }
    }
    let v = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            // (+x) × (+z) = −y: counter-clockwise in (x, z) faces down.
            if up {
                triangles.push([a, c, b]);
                triangles.push([a, d, c]);
            } else {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
    }
    finish("plate", positions, triangles)
}

/// An icosphere of radius `r` around `c`, `subdivisions` times split.
pub fn icosphere(c: Vec3, r: f32, subdivisions: u32, inward: bool) -> Mesh {
    let t = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = HashMap::new();
        let mut next = Vec::new();
        for [a, b, c] in tris {
            let mut m = |x: u32, y: u32| -> u32 {
                *mid.entry((x.min(y), x.max(y))).or_insert_with(|| {
                    let p = ((positions[x as usize] + positions[y as usize]) * 0.5).normalize();
                    positions.push(p);
                    positions.len() as u32 - 1
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    if inward {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    let positions = positions.into_iter().map(|p| c + p * r).collect();
    finish("sphere", positions, tris)
}

fn finish(name: &str, positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Mesh {
    let mesh = Mesh {
        name: name.into(),
        origin: DVec3::ZERO,
        material_ids: vec![0; triangles.len()],
        positions,
        triangles,
        ..Mesh::default()
    };
    mesh.finish(std::path::Path::new("<generated>")).unwrap().0
}

/// An object using material `material` throughout.
pub fn object(name: &str, mut mesh: Mesh, material: u32, grid: Option<GridSpec>) -> Object {
    mesh.material_ids.fill(material);
    Object {
        name: name.into(),
        source: None,
        mesh,
        grid,
        detail: DetailSpec::default(),
        simplify: None,
        surface: None,
        scan: None,
    }
}

/// A Lambertian material of `albedo`.
pub fn diffuse(albedo: Vec3) -> Material {
    Material {
        name: "diffuse".into(),
        base_color: albedo,
        ..Material::default()
    }
}

/// A Lambertian material of `albedo` emitting radiance `emission`.
pub fn emissive(albedo: Vec3, emission: Vec3) -> Material {
    Material {
        name: "emissive".into(),
        base_color: albedo,
        emission,
        ..Material::default()
    }
}

/// A white point light of `intensity` candela at `position`.
pub fn point_light(position: Vec3, intensity: f32) -> Light {
    Light {
        name: "point".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity,
        range: None,
        position,
        direction: Vec3::NEG_Y,
    }
}

/// Wraps objects, materials and lights into a scene named `test`.
pub fn scene(objects: Vec<Object>, materials: Vec<Material>, lights: Vec<Light>) -> Scene {
    Scene {
        name: "test".into(),
        objects,
        materials,
        lights,
        ..Scene::default()
    }
}

/// The component `e` of `I_δ` for colour `c` (see `ivg_grid::grid`).
pub fn comp(v: &[f32; 54], d: usize, c: usize, e: usize) -> f32 {
    v[ivg_grid::grid::irradiance_index(d, c, e)]
}

/// Preview settings with `samples` paths per vertex, at most `bounces`
/// bounces, uniform `environment` radiance and `seed`.
pub fn settings_with_seed(
    samples: u32,
    bounces: u32,
    environment: Vec3,
    seed: u64,
) -> BakeSettings {
    BakeSettings {
        samples_per_vertex: samples,
        max_bounces: bounces,
        environment,
        seed,
        ..BakeSettings::preview()
    }
}

/// Scene-file text of a black `size × size` quad named `ceiling` at
/// `y = 1`, facing down, emitting radiance 1.
pub fn emissive_ceiling_toml(size: f32) -> String {
    format!(
        r#"
[[object]]
name = "ceiling"
shape = {{ kind = "quad", size = [{size:?}, {size:?}] }}
rotate_deg = [180.0, 0.0, 0.0]
translate = [0.0, 1.0, 0.0]
material = {{ base_color = [0.0, 0.0, 0.0], emission = [1.0, 1.0, 1.0] }}
"#
    )
}
