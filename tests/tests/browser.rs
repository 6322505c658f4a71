//! The published site in a real browser: Debian's Chromium (SwiftShader's
//! WebGPU) driven by `tests/browser/run.mjs` through playwright-core. This
//! test publishes the sites (the built-in room with a tour, the room with
//! its statue drawn from a surface bake, the Cornell box, a known-answer
//! scene, and two broken copies), renders the
//! references with the desktop renderer, runs the script and checks the
//! numbers it writes. Without Chromium, Node or `npm ci` in tests/browser
//! it skips, saying so; `IVG_REQUIRE_BROWSER=1` (CI) makes that a failure.
//! Artefacts (frames, tour screenshots, results.json) stay in
//! `target/tmp/browser/out`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use ivg_grid::{BakedGrid, Basis, GridKind, GridLayout, SurfaceBake};
use ivg_publish::{Budget, SiteInput};
use ivg_render::grid::CpuGrid;
use ivg_render::{LightMode, RenderOptions, Renderer, RendererSettings};
use ivg_scene::tour::{Annotation, TourStep};
use ivg_scene::{Camera, GridSize, GridSpec, Scene, SurfaceSpec};

/// Frame size of the image checks.
const SIZE: u32 = 256;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Chromium, Node and playwright-core, or why not.
fn prerequisites() -> Result<PathBuf, String> {
    if let Some(c) = std::env::var_os("IVG_CHROMIUM").map(PathBuf::from)
        && !c.exists()
    {
        return Err(format!(
            "IVG_CHROMIUM={}, which does not exist",
            c.display()
        ));
    }
    let chromium = std::env::var_os("IVG_CHROMIUM")
        .map(PathBuf::from)
        .or_else(|| {
            ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
                .into_iter()
                .map(PathBuf::from)
                .find(|p| p.exists())
        })
        .ok_or("no Chromium (apt-get install chromium, or set IVG_CHROMIUM)")?;
    let node = Command::new("node")
        .arg("--version")
        .output()
        .map_err(|e| format!("no Node.js ({e})"))?;
    // playwright-core's `engines`: Node 20 or later (Debian 12's own is 18).
    let version = String::from_utf8_lossy(&node.stdout).trim().to_string();
    let major: u32 = version
        .trim_start_matches('v')
        .split('.')
        .next()
        .and_then(|m| m.parse().ok())
        .unwrap_or(0);
    if major < 20 {
        return Err(format!(
            "Node.js 20 or later for playwright-core (`node --version` says `{version}`)"
        ));
    }
    let modules = root().join("tests/browser/node_modules/playwright-core");
    if !modules.exists() {
        return Err(format!(
            "no {} (run `PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci` in tests/browser)",
            modules.display()
        ));
    }
    Ok(chromium)
}

fn small_room() -> Scene {
    ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
        statue_triangles: 20_000,
        simplified_triangles: 2_000,
    })
}

/// A tour of two steps through two views, with one annotation each.
fn add_tour(scene: &mut Scene) {
    let b = scene.bounds();
    let c = b.center();
    let top = Vec3::new(c.x, b.min.y + 1.0, c.z);
    let floor = Vec3::new(c.x + 0.5, b.min.y, c.z + 0.5);
    // From the side, both anchors in view (15° and 9° off its axis).
    let side = Camera::look_at(
        "side",
        Vec3::new(c.x + 2.2, b.min.y + 1.6, c.z + 1.8),
        Vec3::new(c.x + 0.2, b.min.y + 0.6, c.z + 0.2),
        Vec3::Y,
        0.9,
    );
    scene.cameras.push(side);
    scene.tour.annotations = vec![
        Annotation {
            id: "statue".into(),
            text: "The statue".into(),
            anchor: top,
            normal: Vec3::Z,
        },
        Annotation {
            id: "floor".into(),
            text: "The floor".into(),
            anchor: floor,
            normal: Vec3::Y,
        },
    ];
    scene.tour.steps = vec![
        TourStep {
            title: "The room".into(),
            text: "Direct and baked light.".into(),
            camera: 0,
            light: Default::default(),
            annotations: vec!["statue".into()],
        },
        TourStep {
            title: "From the side".into(),
            text: "Indirect light only.".into(),
            camera: scene.cameras.len() - 1,
            light: ivg_scene::tour::TourLight::Indirect,
            annotations: vec!["floor".into(), "statue".into()],
        },
    ];
}

fn bake(simplified: &Scene) -> Vec<BakedGrid> {
    bake_all(simplified).0
}

/// The grids and surface bakes of `simplified`, 64 paths a vertex.
fn bake_all(simplified: &Scene) -> (Vec<BakedGrid>, Vec<SurfaceBake>) {
    let settings = ivg_testdata::scenes::settings_with_seed(64, 3, Vec3::ZERO, 7);
    let b = ivg_bake::bake(simplified, &settings).unwrap();
    (b.grids, b.surfaces)
}

fn publish(
    scene: &Scene,
    simplified: &Scene,
    grids: &[BakedGrid],
    dir: &Path,
    still: Option<ivg_publish::Still>,
) {
    publish_with(scene, simplified, (grids, &[]), dir, still);
}

fn publish_with(
    scene: &Scene,
    simplified: &Scene,
    (grids, surfaces): (&[BakedGrid], &[SurfaceBake]),
    dir: &Path,
    still: Option<ivg_publish::Still>,
) {
    let input = SiteInput {
        scene,
        simplified,
        grids,
        surfaces,
        details: &[],
        settings: RendererSettings::default(),
        basis: None,
        with_apo: true,
        with_atlas: true,
        still,
        allow_restricted: false,
    };
    let (site, report) = ivg_publish::publish(&input, Budget::default()).unwrap();
    site.write(dir).unwrap();
    eprintln!("{}:\n{report}", dir.display());
}

/// Exposure of the frame checks, chosen so that few pixels clip (where
/// both sides clip to 255 a comparison proves nothing): the built-in room
/// at exposure 1 clips 19% of its pixels, at 0.25 about 1%.
const ROOM_EXPOSURE: f32 = 0.25;

/// Exposure of the surface-bake site's indirect-only frame check.
const SURFACE_EXPOSURE: f32 = 1.0;

/// `ivg render`'s frame of camera 0 at `exposure` (RGBA8, sRGB).
fn reference(
    gpu: &ivg_render::GpuContext,
    simplified: &Scene,
    grids: &[BakedGrid],
    exposure: f32,
) -> Vec<u8> {
    reference_with(gpu, simplified, (grids, &[]), exposure, LightMode::Both)
}

/// [`reference`] with surface bakes attached, in light mode `light`.
fn reference_with(
    gpu: &ivg_render::GpuContext,
    simplified: &Scene,
    (grids, surfaces): (&[BakedGrid], &[SurfaceBake]),
    exposure: f32,
    light: LightMode,
) -> Vec<u8> {
    let mut r = Renderer::new(
        &gpu.device,
        &gpu.queue,
        simplified,
        RendererSettings::default(),
    )
    .unwrap();
    if !grids.is_empty() {
        r.set_grids(grids).unwrap();
    }
    if !surfaces.is_empty() {
        r.set_surfaces(surfaces).unwrap();
    }
    let camera = simplified.cameras[0].clone();
    let options = RenderOptions {
        light,
        exposure,
        ..RenderOptions::default()
    };
    r.capture_srgb(&camera, &options, SIZE, SIZE)
        .unwrap()
        .into_raw()
}

fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Robust image error of `a` against `b` (RGBA8 sRGB): the relative L1
/// error of the linear values Σ|a − b| / Σ b, and the share of pixels
/// whose largest channel differs by more than 8 of 255.
fn image_error(a: &[u8], b: &[u8]) -> (f64, f64) {
    let (mut num, mut den, mut off, mut n) = (0.0, 0.0, 0usize, 0usize);
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let mut worst = 0;
        for c in 0..3 {
            num += (srgb_to_linear(pa[c]) - srgb_to_linear(pb[c])).abs();
            den += srgb_to_linear(pb[c]);
            worst = worst.max(pa[c].abs_diff(pb[c]));
        }
        off += usize::from(worst > 8);
        n += 1;
    }
    (num / den.max(1e-12), off as f64 / n as f64)
}

fn save_png(path: &Path, rgba: &[u8]) {
    image::RgbaImage::from_raw(SIZE, SIZE, rgba.to_vec())
        .unwrap()
        .save(path)
        .unwrap();
}

/// The known-answer scene: a 2 × 2 m floor quad facing +Y under a 3D grid
/// whose irradiance varies linearly along x (exact under trilinear
/// interpolation), seen straight from above; indirect light only.
fn known_answer() -> (Scene, Vec<BakedGrid>, impl Fn(f32) -> [f32; 3]) {
    let albedo = Vec3::new(0.8, 0.6, 0.4);
    let mut scene = ivg_testdata::scenes::scene(
        vec![ivg_testdata::scenes::object(
            "floor",
            ivg_scene::shapes::quad("floor", 2.0, 2.0),
            0,
            Some(GridSpec::Volume {
                resolution: GridSize::Vertices([2, 2, 2]),
                margin: 0.0,
            }),
        )],
        vec![ivg_testdata::scenes::diffuse(albedo)],
        Vec::new(),
    );
    scene.cameras.push(Camera::look_at(
        "above",
        Vec3::new(0.0, 2.5, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        0.9,
    ));
    let layout = GridLayout {
        object: "floor".into(),
        kind: GridKind::Volume,
        resolution: [2, 2, 2],
        origin: Vec3::new(-1.0, -0.5, -1.0),
        basis: [Vec3::X, Vec3::Y, Vec3::Z],
        extent: Vec3::new(2.0, 1.0, 2.0),
        offset: 0.0,
    };
    // E_+y at x = −1 is 1.0·π, at x = +1 it is 3.0·π (per unit albedo).
    let e = |x: f32| 1.0 + (x + 1.0);
    let irradiance = (0..8)
        .map(|v| {
            let x = if v % 2 == 0 { -1.0 } else { 1.0 };
            let mut f = [0.0f32; 54];
            for (d, axis) in ivg_grid::grid::DIRECTIONS.iter().enumerate() {
                for c in 0..3 {
                    let i = *axis * std::f32::consts::PI * e(x);
                    for k in 0..3 {
                        f[ivg_grid::grid::irradiance_index(d, c, k)] = i[k];
                    }
                }
            }
            f
        })
        .collect();
    let grid = BakedGrid::from_values(layout, irradiance, Vec::new()).unwrap();
    // The texels hold π·e at the two ends in f16; the lookup interpolates
    // them linearly, and the pass draws albedo/π times that.
    let at = move |x: f32| half::f16::from_f32(std::f32::consts::PI * e(x)).to_f32();
    let pixel = move |x: f32| {
        let t = (x + 1.0) / 2.0;
        let irradiance = at(-1.0) * (1.0 - t) + at(1.0) * t;
        let radiance = (albedo * irradiance / std::f32::consts::PI).to_array();
        ivg_render::ToneMap::AcesFitted.display_srgb(radiance, 1.0)
    };
    (scene, vec![grid], pixel)
}

#[test]
fn published_sites_in_chromium() {
    let chromium = match prerequisites() {
        Ok(c) => c,
        Err(why) => {
            if std::env::var_os("IVG_REQUIRE_BROWSER").is_some_and(|v| v == "1") {
                panic!("IVG_REQUIRE_BROWSER=1 but {why}");
            }
            eprintln!("SKIPPED: the browser tests need {why}");
            return;
        }
    };
    let Some(gpu) = ivg_testdata::gpu::gpu() else {
        return;
    };
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("browser");
    let sites = base.join("sites");
    let out = base.join("out");
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&sites).unwrap();

    // The built-in room, small, with a tour.
    let mut room = small_room();
    let (room_simplified, _) = ivg_scene::simplify::simplify_scene(&room);
    add_tour(&mut room);
    let mut room_drawn = room_simplified.clone();
    room_drawn.cameras = room.cameras.clone();
    let room_grids = bake(&room_simplified);
    let room_reference = reference(&gpu, &room_simplified, &room_grids, ROOM_EXPOSURE);
    // The desktop frame as the still image shown where WebGPU is missing.
    let mut still = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_raw(SIZE, SIZE, room_reference.clone())
        .unwrap()
        .write_to(&mut still, image::ImageFormat::Png)
        .unwrap();
    let still = ivg_publish::Still {
        png: still.into_inner(),
        camera: 0,
        size: (SIZE, SIZE),
    };
    publish(
        &room,
        &room_drawn,
        &room_grids,
        &sites.join("room"),
        Some(still),
    );

    // The room with its statue drawn from a surface bake (its 3D grid
    // replaced): the *_surface pipelines with binding 17. Compared with
    // indirect light only, where the statue's light is all the bake's, and
    // against the same frame without the bake, to show the check sees it.
    let mut surface_room = small_room();
    assert_eq!(surface_room.scans_as_surfaces(SurfaceSpec::DEFAULT), 1);
    let (surface_simplified, _) = ivg_scene::simplify::simplify_scene(&surface_room);
    let (surface_grids, surfaces) = bake_all(&surface_simplified);
    assert_eq!(surfaces.len(), 1);
    let surface_reference = reference_with(
        &gpu,
        &surface_simplified,
        (&surface_grids, &surfaces),
        SURFACE_EXPOSURE,
        LightMode::Indirect,
    );
    let surface_direct_reference = reference_with(
        &gpu,
        &surface_simplified,
        (&surface_grids, &surfaces),
        ROOM_EXPOSURE,
        LightMode::Direct,
    );
    let no_surface_reference = reference_with(
        &gpu,
        &surface_simplified,
        (&surface_grids, &[]),
        SURFACE_EXPOSURE,
        LightMode::Indirect,
    );
    publish_with(
        &surface_room,
        &surface_simplified,
        (&surface_grids, &surfaces),
        &sites.join("surface"),
        None,
    );

    // Compute twin queries: 1,200 points and normals in and around the statue's grid.
    let twin_grid = room_grids
        .iter()
        .position(|g| g.layout.kind == GridKind::Volume)
        .unwrap();
    let cpu = CpuGrid::with_basis(
        &room_grids[twin_grid],
        Basis::default_for(&room_grids[twin_grid]),
    )
    .unwrap();
    let (lo, hi) = room_grids[twin_grid]
        .layout
        .positions()
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    let mut state = 0x2545_f491_u32;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        f32::from(u16::try_from(state >> 16).unwrap()) / 65535.0
    };
    let queries: Vec<(Vec3, Vec3)> = (0..1200)
        .map(|_| {
            let p = lo + (hi - lo) * Vec3::new(next(), next(), next());
            let n = (Vec3::new(next(), next(), next()) * 2.0 - 1.0).normalize_or(Vec3::Y);
            (p, n)
        })
        .collect();
    let bytes: Vec<u8> = queries
        .iter()
        .flat_map(|(p, n)| [p.x, p.y, p.z, 0.0, n.x, n.y, n.z, 0.0])
        .flat_map(f32::to_le_bytes)
        .collect();
    std::fs::create_dir_all(sites.join("room/test")).unwrap();
    std::fs::write(sites.join("room/test/twin-queries.bin"), bytes).unwrap();

    // Broken copies: a grid file missing, a mesh corrupt.
    for copy in ["room-missing", "room-corrupt"] {
        let status = Command::new("cp")
            .args(["-r"])
            .arg(sites.join("room"))
            .arg(sites.join(copy))
            .status()
            .unwrap();
        assert!(status.success());
    }
    let grid_file = std::fs::read_dir(sites.join("room-missing/grids"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::remove_file(grid_file).unwrap();
    let mesh_file = std::fs::read_dir(sites.join("room-corrupt/meshes"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let mut glb = std::fs::read(&mesh_file).unwrap();
    glb[0] = b'x';
    std::fs::write(&mesh_file, glb).unwrap();

    // The known-answer scene.
    let (known, known_grids, known_pixel) = known_answer();
    publish(&known, &known, &known_grids, &sites.join("known"), None);
    let known_desktop = reference(&gpu, &known, &known_grids, 1.0);

    // The Cornell box, where the shared scans are.
    let cornell = ivg_testdata::asset("cornell/CornellBox-Original.obj").map(|_| {
        let scene = ivg_scene::load(&root().join("assets/scenes/cornell-box.toml")).unwrap();
        let (simplified, _) = ivg_scene::simplify::simplify_scene(&scene);
        let grids = bake(&simplified);
        publish(&scene, &simplified, &grids, &sites.join("cornell"), None);
        reference(&gpu, &simplified, &grids, 1.0)
    });

    let mut site_names = serde_json::json!({
        "room": "room", "room-missing": "room-missing", "room-corrupt": "room-corrupt", "known": "known",
        "surface": "surface",
    });
    if cornell.is_some() {
        site_names["cornell"] = "cornell".into();
    }
    if let Some(lucy) = std::env::var_os("IVG_BROWSER_LUCY_SITE") {
        // A site published by hand (`ivg publish assets/scenes/lucy-room.toml -o …`) for the load figure.
        let status = Command::new("cp")
            .arg("-r")
            .arg(&lucy)
            .arg(sites.join("lucy"))
            .status()
            .unwrap();
        assert!(status.success());
        site_names["lucy"] = "lucy".into();
    }
    let config = serde_json::json!({
        "chromium": chromium, "root": sites, "out": out, "sites": site_names,
        "size": [SIZE, SIZE], "twinGrid": twin_grid,
        "exposures": {"room": ROOM_EXPOSURE, "cornell": 1.0, "surface": SURFACE_EXPOSURE},
        "lights": {"surface": "indirect"},
    });
    let config_path = base.join("config.json");
    std::fs::write(&config_path, serde_json::to_vec_pretty(&config).unwrap()).unwrap();
    let run = Command::new("node")
        .arg(root().join("tests/browser/run.mjs"))
        .arg(&config_path)
        .current_dir(root().join("tests/browser"))
        .output()
        .unwrap();
    eprintln!(
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        run.status.success(),
        "run.mjs failed (artefacts in {})",
        out.display()
    );

    // The compute twin against the CPU twin, at the Rust tests' tolerance.
    let results = std::fs::read(out.join("twin-results.bin")).unwrap();
    let got: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&results);
    assert_eq!(got.len(), queries.len());
    let mut worst = 0f32;
    for ((p, n), g) in queries.iter().zip(&got) {
        let want = cpu.reconstruct(*p, *n);
        let err = (want - Vec3::new(g[0], g[1], g[2])).abs().max_element();
        worst = worst.max(err);
        assert!(
            err <= 2f32.powi(-11) * want.max_element().max(1.0),
            "{p} {n}: browser {g:?}, CPU {want}"
        );
    }
    eprintln!(
        "compute twin: {} queries, worst |browser − CPU| {worst:.2e}",
        queries.len()
    );

    // The known-answer frame: every pixel whose centre is well inside the
    // quad within 1 of 255 of the analytic value; the background black.
    let frame = std::fs::read(out.join("known-answer.rgba")).unwrap();
    let camera = &known.cameras[0];
    let view_proj = ivg_render::direct::camera_view_proj(camera, 1.0);
    let inverse = view_proj.inverse();
    let (mut checked, mut worst_lsb) = (0, 0u8);
    for j in 0..SIZE {
        for i in 0..SIZE {
            let ndc = glam::Vec2::new(
                (i as f32 + 0.5) / SIZE as f32 * 2.0 - 1.0,
                1.0 - (j as f32 + 0.5) / SIZE as f32 * 2.0,
            );
            let a = inverse.project_point3(ndc.extend(0.0));
            let b = inverse.project_point3(ndc.extend(0.5));
            let t = a.y / (a.y - b.y);
            let hit = a + (b - a) * t;
            let at = ((j * SIZE + i) * 4) as usize;
            let px = &frame[at..at + 3];
            let margin = 2.0 * 2.0 * (0.45f32).tan() * 2.5 / SIZE as f32;
            if hit.x.abs() < 1.0 - margin && hit.z.abs() < 1.0 - margin {
                let want = known_pixel(hit.x).map(|v| (v * 255.0).round() as u8);
                for c in 0..3 {
                    worst_lsb = worst_lsb.max(px[c].abs_diff(want[c]));
                    assert!(
                        px[c].abs_diff(want[c]) <= 1,
                        "pixel ({i}, {j}) at x = {}: {px:?}, analytic {want:?}",
                        hit.x
                    );
                }
                checked += 1;
            } else if hit.x.abs() > 1.0 + margin || hit.z.abs() > 1.0 + margin {
                assert_eq!(px, [0, 0, 0], "background pixel ({i}, {j})");
            }
        }
    }
    assert!(checked > 10_000, "{checked} quad pixels");
    let (desktop_err, _) = image_error(&known_desktop, &frame);
    eprintln!(
        "known-answer frame: {checked} pixels within {worst_lsb} of 255 of the analytic value; desktop vs browser relative error {desktop_err:.2e}"
    );

    // The browser against `ivg render` at the scene camera.
    let surface_browser = std::fs::read(out.join("frame-surface.rgba")).unwrap();
    let (without, _) = image_error(&surface_browser, &no_surface_reference);
    eprintln!(
        "surface: browser vs ivg render without the surface bake: relative L1 error {without:.4}"
    );
    assert!(
        without > 0.05,
        "the surface bake's light is {without} of the frame: the check cannot see it"
    );
    let mut frames = vec![
        ("room", room_reference),
        ("surface", surface_reference),
        ("surface-direct", surface_direct_reference),
    ];
    if let Some(c) = cornell {
        frames.push(("cornell", c));
    }
    for (name, want) in frames {
        let got = std::fs::read(out.join(format!("frame-{name}.rgba"))).unwrap();
        save_png(&out.join(format!("frame-{name}-desktop.png")), &want);
        save_png(&out.join(format!("frame-{name}-browser.png")), &got);
        let (relative, off) = image_error(&got, &want);
        let clipped = want
            .chunks_exact(4)
            .filter(|p| p[..3].contains(&255))
            .count() as f64
            / f64::from(SIZE * SIZE);
        eprintln!(
            "{name}: browser vs ivg render at {SIZE}²: relative L1 error {relative:.4}, {:.3}% of pixels off by more than 8/255 ({:.1}% of the reference clipped)",
            100.0 * off,
            100.0 * clipped
        );
        assert!(
            clipped < 0.05,
            "{name}: {clipped} of the reference's pixels clip; lower its exposure"
        );
        assert!(
            relative < 0.02 && off < 0.01,
            "{name}: relative error {relative}, {off} of pixels off"
        );
    }

    // Decoded meshes equal the simplified meshes, triangle by triangle up
    // to rotation, within half a quantisation step.
    for o in room_simplified
        .objects
        .iter()
        .filter(|o| !o.mesh.triangles.is_empty())
    {
        let slug: String = o
            .name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect();
        let data =
            std::fs::read(out.join(format!("mesh-{}.f32", slug.replace("--", "-")))).unwrap();
        let corners: Vec<[f32; 3]> = bytemuck::pod_collect_to_vec(&data);
        assert_eq!(corners.len(), 3 * o.mesh.triangles.len(), "{}", o.name);
        let b = o.mesh.bounds();
        let step = (b.max - b.min) / 65535.0 * 0.51 + Vec3::splat(1e-6);
        let key = |p: Vec3| {
            ((p - b.min) / (b.max - b.min).max(Vec3::splat(1e-9)) * 4096.0)
                .round()
                .as_ivec3()
        };
        let mut remaining: std::collections::HashMap<[glam::IVec3; 3], usize> = Default::default();
        for t in &o.mesh.triangles {
            let mut k = t.map(|v| key(o.mesh.positions[v as usize]));
            let min = (0..3).min_by_key(|&r| (k[r].x, k[r].y, k[r].z)).unwrap();
            k.rotate_left(min);
            *remaining.entry(k).or_default() += 1;
        }
        for tri in corners.chunks_exact(3) {
            let mut k = [0, 1, 2].map(|c| key(Vec3::from(tri[c])));
            let min = (0..3).min_by_key(|&r| (k[r].x, k[r].y, k[r].z)).unwrap();
            k.rotate_left(min);
            if let Some(n) = remaining.get_mut(&k).filter(|n| **n > 0) {
                *n -= 1;
            } else {
                // A corner on a rounding boundary: find the triangle by distance.
                let found = o.mesh.triangles.iter().any(|t| {
                    (0..3).any(|r| {
                        (0..3).all(|c| {
                            ((Vec3::from(tri[c]) - o.mesh.positions[t[(c + r) % 3] as usize]).abs()
                                - step)
                                .max_element()
                                <= 0.0
                        })
                    })
                });
                assert!(
                    found,
                    "{}: a decoded triangle {tri:?} is no simplified triangle",
                    o.name
                );
            }
        }
    }
    eprintln!("browser artefacts: {}", out.display());
}

/// The viewer's JavaScript passes `tsc --checkJs` with the WebGPU types
/// (`crates/publish/web/jsconfig.json`).
#[test]
fn viewer_scripts_typecheck() {
    let tsc = root().join("tests/browser/node_modules/typescript/bin/tsc");
    if let Err(why) = prerequisites().and_then(|_| {
        tsc.exists()
            .then_some(())
            .ok_or_else(|| format!("no {}", tsc.display()))
    }) {
        if std::env::var_os("IVG_REQUIRE_BROWSER").is_some_and(|v| v == "1") {
            panic!("IVG_REQUIRE_BROWSER=1 but {why}");
        }
        eprintln!("SKIPPED: the type check needs {why}");
        return;
    }
    let out = Command::new("node")
        .arg(&tsc)
        .arg("-p")
        .arg(root().join("crates/publish/web/jsconfig.json"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "tsc --checkJs:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
