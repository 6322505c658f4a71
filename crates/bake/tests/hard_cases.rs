//! Hard cases of the light transport and the grid files, one test per case,
//! each stating its invariant. Scenes are small scene-file texts; hostile
//! files are generated in a temporary folder.
//!
//! Memory cases run in a child process (this test binary again, one
//! `#[ignore]`d test selected by name) under `IVG_MEMORY_LIMIT = 128 MiB` and
//! report the child's peak resident memory (`VmHWM`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ivg_testdata::fresh_temp_dir;
use std::path::Path;

use glam::Vec3;
use ivg_bake::{BakeSettings, Baker, PrimRef, Tracer, VertexSample};
use ivg_grid::Precision;
use ivg_grid::grid::irradiance_index;
use ivg_measure::LinearImage;
use ivg_scene::Scene;
use ivg_testdata::scenes::{emissive_ceiling_toml, settings_with_seed};
use ivg_testdata::survey;

const CHILD_LIMIT: u64 = 128 << 20;
const CHILD_ENV: &str = "IVG_HARD_CASE_CHILD";

/// Hemisphere indices of [`ivg_grid::grid`]: +x, −x, +y, −y, +z, −z.
const PY: usize = 2;
const NY: usize = 3;

fn scene(text: &str) -> Scene {
    ivg_scene::scene_file::parse(Path::new("hard.toml"), text).unwrap()
}

fn settings(samples: u32, bounces: u32) -> BakeSettings {
    settings_with_seed(samples, bounces, Vec3::ZERO, 7)
}

/// The irradiance component along axis `y` of hemisphere `d`, red channel:
/// `I_d · ŷ` (negative for the −y hemisphere).
fn iy(s: &VertexSample, d: usize) -> f32 {
    s.irradiance[irradiance_index(d, 0, 1)]
}

/// The emissive 4 × 4 ceiling most cases light their scene with.
fn ceiling() -> String {
    emissive_ceiling_toml(4.0)
}

const TWIN: &str = r#"
[[object]]
name = "twin"
shape = { kind = "quad", size = [4.0, 4.0] }
translate = [0.0, 1.0, 0.0]
material = { base_color = [0.5, 0.5, 0.5] }
"#;

// ------------------------------------------------------------- ties

/// Coincident, coplanar, opposite-facing triangles (an emissive ceiling and
/// a second skin lying in its plane, facing up): the face that faces the ray
/// wins the tie, whichever object comes first, so the irradiance below is
/// the ceiling's alone (not ~9% lower) and no ray counts as a back face.
#[test]
fn coplanar_opposite_faces_tie_goes_to_the_front_face() {
    let alone = scene(&ceiling());
    let p = Vec3::new(0.1, 0.5, -0.2);
    let s = settings(1024, 1);
    let reference = Baker::new(&alone, s).unwrap().bake_point(p, 0, 0);
    assert!(iy(&reference, PY) > 0.5, "{}", iy(&reference, PY));
    for text in [
        format!("{}{TWIN}", ceiling()),
        format!("{TWIN}{}", ceiling()),
    ] {
        let both = scene(&text);
        let got = Baker::new(&both, s).unwrap().bake_point(p, 0, 0);
        let (a, b) = (iy(&reference, PY), iy(&got, PY));
        assert!(
            (a - b).abs() <= 1e-4 * a,
            "ceiling alone {a}, with its twin {b}"
        );
        assert_eq!(got.backface_ratio, 0.0);
    }
}

// ------------------------------------------------------------- margin 0

/// A floor under a uniform sky of radiance 1 (set in the settings).
const FLOOR: &str = r#"
[[object]]
name = "floor"
shape = { kind = "quad", size = [4.0, 4.0] }
material = { base_color = [0.5, 0.5, 0.5] }
"#;

/// A grid vertex exactly on a surface (what a margin-0 grid puts on a wall)
/// belongs to the surface's front side: its rays into the surface see the
/// surface (they do not leak through it to the sky), so it bakes the value
/// of a vertex just in front, within the noise, and is not a back-face vertex.
#[test]
fn grid_vertex_on_a_wall_belongs_to_its_front_side() {
    let floor = scene(FLOOR);
    let s = BakeSettings {
        environment: Vec3::ONE,
        ..settings(4096, 2)
    };
    let baker = Baker::new(&floor, s).unwrap();
    let on = baker.bake_point(Vec3::new(0.25, 0.0, -0.5), 0, 0);
    let above = baker.bake_point(Vec3::new(0.25, 1e-3, -0.5), 0, 1);
    let (a, b) = (-iy(&on, NY), -iy(&above, NY));
    let sigma = (on.std_error[NY].powi(2) + above.std_error[NY].powi(2)).sqrt();
    assert!(
        (a - b).abs() <= 5.0 * sigma,
        "on the floor {a}, 1 mm above {b} (σ {sigma})"
    );
    // Leaking rays would see the sky below (π·1); the floor gives ~0.5·π.
    assert!(
        a > 0.25 * std::f32::consts::PI && a < 0.75 * std::f32::consts::PI,
        "{a}"
    );
    assert_eq!(on.backface_ratio, 0.0);
    assert_eq!(on.nan_samples, 0);
}

// ------------------------------------------------------------- singular lights

/// A grid vertex next to a point light (1 mm above a light that is itself
/// 1 mm above a floor) bakes a finite value with no dropped samples, equal
/// within 5σ to the analytic one-bounce irradiance from the floor. ivg needs
/// no clamp or exclusion radius there: the bake never evaluates the light's
/// `I/d²` at the vertex (punctual light is drawn per frame), only at surface
/// points, where `d` is bounded by the light's height above the surface.
#[test]
fn grid_vertex_next_to_a_point_light_is_finite_and_right() {
    let h = 1e-3f64;
    let z = 2.0 * h;
    let (rho, intensity) = (0.8f64, 5.0f64);
    let text = format!(
        r#"
[[object]]
name = "floor"
shape = {{ kind = "quad", size = [40.0, 40.0] }}
material = {{ base_color = [{rho}, {rho}, {rho}] }}
[[light]]
kind = "point"
position = [0.0, {h}, 0.0]
intensity = {intensity}
"#
    );
    let s = scene(&text);
    let baker = Baker::new(&s, settings(8192, 1)).unwrap();
    let got = baker.bake_point(Vec3::new(0.0, z as f32, 0.0), 0, 0);
    assert_eq!(got.nan_samples, 0);
    assert!(got.irradiance.iter().all(|v| v.is_finite()));
    // E = ∫ L(r) cosθ dω over the floor, L = ρ/π · I h / (r² + h²)^{3/2},
    // cosθ = z/√(r²+z²), dω = cosθ dA / (r²+z²): a 1D integral over r
    // (substituted r = z·tan φ for an even grid over the hemisphere).
    let n = 200_000;
    let mut e = 0.0;
    for i in 0..n {
        let phi = (i as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
        let r = z * phi.tan();
        let dr = z / phi.cos().powi(2) * std::f64::consts::FRAC_PI_2 / n as f64;
        let l = rho / std::f64::consts::PI * intensity * h / (r * r + h * h).powf(1.5);
        let cos2 = z * z / (r * r + z * z);
        e += 2.0 * std::f64::consts::PI * r * dr * l * cos2 / (r * r + z * z);
    }
    let baked = -f64::from(iy(&got, NY));
    let sigma = f64::from(got.std_error[NY]);
    assert!(
        (baked - e).abs() <= 5.0 * sigma + 1e-3 * e,
        "baked {baked}, analytic {e}, σ {sigma}"
    );
}

/// A point light lying exactly on a surface, and a grid vertex exactly at a
/// light, give finite values with no dropped samples (a zero distance to a
/// light contributes nothing instead of dividing by zero).
#[test]
fn light_on_a_surface_and_vertex_at_a_light_are_finite() {
    let text = r#"
[[object]]
name = "floor"
shape = { kind = "quad", size = [4.0, 4.0] }
[[light]]
kind = "point"
position = [0.0, 0.0, 0.0]
intensity = 1000000.0
[[light]]
kind = "spot"
position = [0.5, 0.25, 0.0]
direction = [1.0, 0.0, 0.0]
intensity = 1000000.0
"#;
    let s = scene(text);
    let baker = Baker::new(&s, settings(1024, 3)).unwrap();
    for p in [
        Vec3::new(0.0, 0.25, 0.0),
        Vec3::new(0.5, 0.25, 0.0),
        Vec3::ZERO,
    ] {
        let got = baker.bake_point(p, 0, 0);
        assert_eq!(got.nan_samples, 0, "{p}");
        assert!(got.irradiance.iter().all(|v| v.is_finite()), "{p}");
        assert!(got.std_error.iter().all(|v| v.is_finite()), "{p}");
    }
}

/// A spot aimed along a floor from 1 cm above it: its cone grazes the floor,
/// which it reaches at angles down to 0° (irradiance `I cos θ / d²` → 0
/// there, never a division by a vanishing cosine). Invariant: finite, no
/// dropped samples, and two seeds agree within their standard errors
/// (bounded variance: no rare enormous samples).
#[test]
fn grazing_spot_is_finite_with_bounded_variance() {
    let text = r#"
[[object]]
name = "floor"
shape = { kind = "quad", size = [10.0, 10.0] }
[[light]]
kind = "spot"
position = [0.0, 0.01, 0.0]
direction = [1.0, 0.0, 0.0]
intensity = 100.0
outer_cone_deg = 40
"#;
    let s = scene(text);
    let p = Vec3::new(2.0, 0.3, 0.0);
    let seeded = |seed| {
        let baker = Baker::new(
            &s,
            BakeSettings {
                seed,
                ..settings(4096, 2)
            },
        )
        .unwrap();
        baker.bake_point(p, 0, 0)
    };
    let (a, b) = (seeded(7), seeded(8));
    for got in [&a, &b] {
        assert_eq!(got.nan_samples, 0);
        assert!(got.irradiance.iter().all(|v| v.is_finite()));
    }
    // The floor below is lit: light arrives through the −y hemisphere.
    let (ea, eb) = (-iy(&a, NY), -iy(&b, NY));
    let sigma = f32::hypot(a.std_error[NY], b.std_error[NY]);
    assert!(ea > 0.0 && eb > 0.0, "{ea} {eb}");
    assert!((ea - eb).abs() <= 5.0 * sigma, "{ea} vs {eb}, σ {sigma}");
}

// ------------------------------------------------------------- extremes

fn box_scene(albedo: f32, emission: f32) -> Scene {
    scene(&format!(
        r#"
[[object]]
name = "floor"
shape = {{ kind = "quad", size = [2.0, 2.0] }}
material = {{ base_color = [{albedo}, {albedo}, {albedo}] }}
[[object]]
name = "ceiling"
shape = {{ kind = "quad", size = [2.0, 2.0] }}
rotate_deg = [180.0, 0.0, 0.0]
translate = [0.0, 1.0, 0.0]
material = {{ base_color = [{albedo}, {albedo}, {albedo}], emission = [{emission}, {emission}, {emission}] }}
"#
    ))
}

/// Emission up to 10⁶ with albedo 1 (light bouncing between two white
/// planes until the bounce limit) stays finite, and the bake is linear in
/// emission: 10⁶ times the emission gives 10⁶ times the irradiance.
#[test]
fn emission_up_to_a_million_is_finite_and_linear() {
    let p = Vec3::new(0.0, 0.5, 0.0);
    let s = settings(512, 16);
    let one = Baker::new(&box_scene(1.0, 1.0), s)
        .unwrap()
        .bake_point(p, 0, 0);
    let big = Baker::new(&box_scene(1.0, 1e6), s)
        .unwrap()
        .bake_point(p, 0, 0);
    assert_eq!(big.nan_samples, 0);
    assert!(iy(&one, PY) > 0.5, "{}", iy(&one, PY));
    // Components that cancel (x, z) are compared at the scale of the largest.
    let scale = big.irradiance.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    for (a, b) in one.irradiance.iter().zip(&big.irradiance) {
        assert!(b.is_finite());
        assert!((b - a * 1e6).abs() <= 1e-5 * scale, "{a} → {b}");
    }
}

/// Albedo 0: nothing is reflected, so a vertex below an emissive ceiling
/// over a black floor sees exactly zero from below and the ceiling from above.
#[test]
fn albedo_zero_reflects_nothing() {
    let p = Vec3::new(0.0, 0.5, 0.0);
    let got = Baker::new(&box_scene(0.0, 1.0), settings(512, 8))
        .unwrap()
        .bake_point(p, 0, 0);
    assert_eq!(iy(&got, NY), 0.0);
    assert!(iy(&got, PY) > 0.0);
}

/// Triangles whose corners are infinite, or so large that their bounds
/// overflow f32, are an error from the tracer, never a panic inside obvhs.
#[test]
fn non_finite_geometry_is_an_error_not_a_panic() {
    let prim = PrimRef {
        object: 0,
        triangle: 0,
    };
    for corners in [
        [Vec3::ZERO, Vec3::X, Vec3::splat(f32::INFINITY)],
        [Vec3::splat(-3e38), Vec3::X, Vec3::splat(3e38)],
        [Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 0.0, 0.0)],
    ] {
        let e = Tracer::from_triangles(vec![corners], vec![prim]);
        assert!(e.is_err(), "{corners:?} was accepted");
    }
}

// ------------------------------------------------------------- grid files

/// Values beyond f16's range (65504) cannot go into an f16 grid file: the
/// write is an error naming the file, the vertex and the channel and saying
/// to write f32 (no `inf` is ever stored for the GPU to read); f32 keeps them.
#[test]
fn f16_overflow_is_a_clear_error_and_f32_keeps_it() {
    let text = format!(
        "{}\n[[object]]\nname = \"floor\"\nshape = {{ kind = \"quad\", size = [2.0, 2.0] }}\n\
translate = [0.0, 0.0, 0.0]\ngrid = {{ kind = \"planar\", resolution = [2, 2] }}\n",
        ceiling().replace("1.0, 1.0, 1.0]", "1000000.0, 1000000.0, 1000000.0]")
    );
    let s = scene(&text);
    let baked = ivg_bake::bake(&s, &settings(64, 1)).unwrap();
    let grid = &baked.grids[0];
    let dir = fresh_temp_dir("f16");
    let path = dir.join("floor.exr");
    let e = ivg_grid::write_grid(&path, grid, Precision::F16)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("floor.exr") && e.contains("f16") && e.contains("vertex") && e.contains("f32"),
        "{e}"
    );
    assert!(!path.exists());
    ivg_grid::write_grid(&path, grid, Precision::F32).unwrap();
    assert_eq!(&ivg_grid::read_grid(&path).unwrap(), grid);
}

// ------------------------------------------------------------- memory (child processes)

fn run_child(name: &str) -> String {
    let limit = CHILD_LIMIT.to_string();
    ivg_testdata::child::run_ignored_test(
        name,
        &[(CHILD_ENV, "1"), (ivg_scene::budget::LIMIT_ENV, &limit)],
    )
}

fn is_child() -> bool {
    std::env::var_os(CHILD_ENV).is_some()
}

fn assert_refused_under_budget(child: &str, names: &[&str]) {
    let text = run_child(child);
    let peak = ivg_testdata::child::peak_bytes(&text);
    for name in names {
        assert!(
            text.contains(name),
            "{child}: error should name {name}:\n{text}"
        );
    }
    assert!(text.contains("memory limit"), "{child}:\n{text}");
    assert!(
        peak < CHILD_LIMIT,
        "{child}: peak {peak} over {CHILD_LIMIT}"
    );
    println!("{child}: refused, peak {:.1} MiB", peak as f64 / 1048576.0);
}

/// A 1 KB EXR whose data window claims 10⁹ pixels is refused from its
/// header, as an image and as a grid file, with the file named, before any
/// pixel is allocated.
#[test]
fn exr_data_window_bomb_is_refused_under_budget() {
    assert_refused_under_budget("child_exr_bomb", &["bomb.exr", "100000x10000"]);
}

#[test]
#[ignore = "run by exr_data_window_bomb_is_refused_under_budget in a child process"]
fn child_exr_bomb() {
    if !is_child() {
        return;
    }
    let path = fresh_temp_dir("exr-bomb").join("bomb.exr");
    let image = LinearImage {
        width: 1,
        height: 1,
        pixels: vec![[1.0, 2.0, 3.0]],
    };
    ivg_measure::write_image(&path, &image).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("a dataWindow attribute")
        + key.len()
        + 4;
    // xMin, yMin, xMax, yMax: 100 000 × 10 000 pixels.
    for (k, v) in [0i32, 0, 99_999, 9_999].into_iter().enumerate() {
        bytes[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&path, &bytes).unwrap();
    let e = ivg_measure::read_image(&path).unwrap_err().to_string();
    let g = ivg_grid::read_grid(&path).unwrap_err().to_string();
    assert!(g.contains("memory limit"), "{g}");
    ivg_testdata::child::report(&e);
}

/// Grids that fit the budget one by one but not together (three planar
/// grids of 150×150 vertices, 44 MiB each at 2048 bytes a vertex, under
/// 128 MiB) are refused before the bake starts, naming the grid that
/// crosses the limit.
#[test]
fn grid_vertices_summed_over_the_scene_are_bounded() {
    assert_refused_under_budget("child_grid_sum", &["object `c`", "3 grids"]);
}

#[test]
#[ignore = "run by grid_vertices_summed_over_the_scene_are_bounded in a child process"]
fn child_grid_sum() {
    if !is_child() {
        return;
    }
    let mut text = ceiling();
    for (i, name) in ["a", "b", "c"].iter().enumerate() {
        text.push_str(&format!(
            "[[object]]\nname = \"{name}\"\nshape = {{ kind = \"quad\", size = [1.0, 1.0] }}\n\
translate = [{}, 0.0, 0.0]\ngrid = {{ kind = \"planar\", resolution = [150, 150] }}\n",
            i as f32 * 1.5 - 1.5
        ));
    }
    let s = scene(&text);
    let e = match ivg_bake::bake(&s, &settings(16, 1)) {
        Ok(_) => panic!("the bake ran"),
        Err(e) => e.to_string(),
    };
    ivg_testdata::child::report(&e);
}

// ------------------------------------------------------------- survey coordinates

/// Where the translated copy of the scene goes: x ≈ 5·10⁵, z ≈ 4·10⁶ (f32
/// spacing 0.03 m and 0.5 m there).
const SURVEY: glam::DVec3 = glam::DVec3::new(512_345.678, 250.0, 4_123_456.789);

/// The 11K-triangle dragon of ../shared, or `None` (with a "skipping" line).
fn shared_dragon() -> Option<ivg_scene::Mesh> {
    let p = ivg_testdata::asset("scans/dragon_vrip_res4.ply.gz")?;
    let mut asset = ivg_scene::load_asset(&p).unwrap();
    Some(asset.meshes.remove(0))
}

/// The dragon on a floor before a wall, lit by one spot, every position
/// written in the frame moved by `shift` (f64 in the file text); a 3D grid
/// on the dragon and a 2D grid on the floor.
fn dragon_room(dir: &Path, dragon: &ivg_scene::Mesh, shift: glam::DVec3) -> Scene {
    let positions = dragon
        .positions
        .iter()
        .map(|p| (dragon.origin + p.as_dvec3() + shift).to_array());
    survey::write_double_ply(&dir.join("dragon.ply"), positions, &dragon.triangles).unwrap();
    let b = dragon.bounds();
    let at = |x: f32, y: f32, z: f32| (shift + glam::Vec3::new(x, y, z).as_dvec3()).to_array();
    let c = b.center();
    let places = survey::RoomPlaces {
        eye: at(c.x + 0.3, c.y + 0.2, c.z + 0.4),
        centre: at(c.x, c.y, c.z),
        floor: at(c.x, b.min.y, c.z),
        wall: at(c.x, b.min.y + 0.15, b.min.z - 0.1),
        spot: at(c.x + 0.15, b.max.y + 0.25, c.z + 0.2),
    };
    let text = survey::room_toml(&places, Some([0.6, 0.6, 0.6]));
    let path = dir.join("room.toml");
    std::fs::write(&path, text).unwrap();
    ivg_scene::load(&path).unwrap()
}

/// Translation invariance: the same scene (a real 11K-triangle scan, a floor
/// and a wall placed by `translate`, one spot) at the origin and at
/// (512345.678, 250, 4123456.789), same seed, gives grids whose layouts
/// agree in f64 world coordinates to 0.1 mm and whose values agree to f32
/// rounding of the relative geometry (the same valid/invalid states; each
/// valid vertex equal to 10⁻⁴ of the largest value or, where a path grazing
/// an edge of the rounded geometry went the other way, within the noise of
/// two estimates, 4·σ·√2), the
/// same ray count to 10⁻³, a bake time within 1.5×
/// of the origin's (best of three each, interleaved), and grid files that
/// record the survey origin in f64.
#[test]
fn translation_to_survey_coordinates_changes_nothing() {
    let Some(dragon) = shared_dragon() else {
        return;
    };
    let (da, db) = (
        fresh_temp_dir("survey-origin"),
        fresh_temp_dir("survey-far"),
    );
    let at_origin = dragon_room(&da, &dragon, glam::DVec3::ZERO);
    let far = dragon_room(&db, &dragon, SURVEY);
    assert_eq!(at_origin.origin, glam::DVec3::ZERO);
    assert!((far.origin - SURVEY).length() < 1.0, "{}", far.origin);
    let s = settings(384, 2);
    let run = |scene: &Scene| ivg_bake::bake(scene, &s).unwrap();
    let (mut best_a, mut best_b) = (f64::INFINITY, f64::INFINITY);
    let (mut a, mut b) = (None, None);
    for _ in 0..3 {
        let x = run(&at_origin);
        let y = run(&far);
        best_a = best_a.min(x.report.seconds);
        best_b = best_b.min(y.report.seconds);
        (a, b) = (Some(x), Some(y));
    }
    let (a, b) = (a.unwrap(), b.unwrap());
    println!("bake at the origin {best_a:.3} s, at survey coordinates {best_b:.3} s");
    assert!(
        best_b <= 1.5 * best_a,
        "{best_b} s vs {best_a} s at the origin"
    );
    // f32 rounding of the relative geometry differs (the shift is not a
    // whole number of f32 steps, ~3·10⁻⁸ m here), so a ray passing that close
    // to an edge of the scan's 1–2 mm triangles may end its path differently:
    // measured 1.5·10⁻⁴ of the rays, bounded at 10⁻³ — not the 17% an f32
    // world frame lost.
    let (ra, rb) = (a.report.rays as f64, b.report.rays as f64);
    println!("rays: {ra} at the origin, {rb} at survey coordinates");
    assert!((ra - rb).abs() <= 1e-3 * ra, "rays {ra} vs {rb}");
    assert_eq!(a.grids.len(), 2);
    for (ga, gb) in a.grids.iter().zip(&b.grids) {
        let (la, lb) = (&ga.layout, &gb.layout);
        let world_a = la.origin.as_dvec3() + SURVEY;
        let world_b = far.origin + lb.origin.as_dvec3();
        assert!(
            (world_a - world_b).length() < 1e-4,
            "{}: {}",
            la.object,
            world_a - world_b
        );
        assert!((la.extent - lb.extent).abs().max_element() < 1e-5 * la.extent.max_element());
        assert_same_values(ga, gb);
    }
    let path = db.join("dragon.exr");
    ivg_grid::write_grid_stamped(
        &path,
        &b.grids[0],
        Precision::F32,
        &ivg_grid::SceneStamp::at(far.origin),
    )
    .unwrap();
    let (back, stamp) = ivg_grid::read_grid_stamped(&path).unwrap();
    let origin = stamp.origin;
    assert_eq!((back, origin), (b.grids[0].clone(), far.origin));
}

/// Two bakes of one scene whose geometry differs only by f32 rounding (moved,
/// or scaled with its lights): the same vertex states, and each valid vertex
/// equal to 10⁻⁴ of the grid's largest value or, where a path grazing an
/// edge of the rounded geometry went the other way, within the noise of two
/// estimates. Prints how many vertices differed and by how much.
fn assert_same_values(ga: &ivg_grid::BakedGrid, gb: &ivg_grid::BakedGrid) {
    let la = &ga.layout;
    assert_eq!(ga.state, gb.state, "{}", la.object);
    let peak = ga
        .irradiance
        .iter()
        .flatten()
        .fold(0f32, |m, v| m.max(v.abs()));
    assert!(peak > 0.0, "{}", la.object);
    let (mut differing, mut worst_in_sigma) = (0, 0f32);
    for (v, (x, y)) in ga.irradiance.iter().zip(&gb.irradiance).enumerate() {
        let worst = x.iter().zip(y).fold(0f32, |m, (p, q)| m.max((p - q).abs()));
        // Filled vertices are averages of valid ones, checked themselves.
        if worst <= 1e-4 * peak || ga.state[v] != ivg_grid::VertexState::Valid {
            continue;
        }
        // One of its paths went the other way at a grazing edge; the
        // vertex's random stream (one per vertex) is then consumed
        // differently, so the rest of its samples are a fresh estimate:
        // the two agree within 4σ of a difference of two, σ·√2.
        differing += 1;
        let sigma = ga.std_error[v].iter().fold(0f32, |m, &e| m.max(e));
        worst_in_sigma = worst_in_sigma.max(worst / sigma);
        assert!(
            worst <= 4.0 * std::f32::consts::SQRT_2 * sigma,
            "{} vertex {v}: {worst} (σ {sigma})",
            la.object
        );
    }
    let total: f32 = ga.irradiance.iter().flatten().map(|v| v.abs()).sum();
    let moved: f32 = ga
        .irradiance
        .iter()
        .flatten()
        .zip(gb.irradiance.iter().flatten())
        .map(|(p, q)| (p - q).abs())
        .sum();
    println!(
        "grid `{}`: {differing} of {} vertices differ by more than 1e-4 of the peak, \
         by at most {worst_in_sigma:.2}σ; summed difference {:.1e} of the summed values",
        la.object,
        ga.irradiance.len(),
        moved / total
    );
}

/// A small room (floor, back wall, an emissive panel, a procedural statue,
/// one point light) in metres times `k`: every length scaled by `k` (the
/// `scale` and `translate` keys), the point light's intensity by `k²` so its
/// irradiance I/d² is unchanged; emission is radiance and does not scale.
fn scaled_room(k: f64) -> Scene {
    let v = |x: f64, y: f64, z: f64| format!("[{}, {}, {}]", x * k, y * k, z * k);
    let text = format!(
        r#"
[[object]]
name = "floor"
shape = {{ kind = "quad", size = [3.0, 3.0] }}
scale = {k}
material = {{ base_color = [0.6, 0.6, 0.6] }}
grid = {{ kind = "planar", resolution = [6, 6] }}
[[object]]
name = "wall"
shape = {{ kind = "quad", size = [3.0, 2.0] }}
scale = {k}
rotate_deg = [90.0, 0.0, 0.0]
translate = {wall}
material = {{ base_color = [0.7, 0.5, 0.3] }}
[[object]]
name = "panel"
shape = {{ kind = "quad", size = [0.8, 0.8] }}
scale = {k}
rotate_deg = [180.0, 0.0, 0.0]
translate = {panel}
material = {{ base_color = [0.0, 0.0, 0.0], emission = [2.0, 2.0, 2.0] }}
[[object]]
name = "statue"
shape = {{ kind = "statue", triangles = 2000, height = 1.0, seed = 3 }}
scale = {k}
translate = {statue}
grid = {{ kind = "volume", resolution = [4, 5, 4] }}
[[light]]
kind = "point"
position = {light}
intensity = {intensity}
"#,
        wall = v(0.0, 1.0, -1.5),
        panel = v(0.0, 2.0, 0.0),
        statue = v(0.3, 0.0, -0.2),
        light = v(-0.8, 1.5, 0.6),
        intensity = 5.0 * k * k,
    );
    scene(&text)
}

/// Scale invariance: the same room in metres and in millimetres (lengths ×
/// 1000, the point light × 10⁶) bakes grids whose layouts are the metre
/// grids × 1000 (to f32 rounding) and whose values are the same — irradiance
/// does not depend on the unit — with the same vertex states and the same
/// ray count to 10⁻³ (rays grazing edges of the rounded geometry).
#[test]
fn a_room_in_millimetres_bakes_the_grids_of_the_room_in_metres() {
    let (m, mm) = (scaled_room(1.0), scaled_room(1000.0));
    let s = settings(256, 3);
    let run = |scene: &Scene| ivg_bake::bake(scene, &s).unwrap();
    let (a, b) = (run(&m), run(&mm));
    let (ra, rb) = (a.report.rays as f64, b.report.rays as f64);
    println!("rays: {ra} in metres, {rb} in millimetres");
    assert!((ra - rb).abs() <= 1e-3 * ra, "rays {ra} vs {rb}");
    assert_eq!(a.grids.len(), 2);
    for (ga, gb) in a.grids.iter().zip(&b.grids) {
        let (la, lb) = (&ga.layout, &gb.layout);
        let size = la.extent.max_element();
        assert!(
            (la.origin * 1000.0 - lb.origin).abs().max_element() < 1e-2 * size,
            "{}",
            la.object
        );
        assert!(
            (la.extent * 1000.0 - lb.extent).abs().max_element() < 1e-2 * size,
            "{}",
            la.object
        );
        assert!(
            (la.offset * 1000.0 - lb.offset).abs() < 1e-2 * size,
            "{}",
            la.object
        );
        assert_same_values(ga, gb);
    }
}
