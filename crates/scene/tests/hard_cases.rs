//! Hard cases of the scene loaders, one test per case, each stating its
//! invariant. Hostile inputs are generated here, small, in a temporary folder.
//!
//! Memory cases run in a child process (this test binary again, one
//! `#[ignore]`d test selected by name) under `IVG_MEMORY_LIMIT = 128 MiB`, so
//! that the peak resident memory (`VmHWM` of `/proc/self/status`) is the
//! child's alone: the invariant is "refused with an error naming the file,
//! and the peak stayed under the budget".

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ivg_testdata::fresh_temp_dir;
use std::io::Write;
use std::path::Path;

use ivg_testdata::child::{is_child, report};

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// A binary PLY quad (4 vertices, 1 face) with optional normals per vertex.
fn quad_ply(normals: Option<[[f32; 3]; 4]>) -> Vec<u8> {
    let mut out = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\n\
property float x\nproperty float y\nproperty float z\n"
        .to_vec();
    if normals.is_some() {
        out.extend_from_slice(b"property float nx\nproperty float ny\nproperty float nz\n");
    }
    out.extend_from_slice(b"element face 1\nproperty list uchar int vertex_indices\nend_header\n");
    let p = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    for (i, v) in p.iter().enumerate() {
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
        if let Some(n) = normals {
            for x in n[i] {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    out.push(4);
    for i in [0i32, 3, 2, 1] {
        out.extend_from_slice(&i.to_le_bytes());
    }
    out
}

fn load_err(path: &Path) -> String {
    match ivg_scene::load(path) {
        Ok(_) => panic!("{} loaded, expected an error", path.display()),
        Err(e) => e.to_string(),
    }
}

/// Parent side of a memory case ([`ivg_testdata::child`]): the child's error
/// names `file` and the memory limit, and its peak stayed under the budget.
fn assert_refused_under_budget(child: &str, file: &str) {
    ivg_testdata::child::assert_refused_under_budget(child, &[file], ivg_scene::budget::LIMIT_ENV);
}

// ------------------------------------------------------------- bombs (memory)

/// A 160 KB `.ply.gz` whose body inflates to 48 MB (294:1) of declared
/// vertices (4 M vertices, ~144 MB once loaded: within deflate's 1032:1, so
/// only the budget can refuse it) is refused from its header's counts
/// before the body is read, and the process peaks under the budget.
#[test]
fn gzip_bomb_is_refused_under_budget() {
    assert_refused_under_budget("child_gzip_bomb", "bomb.ply.gz");
}

#[test]
#[ignore = "run by gzip_bomb_is_refused_under_budget in a child process"]
fn child_gzip_bomb() {
    if !is_child() {
        return;
    }
    let n = 4_000_000u64;
    let header = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {n}\n\
property float x\nproperty float y\nproperty float z\nend_header\n"
    );
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(header.as_bytes()).unwrap();
    // Vertices on a small lattice: compressible, but not 1032:1.
    let mut block = Vec::with_capacity(12 << 16);
    for i in 0..1u32 << 16 {
        for c in [i % 8, i % 4, i % 2] {
            block.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    for _ in 0..n >> 16 {
        e.write_all(&block).unwrap();
    }
    let bytes = e.finish().unwrap();
    println!("bomb: {} bytes compressed", bytes.len());
    let path = fresh_temp_dir("gzip-bomb").join("bomb.ply.gz");
    std::fs::write(&path, &bytes).unwrap();
    drop(bytes);
    report(&load_err(&path));
}

/// A glTF whose one small mesh (1 000 vertices) is placed by 20 000 nodes is
/// refused once the instanced copies exceed the budget, and the process
/// peaks under it (the copies are counted before they are made).
#[test]
fn gltf_instancing_bomb_is_refused_under_budget() {
    assert_refused_under_budget("child_gltf_instancing", "instances.gltf");
}

#[test]
#[ignore = "run by gltf_instancing_bomb_is_refused_under_budget in a child process"]
fn child_gltf_instancing() {
    if !is_child() {
        return;
    }
    let n = 1000usize;
    let mut bin = Vec::new();
    for i in 0..n {
        let a = i as f32 * 0.001;
        for x in [a.cos(), a.sin(), a] {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let dir = fresh_temp_dir("gltf-instancing");
    std::fs::write(dir.join("mesh.bin"), &bin).unwrap();
    let nodes: Vec<String> = (0..20_000)
        .map(|i| format!(r#"{{"mesh":0,"translation":[{i},0,0]}}"#))
        .collect();
    let roots: Vec<String> = (0..20_000).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{}]}}],
"nodes":[{}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":[-1,-1,0],"max":[1,1,1]}}],
"bufferViews":[{{"buffer":0,"byteLength":{len}}}],
"buffers":[{{"uri":"mesh.bin","byteLength":{len}}}]}}"#,
        roots.join(","),
        nodes.join(","),
        len = bin.len()
    );
    let path = dir.join("instances.gltf");
    std::fs::write(&path, json).unwrap();
    report(&load_err(&path));
}

/// A PNG of a few hundred bytes whose header says 20000×20000 pixels is
/// refused from its declared dimensions (no pixel decoded), with an error
/// naming the material file, the texture and the memory limit.
#[test]
fn png_dimension_bomb_is_refused_under_budget() {
    assert_refused_under_budget("child_png_bomb", "big.png");
}

/// A PNG chunk: length, type, data, CRC-32 of type and data.
fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let mut crc = flate2::Crc::new();
    crc.update(kind);
    crc.update(data);
    out.extend_from_slice(&crc.sum().to_be_bytes());
    out
}

#[test]
#[ignore = "run by png_dimension_bomb_is_refused_under_budget in a child process"]
fn child_png_bomb() {
    if !is_child() {
        return;
    }
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&20_000u32.to_be_bytes());
    ihdr.extend_from_slice(&20_000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(png_chunk(b"IHDR", &ihdr));
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(&[0u8; 4096]).unwrap();
    png.extend(png_chunk(b"IDAT", &z.finish().unwrap()));
    png.extend(png_chunk(b"IEND", &[]));
    let dir = fresh_temp_dir("png-bomb");
    std::fs::write(dir.join("big.png"), &png).unwrap();
    std::fs::write(dir.join("m.mtl"), "newmtl m\nKd 1 1 1\nmap_Kd big.png\n").unwrap();
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nusemtl m\nf 1/1 3/3 2/2\n",
    )
    .unwrap();
    report(&load_err(&dir.join("quad.obj")));
}

/// A scene file of legal procedural statues whose sum exceeds the budget
/// (each 20 M triangles is allowed alone) is refused at the first statue
/// that does not fit, naming the scene file, line and key.
#[test]
fn procedural_shapes_over_budget_are_refused() {
    assert_refused_under_budget("child_statues", "statues.toml");
}

#[test]
#[ignore = "run by procedural_shapes_over_budget_are_refused in a child process"]
fn child_statues() {
    if !is_child() {
        return;
    }
    let dir = fresh_temp_dir("statues");
    let one = "[[object]]\nshape = { kind = \"statue\", triangles = 20000000 }\n";
    std::fs::write(dir.join("statues.toml"), one.repeat(8)).unwrap();
    let e = load_err(&dir.join("statues.toml"));
    assert!(e.contains("object[0].shape.triangles"), "{e}");
    report(&e);
}

// ------------------------------------------------------------- corruption

/// Every single-bit flip in a `.ply.gz` after its 10-byte gzip header (the
/// deflate data, the CRC-32, the length) is an error, never good-looking
/// geometry: the CRC and length trailers are verified.
#[test]
fn bit_flip_in_ply_gz_is_an_error() {
    let good = gzip(&quad_ply(None));
    let dir = fresh_temp_dir("bit-flip");
    let path = dir.join("quad.ply.gz");
    std::fs::write(&path, &good).unwrap();
    ivg_scene::load(&path).expect("the intact file loads");
    for byte in 10..good.len() {
        for bit in [0x01u8, 0x10, 0x80] {
            let mut bad = good.clone();
            bad[byte] ^= bit;
            std::fs::write(&path, &bad).unwrap();
            let e = load_err(&path);
            assert!(e.contains("quad.ply.gz"), "byte {byte}: {e}");
        }
    }
}

/// A `.ply.gz` cut short by one byte (its length trailer incomplete) is an error.
#[test]
fn truncated_ply_gz_is_an_error() {
    let good = gzip(&quad_ply(None));
    let path = fresh_temp_dir("truncated").join("quad.ply.gz");
    std::fs::write(&path, &good[..good.len() - 1]).unwrap();
    let e = load_err(&path);
    assert!(e.contains("quad.ply.gz"), "{e}");
}

// ------------------------------------------------------------- special files

/// `/dev/zero` (or a directory) given as a mesh, a scene file, a glTF
/// buffer, an MTL texture or a scene file's object is refused at once with
/// an error naming it, instead of being read until memory runs out.
#[test]
fn special_files_are_refused() {
    let dir = fresh_temp_dir("special");
    let link = |name: &str| {
        let p = dir.join(name);
        std::os::unix::fs::symlink("/dev/zero", &p).unwrap();
        p
    };
    for name in [
        "zero.ply",
        "zero.ply.gz",
        "zero.obj",
        "zero.gltf",
        "zero.toml",
    ] {
        let e = load_err(&link(name));
        assert!(
            e.contains(name) && e.contains("not a regular file"),
            "{name}: {e}"
        );
    }
    std::fs::create_dir(dir.join("folder.ply")).unwrap();
    let e = load_err(&dir.join("folder.ply"));
    assert!(e.contains("folder.ply") && e.contains("directory"), "{e}");

    // A glTF buffer that is a device.
    link("buffer.bin");
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"buffer.bin","byteLength":12}]}"#;
    std::fs::write(dir.join("buffer.gltf"), json).unwrap();
    let e = load_err(&dir.join("buffer.gltf"));
    assert!(
        e.contains("buffer.bin") && e.contains("not a regular file"),
        "{e}"
    );

    // An MTL texture that is a device.
    link("tex.png");
    std::fs::write(dir.join("t.mtl"), "newmtl t\nmap_Kd tex.png\n").unwrap();
    std::fs::write(
        dir.join("t.obj"),
        "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 0 1\nvt 0 0\nusemtl t\nf 1/1 2/1 3/1\n",
    )
    .unwrap();
    let e = load_err(&dir.join("t.obj"));
    assert!(
        e.contains("tex.png") && e.contains("not a regular file"),
        "{e}"
    );

    // A scene file placing a device.
    std::fs::write(dir.join("scene.toml"), "[[object]]\npath = \"zero.ply\"\n").unwrap();
    let e = load_err(&dir.join("scene.toml"));
    assert!(
        e.contains("scene.toml") && e.contains("zero.ply") && e.contains("not a regular file"),
        "{e}"
    );
}

// ------------------------------------------------------------- overflow

/// A vertex at 3·10³⁸ (finite in f32, but its squared distances are not) is
/// refused at load with the vertex named, never inf/NaN bounds.
#[test]
fn coordinates_near_f32_limit_are_refused() {
    let dir = fresh_temp_dir("huge-coordinate");
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
0 0 0\n3e38 0 0\n0 0 1\n3 0 1 2\n";
    let path = dir.join("huge.ply");
    std::fs::write(&path, ply).unwrap();
    let e = load_err(&path);
    assert!(
        e.contains("huge.ply") && e.contains("vertex") && e.contains("beyond"),
        "{e}"
    );
}

/// A scene-file `scale` or `fit_height` that overflows f32 after the
/// transform is an error naming the scene file and the object, never a
/// scene with infinite bounds.
#[test]
fn overflowing_placement_is_refused() {
    let dir = fresh_temp_dir("overflow-placement");
    std::fs::write(dir.join("quad.ply"), quad_ply(None)).unwrap();
    let cases = [
        "scale = 1e37",
        "scale = [1e20, 1e20, 1e20]",
        "fit_height = 3e38\nscale = [1.0, 1e-30, 1.0]",
    ];
    for case in cases {
        let toml =
            format!("[[object]]\npath = \"quad.ply\"\nrotate_deg = [45.0, 0.0, 0.0]\n{case}\n");
        std::fs::write(dir.join("s.toml"), &toml).unwrap();
        let e = match ivg_scene::load(&dir.join("s.toml")) {
            Ok(s) => {
                let b = s.bounds();
                panic!("{case}: loaded with bounds {:?} .. {:?}", b.min, b.max);
            }
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains("s.toml") && e.contains("object[0]"),
            "{case}: {e}"
        );
    }
}

// ------------------------------------------------------------- normals

/// Zero-length and NaN normals in a file are repaired (replaced by the
/// face-weighted normal) with a warning that counts them; every normal of
/// the loaded mesh is a finite unit vector.
#[test]
fn zero_and_nan_normals_are_repaired_with_a_warning() {
    let dir = fresh_temp_dir("normals");
    let n = [
        [0.0, 0.0, 0.0],
        [f32::NAN, 0.0, 1.0],
        [0.0, f32::INFINITY, 0.0],
        [0.0, 2.0, 0.0],
    ];
    let path = dir.join("normals.ply");
    std::fs::write(&path, quad_ply(Some(n))).unwrap();
    let scene = ivg_scene::load(&path).unwrap();
    let mesh = &scene.objects[0].mesh;
    for v in &mesh.normals {
        assert!(v.is_finite() && (v.length() - 1.0).abs() < 1e-5, "{v}");
    }
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("normals.ply") && w.contains("replaced 3")),
        "{:?}",
        scene.warnings
    );
}

// ------------------------------------------------------------- fuzz finds

/// Found by `tests/fuzz.rs`: a glTF primitive whose POSITION names an
/// accessor that does not exist made the gltf crate's validation panic; it
/// is an error naming the file.
#[test]
fn gltf_dangling_position_accessor_is_an_error() {
    let dir = fresh_temp_dir("dangling-accessor");
    let json =
        r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let path = dir.join("dangling.gltf");
    std::fs::write(&path, json).unwrap();
    let e = load_err(&path);
    assert!(
        e.contains("dangling.gltf") && e.contains("glTF document"),
        "{e}"
    );
}

// ------------------------------------------------------------- survey coordinates

/// A survey position (UTM-like metres) where f32 spacing is 0.03 m in x and
/// 0.5 m in z: anything summed or stored there in f32 moves visibly.
const SURVEY: [f64; 3] = [512_345.678, 250.0, 4_123_456.789];

/// A binary PLY with `double` coordinates (how georeferenced scans come).
fn double_ply(points: &[glam::DVec3], faces: &[[u32; 3]]) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\n\
property double x\nproperty double y\nproperty double z\n\
element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        points.len(),
        faces.len()
    )
    .into_bytes();
    for p in points {
        for x in p.to_array() {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in faces {
        out.push(3);
        for &i in f {
            out.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    out
}

/// A 2 m × 1.5 m quad (facing +y) with its first corner at `corner`.
fn survey_quad(corner: glam::DVec3) -> Vec<u8> {
    let d = |x, z| corner + glam::DVec3::new(x, 0.0, z);
    double_ply(
        &[d(0.0, 0.0), d(2.0, 0.0), d(2.0, 1.5), d(0.0, 1.5)],
        &[[0, 3, 2], [0, 2, 1]],
    )
}

/// The f64 world position of vertex `v` of object `o`.
fn world_vertex(scene: &ivg_scene::Scene, o: usize, v: usize) -> glam::DVec3 {
    let m = &scene.objects[o].mesh;
    scene.origin + m.origin + m.positions[v].as_dvec3()
}

/// Positions a scene file gives in survey coordinates come back as given:
/// the spot's world position (scene origin + f32 relative, summed in f64)
/// is the file's to 10⁻⁶ m, its direction points at its target, `ivg info`
/// prints x = 512344.478 as 512344.478 (f32 would show 512344.469), and every
/// f32 position the engine works with is small (relative to the origin).
#[test]
fn survey_positions_come_back_as_the_file_gave_them() {
    let [x, y, z] = SURVEY;
    let text = format!(
        r#"
[camera]
position = [{cx}, {cy}, {cz}]
target = [{x}, {y}, {z}]
[[object]]
name = "floor"
shape = {{ kind = "quad", size = [4.0, 4.0] }}
translate = [{x}, {y}, {z}]
[[light]]
name = "spot"
kind = "spot"
position = [512344.478, {ly}, 4123456.0]
target = [{x}, {y}, {z}]
intensity = 10.0
"#,
        cx = x + 3.0,
        cy = y + 2.0,
        cz = z + 3.0,
        ly = y + 1.5,
    );
    let scene = ivg_scene::scene_file::parse(Path::new("survey.toml"), &text).unwrap();
    assert_eq!(
        scene.origin,
        glam::DVec3::new(512_346.0, 250.0, 4_123_457.0)
    );
    let spot = &scene.lights[0];
    let given = glam::DVec3::new(512_344.478, y + 1.5, 4_123_456.0);
    let world = scene.to_world(spot.position);
    assert!((world - given).abs().max_element() < 1e-6, "{world}");
    let aim = (glam::DVec3::from(SURVEY) - given).normalize().as_vec3();
    assert!(spot.direction.dot(aim) > 1.0 - 1e-6, "{}", spot.direction);
    let eye = scene.to_world(scene.cameras[0].position);
    assert!((eye - glam::DVec3::new(x + 3.0, y + 2.0, z + 3.0)).length() < 1e-6);
    let floor_corner = world_vertex(&scene, 0, 0);
    assert!((floor_corner - glam::DVec3::new(x - 2.0, y, z - 2.0)).length() < 1e-6);
    assert!(scene.bounds().max.abs().max_element() < 10.0);
    assert!(spot.position.abs().max_element() < 10.0);
    let info = ivg_scene::summary::describe(&scene);
    assert!(
        info.contains("spot at (512344.478, 251.500, 4123456.000)"),
        "{info}"
    );
    assert!(
        info.contains("scene origin (512346.000, 250.000, 4123457.000)")
            && info.contains("bounds (512343.678, 250.000, 4123454.789)"),
        "{info}"
    );
}

/// Two scans of one survey (double-precision PLYs 7.9 m apart at survey
/// coordinates) keep their relative placement to 10⁻⁶ m, whether the scene
/// file leaves them where they are or moves both by the same `translate`
/// (the transform applies to the survey frame; no offset is dropped), and
/// the scene's f64 bounds are the files' to 10⁻⁶ m.
#[test]
fn scans_of_one_survey_keep_their_relative_placement() {
    let dir = fresh_temp_dir("survey-scans");
    let a = glam::DVec3::new(512_000.25, 100.0, 4_123_000.5);
    let offset = glam::DVec3::new(3.125, 0.5, -7.25);
    std::fs::write(dir.join("a.ply"), survey_quad(a)).unwrap();
    std::fs::write(dir.join("b.ply"), survey_quad(a + offset)).unwrap();
    for (placement, shift) in [
        ("", glam::DVec3::ZERO),
        (
            "translate = [10.0, 0.0, -5.0]",
            glam::DVec3::new(10.0, 0.0, -5.0),
        ),
    ] {
        let text = format!(
            "[[object]]\npath = \"a.ply\"\n{placement}\n[[object]]\npath = \"b.ply\"\n{placement}\n"
        );
        let path = dir.join("scans.toml");
        std::fs::write(&path, text).unwrap();
        let scene = ivg_scene::load(&path).unwrap();
        assert!(
            !scene.warnings.iter().any(|w| w.contains("dropped")),
            "{:?}",
            scene.warnings
        );
        assert!(scene.origin.length() > 1e6, "{}", scene.origin);
        let (wa, wb) = (world_vertex(&scene, 0, 0), world_vertex(&scene, 1, 0));
        assert!((wa - (a + shift)).length() < 1e-6, "{placement}: {wa}");
        assert!(
            (wb - wa - offset).length() < 1e-6,
            "{placement}: {}",
            wb - wa
        );
        let (lo, hi) = scene.world_bounds().unwrap();
        let want_hi = a + offset.max(glam::DVec3::ZERO) + glam::DVec3::new(2.0, 0.0, 1.5) + shift;
        let want_lo = a + offset.min(glam::DVec3::ZERO) + shift;
        assert!((lo - want_lo).length() < 1e-6 && (hi - want_hi).length() < 1e-6);
    }
    // One scan alone: the scene's origin is the scan's own recentring origin.
    let scene = ivg_scene::load(&dir.join("a.ply")).unwrap();
    assert_eq!(scene.objects[0].mesh.origin, glam::DVec3::ZERO);
    assert!((world_vertex(&scene, 0, 0) - a).length() < 1e-6);
}
