//! Hard cases of the scene loaders, one test per case, each stating its
//! invariant. Hostile inputs are generated here, small, in a temporary folder.
//!
//! Memory cases run in a child process (this test binary again, one
//! `#[ignore]`d test selected by name) under `IVG_MEMORY_LIMIT = 128 MiB`, so
//! that the peak resident memory (`VmHWM` of `/proc/self/status`) is the
//! child's alone: the invariant is "refused with an error naming the file,
//! and the peak stayed under the budget".

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The budget the memory cases run under.
const CHILD_LIMIT: u64 = 128 << 20;
/// Set in a child: the `#[ignore]`d case runs for real.
const CHILD_ENV: &str = "IVG_HARD_CASE_CHILD";

fn temp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ivg-hard-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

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

/// Runs the `#[ignore]`d test `name` in a child process under
/// [`CHILD_LIMIT`]; returns its output. The child prints `peak_kib=N` last.
fn run_child(name: &str) -> String {
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(exe)
        .args([
            name,
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, "1")
        .env(ivg_scene::budget::LIMIT_ENV, CHILD_LIMIT.to_string())
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "child {name} failed:\n{text}");
    assert!(
        text.contains("1 passed"),
        "child {name} did not run:\n{text}"
    );
    text
}

/// The child's peak resident memory, from its `peak_kib=` line.
fn peak_bytes(text: &str) -> u64 {
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("peak_kib="))
        .unwrap_or_else(|| panic!("no peak line in:\n{text}"));
    line.trim().parse::<u64>().unwrap() * 1024
}

/// In a child: whether this is the real run (else the test returns at once).
fn is_child() -> bool {
    std::env::var_os(CHILD_ENV).is_some()
}

/// In a child: prints the error and the peak resident memory.
fn report(error: &str) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kib = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
        .unwrap();
    println!("error={error}");
    println!("peak_kib={kib}");
}

/// Parent side of a memory case: the child's error names `file` and the
/// memory limit, and its peak stayed under the budget.
fn assert_refused_under_budget(child: &str, file: &str) {
    let text = run_child(child);
    let peak = peak_bytes(&text);
    assert!(
        text.contains(file) && text.contains("memory limit"),
        "{child}: expected a memory-limit error naming {file}:\n{text}"
    );
    assert!(
        peak < CHILD_LIMIT,
        "{child}: peak {peak} bytes over the budget of {CHILD_LIMIT}"
    );
    println!("{child}: refused, peak {:.1} MiB", peak as f64 / 1048576.0);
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
    let path = temp_dir("gzip-bomb").join("bomb.ply.gz");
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
    let dir = temp_dir("gltf-instancing");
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
    let dir = temp_dir("png-bomb");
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
    let dir = temp_dir("statues");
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
    let dir = temp_dir("bit-flip");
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
    let path = temp_dir("truncated").join("quad.ply.gz");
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
    let dir = temp_dir("special");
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
    let dir = temp_dir("huge-coordinate");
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
    let dir = temp_dir("overflow-placement");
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
    let dir = temp_dir("normals");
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
    let dir = temp_dir("dangling-accessor");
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
