//! Measuring one study point: its bakes (cached by [`Config`]), its estimate
//! at the probes, its error split into noise and bias, its bytes, and the
//! frame time of one render at the scene's camera.

use std::collections::HashMap;
use std::time::Instant;

use anyhow::{Context, Result};
use glam::Vec3;
use ivg_bake::BakeSettings;
use ivg_bake::accuracy::{
    ErrorSplit, ErrorsByObject, NormalClass, ProbeSet, RelativeError, errors_by_object,
    grid_estimates,
};
use ivg_bake::surface::lookup::surface_estimates;
use ivg_grid::basis::Basis;
use ivg_grid::{BakedGrid, Precision, SurfaceBake};
use ivg_measure::{LinearImage, error_by_class};
use ivg_render::grid::CpuGrid;
use ivg_render::{GpuContext, RenderOptions, Renderer, RendererSettings};
use ivg_scene::{Camera, Scene};

use super::knob::{Config, Estimate, Point, configure};

/// The independent bakes of one config.
pub struct Baked {
    /// The geometry they were baked on (simplified as the config says).
    pub scene: Scene,
    /// One grid set per replica (seed `seed + r`).
    pub grids: Vec<Vec<BakedGrid>>,
    /// One set of surface bakes per replica.
    pub surfaces: Vec<Vec<SurfaceBake>>,
    /// Wall-clock seconds of each replica's bake.
    pub seconds: Vec<f64>,
    /// Rays of each replica.
    pub rays: Vec<u64>,
}

/// What one point measured.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The point.
    pub point: Point,
    /// Error at the probes: total, noise, bias.
    pub split: ErrorSplit,
    /// The total error (the estimate `split.total` measures) per object, for
    /// the scans and the room, and overall.
    pub by_object: ErrorsByObject,
    /// Error of one bake at the probes of each normal class (None: no probe
    /// of that class).
    pub by_class: Vec<(NormalClass, Option<RelativeError>)>,
    /// Bake seconds of the estimate (all bakes it averages).
    pub bake_seconds: f64,
    /// Rays per second of its bakes.
    pub rays_per_second: f64,
    /// Grid and surface-bake vertices.
    pub vertices: usize,
    /// Bytes of the basis's coefficients (and the surface bakes') at the point's precision.
    pub cpu_bytes: u64,
    /// Bytes of the GPU textures of the basis (f16, as the renderer uploads them).
    pub gpu_bytes: u64,
    /// Triangles of the baked and rendered geometry.
    pub triangles: usize,
}

/// Bakes each config once (all its replicas) and keeps the result.
pub struct BakeCache<'a> {
    full: &'a Scene,
    settings: BakeSettings,
    bakes: HashMap<Config, Baked>,
}

impl<'a> BakeCache<'a> {
    /// Bakes of `full` (the scene as loaded) with `settings` as the base.
    pub fn new(full: &'a Scene, settings: BakeSettings) -> BakeCache<'a> {
        BakeCache {
            full,
            settings,
            bakes: HashMap::new(),
        }
    }

    /// The bakes of `config`, baking them first if needed; `progress(done,
    /// total)` counts vertex-paths of this config's replicas.
    pub fn get(&mut self, config: &Config, progress: &(dyn Fn(u64, u64) + Sync)) -> Result<&Baked> {
        if !self.bakes.contains_key(config) {
            let baked = self.bake(config, progress)?;
            self.bakes.insert(*config, baked);
        }
        self.bakes
            .get(config)
            .context("a bake just stored is missing from the cache")
    }

    fn bake(&self, config: &Config, progress: &(dyn Fn(u64, u64) + Sync)) -> Result<Baked> {
        let configured = configure(self.full, config)?;
        let (scene, _) = ivg_scene::simplify::simplify_scene(&configured);
        let mut out = Baked {
            scene,
            grids: Vec::new(),
            surfaces: Vec::new(),
            seconds: Vec::new(),
            rays: Vec::new(),
        };
        let paths = u64::from(config.paths);
        let replicas = u64::from(config.replicas);
        for r in 0..config.replicas {
            let settings = BakeSettings {
                samples_per_vertex: config.paths,
                max_bounces: config.bounces,
                seed: self.settings.seed.wrapping_add(u64::from(r)),
                ..self.settings
            };
            let r = u64::from(r);
            let each = |done: u64, total: u64| {
                progress((r * total + done) * paths, total * replicas * paths);
            };
            let start = Instant::now();
            let bake =
                ivg_bake::bake_with_progress(&out.scene, &settings, &each, &Default::default())?;
            out.seconds.push(start.elapsed().as_secs_f64());
            out.rays.push(bake.report.rays);
            out.grids.push(bake.grids);
            out.surfaces.push(bake.surfaces);
        }
        Ok(out)
    }
}

/// What a renderer draws for one study point: the first replica's grids and
/// surface bakes, in the point's basis.
pub struct Drawn<'a> {
    scene: &'a Scene,
    grids: &'a [BakedGrid],
    surfaces: &'a [SurfaceBake],
    basis: Basis,
}

impl Baked {
    /// The first replica as `point` draws it.
    pub fn drawn(&self, point: &Point) -> Drawn<'_> {
        Drawn {
            scene: &self.scene,
            grids: &self.grids[0],
            surfaces: &self.surfaces[0],
            basis: point.basis,
        }
    }
}

/// The per-probe mean of several estimates.
fn mean(sets: &[Vec<Vec3>]) -> Vec<Vec3> {
    let k = sets.len().max(1) as f32;
    (0..sets.first().map_or(0, Vec::len))
        .map(|i| sets.iter().map(|s| s[i]).sum::<Vec3>() / k)
        .collect()
}

/// Halves a relative MSE and its interval (a mean of two independent estimates).
fn halved(e: RelativeError) -> RelativeError {
    RelativeError {
        mse: e.mse / 2.0,
        mse_ci: e.mse_ci.map(|m| m / 2.0),
        ..e
    }
}

/// Measures `point` from its config's bakes against the probe set.
pub fn measure(point: &Point, baked: &Baked, probes: &ProbeSet) -> Result<Measured> {
    let est: Vec<Vec<Vec3>> = baked
        .grids
        .iter()
        .zip(&baked.surfaces)
        .map(|(g, s)| -> Result<Vec<Vec3>> {
            let mut e = grid_estimates(
                &baked.scene,
                g,
                &probes.probes,
                point.basis,
                point.precision,
            )?;
            surface_estimates(&baked.scene, s, &probes.probes, point.precision, &mut e)?;
            Ok(e)
        })
        .collect::<Result<_>>()?;
    let reference = &probes.reference;
    let k = est.len();
    // The split, the estimate its total is the error of, and the bakes used.
    let (split, measured, used) = match point.estimate {
        Estimate::Pair => (reference.split(&est[0], &est[1])?, est[0].clone(), 1),
        Estimate::MeanOfHalves(_) => {
            let (a, b) = est.split_at(k / 2);
            let first = mean(a);
            (reference.split(&first, &mean(b))?, first, k / 2)
        }
        Estimate::MeanOfAll(_) => {
            let (a, b) = est.split_at(k / 2);
            let halves = reference.split(&mean(a), &mean(b))?;
            let all = mean(&est);
            let split = ErrorSplit {
                total: reference.error(&all)?,
                noise: halved(halves.noise),
                bias: halves.bias,
            };
            (split, all, k)
        }
    };
    let by_object = errors_by_object(&baked.scene, probes, &measured)?;
    let by_class = error_by_class(reference, &est[0], |i| probes.probes[i].normal);
    let bake_seconds: f64 = baked.seconds[..used].iter().sum();
    let rays: u64 = baked.rays[..used].iter().sum();
    let grids = &baked.grids[0];
    let surfaces = &baked.surfaces[0];
    let vertices: usize = grids.iter().map(|g| g.layout.vertex_count()).sum();
    let width = match point.precision {
        Precision::F16 => 2,
        Precision::F32 => 4,
    };
    let mut gpu_bytes = surfaces.iter().map(SurfaceBake::gpu_bytes).sum();
    for g in grids {
        gpu_bytes += CpuGrid::with_basis(g, point.basis)?.bytes();
    }
    let surface_floats: usize = surfaces.iter().map(|s| s.coefficients.len()).sum();
    Ok(Measured {
        point: point.clone(),
        split,
        by_object,
        by_class,
        bake_seconds,
        rays_per_second: rays as f64 / bake_seconds.max(1e-9),
        vertices: vertices
            + surfaces
                .iter()
                .map(SurfaceBake::vertex_count)
                .sum::<usize>(),
        cpu_bytes: ((vertices * point.basis.coefficients_per_vertex() + surface_floats) * width)
            as u64,
        gpu_bytes,
        triangles: baked.scene.triangle_count(),
    })
}

/// Frame timing of one render at the scene's camera.
#[derive(Clone, Debug)]
pub struct FrameTime {
    /// Median milliseconds per frame.
    pub median_ms: f64,
    /// How frames were timed (GPU timestamps or wall clock).
    pub method: &'static str,
}

/// A renderer drawing `drawn`.
fn renderer(gpu: &GpuContext, drawn: &Drawn<'_>) -> Result<Renderer> {
    let mut renderer = Renderer::new(
        &gpu.device,
        &gpu.queue,
        drawn.scene,
        RendererSettings::default(),
    )?;
    renderer.set_grid_basis(Some(drawn.basis));
    renderer.set_grids(drawn.grids)?;
    if !drawn.surfaces.is_empty() {
        renderer.set_surfaces(drawn.surfaces)?;
    }
    Ok(renderer)
}

/// Renders `drawn` from `camera` and times `frames` frames.
pub fn frame_time(
    gpu: &GpuContext,
    drawn: Drawn<'_>,
    camera: &Camera,
    size: (u32, u32),
    frames: u32,
) -> Result<FrameTime> {
    let mut renderer = renderer(gpu, &drawn)?;
    let times = ivg_render::timing::frame_times(
        &mut renderer,
        &ivg_render::timing::FrameRun {
            camera,
            options: &RenderOptions::default(),
            size,
            warmup: 2,
            frames,
        },
    )?;
    Ok(FrameTime {
        median_ms: times.median(),
        method: times.method.label(),
    })
}

/// The linear HDR render of `drawn` from `camera`.
pub fn render_image(
    gpu: &GpuContext,
    drawn: Drawn<'_>,
    camera: &Camera,
    (w, h): (u32, u32),
) -> Result<LinearImage> {
    let mut renderer = renderer(gpu, &drawn)?;
    Ok(renderer.capture_linear(camera, &RenderOptions::linear(), w, h)?)
}
