//! Scene files: the annotated example loads as documented, and every kind of
//! mistake is an error naming the file, the line and the key.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use ivg_scene::{
    GridFilter, GridSize, GridSpec, LightKind, PlaneFacing, SimplifyTarget, SurfacePoints,
    SurfaceSpec, SurfaceStore, scene_file,
};

fn example_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/example.toml")
}

#[test]
fn annotated_example_loads_as_documented() {
    let scene = ivg_scene::load(&example_path()).unwrap();
    assert_eq!(scene.name, "Example gallery");
    assert_eq!(scene.objects.len(), 4);
    let statue = &scene.objects[0];
    assert_eq!(statue.name, "statue");
    assert!(statue.detail.apo && statue.detail.atlas);
    assert_eq!(statue.simplify, Some(SimplifyTarget::Triangles(20_000)));
    assert_eq!(
        statue.grid,
        Some(GridSpec::Volume {
            resolution: GridSize::Vertices([8, 16, 8]),
            margin: 0.1
        })
    );
    assert!((statue.mesh.triangle_count() as i64 - 200_000).abs() < 2_000);
    let floor = &scene.objects[1];
    assert!(
        matches!(floor.grid, Some(GridSpec::Planar { resolution: GridSize::Vertices([32, 32]), facing: PlaneFacing::PosY, offset: Some(o) }) if o == 0.02)
    );
    // The back wall was rotated to face +Z and moved to z = -2.
    let wall = &scene.objects[2];
    assert!(wall.mesh.normals.iter().all(|n| (n.z - 1.0).abs() < 1e-5));
    assert!(wall.mesh.positions.iter().all(|p| (p.z + 2.0).abs() < 1e-5));
    // Material overrides land in the scene's list.
    let skylight = &scene.objects[3];
    let m = &scene.materials[skylight.mesh.material_ids[0] as usize];
    assert_eq!(m.name, "diffuser");
    assert!(m.is_emissive());
    assert!(scene.has_emissive_triangles());
    assert_eq!(scene.lights.len(), 2);
    assert!(
        matches!(scene.lights[0].kind, LightKind::Spot { outer_cone_angle, .. } if (outer_cone_angle - 25f32.to_radians()).abs() < 1e-6)
    );
    assert_eq!(scene.cameras.len(), 2, "[camera] and one [[view]]");
    assert_eq!(scene.bake.samples_per_vertex, Some(2048));
    assert_eq!(scene.bake.grid_filter, Some(GridFilter::GeometryAware));
    assert_eq!(scene.bake.relocation, Some(true));
}

#[test]
fn grid_lookup_switches_are_read_and_checked() {
    let scene = scene_file::parse(
        Path::new("/rooms/plain.toml"),
        "[bake]\ngrid_filter = \"trilinear\"\nrelocation = false\n",
    )
    .unwrap();
    assert_eq!(scene.bake.grid_filter, Some(GridFilter::Trilinear));
    assert_eq!(scene.bake.relocation, Some(false));
    let silent = scene_file::parse(Path::new("/rooms/silent.toml"), "[bake]\n").unwrap();
    assert_eq!(
        (silent.bake.grid_filter, silent.bake.relocation),
        (None, None)
    );
    let e = parse_err("[bake]\ngrid_filter = \"nearest\"\n");
    assert!(e.contains("line 2") && e.contains("nearest"), "{e}");
    assert!(
        e.contains("geometry-aware") && e.contains("trilinear"),
        "{e}"
    );
    let e = parse_err("[bake]\nrelocation = \"yes\"\n");
    assert!(e.contains("line 2") && e.contains("boolean"), "{e}");
    let on = scene_file::parse(
        Path::new("/rooms/on.toml"),
        "[bake]\ngrid_extrapolation = 0.5\n",
    )
    .unwrap();
    assert_eq!(on.bake.grid_extrapolation, Some(0.5));
    assert_eq!(silent.bake.grid_extrapolation, None);
    let e = parse_err("[bake]\ngrid_extrapolation = 1.5\n");
    assert!(
        e.contains("grid_extrapolation") && e.contains("[0, 1]"),
        "{e}"
    );
}

#[test]
fn the_target_allocation_is_read_and_checked() {
    let scene = scene_file::parse(
        Path::new("/rooms/even.toml"),
        "[bake]\ntarget_error = 0.05\ntarget_allocation = \"per-vertex\"\n",
    )
    .unwrap();
    assert_eq!(
        scene.bake.target_allocation,
        Some(ivg_scene::TargetAllocation::PerVertex)
    );
    let e = parse_err("[bake]\ntarget_allocation = \"even\"\n");
    assert!(
        e.contains("line 2") && e.contains("energy-weighted") && e.contains("per-vertex"),
        "{e}"
    );
}

#[test]
fn the_emissive_direct_setting_is_read_and_checked() {
    let scene = scene_file::parse(
        Path::new("/rooms/baked.toml"),
        "[bake]\nemissive_direct = \"baked\"\n",
    )
    .unwrap();
    assert_eq!(
        scene.bake.emissive_direct,
        Some(ivg_scene::EmissiveDirect::Baked)
    );
    let e = parse_err("[bake]\nemissive_direct = \"sometimes\"\n");
    assert!(
        e.contains("line 2") && e.contains("per-frame") && e.contains("baked"),
        "{e}"
    );
}

#[test]
fn mistyped_values_name_their_key() {
    let e = parse_err("name = \"x\"\n[bake]\nsamples_per_vertex = \"many\"\n");
    assert!(
        e.contains("line 3") && e.contains("bake.samples_per_vertex") && e.contains("u32"),
        "{e}"
    );
    let e = parse_err(
        "[[object]]\nname = \"a\"\npath = \"a.ply\"\ngrid = { kind = \"volume\", resolution = \"8\" }\n",
    );
    // The parser places this error at the inline table itself.
    assert!(e.contains("line 4") && e.contains("object.grid:"), "{e}");
    let e = parse_err(
        "[[object]]\nname = \"a\"\npath = \"a.ply\"\ngrid = { resolution = [8, 8, 8], kind = \"cube\" }\n",
    );
    assert!(e.contains("object.grid.kind") && e.contains("cube"), "{e}");
    // A value continued on the next line has no key there: position only.
    let e = parse_err("[camera]\nposition = [\n  0.0,\n  \"up\",\n  1.0]\n");
    assert!(e.contains("line 4") && !e.contains("camera."), "{e}");
}

fn parse_err(text: &str) -> String {
    scene_file::parse(Path::new("/rooms/bad.toml"), text)
        .unwrap_err()
        .to_string()
}

#[test]
fn unknown_keys_name_line_and_key() {
    let e = parse_err(
        "name = \"x\"\n\n[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ncolour = [1, 0, 0]\n",
    );
    assert!(e.starts_with("/rooms/bad.toml: line 5"), "{e}");
    assert!(e.contains("colour"), "{e}");
    let e = parse_err("[camera]\nposition = [0, 0, 1]\ntarget = [0, 0, 0]\nfov = 40\n");
    assert!(e.contains("line 4") && e.contains("fov"), "{e}");
    let e = parse_err("[[light]]\nkind = \"area\"\nintensity = 1\n");
    assert!(e.contains("line 2") && e.contains("area"), "{e}");
}

#[test]
fn bad_values_name_line_and_key() {
    let cases = [
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ngrid = { kind = \"volume\", resolution = [0, 8, 8] }\n",
            "object[0].grid",
        ),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ngrid = { kind = \"planar\", resolution = [100000, 8] }\n",
            "object[0].grid",
        ),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [-1, 1] }\n",
            "object[0].shape.size",
        ),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\nsimplify = { ratio = 1.5 }\n",
            "object[0].simplify",
        ),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\nmaterial = { base_color = [2, 0, 0] }\n",
            "base_color",
        ),
        (
            "[[object]]\nname = \"a\"\nshape = { kind = \"quad\", size = [1, 1] }\n[[object]]\nname = \"a\"\nshape = { kind = \"quad\", size = [1, 1] }\n",
            "already named",
        ),
        (
            "[[object]]\nname = \"a\"\n",
            "exactly one of `path` or `shape`",
        ),
        (
            "[[light]]\nkind = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\nintensity = 1\ninner_cone_deg = 40\nouter_cone_deg = 30\n",
            "cone",
        ),
        (
            "[[light]]\nkind = \"point\"\nintensity = 1\n",
            "light[0].position",
        ),
        (
            "[[light]]\nkind = \"directional\"\nintensity = 1\ndirection = [0, 0, 0]\n",
            "direction",
        ),
        (
            "[camera]\nposition = [0, 0, 0]\ntarget = [0, 0, 0]\n",
            "camera",
        ),
        ("[bake]\nsamples_per_vertex = 0\n", "samples_per_vertex"),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ngrid = { kind = \"planar\", cell = -0.1 }\n",
            "grid cell -0.1: must be a finite length > 0",
        ),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ngrid = { kind = \"volume\", cell = 0.1, resolution = [4, 4, 4] }\n",
            "give either `resolution` (vertices per axis) or `cell`",
        ),
        (
            "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ngrid = { kind = \"planar\" }\n",
            "object[0].grid: give either `resolution`",
        ),
    ];
    for (text, expected) in cases {
        let e = parse_err(text);
        assert!(e.starts_with("/rooms/bad.toml: "), "{e}");
        assert!(e.contains(expected), "expected `{expected}` in: {e}");
    }
    // Errors after parsing still carry a line number.
    let e = parse_err(
        "name = \"x\"\n[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\ngrid = { kind = \"volume\", resolution = [1, 8, 8] }\n",
    );
    assert!(e.contains("line 2"), "{e}");
}

/// `cell` sizes a grid by its cell edge; the layout derives the vertices.
#[test]
fn grids_take_a_cell_size_instead_of_a_resolution() {
    let scene = scene_file::parse(
        Path::new("cells.toml"),
        "[[object]]\nname = \"wall\"\nshape = { kind = \"quad\", size = [6, 3] }\n\
         grid = { kind = \"planar\", cell = 0.15 }\n\
         [[object]]\nname = \"block\"\nshape = { kind = \"quad\", size = [1, 1] }\n\
         grid = { kind = \"volume\", cell = 0.1, margin = 0.2 }\n",
    )
    .unwrap();
    assert!(matches!(
        scene.objects[0].grid,
        Some(GridSpec::Planar { resolution: GridSize::Cell(c), .. }) if c == 0.15
    ));
    assert!(matches!(
        scene.objects[1].grid,
        Some(GridSpec::Volume { resolution: GridSize::Cell(c), margin }) if c == 0.1 && margin == 0.2
    ));
    assert_eq!(GridSize::Cell(0.15).vertices([6.0, 3.0]), [41, 21]);
}

#[test]
fn surface_bakes_are_read_and_their_settings_checked() {
    let text = |grid: &str| {
        format!(
            "[[object]]\nname = \"bust\"\nshape = {{ kind = \"quad\", size = [1, 1] }}\ngrid = {grid}\n"
        )
    };
    let scene = scene_file::parse(
        Path::new("s.toml"),
        &text("{ kind = \"surface\", paths_per_vertex = 512, paths_per_point = 8, store = \"paper-fit\", points = \"simplified\" }"),
    )
    .unwrap();
    let bust = &scene.objects[0];
    assert!(bust.grid.is_none() && bust.bakes());
    assert_eq!(
        bust.surface,
        Some(SurfaceSpec {
            paths_per_vertex: Some(512),
            paths_per_point: 8,
            store: SurfaceStore::PaperFit,
            points: SurfacePoints::Simplified,
            ..SurfaceSpec::DEFAULT
        })
    );
    let plain = scene_file::parse(Path::new("s.toml"), &text("{ kind = \"surface\" }")).unwrap();
    assert_eq!(plain.objects[0].surface, Some(SurfaceSpec::DEFAULT));
    for (grid, expect) in [
        (
            "{ kind = \"surface\", paths_per_point = 0 }",
            "paths_per_point 0",
        ),
        ("{ kind = \"surface\", smoothness = -1.0 }", "smoothness -1"),
        ("{ kind = \"surface\", store = \"sh-l9\" }", "sh-l9"),
    ] {
        let e = parse_err(&text(grid));
        assert!(e.contains(expect) && e.contains("grid"), "{grid}: {e}");
    }
}

#[test]
fn automatic_grids_split_an_object_and_their_settings_are_checked() {
    // A floor quad and a small statue in one object: the floor's plane gets
    // a 2D grid of the cell asked for, the statue the 3D grid.
    let scene = scene_file::parse(
        Path::new("auto.toml"),
        "[[object]]\nname = \"floor\"\nshape = { kind = \"quad\", size = [6, 6] }\n\
         grid = { kind = \"auto\", cell_2d = 0.5, cell_3d = 0.25 }\n",
    )
    .unwrap();
    assert!(
        matches!(
            scene.objects[0].grid,
            Some(GridSpec::Planar { resolution: GridSize::Cell(c), .. }) if c == 0.5
        ),
        "{:#?}",
        scene.notes
    );
    assert_eq!(scene.objects[0].name, "floor floor 1");
    assert!(scene.notes[0].starts_with("automatic grids: `floor floor 1`"));
    // The baseline: the same parts; the plane, the only one, carries the
    // one 3D grid instead of its 2D grid.
    let baseline = scene_file::parse(
        Path::new("auto.toml"),
        "[[object]]\nname = \"floor\"\nshape = { kind = \"quad\", size = [6, 6] }\n\
         grid = { kind = \"auto\", cell_2d = 0.5, cell_3d = 0.25, planar_grids = false }\n",
    )
    .unwrap();
    let names = |s: &ivg_scene::Scene| s.objects.iter().map(|o| o.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&baseline), names(&scene));
    assert!(matches!(
        baseline.objects[0].grid,
        Some(GridSpec::Volume { .. })
    ));
    for (bad, key) in [
        ("cell_2d = -1.0", "grid.cell_2d"),
        ("cell_3d = nan", "grid.cell_3d"),
        ("min_plane_share = 2.0", "grid.min_plane_share"),
        ("planar_grids = 3", "grid"),
        ("rest = \"cloud\"", "cloud"),
    ] {
        let e = parse_err(&format!(
            "[[object]]\nshape = {{ kind = \"quad\", size = [1, 1] }}\ngrid = {{ kind = \"auto\", {bad} }}\n"
        ));
        assert!(e.contains(key), "{bad}: {e}");
    }
}

#[test]
fn the_rest_of_an_automatic_placement_can_be_a_surface_bake() {
    let text = |rest: &str| {
        format!(
            "[[object]]\nname = \"statue\"\nshape = {{ kind = \"statue\", triangles = 2000 }}\n\
             grid = {{ kind = \"auto\"{rest} }}\n"
        )
    };
    let volume = scene_file::parse(Path::new("auto.toml"), &text(", rest = \"volume\"")).unwrap();
    let rest = volume.objects.last().unwrap();
    assert!(matches!(rest.grid, Some(GridSpec::Volume { .. })) && rest.surface.is_none());
    // The statue's triangles are finer than the 3D cells: "auto", the
    // default, gives it the surface bake too.
    let auto = scene_file::parse(Path::new("auto.toml"), &text("")).unwrap();
    assert!(
        auto.objects.last().unwrap().surface.is_some(),
        "{:#?}",
        auto.notes
    );
    let surface = scene_file::parse(Path::new("auto.toml"), &text(", rest = \"surface\"")).unwrap();
    let rest = surface.objects.last().unwrap();
    assert!(rest.grid.is_none(), "{:?}", rest.grid);
    assert_eq!(rest.surface, Some(ivg_scene::SurfaceSpec::DEFAULT));
    assert!(
        surface
            .notes
            .iter()
            .any(|n| n.contains("surface bake on its")),
        "{:#?}",
        surface.notes
    );
}

#[test]
fn missing_referenced_file_names_both_files() {
    let dir = std::env::temp_dir().join(format!("ivg-scene-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("room.toml");
    std::fs::write(&scene, "[[object]]\npath = \"scans/missing.ply\"\n").unwrap();
    let e = ivg_scene::load(&scene).unwrap_err().to_string();
    assert!(
        e.contains("room.toml") && e.contains("line 1") && e.contains("missing.ply"),
        "{e}"
    );
    std::fs::write(&scene, "[[object]]\nshape = { kind = \"quad\", size = [1, 1] }\nmaterial = { normal_texture = \"nope.png\" }\n").unwrap();
    let e = ivg_scene::load(&scene).unwrap_err().to_string();
    assert!(e.contains("room.toml") && e.contains("nope.png"), "{e}");
    std::fs::write(&scene, "[[object]]\npath = \"other.toml\"\n").unwrap();
    std::fs::write(dir.join("other.toml"), "").unwrap();
    let e = ivg_scene::load(&scene).unwrap_err().to_string();
    assert!(e.contains("scene file cannot be placed"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn fit_height_scales_and_grounds() {
    let text = "[[object]]\nshape = { kind = \"statue\", triangles = 2000, height = 10.0 }\nfit_height = 2.0\ntranslate = [1, 0, 0]\n";
    let scene = scene_file::parse(Path::new("fit.toml"), text).unwrap();
    let b = scene.objects[0].mesh.bounds();
    assert!(
        (b.size().y - 2.0).abs() < 1e-4 && b.min.y.abs() < 1e-5,
        "{b:?}"
    );
    assert!((b.center().x - 1.0).abs() < 0.05, "{b:?}");
}

#[test]
fn heritage_scenes_load_with_their_grids() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
    if ivg_testdata::assets_dir().is_none() {
        return;
    }
    let count = |scene: &ivg_scene::Scene| {
        let volume = scene
            .objects
            .iter()
            .filter(|o| matches!(o.grid, Some(GridSpec::Volume { .. })))
            .count();
        let planar = scene
            .objects
            .iter()
            .filter(|o| {
                matches!(
                    o.grid,
                    Some(GridSpec::Planar {
                        resolution: GridSize::Vertices([32, 32]),
                        ..
                    })
                )
            })
            .count();
        (volume, planar)
    };
    let lucy = ivg_scene::load(&scenes.join("lucy-room.toml")).unwrap();
    assert_eq!(count(&lucy), (1, 6));
    let dragon = &lucy.objects[0];
    assert_eq!(
        dragon.grid,
        Some(GridSpec::Volume {
            resolution: GridSize::Vertices([8, 16, 8]),
            margin: 0.1
        })
    );
    assert!(dragon.mesh.triangle_count() > 870_000);
    assert!((dragon.mesh.bounds().size().y - 0.9).abs() < 1e-3);
    let floor = lucy.objects.iter().find(|o| o.name == "floor").unwrap();
    let floor_material = &lucy.materials[floor.mesh.material_ids[0] as usize];
    assert!(
        floor_material.normal_map.is_some(),
        "the Lucy room's floor is normal-mapped"
    );
    assert!(
        floor.mesh.tangents.is_some(),
        "tangents are generated for normal-mapped meshes"
    );
    assert!(matches!(lucy.lights[0].kind, LightKind::Spot { .. }));

    let med = ivg_scene::load(&scenes.join("mediterranean-room.toml")).unwrap();
    assert_eq!(count(&med), (3, 6));
    assert!(
        med.objects
            .iter()
            .filter(|o| matches!(
                o.grid,
                Some(GridSpec::Volume {
                    resolution: GridSize::Vertices([16, 16, 16]),
                    ..
                })
            ))
            .count()
            == 3
    );
    // Detail restores a full mesh's normals on its simplified copy, so every
    // object asking for detail is simplified (`ivg detail` refuses otherwise).
    for scene in [&lucy, &med] {
        for o in scene
            .objects
            .iter()
            .filter(|o| o.detail.apo || o.detail.atlas)
        {
            assert!(
                o.simplify.is_some(),
                "`{}` asks for detail without simplify",
                o.name
            );
        }
    }
    // The camera is inside the room (a camera outside sees only back faces).
    let b = med.bounds();
    let eye = med.cameras[0].position;
    assert!(
        eye.cmpgt(b.min).all() && eye.cmplt(b.max).all(),
        "{eye} outside {b:?}"
    );
}

/// Without the scans, a heritage scene's error names the scene file, the
/// missing scan, where the scan comes from and the script that fetches it.
/// Runs everywhere: the scene file is copied where its relative paths lead
/// nowhere.
#[test]
fn a_missing_scan_names_its_source_and_the_fetch_script() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
    let dir = std::env::temp_dir().join(format!("ivg-missing-scan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let copy = dir.join("lucy-room.toml");
    std::fs::copy(scenes.join("lucy-room.toml"), &copy).unwrap();
    let e = ivg_scene::load(&copy).unwrap_err().to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    for part in [
        "lucy-room.toml",
        "dragon_vrip.ply.gz",
        "does not exist",
        "Stanford",
        "fetch-assets",
    ] {
        assert!(e.contains(part), "`{part}` missing from: {e}");
    }
}

#[test]
fn tours_resolve_views_and_annotations() {
    let scene = ivg_scene::load(&example_path()).unwrap();
    assert_eq!(scene.cameras.len(), 2);
    assert_eq!(scene.cameras[1].name, "statue close-up");
    let tour = &scene.tour;
    assert_eq!(tour.steps.len(), 2);
    assert_eq!(tour.steps[0].camera, 0);
    assert_eq!(tour.steps[1].camera, 1);
    assert_eq!(tour.steps[1].light, ivg_scene::tour::TourLight::Indirect);
    assert_eq!(tour.annotations[0].id, "head");
    assert_eq!(tour.steps[1].annotations, ["head"]);
    let statue = scene.credits.iter().find(|c| c.object == "statue");
    assert!(statue.is_none(), "a procedural object has no credit");

    let view = "[[view]]\nname = \"a\"\nposition = [0, 1, 2]\ntarget = [0, 0, 0]\n";
    let twice = format!("{view}{view}");
    let e = parse_err(&twice);
    assert!(
        e.contains("view[1].name") && e.contains("already named `a`"),
        "{e}"
    );
    let e = parse_err(&format!(
        "{view}[tour]\n[[tour.step]]\ntitle = \"x\"\nview = \"b\"\n"
    ));
    assert!(
        e.contains("tour.step[0].view") && e.contains("views: a"),
        "{e}"
    );
    let e = parse_err("[tour]\n[[tour.step]]\ntitle = \"x\"\nannotations = [\"nope\"]\n");
    assert!(
        e.contains("tour.step[0].annotations") && e.contains("`nope`"),
        "{e}"
    );
    let e = parse_err("[tour]\nexposure = \"bright\"\n");
    assert!(e.contains("tour.exposure"), "{e}");
    let e = parse_err(
        "[[annotation]]\nid = \"a\"\ntext = \"t\"\nanchor = [0, 0, 0]\nnormal = [0, 0, 0]\n",
    );
    assert!(e.contains("annotation[0].normal"), "{e}");
}
