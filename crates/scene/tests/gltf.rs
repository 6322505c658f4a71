//! glTF loader tests: Khronos sample models and KHR_lights_punctual test
//! scenes from `../shared/assets/gltf` (skipped with a message where that is
//! absent), and small synthetic files written to a temporary directory.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ivg_testdata::temp_dir;
use std::path::PathBuf;
use std::time::Instant;

use glam::{Quat, Vec3};
use ivg_scene::load::gltf::load;
use ivg_scene::{Asset, ColorSpace, LightKind, Mesh, NormalMapKind};

/// The path of a shared glTF asset, or `None` (with the skip message) when
/// it is not on this machine.
fn asset(rel: &str) -> Option<PathBuf> {
    ivg_testdata::asset(&format!("gltf/{rel}"))
}

fn mesh<'a>(a: &'a Asset, name: &str) -> &'a Mesh {
    a.meshes
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no mesh `{name}`"))
}

fn world_positions(m: &Mesh) -> Vec<Vec3> {
    m.positions
        .iter()
        .map(|&p| p + m.origin.as_vec3())
        .collect()
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

// ------------------------------------------------------------------ real data

#[test]
fn normal_tangent_test_has_normal_map() {
    let Some(p) = asset("NormalTangentTest/NormalTangentTest.gltf") else {
        return;
    };
    let a = load(&p).unwrap();
    assert_eq!(a.meshes.len(), 1);
    assert_eq!(a.triangle_count(), 7774, "{:?}", a.warnings);
    let m = &a.materials[0];
    let nm = m.normal_map.expect("normal map");
    assert_eq!(nm.kind, NormalMapKind::TangentSpace);
    assert_eq!(nm.scale, 1.0);
    assert_eq!(a.textures[nm.texture].color_space, ColorSpace::Linear);
    assert_eq!(a.textures[nm.texture].name, "NormalTangentTest_Normal.png");
    let bc = m.base_color_texture.expect("base colour texture");
    assert_eq!(a.textures[bc].color_space, ColorSpace::Srgb);
    assert!(m.double_sided);
    // Occlusion/metal-roughness is never decoded: two textures of three images.
    assert_eq!(a.textures.len(), 2);
    assert!(a.meshes[0].uvs.is_some());
}

/// README: "if each colored arrow points directly at a target of the same
/// color, the test passes". The X and Z arrows' meshes point along local +Y
/// (from −1 to the tip plane at 3), the Y arrows' along local −Z (Y1) and +Z
/// (Y2), over the same span; the node rotations below are copied from
/// OrientationTest.gltf (quaternions x,y,z,w for set 1, column-major
/// matrices for set 2), and the world axis of each is worked out by hand.
#[test]
fn orientation_test_arrows_hit_their_targets() {
    let Some(p) = asset("OrientationTest/OrientationTest.gltf") else {
        return;
    };
    let a = load(&p).unwrap();
    assert_eq!(a.meshes.len(), 13);
    let (s15, c15) = (15f32.to_radians().sin(), 15f32.to_radians().cos());
    let (s5, c5) = (5f32.to_radians().sin(), 5f32.to_radians().cos());
    let (s12, c12) = (12f32.to_radians().sin(), 12f32.to_radians().cos());
    let (s17, c17) = (17f32.to_radians().sin(), 17f32.to_radians().cos());
    // (arrow mesh, target mesh, node translation, world direction of local +Y)
    let cases = [
        // ArrowZ1: rotation z = sin(7.5°) → 15° about +Z: +Y → (−sin15, cos15, 0).
        (
            "ArrowMeshZ1",
            "TargetMeshZ1",
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::new(-s15, c15, 0.0),
        ),
        // ArrowX1: rotation x = −sin(17.5°) → −35° about +X: +Y → (0, cos35, −sin35).
        (
            "ArrowMeshX1",
            "TargetMeshX1",
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(0.0, 35f32.to_radians().cos(), -(35f32.to_radians().sin())),
        ),
        // ArrowY1 points along local −Z (z from 1 to −3); rotation
        // y = −sin(35°) → −70° about +Y: −Z → (sin70, 0, −cos70).
        (
            "ArrowMeshY1",
            "TargetMeshY1",
            Vec3::new(0.0, 5.0, 0.0),
            Vec3::new(70f32.to_radians().sin(), 0.0, -(70f32.to_radians().cos())),
        ),
        // ArrowX2: matrix columns (1,0,0), (0, cos5, sin5), (0, −sin5, cos5).
        (
            "ArrowMeshX2",
            "TargetMeshX2",
            Vec3::new(-5.0, 0.0, 0.0),
            Vec3::new(0.0, c5, s5),
        ),
        // ArrowY2 points along local +Z (z from −1 to 3); matrix columns
        // (cos12, 0, sin12), (0,1,0), (−sin12, 0, cos12): +Z → (−sin12, 0, cos12).
        (
            "ArrowMeshY2",
            "TargetMeshY2",
            Vec3::new(0.0, -5.0, 0.0),
            Vec3::new(-s12, 0.0, c12),
        ),
        // ArrowZ2: columns (cos17, −sin17, 0), (sin17, cos17, 0), (0,0,1).
        (
            "ArrowMeshZ2",
            "TargetMeshZ2",
            Vec3::new(0.0, 0.0, -5.0),
            Vec3::new(s17, c17, 0.0),
        ),
    ];
    for (arrow, target, t, axis) in cases {
        let pts = world_positions(mesh(&a, arrow));
        // The loader applied the node transform: along the world axis the
        // arrow spans exactly y ∈ [−1, 3] of its local frame.
        let along: Vec<f32> = pts.iter().map(|&q| (q - t).dot(axis)).collect();
        let hi = along.iter().copied().fold(f32::MIN, f32::max);
        let lo = along.iter().copied().fold(f32::MAX, f32::min);
        assert!(
            (hi - 3.0).abs() < 1e-4 && (lo + 1.0).abs() < 1e-4,
            "{arrow}: {lo}..{hi}"
        );
        // The arrow points at its target (whose position is baked into its
        // vertex data): the target's centre lies within 3° of the axis.
        let target = mesh(&a, target);
        let to_target = (target.bounds().center() + target.origin.as_vec3() - t).normalize();
        let angle = axis.angle_between(to_target).to_degrees();
        assert!(angle < 3.0, "{arrow} is {angle}° off its target");
    }
    // Two concrete world positions by hand. ArrowZ1 rotates about Z only, so
    // its z extent is its local one moved by 5: local z ∈ ±0.33065110.
    let b = mesh(&a, "ArrowMeshZ1").bounds();
    assert!((b.min.z - (5.0 - 0.330_651_1)).abs() < 1e-5, "{b:?}");
    assert!((b.max.z - (5.0 + 0.330_651_1)).abs() < 1e-5, "{b:?}");
    // ArrowX2 rotates about X only: x extent is local x ∈ ±0.33065116 − 5.
    let b = mesh(&a, "ArrowMeshX2").bounds();
    assert!((b.min.x - (-5.0 - 0.330_651_16)).abs() < 1e-5, "{b:?}");
    assert!((b.max.x - (-5.0 + 0.330_651_16)).abs() < 1e-5, "{b:?}");
    // The base cube has no transform: its world bounds are its accessor's.
    assert!(mesh(&a, "BaseCubeMesh").origin == glam::DVec3::ZERO);
}

/// Loads a light test scene. The shared copies of `LightsSpot.bin` and
/// `LightsPoint.bin` are Git LFS pointer stubs: the loader skips the plane
/// that needs them with a warning saying so, and the lights (which live in the
/// JSON) are then tested with the `.gltf` copied beside a stand-in for the
/// 108-byte buffer it describes (the plane from its POSITION min/max: 4
/// positions, 4 normals, 6 u16 indices).
fn light_scene(rel: &str) -> Option<Asset> {
    let p = asset(rel)?;
    match load(&p) {
        Ok(a) if a.meshes.is_empty() => {
            let w = a.warnings.iter().find(|w| w.contains("Git LFS pointer"));
            let w = w.expect("a glTF without geometry must say why");
            assert!(
                !a.lights.is_empty(),
                "the lights live in the JSON and must load"
            );
            println!("note: {w}; testing the JSON with a stand-in buffer");
            let json = std::fs::read_to_string(&p).unwrap();
            let dir = temp_dir(&rel.replace('/', "-"));
            let bin_name = p.with_extension("bin");
            let bin_name = bin_name.file_name().unwrap();
            let mut bin = Vec::new();
            let corners = [
                [-5.0f32, 0.0, -5.0],
                [5.0, 0.0, -5.0],
                [5.0, 0.0, 5.0],
                [-5.0, 0.0, 5.0],
            ];
            for c in corners.iter().chain(&[[0.0, 1.0, 0.0]; 4]) {
                for v in c {
                    bin.extend_from_slice(&v.to_le_bytes());
                }
            }
            for i in [0u16, 2, 1, 0, 3, 2] {
                bin.extend_from_slice(&i.to_le_bytes());
            }
            assert_eq!(bin.len(), 108);
            std::fs::write(dir.join(bin_name), &bin).unwrap();
            let copy = dir.join(p.file_name().unwrap());
            std::fs::write(&copy, json).unwrap();
            Some(load(&copy).unwrap())
        }
        Ok(a) => Some(a),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn lfs_pointer_buffer_skips_its_geometry_with_a_warning() {
    let p = write(
        "lfs",
        "stub.bin",
        b"version https://git-lfs.github.com/spec/v1\noid sha256:00\nsize 108\n",
    );
    let doc = r#"{"asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36, "uri": "stub.bin"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}, {"name": "lamp", "translation": [0, 2, 0],
                   "extensions": {"KHR_lights_punctual": {"light": 0}}}],
        "scenes": [{"nodes": [0, 1]}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 5}]}}}"#;
    let g = p.with_file_name("stub.gltf");
    std::fs::write(&g, doc).unwrap();
    let a = load(&g).unwrap();
    assert!(a.meshes.is_empty());
    assert_eq!(a.lights.len(), 1);
    let w = a.warnings.join("\n");
    assert!(
        w.contains("stub.gltf")
            && w.contains("`stub.bin`")
            && w.contains("Git LFS pointer")
            && w.contains("mesh `tri`"),
        "{w}"
    );
    // As a scene: no objects, the light kept, the warning shown.
    let scene = ivg_scene::load(&g).unwrap();
    assert!(scene.objects.is_empty() && scene.lights.len() == 1);
}

#[test]
fn spot_lights_have_their_cones() {
    let Some(a) = light_scene("Spot/LightsSpot.gltf") else {
        return;
    };
    assert_eq!(a.lights.len(), 3);
    for l in &a.lights {
        let LightKind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } = l.kind
        else {
            panic!("{} is not a spot light", l.name);
        };
        assert!((inner_cone_angle - 0.314_159_27).abs() < 1e-6);
        assert!((outer_cone_angle - std::f32::consts::FRAC_PI_6).abs() < 1e-6);
        assert_eq!(l.intensity, 450.0);
    }
    let red = a.lights.iter().find(|l| l.name == "SpotRed").unwrap();
    assert_eq!(red.position, Vec3::new(2.0, 5.0, 0.0));
    // rotation −90° about X turns −Z into −Y: the spot points down.
    assert!(close(red.direction, Vec3::NEG_Y, 1e-6), "{}", red.direction);
    assert!(close(red.color, Vec3::new(0.8, 0.0, 0.0), 1e-6));
    assert_eq!(red.range, None);
    let blue = a.lights.iter().find(|l| l.name == "SpotBlue").unwrap();
    assert_eq!(blue.range, Some(40.0));
    // Every spot in this file aims at the ground plane from y = 5.
    for l in &a.lights {
        assert!(l.direction.y < -0.4, "{}: {}", l.name, l.direction);
        assert!((l.direction.length() - 1.0).abs() < 1e-6);
    }
    assert_eq!(a.triangle_count(), 2);
}

#[test]
fn point_lights() {
    let Some(a) = light_scene("Point/LightsPoint.gltf") else {
        return;
    };
    assert_eq!(a.lights.len(), 3);
    assert!(a.lights.iter().all(|l| l.kind == LightKind::Point));
    let red = a.lights.iter().find(|l| l.name == "PointLightRed").unwrap();
    assert_eq!(red.position, Vec3::new(2.0, 1.0, 0.0));
    assert_eq!(red.range, Some(10.0));
    assert_eq!(red.intensity, 450.0);
    let green = a
        .lights
        .iter()
        .find(|l| l.name == "PointLightGreen")
        .unwrap();
    assert!(close(
        green.position,
        Vec3::new(-1.0, 1.0, -1.732_050_8),
        1e-6
    ));
}

/// Also the load-time measurement for the largest sample (printed; run with
/// `cargo test -p ivg-scene --test gltf -- --nocapture metal`).
#[test]
fn metal_rough_spheres_loads_a_million_triangles() {
    let Some(p) = asset("MetalRoughSpheresNoTextures/MetalRoughSpheresNoTextures.gltf") else {
        return;
    };
    let t0 = Instant::now();
    let a = load(&p).unwrap();
    let dt = t0.elapsed();
    println!(
        "MetalRoughSpheresNoTextures: {} triangles, {} meshes, loaded in {:.3} s",
        a.triangle_count(),
        a.meshes.len(),
        dt.as_secs_f64()
    );
    // 1,040,409 index triples in the file (SOURCES.md), one instance per mesh.
    let dropped: usize = a
        .warnings
        .iter()
        .filter_map(|w| {
            w.split("dropped ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<usize>()
                .ok()
        })
        .sum();
    assert_eq!(a.triangle_count() + dropped, 1_040_409, "{:?}", a.warnings);
    assert_eq!(a.triangle_count(), 1_040_409 - dropped);
    // One mesh per primitive: 123 primitives in 102 meshes, each instanced once.
    assert_eq!(a.meshes.len(), 123);
    // 98 materials, plus the default one for the 25 label primitives
    // ("Metal", "Rough", ...) that have none.
    assert_eq!(a.materials.len(), 99);
    assert_eq!(a.materials[98], ivg_scene::Material::default());
    let labelled = a.meshes.iter().filter(|m| m.material_ids[0] == 98).count();
    assert_eq!(labelled, 25);
    assert!(a.textures.is_empty());
    assert!(
        a.meshes
            .iter()
            .all(|m| m.normals.len() == m.positions.len())
    );
}

#[test]
fn damaged_helmet_glb_with_textures() {
    let Some(p) = asset("DamagedHelmet.glb") else {
        return;
    };
    let t0 = Instant::now();
    let a = load(&p).unwrap();
    println!(
        "DamagedHelmet.glb: {} triangles, {} textures, loaded in {:.3} s",
        a.triangle_count(),
        a.textures.len(),
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(a.triangle_count(), 15_452);
    assert_eq!(a.materials.len(), 1);
    let m = &a.materials[0];
    // Base colour, emission and normal map; occlusion and metal/roughness skipped.
    assert_eq!(a.textures.len(), 3);
    let bc = &a.textures[m.base_color_texture.unwrap()];
    assert_eq!((bc.width, bc.height), (2048, 2048));
    assert_eq!(bc.rgba8.len(), 2048 * 2048 * 4);
    assert_eq!(bc.color_space, ColorSpace::Srgb);
    assert!(bc.source.as_os_str().is_empty());
    assert_eq!(
        a.textures[m.emission_texture.unwrap()].color_space,
        ColorSpace::Srgb
    );
    assert_eq!(m.emission, Vec3::ONE);
    assert_eq!(
        a.textures[m.normal_map.unwrap().texture].color_space,
        ColorSpace::Linear
    );
    // The node rotates +90° about X, (x, y, z) → (x, −z, y), so the world
    // bounds are the POSITION accessor's min/max (x [−0.94746, 0.94250],
    // y [−1.18716, 0.81285], z [−0.90099, 0.90097]) permuted that way.
    let b = a.meshes[0].bounds();
    assert!(
        close(
            b.min,
            Vec3::new(-0.947_458_6, -0.900_973_9, -1.187_155),
            1e-5
        ),
        "{b:?}"
    );
    assert!(
        close(b.max, Vec3::new(0.942_495_4, 0.900_995, 0.812_845_1), 1e-5),
        "{b:?}"
    );
}

#[test]
fn other_samples_load() {
    for (rel, triangles, textures) in [
        ("BoxTextured/BoxTextured.gltf", 12, 1),
        ("TextureCoordinateTest/TextureCoordinateTest.gltf", 10, 1),
        (
            "NormalTangentMirrorTest/NormalTangentMirrorTest.gltf",
            5240,
            2,
        ),
    ] {
        let Some(p) = asset(rel) else {
            return;
        };
        let a = load(&p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a.triangle_count(), triangles, "{rel}: {:?}", a.warnings);
        assert_eq!(a.textures.len(), textures, "{rel}");
        for t in &a.textures {
            assert_eq!(t.rgba8.len(), (t.width * t.height * 4) as usize);
            assert!(t.source.is_file(), "{rel}: {}", t.source.display());
        }
    }
    // BoxTextured's root matrix turns Z-up into Y-up (columns (1,0,0),
    // (0,0,−1), (0,1,0)); the unit box stays a unit box centred on 0.
    let a = load(&asset("BoxTextured/BoxTextured.gltf").unwrap()).unwrap();
    let b = a.meshes[0].bounds();
    assert!(close(b.min, Vec3::splat(-0.5), 1e-6) && close(b.max, Vec3::splat(0.5), 1e-6));
    let m = &a.materials[0];
    assert_eq!(
        a.textures[m.base_color_texture.unwrap()].name,
        "CesiumLogoFlat.png"
    );
    // The whole scene path works too (materials renumbered; the back plate
    // and each of the four squares in front of it, apart from each other,
    // get a 2D grid; the default light, as the file names none).
    let scene =
        ivg_scene::load(&asset("TextureCoordinateTest/TextureCoordinateTest.gltf").unwrap())
            .unwrap();
    assert_eq!(scene.objects.len(), 5, "{:#?}", scene.notes);
    assert_eq!(scene.triangle_count(), 10);
    assert!(scene.objects.iter().all(|o| o.grid.is_some()));
    assert!(
        scene.notes[0].starts_with("default light"),
        "{:?}",
        scene.notes
    );
}

// ------------------------------------------------------------------ synthetic

fn b64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A buffer of positions, normals and u16 indices, and the accessors
/// (0 POSITION, 1 NORMAL, 2 indices) and views describing it.
struct Geometry {
    bin: Vec<u8>,
    json: String,
}

fn geometry(positions: &[[f32; 3]], normals: &[[f32; 3]], indices: &[u16]) -> Geometry {
    let mut bin = Vec::new();
    for p in positions.iter().chain(normals) {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let np = positions.len();
    let ib = bin.len();
    for i in indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let json = format!(
        r#""bufferViews": [
            {{"buffer": 0, "byteOffset": 0, "byteLength": {pl}}},
            {{"buffer": 0, "byteOffset": {pl}, "byteLength": {pl}}},
            {{"buffer": 0, "byteOffset": {ib}, "byteLength": {il}}}
        ],
        "accessors": [
            {{"bufferView": 0, "componentType": 5126, "count": {np}, "type": "VEC3",
              "min": [{lo}], "max": [{hi}]}},
            {{"bufferView": 1, "componentType": 5126, "count": {np}, "type": "VEC3"}},
            {{"bufferView": 2, "componentType": 5123, "count": {ni}, "type": "SCALAR"}}
        ]"#,
        pl = np * 12,
        il = indices.len() * 2,
        ni = indices.len(),
        lo = bound(positions, f32::min),
        hi = bound(positions, f32::max),
    );
    Geometry { bin, json }
}

/// Accessor min/max (required for POSITION), over the finite coordinates.
fn bound(positions: &[[f32; 3]], pick: fn(f32, f32) -> f32) -> String {
    (0..3)
        .map(|k| {
            let v = positions
                .iter()
                .map(|p| p[k])
                .filter(|v| v.is_finite())
                .reduce(pick)
                .unwrap_or(0.0);
            format!("{v:?}")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One triangle in the z = 0 plane facing +Z, with +Z normals.
fn triangle() -> Geometry {
    geometry(
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[[0.0, 0.0, 1.0]; 3],
        &[0, 1, 2],
    )
}

/// A glTF document around `g` with the buffer as a data: URI.
fn document(g: &Geometry, rest: &str) -> String {
    format!(
        r#"{{"asset": {{"version": "2.0"}},
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
        {},
        "meshes": [{{"name": "tri", "primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2}}]}}],
        {rest}}}"#,
        g.bin.len(),
        b64(&g.bin),
        g.json
    )
}

fn write(name: &str, file: &str, content: &[u8]) -> PathBuf {
    let p = temp_dir(name).join(file);
    std::fs::write(&p, content).unwrap();
    p
}

#[test]
fn hierarchy_translation_rotation_scale() {
    let g = triangle();
    // parent: T(1,2,3) · R(90° about Z) · S(2); child: T(1,0,0), the mesh.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let doc = document(
        &g,
        &format!(
            r#""scene": 0, "scenes": [{{"nodes": [0]}}],
            "nodes": [
                {{"name": "parent", "translation": [1, 2, 3], "rotation": [0, 0, {h}, {h}], "scale": [2, 2, 2], "children": [1]}},
                {{"name": "child", "translation": [1, 0, 0], "mesh": 0}}
            ]"#
        ),
    );
    let a = load(&write("hierarchy", "h.gltf", doc.as_bytes())).unwrap();
    assert_eq!(a.meshes.len(), 1);
    let p = world_positions(&a.meshes[0]);
    // (0,0,0) → child (1,0,0) → ×2 (2,0,0) → rot (0,2,0) → +T (1,4,3)
    // (1,0,0) → (2,0,0) → (4,0,0) → (0,4,0) → (1,6,3)
    // (0,1,0) → (1,1,0) → (2,2,0) → (−2,2,0) → (−1,4,3)
    assert!(close(p[0], Vec3::new(1.0, 4.0, 3.0), 1e-5), "{p:?}");
    assert!(close(p[1], Vec3::new(1.0, 6.0, 3.0), 1e-5), "{p:?}");
    assert!(close(p[2], Vec3::new(-1.0, 4.0, 3.0), 1e-5), "{p:?}");
    assert!(a.meshes[0].normals.iter().all(|&n| close(n, Vec3::Z, 1e-6)));
    // No material: one default material appended.
    assert_eq!(a.materials.len(), 1);
    assert_eq!(a.meshes[0].material_ids, vec![0]);
}

#[test]
fn mirrored_node_keeps_front_faces_and_instances_repeat() {
    let g = triangle();
    let doc = document(
        &g,
        r#""scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "plain", "mesh": 0},
            {"name": "mirror", "scale": [-1, 1, 1], "mesh": 0}
        ]"#,
    );
    let a = load(&write("mirror", "m.gltf", doc.as_bytes())).unwrap();
    // The mesh is instanced by both nodes: emitted twice.
    assert_eq!(a.meshes.len(), 2);
    let m = &a.meshes[1];
    assert!(close(m.positions[1], Vec3::new(-1.0, 0.0, 0.0), 0.0));
    let [p0, p1, p2] = m.triangle_positions(0);
    let face = (p1 - p0).cross(p2 - p0).normalize();
    // The mirror maps the +Z normal to +Z and flips the winding, so the
    // geometric face still agrees with the shading normal.
    assert!(close(m.normals[0], Vec3::Z, 1e-6));
    assert!(face.dot(m.normals[0]) > 0.99, "{face}");
    assert_eq!(m.triangles[0], [0, 2, 1]);
    assert_eq!(a.meshes[0].triangles[0], [0, 1, 2]);
}

#[test]
fn missing_bin_names_file_and_uri() {
    let doc = r#"{"asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36, "uri": "missing.bin"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
            "min": [0, 0, 0], "max": [1, 1, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}"#;
    let p = write("missing", "needs_bin.gltf", doc.as_bytes());
    let e = load(&p).unwrap_err().to_string();
    assert!(
        e.contains("needs_bin.gltf") && e.contains("`missing.bin`"),
        "{e}"
    );
    assert!(e.contains("buffer 0") && e.contains("cannot read"), "{e}");
}

#[test]
fn missing_image_names_file_and_uri() {
    let g = triangle();
    let doc = document(
        &g,
        r#""nodes": [{"mesh": 0}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "gone%20away.png"}]"#,
    );
    let p = write("noimage", "img.gltf", doc.as_bytes());
    let e = load(&p).unwrap_err().to_string();
    assert!(
        e.contains("img.gltf") && e.contains("`gone%20away.png`"),
        "{e}"
    );
    assert!(e.contains("gone away.png"), "percent-decoded path: {e}");
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

#[test]
fn glb_loads_and_truncated_glb_is_an_error() {
    let g = triangle();
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "buffers": [{{"byteLength": {}}}], {},
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 2}}]}}],
        "nodes": [{{"mesh": 0}}]}}"#,
        g.bin.len(),
        g.json
    );
    let bytes = glb(&json, &g.bin);
    let a = load(&write("glb", "ok.glb", &bytes)).unwrap();
    assert_eq!(a.triangle_count(), 1);
    // No scene: root nodes are used; normals computed.
    assert!(close(a.meshes[0].normals[0], Vec3::Z, 1e-6));

    for cut in [5, 12, 30, bytes.len() - 10] {
        let p = write("glb", &format!("cut{cut}.glb"), &bytes[..cut]);
        let e = load(&p).unwrap_err().to_string();
        assert!(e.contains(&format!("cut{cut}.glb")), "{e}");
    }
    let e = load(&write("glb", "cut30.glb", &bytes[..30]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("truncated"), "{e}");
    // A header claiming fewer bytes than the header itself.
    let mut bad = bytes.clone();
    bad[8..12].copy_from_slice(&4u32.to_le_bytes());
    let e = load(&write("glb", "short.glb", &bad))
        .unwrap_err()
        .to_string();
    assert!(e.contains("GLB header"), "{e}");
    // BIN chunk missing although the buffer refers to it.
    let e = load(&write("glb", "nobin.glb", &glb(&json, &[])[..]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nobin.glb") && e.contains("buffer 0"), "{e}");
}

#[test]
fn index_out_of_range_names_the_primitive() {
    let g = geometry(
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[[0.0, 0.0, 1.0]; 3],
        &[0, 1, 7],
    );
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#);
    let e = load(&write("oob", "oob.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("oob.gltf") && e.contains("mesh `tri` primitive 0"),
        "{e}"
    );
    assert!(e.contains("face 0") && e.contains("7"), "{e}");
}

#[test]
fn malformed_accessors_are_errors() {
    let g = triangle();
    // An accessor index that does not exist: the gltf crate's validation.
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#).replace(r#""NORMAL": 1"#, r#""NORMAL": 9"#);
    let e = load(&write("acc", "idx.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("idx.gltf") && e.contains("NORMAL"), "{e}");
    // A count that overruns its bufferView.
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#).replacen(
        r#""count": 3, "type": "VEC3""#,
        r#""count": 300, "type": "VEC3""#,
        1,
    );
    let e = load(&write("acc", "count.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("count.gltf") && e.contains("POSITION accessor 0"),
        "{e}"
    );
    assert!(e.contains("overrun"), "{e}");
    // A bufferView past the end of its buffer.
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#).replacen(
        r#""byteOffset": 0, "byteLength": 36"#,
        r#""byteOffset": 4000, "byteLength": 36"#,
        1,
    );
    let e = load(&write("acc", "view.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("outside buffer 0"), "{e}");
    // Wrong accessor type for POSITION.
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#).replacen(
        r#""count": 3, "type": "VEC3""#,
        r#""count": 3, "type": "VEC2""#,
        1,
    );
    let e = load(&write("acc", "type.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected Vec3"), "{e}");
    // POSITION without the required min/max: loaded, with a warning.
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#)
        .replacen(r#""min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]"#, "", 1)
        .replacen(
            r#""VEC3",
              }"#,
            r#""VEC3"}"#,
            1,
        );
    let a = load(&write("acc", "nominmax.gltf", doc.as_bytes()))
        .unwrap_or_else(|e| panic!("{e}\n{doc}"));
    assert_eq!(a.triangle_count(), 1);
    assert!(
        a.warnings.iter().any(|w| w.contains("min/max")),
        "{:?}",
        a.warnings
    );
    // A node light without the root's light list: an error, not a panic.
    let doc = document(
        &g,
        r#""nodes": [{"mesh": 0, "extensions": {"KHR_lights_punctual": {"light": 0}}}]"#,
    );
    let e = load(&write("acc", "nolight.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nolight.gltf") && e.contains("light"), "{e}");
    // Bad JSON.
    let e = load(&write("acc", "bad.gltf", b"{\"asset\": "))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.gltf"), "{e}");
    // NaN positions (binary data can hold them).
    let g = geometry(
        &[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[[0.0, 0.0, 1.0]; 3],
        &[0, 1, 2],
    );
    let doc = document(&g, r#""nodes": [{"mesh": 0}]"#);
    let e = load(&write("acc", "nan.gltf", doc.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 1") && e.contains("not finite"), "{e}");
    // A node that is its own ancestor: a warning, not a hang.
    let doc = document(
        &triangle(),
        r#""nodes": [{"mesh": 0, "children": [1]}, {"children": [0]}], "scenes": [{"nodes": [0]}]"#,
    );
    let a = load(&write("acc", "cycle.gltf", doc.as_bytes())).unwrap();
    assert_eq!(a.meshes.len(), 1);
    assert!(
        a.warnings.iter().any(|w| w.contains("more than once")),
        "{:?}",
        a.warnings
    );
}

#[test]
fn camera_node_and_materials() {
    let g = triangle();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    // Camera at (0,1,5) turned 90° about +Y: it looks down world −X.
    let doc = document(
        &g,
        &format!(
            r#""nodes": [
                {{"mesh": 0}},
                {{"name": "eye", "camera": 0, "translation": [0, 1, 5], "rotation": [0, {h}, 0, {h}], "scale": [3, 3, 3]}},
                {{"camera": 1}}
            ],
            "cameras": [
                {{"type": "perspective", "perspective": {{"yfov": 0.8, "znear": 0.1, "zfar": 100, "aspectRatio": 1.5}}}},
                {{"type": "orthographic", "orthographic": {{"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}}}
            ],
            "materials": [{{"name": "glow", "emissiveFactor": [1, 0.5, 0],
                "extensions": {{"KHR_materials_emissive_strength": {{"emissiveStrength": 4}}}},
                "pbrMetallicRoughness": {{"baseColorFactor": [0.2, 0.4, 0.6, 1]}}, "doubleSided": true}}],
            "extensionsUsed": ["KHR_materials_emissive_strength"]"#
        ),
    )
    .replace(r#""indices": 2}"#, r#""indices": 2, "material": 0}"#);
    let a = load(&write("camera", "cam.gltf", doc.as_bytes())).unwrap();
    assert_eq!(a.cameras.len(), 1, "{:?}", a.warnings);
    let c = &a.cameras[0];
    assert_eq!(c.name, "eye");
    assert!(close(c.position, Vec3::new(0.0, 1.0, 5.0), 1e-6));
    assert!(close(c.forward(), Vec3::NEG_X, 1e-6), "{}", c.forward());
    assert!(c.rotation.is_normalized());
    assert!(
        c.rotation
            .angle_between(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2))
            < 1e-3
    );
    assert_eq!(
        (c.yfov, c.aspect_ratio, c.znear, c.zfar),
        (0.8, Some(1.5), 0.1, Some(100.0))
    );
    assert!(
        a.warnings.iter().any(|w| w.contains("orthographic")),
        "{:?}",
        a.warnings
    );
    let m = &a.materials[0];
    assert_eq!(a.materials.len(), 1);
    assert_eq!(m.name, "glow");
    assert!(close(m.emission, Vec3::new(4.0, 2.0, 0.0), 1e-6));
    assert!(close(m.base_color, Vec3::new(0.2, 0.4, 0.6), 1e-6));
    assert!(m.double_sided && m.is_emissive());
    assert_eq!(a.meshes[0].material_ids, vec![0]);
}

#[test]
fn strips_points_and_directional_lights() {
    // Four vertices as a strip: two triangles; the same as points: skipped.
    let g = geometry(
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        &[[0.0, 0.0, 1.0]; 4],
        &[0, 1, 2, 3],
    );
    let doc = document(
        &g,
        r#""nodes": [{"mesh": 0}, {"mesh": 1}, {"rotation": [-0.5, 0.5, 0.5, 0.5], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"translation": [1, 2, 3], "extensions": {"KHR_lights_punctual": {"light": 1}}}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 3, "color": [1, 0.9, 0.8]},
            {"type": "spot", "spot": {}}]}}"#,
    )
    .replace(
        r#""indices": 2}]}]"#,
        r#""indices": 2, "mode": 5}]}, {"name": "dots", "primitives": [{"attributes": {"POSITION": 0}, "mode": 0}]}]"#,
    );
    let a = load(&write("strip", "strip.gltf", doc.as_bytes())).unwrap();
    assert_eq!(a.meshes.len(), 1);
    assert_eq!(a.meshes[0].triangles, vec![[0, 1, 2], [1, 3, 2]]);
    // Both strip triangles face +Z.
    for t in 0..2 {
        let [p0, p1, p2] = a.meshes[0].triangle_positions(t);
        assert!((p1 - p0).cross(p2 - p0).z > 0.0);
    }
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("dots") && w.contains("Points")),
        "{:?}",
        a.warnings
    );
    assert_eq!(a.lights.len(), 2);
    let l = &a.lights[0];
    assert_eq!(l.kind, LightKind::Directional);
    assert_eq!(l.intensity, 3.0);
    // q = (−½, ½, ½, ½): a rotation by 120° about (−1,1,1)/√3, which maps
    // x → −z, y → −x, z → y; so −Z → −Y.
    assert!(close(l.direction, Vec3::NEG_Y, 1e-6), "{}", l.direction);
    // A spot without angles gets the specification's defaults, 0 and π/4,
    // and the defaults for colour and intensity (white, 1 cd).
    let spot = &a.lights[1];
    assert_eq!(
        spot.kind,
        LightKind::Spot {
            inner_cone_angle: 0.0,
            outer_cone_angle: std::f32::consts::FRAC_PI_4
        }
    );
    assert_eq!((spot.color, spot.intensity), (Vec3::ONE, 1.0));
    assert_eq!(spot.position, Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(spot.direction, Vec3::NEG_Z);
}

#[test]
fn embedded_image_decoded_once_per_colour_space() {
    // A 1×1 RGBA PNG as a data: URI, used by two materials' base colour and
    // emission (sRGB: one texture) and as a normal map (linear: a second).
    const PNG: &str = "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg==";
    let g = triangle();
    let doc = document(
        &g,
        &format!(
            r#""nodes": [{{"mesh": 0}}],
            "materials": [
                {{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}, "emissiveTexture": {{"index": 1, "texCoord": 1}}}},
                {{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 1}}}}, "normalTexture": {{"index": 0, "scale": 0.5}}}}
            ],
            "textures": [{{"source": 0}}, {{"source": 0}}],
            "images": [{{"uri": "data:image/png;base64,{PNG}"}}]"#
        ),
    );
    let a = load(&write("embedded", "e.gltf", doc.as_bytes())).unwrap();
    assert_eq!(a.textures.len(), 2);
    let [m0, m1] = [&a.materials[0], &a.materials[1]];
    let srgb = m0.base_color_texture.unwrap();
    assert_eq!(m0.emission_texture, Some(srgb));
    assert_eq!(m1.base_color_texture, Some(srgb));
    let nm = m1.normal_map.unwrap();
    assert_ne!(nm.texture, srgb);
    assert_eq!(nm.scale, 0.5);
    assert_eq!(a.textures[srgb].color_space, ColorSpace::Srgb);
    assert_eq!(a.textures[nm.texture].color_space, ColorSpace::Linear);
    assert_eq!((a.textures[srgb].width, a.textures[srgb].height), (1, 1));
    assert!(a.textures[srgb].source.as_os_str().is_empty());
    assert!(
        a.warnings.iter().any(|w| w.contains("TEXCOORD_1")),
        "{:?}",
        a.warnings
    );
    // The mesh has no material: it gets the default, appended after the two.
    assert_eq!(a.materials.len(), 3);
    assert_eq!(a.meshes[0].material_ids, vec![2]);
}

/// Generated tangents agree with the tangents a glTF file supplies
/// (Khronos NormalTangentMirrorTest, from the shared assets; skipped
/// without them): same direction and the same handedness.
#[test]
fn generated_tangents_have_the_handedness_of_gltf_files() {
    let Some(path) = asset("NormalTangentMirrorTest/NormalTangentMirrorTest.gltf") else {
        return;
    };
    let scene = ivg_scene::load(&path).unwrap();
    let mesh = &scene.objects[0].mesh;
    let file = mesh.tangents.as_ref().expect("the file has tangents");
    let ours = ivg_scene::scene::tangents_from_uvs(mesh);
    let (mut same_w, mut aligned, mut n) = (0, 0, 0);
    for (a, b) in file.iter().zip(&ours) {
        n += 1;
        same_w += usize::from(a.w == b.w);
        aligned += usize::from(a.truncate().dot(b.truncate()) > 0.9);
    }
    eprintln!("{n} vertices: handedness agrees at {same_w}, direction at {aligned}");
    assert!(same_w as f64 > 0.98 * n as f64, "{same_w} of {n}");
    assert!(aligned as f64 > 0.95 * n as f64, "{aligned} of {n}");
}
