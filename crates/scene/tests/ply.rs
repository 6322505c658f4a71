//! PLY loader tests: the real Stanford scans when `../shared/assets` is present
//! (skipped with a message otherwise), and synthetic files written to the
//! temporary directory for every format variant and malformed case.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::{DVec3, Vec2, Vec3};
use ivg_scene::load::ply;
use ivg_scene::material::srgb_to_linear;
use ivg_scene::{Asset, SceneError};

/// A temporary file in a directory of its own; both removed on drop.
struct Temp(PathBuf);

impl Drop for Temp {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
        if let Some(dir) = self.0.parent() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

fn temp(name: &str, bytes: &[u8]) -> Temp {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("ivg-ply-test-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    Temp(path)
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn load(name: &str, bytes: &[u8]) -> Result<Asset, SceneError> {
    let t = temp(name, bytes);
    ply::load(&t.0)
}

/// Loads a file that must fail; returns the message after checking it names
/// the file and `element`.
fn fails(name: &str, bytes: &[u8], element: &str) -> String {
    let e = load(name, bytes).expect_err("malformed file loaded");
    let m = e.to_string();
    assert!(m.contains(name), "message does not name the file: {m}");
    assert!(
        m.contains(element),
        "message does not name `{element}`: {m}"
    );
    m
}

/// [`QUADS`] with `from` replaced by `to` must fail naming `element`, with
/// a message containing `expected`.
fn edited_fails(name: &str, from: &str, to: &str, element: &str, expected: &str) {
    let m = fails(name, QUADS.replace(from, to).as_bytes(), element);
    assert!(m.contains(expected), "{m}");
}

/// An ASCII PLY of `vertices` float xyz vertices and one index element
/// (`faces`: "face 3", "tristrips 1", ...) whose `vertex_indices` list has
/// types `list` ("uchar int"), followed by `body`.
fn ascii_xyz(vertices: usize, faces: &str, list: &str, body: &str) -> String {
    format!(
        "ply\nformat ascii 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\n\
         property float z\nelement {faces}\nproperty list {list} vertex_indices\nend_header\n{body}"
    )
}

/// The triangles and warnings of [`ascii_xyz`] loaded as `name`.
fn load_xyz(
    name: &str,
    vertices: usize,
    faces: &str,
    list: &str,
    body: &str,
) -> (Vec<[u32; 3]>, Vec<String>) {
    let a = load(name, ascii_xyz(vertices, faces, list, body).as_bytes()).unwrap();
    (a.meshes[0].triangles.clone(), a.warnings)
}

/// The PLY format keyword of binary data, big- or little-endian.
fn binary_format(big: bool) -> &'static str {
    if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    }
}

/// Encodes `v` as PLY type `ty` (little- or big-endian).
fn enc(out: &mut Vec<u8>, ty: &str, v: f64, big: bool) {
    macro_rules! put {
        ($t:ty) => {{
            let x = v as $t;
            out.extend_from_slice(&if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            });
        }};
    }
    match ty {
        "char" | "int8" => put!(i8),
        "uchar" | "uint8" => put!(u8),
        "short" | "int16" => put!(i16),
        "ushort" | "uint16" => put!(u16),
        "int" | "int32" => put!(i32),
        "uint" | "uint32" => put!(u32),
        "float" | "float32" => put!(f32),
        "double" | "float64" => put!(f64),
        _ => panic!("bad type {ty}"),
    }
}

const ALL_TYPES: [&str; 16] = [
    "char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8", "int16",
    "uint16", "int32", "uint32", "float32", "float64",
];

// ---------------------------------------------------------------- real scans

/// Loads a real scan: `faces` triangles in the file, of which `zero_area`
/// have collinear corners (exactly, in the file's own decimals) and are
/// dropped by [`ivg_scene::Mesh::finish`] with a warning.
fn real(name: &str, faces: usize, zero_area: usize) {
    let Some(path) = ivg_testdata::asset(&format!("scans/{name}")) else {
        return;
    };
    let start = Instant::now();
    let asset = ply::load(&path).unwrap();
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{name}: {} triangles, {} vertices in {secs:.3} s; warnings {:?}",
        asset.triangle_count(),
        asset.meshes[0].vertex_count(),
        asset.warnings
    );
    assert_eq!(asset.meshes.len(), 1);
    assert_eq!(asset.materials.len(), 1);
    let mesh = &asset.meshes[0];
    assert_eq!(mesh.triangle_count() + zero_area, faces);
    if zero_area > 0 {
        let expected = format!("dropped {zero_area} zero-area triangle(s)");
        assert!(
            asset.warnings.iter().any(|w| w.ends_with(&expected)),
            "{:?}",
            asset.warnings
        );
    }
    assert_eq!(mesh.name, name.split('.').next().unwrap());
    assert_eq!(mesh.normals.len(), mesh.vertex_count());
    // The Stanford scans are in metres around the origin: no recentring.
    assert_eq!(mesh.origin, DVec3::ZERO);
    let size = mesh.bounds().size();
    assert!(
        size.max_element() > 0.1 && size.max_element() < 2000.0,
        "{size}"
    );
}

#[test]
fn dragon_full_ascii_gz() {
    // 871,414 faces; 108 of them are exactly collinear in the file.
    real("dragon_vrip.ply.gz", 871_414, 108);
}

#[test]
fn dragon_res4_ascii_gz() {
    real("dragon_vrip_res4.ply.gz", 11_102, 0);
}

#[test]
fn lucy_binary_le() {
    real("lucy100k.ply", 99_970, 0);
}

// ---------------------------------------------------------------- synthetic, valid

const QUADS: &str = "ply
format ascii 1.0
comment two quads, a triangle and a pentagon
obj_info made by hand
element vertex 9
property float x
property float y
property float z
element face 4
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
2 0 0
2 1 0
3 0 0
3 1 0
2.5 2 0
4 0 1 2 3
4 1 4 5 2
3 4 6 7
5 4 6 7 8 5
";

#[test]
fn ascii_polygons_are_fan_triangulated() {
    let a = load("quads.ply", QUADS.as_bytes()).unwrap();
    let m = &a.meshes[0];
    assert_eq!(m.triangle_count(), 2 + 2 + 1 + 3);
    assert_eq!(m.triangles[0], [0, 1, 2]);
    assert_eq!(m.triangles[1], [0, 2, 3]);
    assert_eq!(&m.triangles[5..], &[[4, 6, 7], [4, 7, 8], [4, 8, 5]]);
    assert_eq!(m.name, "quads");
    assert!(m.colors.is_none() && m.uvs.is_none());
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    // Normals computed (+Z for this planar mesh).
    assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-5));
    assert!(
        (m.surface_area() - 4.0).abs() < 1e-6,
        "{}",
        m.surface_area()
    );
}

#[test]
fn ascii_gz_and_crlf_and_blank_lines() {
    let text = QUADS
        .replace('\n', "\r\n")
        .replace("end_header\r\n", "end_header\r\n\r\n");
    let a = load("quads.ply.gz", &gzip(text.as_bytes())).unwrap();
    assert_eq!(a.meshes[0].triangle_count(), 8);
    assert_eq!(a.meshes[0].name, "quads");
}

/// A unit square in binary with the given endianness, coordinate type, count
/// and index types, and uchar colours.
fn square_binary(big: bool, coord: &str, count: &str, index: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_{}_endian 1.0\nelement vertex 4\nproperty {coord} x\nproperty {coord} y\n\
         property {coord} z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face 1\nproperty list {count} {index} vertex_indices\nend_header\n",
        if big { "big" } else { "little" }
    )
    .into_bytes();
    let verts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    for (i, v) in verts.iter().enumerate() {
        for &c in v {
            enc(&mut out, coord, c, big);
        }
        out.extend_from_slice(&[0, 128, 255 - i as u8]);
    }
    enc(&mut out, count, 4.0, big);
    for i in 0..4 {
        enc(&mut out, index, f64::from(i), big);
    }
    out
}

#[test]
fn binary_big_endian_doubles_uint_indices_uchar_colours() {
    let a = load("be.ply", &square_binary(true, "double", "uchar", "uint")).unwrap();
    let m = &a.meshes[0];
    assert_eq!(
        m.positions,
        vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]
    );
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    let c = m.colors.as_ref().unwrap();
    assert_eq!(c.len(), 4);
    assert_eq!(c[0].x, 0.0);
    assert!((c[0].y - srgb_to_linear(128.0 / 255.0)).abs() < 1e-6);
    assert!((c[0].z - 1.0).abs() < 1e-6);
    assert!((c[3].z - srgb_to_linear(252.0 / 255.0)).abs() < 1e-6);
}

#[test]
fn binary_little_endian_int16_list_counts() {
    for (count, index) in [
        ("int16", "int32"),
        ("short", "ushort"),
        ("uint16", "uint8"),
        ("int", "int"),
    ] {
        let a = load("le16.ply", &square_binary(false, "float", count, index)).unwrap();
        assert_eq!(
            a.meshes[0].triangles,
            vec![[0, 1, 2], [0, 2, 3]],
            "{count} {index}"
        );
    }
}

#[test]
fn every_scalar_type_in_every_format() {
    for ty in ALL_TYPES {
        let header = |format: &str| {
            format!(
                "ply\nformat {format} 1.0\nelement vertex 3\nproperty {ty} x\nproperty {ty} y\n\
                 property {ty} z\nelement face 1\nproperty list {cty} {ity} vertex_indices\nend_header\n",
                cty = if ty.starts_with('f') || ty == "double" {
                    "uchar"
                } else {
                    ty
                },
                ity = if ty.starts_with('f') || ty == "double" {
                    "int"
                } else {
                    ty
                },
            )
        };
        let verts = [[0.0, 0.0, 0.0], [5.0, 0.0, 1.0], [0.0, 7.0, 2.0]];
        let mut ascii = header("ascii");
        for v in verts {
            ascii += &format!("{} {} {}\n", v[0], v[1], v[2]);
        }
        ascii += "3 0 1 2\n";
        let mut files = vec![ascii.into_bytes()];
        for big in [false, true] {
            let mut b = header(binary_format(big)).into_bytes();
            for v in verts {
                for c in v {
                    enc(&mut b, ty, c, big);
                }
            }
            let (cty, ity) = if ty.starts_with('f') || ty == "double" {
                ("uchar", "int")
            } else {
                (ty, ty)
            };
            enc(&mut b, cty, 3.0, big);
            for i in 0..3 {
                enc(&mut b, ity, f64::from(i), big);
            }
            files.push(b);
        }
        for f in files {
            let a = load("types.ply", &f).unwrap_or_else(|e| panic!("{ty}: {e}"));
            let m = &a.meshes[0];
            assert_eq!(m.positions[1], Vec3::new(5.0, 0.0, 1.0), "{ty}");
            assert_eq!(m.positions[2], Vec3::new(0.0, 7.0, 2.0), "{ty}");
            assert_eq!(m.triangles, vec![[0, 1, 2]], "{ty}");
        }
    }
}

const EXTRAS_HEADER: &str = "ply
format FORMAT 1.0
element material 2
property list uchar float weights
property uchar id
element vertex 3
property float confidence
property float x
property list uchar int neighbours
property float y
property float z
property float nx
property float ny
property float nz
property float texture_u
property float texture_v
property float red
property float green
property float blue
property uchar alpha
element face 1
property int flags
property list uchar float texcoord
property list ushort uint vertex_index
property uchar intensity
element camera 1
property float fov
end_header
";

#[test]
fn unknown_elements_and_properties_are_skipped() {
    let ascii = EXTRAS_HEADER.replace("FORMAT", "ascii")
        + "3 0.5 0.25 1 7\n0 9\n\
           0.9 0 2 11 12 0 0 0 0 1 0 0 0.5 1 0 255\n\
           0.8 1 0 0 0 0 0 1 1 0 0 0 0 255\n\
           0.7 0 3 1 2 3 1 0 0 0 1 0 1 1 0 0 255\n\
           42 6 0 0 1 0 0 1 3 0 1 2 200\n\
           1.2\n";
    // The binary file holds the same values, its vertices taken from the ASCII rows.
    let mut bin = EXTRAS_HEADER
        .replace("FORMAT", "binary_little_endian")
        .into_bytes();
    bin.push(3);
    for w in [0.5f32, 0.25, 1.0] {
        bin.extend_from_slice(&w.to_le_bytes());
    }
    bin.push(7);
    bin.extend_from_slice(&[0, 9]);
    for row in ascii
        .lines()
        .skip(EXTRAS_HEADER.lines().count() + 2)
        .take(3)
    {
        let v: Vec<f64> = row.split(' ').map(|t| t.parse().unwrap()).collect();
        let mut k = 0;
        let mut f = |ty: &str| {
            enc(&mut bin, ty, v[k], false);
            k += 1;
            v[k - 1]
        };
        f("float"); // confidence
        f("float"); // x
        let n = f("uchar") as usize;
        for _ in 0..n {
            f("int");
        }
        for _ in 0..10 {
            f("float"); // y z nx ny nz u v r g b
        }
        f("uchar"); // alpha
        assert_eq!(k, v.len());
    }
    enc(&mut bin, "int", 42.0, false);
    bin.push(6);
    for t in [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend_from_slice(&t.to_le_bytes());
    }
    bin.extend_from_slice(&3u16.to_le_bytes());
    for i in 0..3u32 {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    bin.push(200);
    bin.extend_from_slice(&1.2f32.to_le_bytes());

    for (name, bytes) in [("extras.ply", ascii.into_bytes()), ("extras_bin.ply", bin)] {
        let a = load(name, &bytes).unwrap_or_else(|e| panic!("{e}"));
        assert!(a.warnings.is_empty(), "{:?}", a.warnings);
        let m = &a.meshes[0];
        assert_eq!(m.positions, vec![Vec3::ZERO, Vec3::X, Vec3::Y], "{name}");
        assert_eq!(m.triangles, vec![[0, 1, 2]], "{name}");
        assert_eq!(m.normals, vec![Vec3::Z; 3], "{name}");
        // v flipped to glTF's v-down convention.
        let uvs = m.uvs.as_ref().unwrap();
        assert_eq!(
            uvs,
            &vec![
                Vec2::new(0.0, 1.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 0.0)
            ]
        );
        let c = m.colors.as_ref().unwrap();
        assert!(
            (c[0] - Vec3::new(srgb_to_linear(0.5), 1.0, 0.0)).length() < 1e-6,
            "{c:?}"
        );
        assert_eq!(c[2], Vec3::new(1.0, 0.0, 0.0));
    }
}

#[test]
fn survey_coordinates_are_recentred_keeping_millimetres() {
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\n\
         property double z\nelement face 2\nproperty list uchar uint vertex_indices\nend_header\n",
    );
    let base = DVec3::new(1_000_000.0, 2_000_000.0, 150.0);
    let offsets = [
        [0.0, 0.0, 0.0],
        [0.001, 0.0, 0.0],
        [0.001, 0.001, 0.0],
        [0.0, 0.001, 0.0005],
    ];
    for o in offsets {
        let p = base + DVec3::from_array(o);
        text += &format!("{:.4} {:.4} {:.4}\n", p.x, p.y, p.z);
    }
    text += "3 0 1 2\n3 0 2 3\n";
    let a = load("survey.ply", text.as_bytes()).unwrap();
    let m = &a.meshes[0];
    assert_ne!(m.origin, DVec3::ZERO);
    assert!((m.origin - base).length() < 1.0, "{}", m.origin);
    for (p, o) in m.positions.iter().zip(offsets) {
        let world = m.origin + p.as_dvec3();
        assert!(
            (world - base - DVec3::from_array(o)).abs().max_element() < 1e-6,
            "{world}"
        );
    }
    let d = m.positions[1] - m.positions[0];
    assert!((d.x - 0.001).abs() < 1e-7, "{d}");
    assert_eq!(m.triangle_count(), 2);
}

#[test]
fn zero_area_triangles_are_dropped_with_a_warning() {
    let body = "0 0 0\n1 0 0\n2 0 0\n0 1 0\n3 0 1 3\n3 0 1 2\n3 1 1 3\n";
    let (triangles, warnings) = load_xyz("degenerate.ply", 4, "face 3", "uchar int", body);
    assert_eq!(triangles, vec![[0, 1, 3]]);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let w = &warnings[0];
    assert!(
        w.contains("degenerate.ply") && w.contains("2 zero-area"),
        "{w}"
    );
}

#[test]
fn faces_with_fewer_than_three_vertices_are_skipped_with_a_warning() {
    let body = "0 0 0\n1 0 0\n0 1 0\n0\n1 2\n2 0 1\n3 0 1 2\n";
    let (triangles, warnings) = load_xyz("short.ply", 3, "face 4", "uchar int", body);
    assert_eq!(triangles, vec![[0, 1, 2]]);
    let skipped = |w: &String| w.contains("short.ply") && w.contains("skipped 3 face(s)");
    assert!(warnings.iter().any(skipped), "{warnings:?}");
}

#[test]
fn tristrips_are_read() {
    let body = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n5 5 5\n9 0 1 2 3 -1 0 1 2 4\n";
    let (triangles, _) = load_xyz("strips.ply", 5, "tristrips 1", "int int", body);
    assert_eq!(triangles[..3], [[0, 1, 2], [2, 1, 3], [0, 1, 2]]);
}

/// A grid of `n`×`n` quads, big enough that values straddle the loader's
/// buffer refills, written in every format: all must load the same mesh.
#[test]
fn large_grid_agrees_across_formats() {
    let n = 200usize;
    let verts: Vec<[f64; 3]> = (0..=n)
        .flat_map(|j| {
            (0..=n).map(move |i| [i as f64 * 0.013, j as f64 * -0.0071, (i * j) as f64 * 1e-5])
        })
        .collect();
    let quads: Vec<[u32; 4]> = (0..n)
        .flat_map(|j| {
            (0..n).map(move |i| {
                let a = (j * (n + 1) + i) as u32;
                let r = (n + 1) as u32;
                [a, a + 1, a + 1 + r, a + r]
            })
        })
        .collect();
    let header = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\ncomment grid\nelement vertex {}\nproperty double x\n\
             property double y\nproperty double z\nproperty ushort red\nproperty ushort green\n\
             property ushort blue\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
            verts.len(),
            quads.len()
        )
    };
    let mut ascii = header("ascii");
    for v in &verts {
        ascii += &format!("{} {} {} 65535 0 32768\n", v[0], v[1], v[2]);
    }
    for q in &quads {
        ascii += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    let mut files = vec![
        ("grid.ply", ascii.clone().into_bytes()),
        ("grid.ply.gz", gzip(ascii.as_bytes())),
    ];
    for big in [false, true] {
        let mut b = header(binary_format(big)).into_bytes();
        for v in &verts {
            for &c in v {
                enc(&mut b, "double", c, big);
            }
            for c in [65535.0, 0.0, 32768.0] {
                enc(&mut b, "ushort", c, big);
            }
        }
        for q in &quads {
            b.push(4);
            for &i in q {
                enc(&mut b, "uint", f64::from(i), big);
            }
        }
        files.push((if big { "grid_be.ply" } else { "grid_le.ply" }, b.clone()));
        files.push((
            if big {
                "grid_be.ply.gz"
            } else {
                "grid_le.ply.gz"
            },
            gzip(&b),
        ));
    }
    assert!(files[0].1.len() > 1 << 20);
    let meshes: Vec<_> = files
        .iter()
        .map(|(name, bytes)| {
            let a = load(name, bytes).unwrap_or_else(|e| panic!("{e}"));
            assert!(a.warnings.is_empty(), "{name}: {:?}", a.warnings);
            a.meshes.into_iter().next().unwrap()
        })
        .collect();
    assert_eq!(meshes[0].triangle_count(), 2 * n * n);
    assert_eq!(meshes[0].positions[n + 2], Vec3::new(0.013, -0.0071, 1e-5));
    let c = meshes[0].colors.as_ref().unwrap()[0];
    assert!(
        (c - Vec3::new(1.0, 0.0, srgb_to_linear(32768.0 / 65535.0))).length() < 1e-6,
        "{c}"
    );
    for (m, (name, _)) in meshes.iter().zip(&files) {
        assert_eq!(m.positions, meshes[0].positions, "{name}");
        assert_eq!(m.triangles, meshes[0].triangles, "{name}");
        assert_eq!(m.colors, meshes[0].colors, "{name}");
    }
}

#[test]
fn point_clouds_load_without_triangles_and_scenes_refuse_them() {
    let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                property float z\nend_header\n0 0 0\n1 2 3\n";
    let a = load("cloud.ply", text.as_bytes()).unwrap();
    assert_eq!(a.meshes[0].vertex_count(), 2);
    assert_eq!(a.triangle_count(), 0);
    let t = temp("cloud.ply", text.as_bytes());
    let e = ivg_scene::load(&t.0).unwrap_err().to_string();
    assert!(e.contains("cloud.ply") && e.contains("no triangles"), "{e}");
}

#[test]
fn data_after_the_last_element_is_a_warning() {
    let a = load(
        "trailing.ply",
        (QUADS.to_owned() + "\n\n9 9 9\n").as_bytes(),
    )
    .unwrap();
    assert_eq!(a.meshes[0].triangle_count(), 8);
    assert_eq!(a.warnings.len(), 1, "{:?}", a.warnings);
    assert!(
        a.warnings[0].contains("trailing.ply") && a.warnings[0].contains("after the last element")
    );
}

// ---------------------------------------------------------------- malformed

#[test]
fn truncated_binary_body() {
    let full = square_binary(false, "float", "uchar", "int");
    // Cut inside the face list: the header's minimum sizes still fit.
    let m = fails("cut_face.ply", &full[..full.len() - 3], "face 0");
    assert!(
        m.contains("file ends early (header declares 1 faces)"),
        "{m}"
    );
    // Cut inside the vertices: refused from the header, before reading.
    let header_len = full.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let m = fails("cut_vertex.ply", &full[..header_len + 20], "header line 3");
    assert!(m.contains("element `vertex` declares 4 vertices"), "{m}");
    // Compressed, the size is unknown until the stream ends.
    let m = fails(
        "cut_vertex.ply.gz",
        &gzip(&full[..header_len + 20]),
        "vertex 1",
    );
    assert!(
        m.contains("file ends early (header declares 4 vertices)"),
        "{m}"
    );
    // A gzip stream itself cut short.
    let gz = gzip(&full);
    let m = fails("cut_stream.ply.gz", &gz[..gz.len() - 12], "");
    assert!(m.contains("ends early") || m.contains("corrupt"), "{m}");
}

#[test]
fn truncated_ascii() {
    let cut = &QUADS[..QUADS.len() - 8];
    let m = fails("cut.ply", cut.as_bytes(), "face 3");
    assert!(
        m.contains("file ends early (header declares 4 faces)"),
        "{m}"
    );
    let m = fails(
        "cut_vertices.ply",
        &QUADS.as_bytes()[..QUADS.find("2.5 2 0").unwrap()],
        "",
    );
    assert!(m.contains("vertex") && m.contains("9 vertices"), "{m}");
}

/// Each edit in `cases/ply_quads_edits.txt` makes [`QUADS`] malformed.
#[test]
fn malformed_edits_of_quads_fail_naming_the_element() {
    let table = include_str!("cases/ply_quads_edits.txt");
    let mut cases = 0;
    for line in table.lines().filter(|l| !l.starts_with('#')) {
        let fields: Vec<String> = line.split(" | ").map(|f| f.replace("\\n", "\n")).collect();
        let [name, from, to, element, expected] = fields.as_slice() else {
            panic!("not five fields: {line}");
        };
        edited_fails(name, from, to, element, expected);
        cases += 1;
    }
    assert_eq!(cases, 13);
}

#[test]
fn four_billion_vertices_in_a_tiny_file_is_refused_quickly() {
    let header = "ply\nformat FORMAT 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n\
                  property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    for (name, format, gz) in [
        ("huge.ply", "binary_little_endian", false),
        ("huge_ascii.ply", "ascii", false),
        ("huge.ply.gz", "binary_big_endian", true),
        ("huge_ascii.ply.gz", "ascii", true),
    ] {
        let mut bytes = header.replace("FORMAT", format).into_bytes();
        bytes.extend_from_slice(&[0u8; 64]);
        if gz {
            bytes = gzip(&bytes);
        }
        let start = Instant::now();
        let m = fails(name, &bytes, "header line 3");
        assert!(
            start.elapsed().as_secs_f64() < 1.0,
            "{name} took {:?}",
            start.elapsed()
        );
        assert!(m.contains("4000000000 vertices"), "{m}");
    }
    // Many faces in a small file, too.
    let text = QUADS.replace("element face 4", "element face 3000000000");
    let m = fails("faces.ply", text.as_bytes(), "header line 9");
    assert!(m.contains("3000000000 faces"), "{m}");
}

#[test]
fn huge_list_count_ends_with_an_error() {
    let mut b = square_binary(false, "float", "uint", "int");
    let at = b.len() - 20;
    b[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let start = Instant::now();
    let m = fails("huge_list.ply", &b, "face 0");
    // Refused by the memory budget before reading where the fan's 80 GiB
    // passes it (any machine with under 160 GiB), else when the file ends.
    assert!(
        m.contains("would need 80.00 GiB") || m.contains("file ends early"),
        "{m}"
    );
    assert!(start.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn nan_coordinate() {
    let mut b = square_binary(true, "float", "uchar", "int");
    let header_len = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let at = header_len + 15 + 4; // vertex 1, y
    b[at..at + 4].copy_from_slice(&f32::NAN.to_be_bytes());
    let m = fails("nan_bin.ply", &b, "vertex 1");
    assert!(m.contains("not finite"), "{m}");
}

#[test]
fn index_out_of_range() {
    let mut b = square_binary(false, "float", "uchar", "uint");
    let n = b.len();
    b[n - 4..].copy_from_slice(&4_000_000_000u32.to_le_bytes());
    let m = fails("range_bin.ply", &b, "face 0");
    assert!(m.contains("4000000000 out of range"), "{m}");
}

#[test]
fn missing_end_header() {
    let text = QUADS.replace("end_header\n", "");
    let m = fails("noend.ply", text.as_bytes(), "header line");
    assert!(m.contains("end_header"), "{m}");
    let header_only = &QUADS[..QUADS.find("end_header").unwrap()];
    let m = fails("noend2.ply", header_only.as_bytes(), "header line 11");
    assert!(m.contains("ends before `end_header`"), "{m}");
}

#[test]
fn garbage_bytes() {
    let garbage: Vec<u8> = (0..5000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let m = fails("garbage.ply", &garbage, "header line 1");
    assert!(m.contains("not a PLY file"), "{m}");
    // A valid start, then binary noise instead of header lines.
    let mut b = b"ply\nformat ascii 1.0\n".to_vec();
    b.extend_from_slice(&garbage);
    fails("garbage2.ply", &b, "header line 3");
    // Gzip noise.
    let mut gz = vec![0x1f, 0x8b];
    gz.extend_from_slice(&garbage);
    let m = fails("garbage.ply.gz", &gz, "header");
    assert!(m.contains("corrupt compressed data"), "{m}");
}

#[test]
fn empty_file() {
    let m = fails("empty.ply", b"", "header line 1");
    assert!(m.contains("empty"), "{m}");
    let m = fails("empty.ply.gz", &gzip(b""), "header line 1");
    assert!(m.contains("empty"), "{m}");
}

#[test]
fn header_errors_name_their_line() {
    let m = fails("novertex.ply", b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n", "header");
    assert!(m.contains("no `vertex` element"), "{m}");
}

/// Mutated and truncated copies of valid files (a fixed-seed LCG picks the
/// damage) must load or fail with an error naming the file — never panic.
#[test]
fn damaged_files_never_panic() {
    let originals = [
        ("damaged.ply", QUADS.as_bytes().to_vec()),
        (
            "damaged_be.ply",
            square_binary(true, "double", "ushort", "uint"),
        ),
        (
            "damaged_le.ply",
            square_binary(false, "float", "int16", "int8"),
        ),
        ("damaged.ply.gz", gzip(QUADS.as_bytes())),
    ];
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as usize
    };
    let mut failures = 0;
    for round in 0..600 {
        for (name, original) in &originals {
            let mut bytes = original.clone();
            match round % 3 {
                0 => bytes.truncate(next() % (bytes.len() + 1)),
                1 => {
                    for _ in 0..1 + next() % 4 {
                        let i = next() % bytes.len();
                        bytes[i] = next() as u8;
                    }
                }
                _ => {
                    let i = next() % bytes.len();
                    let digit = b"0123456789-. \n"[next() % 14];
                    bytes.insert(i, digit);
                }
            }
            let result = std::panic::catch_unwind(|| load(name, &bytes));
            match result {
                Ok(Ok(_)) => {}
                Ok(Err(e)) => {
                    failures += 1;
                    assert!(e.to_string().contains(name), "{e}");
                }
                Err(_) => panic!("{name}, round {round}: the loader panicked on {bytes:?}"),
            }
        }
    }
    assert!(
        failures > 600,
        "only {failures} of the damaged files failed"
    );
}
