//! GPU tests of the grid lookups: the shader's reconstruction against its
//! CPU twin and the errors for grids that do not fit the scene (the Cornell
//! box against the path-traced reference is an end-to-end test, in the
//! workspace's `tests/`). Each skips with a printed
//! message when the machine has no adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use glam::Vec3;
use ivg_grid::basis::SH_FLOATS;
use ivg_grid::grid::{DIRECTIONS, FLOATS_PER_VERTEX, irradiance_index};
use ivg_grid::{BakedGrid, Basis, GridFilter, GridKind, GridLayout, Interpolation, VertexState};
use ivg_render::grid::{CpuGrid, reconstruct_gpu};
use ivg_render::{LightMode, RenderError, RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, GridSize, GridSpec};
use ivg_testdata::gpu::*;

/// Small deterministic generator (SplitMix64).
struct Rand(u64);
impl Rand {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - Vec3::ONE;
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// A grid with irradiance vectors roughly along their hemisphere's axis,
/// random per vertex, direction and colour, and random SH coefficients
/// around a positive constant term.
fn random_grid(layout: GridLayout, rand: &mut Rand) -> BakedGrid {
    let n = layout.vertex_count();
    let irradiance = (0..n)
        .map(|_| {
            let mut v = [0.0; FLOATS_PER_VERTEX];
            for (d, axis) in DIRECTIONS.iter().enumerate() {
                for c in 0..3 {
                    let i = *axis * (0.5 + 3.0 * rand.next()) + rand.unit() * 0.4;
                    for e in 0..3 {
                        v[irradiance_index(d, c, e)] = i[e];
                    }
                }
            }
            v
        })
        .collect();
    let sh = (0..n)
        .map(|_| {
            let mut v = [0.0; SH_FLOATS];
            for (i, x) in v.iter_mut().enumerate() {
                *x = if i < 3 {
                    2.0 + 3.0 * rand.next()
                } else {
                    rand.next() - 0.5
                };
            }
            v
        })
        .collect();
    BakedGrid::from_values(layout, irradiance, sh).unwrap()
}

fn volume_layout(object: &str) -> GridLayout {
    GridLayout {
        object: object.into(),
        kind: GridKind::Volume,
        resolution: [5, 4, 3],
        origin: Vec3::new(-1.0, 0.0, -0.5),
        basis: [Vec3::X, Vec3::Y, Vec3::Z],
        extent: Vec3::new(2.0, 1.5, 1.0),
        offset: 0.0,
    }
}

fn planar_layout(object: &str) -> GridLayout {
    let n = Vec3::new(0.3, 1.0, -0.2).normalize();
    let u = (Vec3::Z - n * n.z).normalize();
    GridLayout {
        object: object.into(),
        kind: GridKind::Planar,
        resolution: [6, 5, 1],
        origin: Vec3::new(-1.0, 0.2, -1.0),
        basis: [u, n.cross(u), n],
        extent: Vec3::new(2.0, 1.6, 0.0),
        offset: 0.05,
    }
}

/// The shader's reconstruction equals the CPU twin to f16 precision over
/// many random points (inside the grid and outside it, where both clamp)
/// and normals, for a 3D and a tilted 2D grid, in every basis.
#[test]
fn shader_reconstruction_matches_the_cpu_twin() {
    let Some(gpu) = gpu() else { return };
    let mut rand = Rand(7);
    for ((layout, basis), interpolation) in [volume_layout("box"), planar_layout("wall")]
        .into_iter()
        .flat_map(|l| Basis::ALL.map(|b| (l.clone(), b)))
        .flat_map(|lb| {
            [
                Interpolation::TRILINEAR,
                Interpolation::EXTRAPOLATED,
                Interpolation::DEFAULT,
            ]
            .map(|i| (lb.clone(), i))
        })
    {
        let mut baked = random_grid(layout.clone(), &mut rand);
        if interpolation.filter == GridFilter::GeometryAware {
            // A fifth of the vertices invalid, every vertex moved up to a
            // tenth of a cell: the weights see validity and offsets.
            let cell = layout.min_cell();
            baked.interpolation = interpolation;
            for s in &mut baked.state {
                if rand.next() < 0.2 {
                    *s = VertexState::Filled;
                }
            }
            baked.relocation = (0..layout.vertex_count())
                .map(|_| rand.unit() * (0.1 * cell * rand.next()))
                .collect();
        }
        let cpu = CpuGrid::with_basis(&baked, basis).unwrap();
        let (lo, hi) = layout
            .positions()
            .iter()
            .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
        let margin = Vec3::splat(0.3);
        let queries: Vec<(Vec3, Vec3)> = (0..2000)
            .map(|_| {
                let t = Vec3::new(rand.next(), rand.next(), rand.next());
                let p = (lo - margin) + (hi - lo + 2.0 * margin) * t;
                (p, rand.unit())
            })
            .collect();
        let got = no_wgpu_errors(&gpu, || {
            reconstruct_gpu(&gpu.device, &gpu.queue, &cpu, &queries).unwrap()
        });
        let mut worst = 0.0f32;
        let mut nonzero = 0;
        for ((p, n), g) in queries.iter().zip(&got) {
            let want = cpu.reconstruct(*p, *n);
            // Both read the same f16 texels, so they differ only by the
            // filter's arithmetic: bound it by f16 precision (2⁻¹¹ relative)
            // of the result. Measured on lavapipe: ~5e-6 absolute.
            let err = (want - *g).abs().max_element();
            worst = worst.max(err);
            assert!(
                err <= 2f32.powi(-11) * want.max_element().max(1.0),
                "{:?} grid, {basis}, {}, at {p} normal {n}: GPU {g}, CPU {want}",
                layout.kind,
                interpolation.describe()
            );
            nonzero += usize::from(want.max_element() > 0.1);
        }
        eprintln!(
            "{:?} grid, {basis}, {}: {} queries, worst |GPU − CPU| {worst:.2e}",
            layout.kind,
            interpolation.describe(),
            queries.len()
        );
        assert!(nonzero > queries.len() / 2, "the test grid is mostly dark");
        if interpolation.extrapolation > 0.0 {
            let extrapolated = queries
                .iter()
                .filter(|(p, n)| {
                    cpu.lookup_weights(*p, *n).taps[8..]
                        .iter()
                        .any(|t| t.1 != 0.0)
                })
                .count();
            assert!(
                extrapolated > queries.len() / 20,
                "only {extrapolated} queries extrapolate"
            );
        }
    }
}

fn two_object_scene() -> ivg_scene::Scene {
    let mut boxed = box_on_floor("box", 0.0, 0.0, 0.5, 0);
    boxed.grid = Some(GridSpec::Volume {
        resolution: GridSize::Vertices([5, 4, 3]),
        margin: 0.1,
    });
    let mut ground = floor(2.0);
    ground.grid = Some(GridSpec::Planar {
        resolution: GridSize::Vertices([6, 5]),
        facing: ivg_scene::PlaneFacing::PosY,
        offset: None,
    });
    scene(vec![ground, boxed], vec![grey("grey", 0.5)], vec![], vec![])
}

fn grid_for(object: &str, kind: GridKind, rand: &mut Rand) -> BakedGrid {
    let mut layout = match kind {
        GridKind::Volume => volume_layout(object),
        GridKind::Planar => planar_layout(object),
    };
    layout.object = object.into();
    random_grid(layout, rand)
}

/// Grids that do not fit the scene are clear errors naming the object, and
/// leave the renderer drawing; the grid variant appears only with grids.
#[test]
fn mismatched_grids_are_clear_errors() {
    let Some(gpu) = gpu() else { return };
    let scene = two_object_scene();
    let floor_name = scene.objects[0].name.clone();
    let mut rand = Rand(3);
    no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        let camera = Camera::look_at("c", Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, Vec3::Y, 1.0);
        r.capture_linear(&camera, &RenderOptions::linear(), 32, 32)
            .unwrap();
        assert!(!r.report().variants.iter().any(|v| v.contains("grid")));

        let good = vec![
            grid_for(&floor_name, GridKind::Planar, &mut rand),
            grid_for("box", GridKind::Volume, &mut rand),
        ];
        let mut expect = |grids: &[BakedGrid], object: &str, words: &str| {
            let message = match r_set(&mut r, grids) {
                Err(e @ RenderError::Grid { .. }) => e.to_string(),
                other => panic!("expected a grid error, got {other:?}"),
            };
            assert!(
                message.contains(object) && message.contains(words),
                "{message}"
            );
        };
        fn r_set(r: &mut Renderer, grids: &[BakedGrid]) -> Result<(), RenderError> {
            r.set_grids(grids)
        }
        let mut unknown = good.clone();
        unknown.push(grid_for("statue", GridKind::Volume, &mut rand));
        expect(&unknown, "statue", "no object");
        let wrong = vec![
            grid_for(&floor_name, GridKind::Volume, &mut rand),
            good[1].clone(),
        ];
        expect(&wrong, &floor_name, "asks for a 2D grid");
        expect(&good[1..], &floor_name, "none was given");
        let twice = vec![good[0].clone(), good[1].clone(), good[1].clone()];
        expect(&twice, "box", "more than one");
        let mut short = good.clone();
        short[1].irradiance.pop();
        expect(&short, "box", "vertex values");
        let mut huge = good.clone();
        huge[1].irradiance[0][0] = 1e6;
        expect(&huge, "box", "f16 range");
        assert!(
            r.grid_objects().is_empty(),
            "a failed set_grids attached grids"
        );

        r.set_grids(&good).unwrap();
        assert_eq!(r.grid_objects().len(), 2);
        let both = r
            .capture_linear(&camera, &RenderOptions::linear(), 32, 32)
            .unwrap();
        let report = r.report();
        assert!(report.variants.iter().any(|v| v.contains("grid")));
        assert!(report.passes.iter().any(|p| p.contains("grid indirect")));
        let indirect = r
            .capture_linear(
                &camera,
                &RenderOptions {
                    light: LightMode::Indirect,
                    ..RenderOptions::linear()
                },
                32,
                32,
            )
            .unwrap();
        // No lights and no emission: the indirect-only frame is the whole
        // frame, and not black.
        assert_eq!(both.pixels, indirect.pixels);
        assert!(indirect.pixels.iter().any(|p| p[1] > 0.01));
        let direct = r
            .capture_linear(
                &camera,
                &RenderOptions {
                    light: LightMode::Direct,
                    ..RenderOptions::linear()
                },
                32,
                32,
            )
            .unwrap();
        assert!(direct.pixels.iter().all(|p| p[0] == 0.0));
    });

    // Grid folders: a folder without grid files, a file that is not a grid.
    let dir = std::env::temp_dir().join(format!("ivg-grid-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut r =
        Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
    let read =
        |dir: &std::path::Path| ivg_grid::read_grid_folder(dir, &ivg_grid::SceneStamp::default());
    let e = read(&dir).unwrap_err().to_string();
    assert!(e.contains("no .exr"), "{e}");
    std::fs::write(dir.join("box.exr"), b"not an exr").unwrap();
    let e = read(&dir).unwrap_err().to_string();
    assert!(e.contains("box.exr"), "{e}");
    let good = [
        grid_for(&floor_name, GridKind::Planar, &mut rand),
        grid_for("box", GridKind::Volume, &mut rand),
    ];
    for g in &good {
        let path = dir.join(format!("{}.exr", g.layout.object));
        ivg_grid::write_grid(&path, g, ivg_grid::Precision::F16).unwrap();
    }
    r.set_grids(&read(&dir).unwrap()).unwrap();
    assert_eq!(r.grid_objects().len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Grids draw in `paper-fit` where they hold SH data (version 2) and in `paper`
/// where they do not (version-1 files); a basis asked for that a grid has no data for
/// is a clear error; the pipeline variant names the basis it compiled.
#[test]
fn grids_draw_in_the_default_or_the_requested_basis() {
    let Some(gpu) = gpu() else { return };
    let scene = two_object_scene();
    let floor_name = scene.objects[0].name.clone();
    let mut rand = Rand(11);
    let good = vec![
        grid_for(&floor_name, GridKind::Planar, &mut rand),
        grid_for("box", GridKind::Volume, &mut rand),
    ];
    let mut old = good.clone();
    old[1].sh.clear();
    no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        let camera = Camera::look_at("c", Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, Vec3::Y, 1.0);
        r.set_grids(&old).unwrap();
        assert_eq!(
            r.grid_bases(),
            [
                (floor_name.as_str(), Basis::PaperFit),
                ("box", Basis::Paper)
            ]
        );
        r.capture_linear(&camera, &RenderOptions::linear(), 16, 16)
            .unwrap();
        let variants = r.report().variants;
        assert!(
            variants.iter().any(|v| v.contains("grid paper-fit")),
            "{variants:?}"
        );
        assert!(
            variants.iter().any(|v| v.contains("grid paper")),
            "{variants:?}"
        );

        r.set_grid_basis(Some(Basis::ShL1));
        let e = r.set_grids(&old).unwrap_err().to_string();
        assert!(e.contains("box") && e.contains("sh-l1"), "{e}");
        for basis in Basis::ALL {
            r.set_grid_basis(Some(basis));
            r.set_grids(&good).unwrap();
            r.capture_linear(&camera, &RenderOptions::linear(), 16, 16)
                .unwrap();
            let want = format!("grid {basis}");
            assert!(
                r.report().variants.iter().any(|v| v.contains(&want)),
                "{basis}"
            );
        }
    });
}

/// An object without a grid of its own reads the 3D grid that encloses it
/// (instead of rendering black); one outside every grid stays unlit.
#[test]
fn an_object_without_a_grid_reads_the_enclosing_one() {
    let Some(gpu) = gpu() else { return };
    let mut scene = two_object_scene();
    scene.objects.push(box_on_floor("prop", 0.6, 0.2, 0.1, 0));
    scene
        .objects
        .push(box_on_floor("far prop", 6.0, 0.0, 0.1, 0));
    let floor_name = scene.objects[0].name.clone();
    let mut rand = Rand(5);
    let grids = vec![
        grid_for(&floor_name, GridKind::Planar, &mut rand),
        grid_for("box", GridKind::Volume, &mut rand),
    ];
    let options = RenderOptions {
        light: LightMode::Indirect,
        ..RenderOptions::linear()
    };
    let centre = |r: &mut Renderer, at: Vec3| {
        let camera = Camera::look_at("c", at + Vec3::new(0.0, 0.05, 0.6), at, Vec3::Y, 0.3);
        let image = r.capture_linear(&camera, &options, 16, 16).unwrap();
        let p = image.pixels[8 * 16 + 8];
        p[0] + p[1] + p[2]
    };
    no_wgpu_errors(&gpu, || {
        let mut r =
            Renderer::new(&gpu.device, &gpu.queue, &scene, RendererSettings::default()).unwrap();
        r.set_grids(&grids).unwrap();
        let lit = r.grid_objects();
        assert!(
            lit.contains(&"prop") && !lit.contains(&"far prop"),
            "{lit:?}"
        );
        let prop = centre(&mut r, Vec3::new(0.6, 0.1, 0.2));
        let far = centre(&mut r, Vec3::new(6.0, 0.1, 0.0));
        assert!(prop > 0.1, "the prop reads the box's grid: {prop}");
        assert_eq!(far, 0.0, "the far prop has no grid to read");
    });
}
