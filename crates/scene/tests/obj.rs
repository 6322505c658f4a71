//! OBJ/MTL loading: the real files of `../shared/assets` (skipped with a
//! message where that folder is absent) and small synthetic files written to
//! a temporary folder, malformed ones included.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ivg_testdata::fresh_temp_dir;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{Vec2, Vec3};
use ivg_scene::load::obj;
use ivg_scene::{Asset, ColorSpace, NormalMapKind, SceneError};

/// The shared assets folder, or `None` (with a message) where it is absent.
fn assets() -> Option<PathBuf> {
    ivg_testdata::assets_dir()
}

/// Writes `files` (name, contents) into a fresh folder; returns the folder.
fn write_files(test: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = fresh_temp_dir(test);
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    dir
}

fn write_png(path: &Path, rgba: [u8; 4]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba(rgba))
        .save(path)
        .unwrap();
}

fn load_err(path: &Path) -> String {
    match obj::load(path) {
        Ok(a) => panic!(
            "{} loaded ({} triangles) but should fail",
            path.display(),
            a.triangle_count()
        ),
        Err(e) => e.to_string(),
    }
}

// ---------------------------------------------------------------- real files

#[test]
fn bunny_has_all_its_triangles() {
    let Some(dir) = assets() else { return };
    let asset = obj::load(&dir.join("scans/bunny.obj")).unwrap();
    assert_eq!(asset.meshes.len(), 1);
    let mesh = &asset.meshes[0];
    assert_eq!(mesh.triangle_count(), 69_451);
    assert_eq!(mesh.normals.len(), mesh.vertex_count());
    assert!(mesh.uvs.is_none());
    // No materials in the file: the default one, once.
    assert_eq!(asset.materials.len(), 1);
    assert_eq!(asset.materials[0].name, "default");
}

#[test]
fn nefertiti_loads() {
    let Some(dir) = assets() else { return };
    let asset = obj::load(&dir.join("scans/nefertiti.obj")).unwrap();
    assert_eq!(asset.triangle_count(), 99_938);
    let size = asset.meshes[0].bounds().size();
    assert!(size.min_element() > 0.0, "{size}");
}

#[test]
fn every_cornell_box_loads() {
    let Some(dir) = assets() else { return };
    let mut loaded = 0;
    for entry in std::fs::read_dir(dir.join("cornell")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "obj") {
            let asset = obj::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let mesh = &asset.meshes[0];
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let (triangles, emissive) = match name.as_str() {
                "CornellBox-Empty-RG.obj" => (12, true),
                "CornellBox-Original.obj" => (36, true),
                "CornellBox-Sphere.obj" => (2188, true),
                // tinyobjloader's box marks its light with `Ka 20 20 20`, not
                // `Ke`: nothing emits there.
                "cornell_box.obj" => (36, false),
                other => panic!("unexpected file {other}"),
            };
            assert_eq!(mesh.triangle_count(), triangles, "{name}");
            assert_eq!(
                asset.materials.iter().any(|m| m.is_emissive()),
                emissive,
                "{name}"
            );
            assert!(
                mesh.material_ids
                    .iter()
                    .all(|&id| (id as usize) < asset.materials.len())
            );
            println!(
                "{}: {} triangles, {} materials, {} warnings",
                path.display(),
                mesh.triangle_count(),
                asset.materials.len(),
                asset.warnings.len()
            );
            loaded += 1;
        }
    }
    assert_eq!(loaded, 4);
}

#[test]
fn cornell_box_light_is_emissive() {
    let Some(dir) = assets() else { return };
    let asset = obj::load(&dir.join("cornell/CornellBox-Original.obj")).unwrap();
    let light = asset
        .materials
        .iter()
        .position(|m| m.name == "light")
        .unwrap();
    assert_eq!(asset.materials[light].emission, Vec3::new(17.0, 12.0, 4.0));
    assert!(
        asset
            .materials
            .iter()
            .filter(|m| m.is_emissive())
            .all(|m| m.name == "light")
    );
    let mesh = &asset.meshes[0];
    let lit: Vec<usize> = (0..mesh.triangle_count())
        .filter(|&t| mesh.material_ids[t] as usize == light)
        .collect();
    // One quad, two triangles, at the ceiling (y = 1.98).
    assert_eq!(lit.len(), 2);
    for t in lit {
        for p in mesh.triangle_positions(t) {
            assert!((p.y - 1.98).abs() < 1e-5, "{p}");
        }
    }
    let group = mesh.groups.iter().find(|g| g.name == "light").unwrap();
    assert_eq!(group.triangles.len(), 2);
    assert_eq!(asset.materials[0].base_color, Vec3::new(0.63, 0.065, 0.05));
}

#[test]
fn sponza_as_a_scene_gets_2d_grids_on_its_floors_and_walls_and_the_default_light() {
    let Some(dir) = assets() else { return };
    let scene = ivg_scene::load(&dir.join("sponza/sponza.obj")).unwrap();
    let planar = |label: &str| {
        scene
            .objects
            .iter()
            .filter(|o| {
                o.name.contains(label) && matches!(o.grid, Some(ivg_scene::GridSpec::Planar { .. }))
            })
            .count()
    };
    // The atrium's floor and the two storeys' galleries; its long walls,
    // the arcades' back walls and the end walls; the outer shell too.
    assert!(planar("floor") >= 3, "{:#?}", scene.notes);
    assert!(planar("wall") >= 8, "{:#?}", scene.notes);
    // The columns, arches and props, finer than the 3D cells: a surface
    // bake on the rest.
    let rest = scene.objects.last().unwrap();
    assert_eq!(rest.name, "sponza");
    assert!(rest.grid.is_none());
    assert_eq!(rest.surface, Some(ivg_scene::SurfaceSpec::DEFAULT));
    assert_eq!(scene.triangle_count(), 66_444);
    assert_eq!(scene.lights, vec![ivg_scene::default_light::sun()]);
    assert!(scene.notes.iter().any(|n| n.starts_with("default light")));
    // It brings no camera: the first view is from inside the atrium (its
    // inner walls stand at |z| ≈ 7.15, its end walls at |x| ≈ 16.2), not
    // the outside of its shell.
    let eye = scene.cameras[0].position;
    assert!(
        eye.x.abs() < 16.0 && eye.z.abs() < 7.0 && eye.y > 0.2 && eye.y < 15.0,
        "{eye}"
    );
    assert!(scene.notes.iter().any(|n| n.starts_with("first view")));
}

#[test]
fn sponza_loads_with_textures_and_bump_maps() {
    let Some(dir) = assets() else { return };
    let start = Instant::now();
    let asset: Asset = obj::load(&dir.join("sponza/sponza.obj")).unwrap();
    let elapsed = start.elapsed();
    println!(
        "sponza: {} triangles, {} materials, {} textures in {:.2} s ({} profile)",
        asset.triangle_count(),
        asset.materials.len(),
        asset.textures.len(),
        elapsed.as_secs_f64(),
        if cfg!(debug_assertions) {
            "dev"
        } else {
            "release"
        }
    );
    for w in &asset.warnings {
        println!("  warning: {w}");
    }
    // 13,972 triangles and 26,239 quads in the file: 66,450 after
    // triangulation, of which 6 have zero area and are dropped.
    assert_eq!(asset.triangle_count(), 66_444);
    assert!(
        asset
            .warnings
            .iter()
            .any(|w| w.contains("dropped 6 zero-area triangle(s)"))
    );
    let mesh = &asset.meshes[0];
    assert!(mesh.uvs.is_some());
    // 20 materials, all used with usemtl: no default material.
    assert_eq!(asset.materials.len(), 20);
    let textured = asset
        .materials
        .iter()
        .filter(|m| m.base_color_texture.is_some())
        .count();
    let bumped = asset
        .materials
        .iter()
        .filter(|m| m.normal_map.is_some_and(|n| n.kind == NormalMapKind::Bump))
        .count();
    assert_eq!(textured, 19);
    assert_eq!(bumped, 18);
    // 12 colour images and 11 height images, 6 of those the colour images
    // again (decoded once, kept as a linear copy): 17 files, 23 textures.
    let srgb = asset
        .textures
        .iter()
        .filter(|t| t.color_space == ColorSpace::Srgb)
        .count();
    assert_eq!((srgb, asset.textures.len() - srgb), (12, 11));
    let files: std::collections::HashSet<_> =
        asset.textures.iter().map(|t| t.source.clone()).collect();
    assert_eq!(files.len(), 17);
    for t in &asset.textures {
        assert_eq!(t.rgba8.len(), 4 * (t.width * t.height) as usize);
    }
    // `SP_LUK.JPG` in the MTL is `sp_luk.JPG` on disk.
    assert!(asset.warnings.iter().any(|w| w.contains("SP_LUK.JPG")));
}

// ----------------------------------------------------------- synthetic files

#[test]
fn polygons_are_triangulated_and_groups_kept() {
    let dir = write_files(
        "polygons",
        &[(
            "p.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\n\
             g quad\nf 1 2 3 4\ng pentagon\nf 1 2 3 4 5\n",
        )],
    );
    let asset = obj::load(&dir.join("p.obj")).unwrap();
    let mesh = &asset.meshes[0];
    assert_eq!(mesh.triangle_count(), 5);
    let names: Vec<&str> = mesh.groups.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["quad", "pentagon"]);
    assert_eq!(mesh.groups[0].triangles, 0..2);
    assert_eq!(mesh.groups[1].triangles, 2..5);
    // Counter-clockwise in the file: normals along +z.
    assert!(mesh.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    // The quad (1) and the pentagon (1 + 0.5).
    assert!((mesh.surface_area() - 2.5).abs() < 1e-6);
}

#[test]
fn uvs_are_flipped_to_v_down_and_normals_read() {
    let dir = write_files(
        "uvs",
        &[(
            "t.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25 0.0\nvt 0.5 0.25\nvt 0.0 1.0\n\
             vn 0 0 2\nf 1/1/1 2/2/1 3/3/1\n",
        )],
    );
    let mesh = &obj::load(&dir.join("t.obj")).unwrap().meshes[0];
    let uvs = mesh.uvs.as_ref().unwrap();
    // Find each corner by position: vertex order is tobj's.
    for (p, uv) in mesh.positions.iter().zip(uvs) {
        let want = if *p == Vec3::ZERO {
            Vec2::new(0.25, 1.0)
        } else if *p == Vec3::X {
            Vec2::new(0.5, 0.75)
        } else {
            Vec2::new(0.0, 0.0)
        };
        assert_eq!(*uv, want, "at {p}");
    }
    // The file's normal, normalised.
    assert!(mesh.normals.iter().all(|n| *n == Vec3::Z));

    // `vt u` alone: v defaults to 0, so 1 after the flip.
    let dir = write_files(
        "uvs-one",
        &[(
            "t.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nf 1/1 2/1 3/1\n",
        )],
    );
    let mesh = &obj::load(&dir.join("t.obj")).unwrap().meshes[0];
    assert!(
        mesh.uvs
            .as_ref()
            .unwrap()
            .iter()
            .all(|uv| *uv == Vec2::new(0.5, 1.0))
    );
}

#[test]
fn materials_from_mtl() {
    let dir = write_files(
        "materials",
        &[
            (
                "m.obj",
                "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n\
                 usemtl lamp\nf 1/1 2/2 3/3\n\tusemtl\tgrey\nf 1/1 3/3 2/2\n\
                 usemtl bumpy\nf 1/1 2/2 3/3\nusemtl nowhere\nf 1/1 2/2 3/3\n",
            ),
            (
                "m.mtl",
                "# comment\nnewmtl lamp\n  Kd 0.5 0.5 0.5 # inline\n  Ke 10 9 8\n  map_Ke glow.png\n\
                 newmtl grey\nKd 0.25\nd -halo 0.5\n\
                 newmtl bumpy\nmap_Kd -s 2 2 tex\\albedo.png\nbump -bm 0.5 tex\\ALBEDO.PNG\n",
            ),
        ],
    );
    write_png(&dir.join("glow.png"), [255, 255, 255, 255]);
    write_png(&dir.join("tex/albedo.png"), [128, 64, 32, 255]);
    let asset = obj::load(&dir.join("m.obj")).unwrap();
    let m = &asset.materials;
    assert_eq!(m.len(), 4, "three from the MTL, the default for `nowhere`");
    assert_eq!(m[0].name, "lamp");
    assert_eq!(m[0].emission, Vec3::new(10.0, 9.0, 8.0));
    assert_eq!(m[0].base_color, Vec3::splat(0.5));
    let glow = &asset.textures[m[0].emission_texture.unwrap()];
    assert_eq!(glow.color_space, ColorSpace::Srgb);
    assert_eq!(m[1].base_color, Vec3::splat(0.25));
    assert!(!m[1].is_emissive());
    let albedo = m[2].base_color_texture.unwrap();
    let bump = m[2].normal_map.unwrap();
    assert_eq!(bump.kind, NormalMapKind::Bump);
    assert_eq!(bump.scale, 0.5);
    // One file (found ignoring case) as colour and as height.
    assert_ne!(albedo, bump.texture);
    let (a, b) = (&asset.textures[albedo], &asset.textures[bump.texture]);
    assert_eq!(a.source, b.source);
    assert_eq!(a.rgba8, b.rgba8);
    assert_eq!(
        (a.color_space, b.color_space),
        (ColorSpace::Srgb, ColorSpace::Linear)
    );
    assert_eq!(asset.textures.len(), 3);
    assert_eq!(m[3].name, "default");
    assert_eq!(asset.meshes[0].material_ids, [0, 1, 2, 3]);
    let warnings = asset.warnings.join("\n");
    assert!(warnings.contains("`nowhere`"), "{warnings}");
    assert!(warnings.contains("-s 2 2"), "{warnings}");
}

#[test]
fn tangent_space_normal_map() {
    let dir = write_files(
        "norm",
        &[
            (
                "n.obj",
                "mtllib n.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
            ),
            ("n.mtl", "newmtl a\nbump h.png\nnorm n.png\n"),
        ],
    );
    write_png(&dir.join("h.png"), [0, 0, 0, 255]);
    write_png(&dir.join("n.png"), [128, 128, 255, 255]);
    let asset = obj::load(&dir.join("n.obj")).unwrap();
    let n = asset.materials[0].normal_map.unwrap();
    assert_eq!(n.kind, NormalMapKind::TangentSpace);
    assert_eq!(asset.textures[n.texture].name, "n.png");
    assert_eq!(asset.textures[n.texture].color_space, ColorSpace::Linear);
}

#[test]
fn missing_mtl_names_both_files() {
    let dir = write_files(
        "missing-mtl",
        &[(
            "a.obj",
            "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )],
    );
    let e = load_err(&dir.join("a.obj"));
    assert!(
        e.contains("a.obj") && e.contains("gone.mtl") && e.contains("line 1"),
        "{e}"
    );
}

#[test]
fn missing_texture_names_mtl_and_texture() {
    let dir = write_files(
        "missing-texture",
        &[
            (
                "a.obj",
                "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
            ),
            ("a.mtl", "newmtl m\nKd 1 1 1\nmap_Kd -bm 2 absent.jpg\n"),
        ],
    );
    let e = load_err(&dir.join("a.obj"));
    assert!(
        e.contains("a.mtl") && e.contains("absent.jpg") && e.contains("line 3"),
        "{e}"
    );
}

#[test]
fn undecodable_texture_is_an_error() {
    let dir = write_files(
        "bad-texture",
        &[
            (
                "a.obj",
                "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
            ),
            ("a.mtl", "newmtl m\nmap_Kd fake.png\n"),
            ("fake.png", "not a png"),
        ],
    );
    let e = load_err(&dir.join("a.obj"));
    assert!(e.contains("a.mtl") && e.contains("fake.png"), "{e}");
}

#[test]
fn nan_vertex_is_an_error_naming_the_line() {
    let dir = write_files(
        "nan",
        &[("a.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")],
    );
    let e = load_err(&dir.join("a.obj"));
    assert!(
        e.contains("a.obj") && e.contains("line 2") && e.contains("not finite"),
        "{e}"
    );
    let dir = write_files("inf", &[("a.obj", "v 0 0 0\nv 1e999 0 0\nf 1 2 1\n")]);
    assert!(load_err(&dir.join("a.obj")).contains("not finite"));
}

#[test]
fn out_of_range_indices_are_errors_naming_the_line() {
    for (i, face) in [
        "f 1 2 4",
        "f 1 2 0",
        "f -4 -2 -1",
        "f 1/1 2/1 3/1",
        "f 1//2 2//1 3//1",
    ]
    .into_iter()
    .enumerate()
    {
        let text = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\n{face}\n");
        let dir = write_files(&format!("range{i}"), &[("a.obj", &text)]);
        let e = load_err(&dir.join("a.obj"));
        assert!(
            e.contains("a.obj") && e.contains("line 5") && e.contains("out of range"),
            "{face}: {e}"
        );
    }
    // Far out of range, negative: tobj alone would overflow here.
    let dir = write_files(
        "range-far",
        &[(
            "a.obj",
            "v 0 0 0\nvt 0 0\nf 1/-9223372036854775807 1/1 1/1\n",
        )],
    );
    assert!(load_err(&dir.join("a.obj")).contains("out of range"));
}

#[test]
fn empty_file_is_an_error() {
    // Documented choice: a file without triangles is `Invalid`, not an empty asset.
    for (name, text) in [
        ("empty", ""),
        ("comments", "# nothing\n\n"),
        ("points", "v 0 0 0\nv 1 0 0\np 1 2\nl 1 2\n"),
        ("degenerate", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
    ] {
        let dir = write_files(name, &[("a.obj", text)]);
        match obj::load(&dir.join("a.obj")) {
            Err(SceneError::Invalid { message, .. }) => {
                assert!(message.contains("no triangles"), "{message}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn malformed_lines_name_the_line() {
    for (text, line, what) in [
        ("v 0 0 0\nv 1 0\n", "line 2", ""),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4", "corner"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "line 4", "`x`"),
        ("v 0 0 0\nvn 1 a 0\n", "line 2", "vn"),
        ("v 0 0 0\nv 1 0 0 1 1 1\n", "line 2", "colour"),
        ("v 0 0 0 1 1 1\nv 1 0 0 a b c\n", "line 2", "colour `a b c`"),
        ("v 0 0 0\n\0\0\0garbage", "line 2", "binary"),
    ] {
        let dir = write_files("malformed", &[("a.obj", text)]);
        let e = load_err(&dir.join("a.obj"));
        assert!(e.contains(line) && e.contains(what), "{text:?}: {e}");
    }
}

#[test]
fn malformed_mtl_names_the_mtl_line() {
    for (mtl, line) in [
        ("newmtl a\nKd 1 1\n", "line 2"),
        ("newmtl a\nKd 1 nan 1\n", "line 2"),
        ("\nnewmtl a\nKe -1 0 0\n", "line 3"),
        ("newmtl a\nmap_Kd -bm\n", "line 2"),
        ("newmtl a\nmap_Kd -zz 1 x.png\n", "line 2"),
        ("newmtl\n", "line 1"),
    ] {
        let dir = write_files(
            "bad-mtl",
            &[
                (
                    "a.obj",
                    "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
                ),
                ("a.mtl", mtl),
            ],
        );
        let e = load_err(&dir.join("a.obj"));
        assert!(e.contains("a.mtl") && e.contains(line), "{mtl:?}: {e}");
    }
}

#[test]
fn zero_area_triangles_are_dropped_with_a_warning() {
    let dir = write_files(
        "zero-area",
        &[(
            "a.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n",
        )],
    );
    let asset = obj::load(&dir.join("a.obj")).unwrap();
    assert_eq!(asset.triangle_count(), 1);
    assert!(asset.warnings.iter().any(|w| w.contains("zero-area")));
}

#[test]
fn far_coordinates_are_recentred() {
    let dir = write_files(
        "far",
        &[(
            "a.obj",
            "v 500000.25 4000000.5 10\nv 500001.25 4000000.5 10\nv 500000.25 4000001.5 10\nf 1 2 3\n",
        )],
    );
    let mesh = &obj::load(&dir.join("a.obj")).unwrap().meshes[0];
    assert!(mesh.origin.length() > 1e6);
    let [a, b, c] = mesh.triangle_positions(0);
    assert!((b - a - Vec3::X).length() < 1e-6 && (c - a - Vec3::Y).length() < 1e-6);
}

/// Truncations and byte flips of a valid file (fixed seed): every one must
/// load or fail with an error, never panic.
#[test]
fn mangled_files_never_panic() {
    let dir = write_files("mangled", &[("a.mtl", "newmtl m\nKd 0.5 0.5 0.5\n")]);
    let base = "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n\
                vn 0 0 1\ng a\nusemtl m\nf 1/1/1 2/2/1 3/3/1 4/1/1\nf -4/-3/-1 -3/-2/-1 -2/-1/-1\n"
        .as_bytes()
        .to_vec();
    let path = dir.join("a.obj");
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let alphabet = b" \n\t/-.0123456789eafvtnlgp#\0\xff";
    let mut failures = 0;
    for round in 0..400 {
        let mut bytes = base.clone();
        if round % 4 == 0 {
            bytes.truncate((next() % bytes.len() as u64) as usize);
        }
        for _ in 0..1 + next() % 4 {
            let at = (next() % bytes.len().max(1) as u64) as usize;
            let with = alphabet[(next() % alphabet.len() as u64) as usize];
            if at < bytes.len() {
                bytes[at] = with;
            }
        }
        std::fs::write(&path, &bytes).unwrap();
        if obj::load(&path).is_err() {
            failures += 1;
        }
    }
    println!("{failures} of 400 mangled files were rejected");
    assert!(failures > 0);
}

#[test]
fn sponza_style_case_and_backslash_mtllib() {
    let dir = write_files(
        "mtllib-case",
        &[
            (
                "a.obj",
                "mtllib Sub\\A.MTL\nv 0 0 0\nv 1 0 0\nv 0 1 0\n  usemtl m\nf 1 2 3\n",
            ),
            ("sub/a.mtl", "newmtl m\nKd 0.1 0.2 0.3\n"),
        ],
    );
    let asset = obj::load(&dir.join("a.obj")).unwrap();
    assert_eq!(asset.materials.len(), 1);
    assert_eq!(asset.materials[0].base_color, Vec3::new(0.1, 0.2, 0.3));
    assert_eq!(asset.meshes[0].material_ids, [0]);
    assert!(
        asset.warnings.iter().any(|w| w.contains("Sub\\A.MTL")),
        "{:?}",
        asset.warnings
    );
}

#[test]
fn vertex_colours_are_decoded_from_srgb() {
    let dir = write_files(
        "colours",
        &[(
            "a.obj",
            "v 0 0 0 1 0.5 0\nv 1 0 0 1 0.5 0\nv 0 1 0 1 0.5 0\nf 1 2 3\n",
        )],
    );
    let mesh = &obj::load(&dir.join("a.obj")).unwrap().meshes[0];
    let want = Vec3::new(1.0, ivg_scene::material::srgb_to_linear(0.5), 0.0);
    for c in mesh.colors.as_ref().unwrap() {
        assert!((*c - want).length() < 1e-6, "{c}");
    }
}
