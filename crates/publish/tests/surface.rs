//! A scene with a surface-baked object publishes its coefficients: one
//! `surfaces/<object>.bin` in the renderer's packed layout (binding 17),
//! per vertex of the published (decoded, reordered) mesh, listed in
//! manifest.json and scene-gpu.json, counted in the report and the budget;
//! a bake of another mesh is refused naming its file.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::Vec3;
use ivg_grid::{Basis, SurfaceBake, VertexState};
use ivg_publish::{Budget, PublishError, SiteInput};
use ivg_render::RendererSettings;
use ivg_scene::shapes::{StatueParams, statue};
use ivg_scene::{DetailSpec, EmissiveDirect, Material, Object, Scene, SurfaceSpec};

/// A small procedural statue asking for a surface bake.
fn scene() -> Scene {
    let params = StatueParams {
        triangles: 600,
        ..StatueParams::default()
    };
    let ball = Object {
        name: "ball".into(),
        source: None,
        mesh: statue("ball", params),
        grid: None,
        detail: DetailSpec::default(),
        simplify: None,
        surface: Some(SurfaceSpec::DEFAULT),
        scan: None,
    };
    let mut s = Scene {
        name: "surface test".into(),
        objects: vec![ball],
        materials: vec![Material::default()],
        ..Scene::default()
    };
    s.cameras.push(ivg_scene::Camera::look_at(
        "front",
        Vec3::new(0.0, 1.0, 3.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::Y,
        0.9,
    ));
    s
}

/// Coefficient `i` of the vertex at `p`: a function of the position, so
/// that a vertex's values can be checked wherever the encoder puts it.
fn value(p: Vec3, i: usize) -> f32 {
    p.x + 2.0 * p.y + 3.0 * p.z + 0.125 * i as f32
}

fn bake_of(scene: &Scene, basis: Basis) -> SurfaceBake {
    let mesh = &scene.objects[0].mesh;
    let origin = mesh.origin.as_vec3();
    let positions: Vec<Vec3> = mesh.positions.iter().map(|&p| p + origin).collect();
    let k = basis.coefficients_per_vertex();
    let n = positions.len();
    SurfaceBake {
        object: "ball".into(),
        basis,
        coefficients: positions
            .iter()
            .flat_map(|&p| (0..k).map(move |i| value(p, i)))
            .collect(),
        positions,
        std_error: vec![0.0; n],
        state: vec![VertexState::Valid; n],
        triangles: mesh.triangles.len() as u32,
        points: n as u64,
        paths_per_point: 1,
        emissive_direct: EmissiveDirect::PerFrame,
    }
}

fn input<'a>(scene: &'a Scene, surfaces: &'a [SurfaceBake]) -> SiteInput<'a> {
    SiteInput {
        scene,
        simplified: scene,
        grids: &[],
        surfaces,
        details: &[],
        settings: RendererSettings::default(),
        basis: None,
        with_apo: true,
        with_atlas: true,
        still: None,
        allow_restricted: false,
    }
}

fn json(site: &ivg_publish::Site, path: &str) -> serde_json::Value {
    serde_json::from_slice(&site.file(path).unwrap().bytes).unwrap()
}

#[test]
fn surface_bake_is_published_per_decoded_vertex() {
    let scene = scene();
    let bake = bake_of(&scene, Basis::HemisphereVector);
    let (site, report) = ivg_publish::publish(&input(&scene, &[bake]), Budget::default()).unwrap();

    // The mesh as the browser decodes it (the encoder is deterministic).
    let mesh = &scene.objects[0].mesh;
    let encoded = ivg_publish::glb::encode(mesh, &scene.materials, None).unwrap();
    let decoded = &encoded.decoded;
    let n = decoded.positions.len();
    assert_ne!(
        encoded.vertex_origin,
        (0..n as u32).collect::<Vec<_>>(),
        "the fetch reorder moves vertices: the test must see it"
    );

    // 9 coefficients: 3 slabs of four f16, 8 bytes a slab.
    let file = site.file("surfaces/ball.bin").expect("surfaces/ball.bin");
    assert_eq!(file.part, ivg_publish::Part::Surfaces);
    assert_eq!(file.bytes.len(), n * 3 * 8);
    let halves: Vec<f32> = file
        .bytes
        .chunks_exact(2)
        .map(|h| half::f16::from_le_bytes([h[0], h[1]]).to_f32())
        .collect();
    let origin = decoded.origin.as_vec3();
    for v in 0..n {
        let p = decoded.positions[v] + origin;
        for i in 0..12 {
            let got = halves[12 * v + i];
            let want = if i < 9 { value(p, i) } else { 0.0 };
            // f16 rounding (2⁻¹¹ relative) plus half a quantisation step of the position.
            let tol =
                2f32.powi(-10) * want.abs().max(1.0) + 6.0 * encoded.dequantize[1].max_element();
            assert!(
                (got - want).abs() <= tol,
                "vertex {v} coefficient {i}: {got}, want {want}"
            );
        }
    }

    let manifest = json(&site, "manifest.json");
    let object = &manifest["objects"][0];
    assert_eq!(object["surface"], "surfaces/ball.bin");
    assert_eq!(object["grid"], serde_json::Value::Null);
    let listed = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["path"] == "surfaces/ball.bin")
        .unwrap();
    assert_eq!(listed["part"], "surfaces");
    assert_eq!(listed["bytes"].as_u64().unwrap(), file.bytes.len() as u64);

    let gpu = json(&site, "scene-gpu.json");
    let surface = &gpu["objects"][0]["surface"];
    assert_eq!(surface["file"], "surfaces/ball.bin");
    assert_eq!(surface["basis"], Basis::HemisphereVector.to_string());
    assert_eq!(surface["vertexCount"].as_u64().unwrap(), n as u64);
    assert_eq!(surface["slabs"], 3);
    // Frames with indirect light draw the surface variants, direct-only
    // frames the plain ones, as the renderer's variant keys say.
    let draw = &gpu["objects"][0]["draws"][0]["variants"]["simplified"];
    let variant = |light: &str| &gpu["variants"][draw[light].as_u64().unwrap() as usize];
    for light in ["both", "indirect"] {
        assert_eq!(variant(light)["pipeline"], "direct_surface", "{light}");
        assert_eq!(variant(light)["fragmentEntry"], "fs_surface", "{light}");
        assert_eq!(variant(light)["vertexEntry"], "vs_main_surface", "{light}");
        assert_eq!(variant(light)["constants"]["HAS_SURFACE"], 1.0, "{light}");
    }
    assert_eq!(variant("direct")["pipeline"], "direct");
    assert_eq!(variant("direct")["fragmentEntry"], "fs_main");

    // Counted in the report and held to the budget.
    let line = report
        .lines()
        .find(|l| l.starts_with("surfaces"))
        .unwrap_or_else(|| panic!("no surfaces line in\n{report}"));
    assert!(line.ends_with(&file.bytes.len().to_string()), "{line}");
    let tight = Budget {
        bytes: Some(site.bytes() - 1),
    };
    let bake = bake_of(&scene, Basis::HemisphereVector);
    match ivg_publish::publish(&input(&scene, &[bake]), tight) {
        Err(PublishError::OverBudget { bytes, .. }) => assert_eq!(bytes, site.bytes()),
        other => panic!("expected over budget, got {other:?}"),
    }
}

#[test]
fn surface_bake_of_another_mesh_is_refused_naming_its_file() {
    let scene = scene();
    let mut bake = bake_of(&scene, Basis::ShL1);
    let k = bake.stride();
    bake.positions.pop();
    bake.std_error.pop();
    bake.state.pop();
    bake.coefficients.truncate(bake.coefficients.len() - k);
    let e = ivg_publish::publish(&input(&scene, &[bake]), Budget::default())
        .unwrap_err()
        .to_string();
    let n = scene.objects[0].mesh.positions.len();
    assert!(
        e.contains("ball.surface.exr") && e.contains(&format!("{} vertices", n - 1)),
        "{e}"
    );

    // The same count, moved: the renderer's packing finds the vertex.
    let mut bake = bake_of(&scene, Basis::ShL1);
    bake.positions[5].y += 0.05;
    let e = ivg_publish::publish(&input(&scene, &[bake]), Budget::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ball") && e.contains("baked on another mesh"),
        "{e}"
    );

    // The paper basis does not fit the varyings, as on the desktop.
    let bake = bake_of(&scene, Basis::Paper);
    let e = ivg_publish::publish(&input(&scene, &[bake]), Budget::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("paper"), "{e}");

    // A bake naming no object.
    let mut bake = bake_of(&scene, Basis::ShL1);
    bake.object = "nobody".into();
    let e = ivg_publish::publish(&input(&scene, &[bake]), Budget::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nobody") && e.contains("ball"), "{e}");
}
