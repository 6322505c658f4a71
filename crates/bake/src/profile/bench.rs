//! The baker against its own BVH ([module doc](super)): the first-segment
//! rays, the queries on them, the baker on the same vertices, thread
//! scaling, the stages and the BVH qualities.

use std::time::Instant;

use glam::Vec3;
use ivg_scene::Scene;
use rayon::prelude::*;

use super::stages::{Profile, StageTimes};
use crate::bake::{bake_vertices, grid_layouts};
use crate::baker::Baker;
use crate::error::{BakeError, Result};
use crate::sampling::{Rng, SphereSequence};
use crate::settings::BakeSettings;
use crate::trace::{BvhQuality, Tracer};
use crate::vertex::numbering::VertexNumbering;
use crate::vertex::sample::relative_noise_of;
use ivg_grid::grid::GridLayout;

/// What [`run`] measures.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Grid vertices sampled (all of them if the scene has fewer).
    pub vertices: usize,
    /// Runs per figure; the best is kept (≥ 1).
    pub repeats: usize,
    /// Thread counts of the scaling runs (0 stands for all threads).
    pub threads: Vec<usize>,
    /// Whether to time the BVH build qualities.
    pub bvh_qualities: bool,
}

impl Default for BenchOptions {
    fn default() -> BenchOptions {
        BenchOptions {
            vertices: 64,
            repeats: 2,
            threads: vec![1, 2, 0],
            bvh_qualities: true,
        }
    }
}

/// Rays traced in some seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rate {
    /// Rays traced.
    pub rays: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Rays that hit something (queries only; 0 for the baker).
    pub hits: u64,
}

impl Rate {
    /// Rays per second.
    pub(crate) fn per_second(&self) -> f64 {
        if self.seconds > 0.0 {
            self.rays as f64 / self.seconds
        } else {
            0.0
        }
    }

    fn best(self, other: Rate) -> Rate {
        if other.per_second() > self.per_second() {
            other
        } else {
            self
        }
    }
}

/// The three queries on the first-segment rays.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QueryRates {
    /// obvhs traversal with obvhs's Möller–Trumbore test.
    pub raw: Rate,
    /// [`Tracer::closest_hit`].
    pub closest: Rate,
    /// [`Tracer::occluded`].
    pub occluded: Rate,
}

/// One run of the baker over the sampled vertices.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakerRun {
    /// Threads of the pool it ran on.
    pub threads: usize,
    /// Paths traced.
    pub paths: u64,
    /// Closest-hit rays.
    pub closest_rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// CPU seconds the process spent during the run (its threads' time on
    /// CPU, `process_cpu_seconds`); threads × wall where there is none.
    pub cpu_seconds: f64,
    /// The energy-weighted relative noise of the vertices baked, as a bake
    /// reports it ([`crate::BakeReport::relative_noise`]).
    pub noise: f64,
}

impl BakerRun {
    /// All rays, in a [`Rate`].
    pub fn rate(&self) -> Rate {
        Rate {
            rays: self.closest_rays + self.shadow_rays,
            seconds: self.seconds,
            hits: 0,
        }
    }

    /// Rays per path.
    pub(crate) fn rays_per_path(&self) -> f64 {
        (self.closest_rays + self.shadow_rays) as f64 / self.paths.max(1) as f64
    }

    /// Issue 33's figure of merit, `1 / (noise² × CPU seconds)`: the
    /// inverse of the CPU time a relative noise of 1 would cost, so it
    /// compares runs of any path count (noise² falls as 1/N while the CPU
    /// grows as N). `None` without noise or time to divide by.
    pub fn noise_efficiency(&self) -> Option<f64> {
        let cost = self.noise * self.noise * self.cpu_seconds;
        (cost > 0.0 && cost.is_finite()).then(|| 1.0 / cost)
    }
}

/// CPU seconds of this process so far: the sum over its threads of
/// `/proc/self/task/*/schedstat`'s time on CPU (nanoseconds), else
/// `/proc/self/stat`'s user + system (clock ticks of 10 ms, too coarse for
/// a run of a tenth of a second), else None. On a shared machine a fairer
/// clock than the wall. Threads that ended are not in the first sum: take
/// differences over a stretch in which the pool's threads stay alive.
fn process_cpu_seconds() -> Option<f64> {
    let from_tasks = || -> Option<f64> {
        let mut ns = 0u64;
        for task in std::fs::read_dir("/proc/self/task").ok()? {
            let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
            ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
        }
        Some(ns as f64 * 1e-9)
    };
    from_tasks().or_else(|| {
        let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
        // Fields after the parenthesised name: state is field 3, utime 14,
        // stime 15 (clock ticks, 100 per second on Linux).
        let rest = stat.rsplit(')').next()?;
        let f: Vec<&str> = rest.split_whitespace().collect();
        let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok());
        Some((ticks(11)? + ticks(12)?) / 100.0)
    })
}

/// One BVH build quality: what it costs to build and to trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhTrade {
    /// The quality.
    pub quality: BvhQuality,
    /// Seconds to build the tracer (all threads).
    pub build_seconds: f64,
    /// Closest-hit queries on the first-segment rays (best of the repeats).
    pub closest: Rate,
}

/// Everything [`run`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeBench {
    /// Triangles in the BVH.
    pub triangles: usize,
    /// Seconds to build the BVH and light tables.
    pub setup_seconds: f64,
    /// Grid vertices sampled, of `total_vertices`.
    pub vertices: usize,
    /// Grid vertices of the whole bake.
    pub total_vertices: u64,
    /// Paths per vertex.
    pub samples_per_vertex: u32,
    /// Threads of the caller's pool ("all").
    pub threads: usize,
    /// The queries on the first-segment rays, all threads.
    pub queries: QueryRates,
    /// The baker on the same vertices, all threads.
    pub baker: BakerRun,
    /// The baker on pools of each thread count asked for.
    pub scaling: Vec<BakerRun>,
    /// The baker with the stage clocks on, all threads.
    pub profiled: BakerRun,
    /// Its stage times.
    pub stages: StageTimes,
    /// The BVH qualities (empty unless asked for).
    pub bvh: Vec<BvhTrade>,
}

impl BakeBench {
    /// Baker rays/s over raw obvhs closest-hit rays/s (the target ≥ 0.8).
    pub(crate) fn baker_over_raw(&self) -> f64 {
        self.baker.rate().per_second() / self.queries.raw.per_second().max(f64::MIN_POSITIVE)
    }

    /// The baker's rate over raw if it did nothing but trace: its mix of
    /// closest-hit and shadow rays at the two queries' rates,
    /// `1 / (f_c · raw/closest + f_s · raw/occluded)` (the ceiling that
    /// sampling, shading, NEE and accumulation bring down to
    /// [`BakeBench::baker_over_raw`]).
    pub(crate) fn tracing_only_over_raw(&self) -> f64 {
        let b = &self.baker;
        let rays = (b.closest_rays + b.shadow_rays).max(1) as f64;
        let raw = self.queries.raw.per_second();
        let cost = |rate: &Rate, share: f64| share * raw / rate.per_second().max(f64::MIN_POSITIVE);
        let time = cost(&self.queries.closest, b.closest_rays as f64 / rays)
            + cost(&self.queries.occluded, b.shadow_rays as f64 / rays);
        if time > 0.0 { 1.0 / time } else { 0.0 }
    }

    /// Thread-scaling efficiency of `run`: `rate / (threads · rate(1 thread))`,
    /// or `None` without a 1-thread run.
    pub(crate) fn efficiency(&self, run: &BakerRun) -> Option<f64> {
        let one = self.scaling.iter().find(|r| r.threads == 1)?;
        let base = one.rate().per_second() * run.threads as f64;
        (base > 0.0).then(|| run.rate().per_second() / base)
    }
}

/// `count` vertex numbers spread evenly over `0..total` (all if fewer).
pub fn sample_vertices(total: u64, count: usize) -> Vec<u64> {
    let count = (count as u64).min(total);
    (0..count).map(|k| k * total / count).collect()
}

/// The position of vertex number `t`, as [`bake_vertices`] places it.
fn vertex_point(layouts: &[GridLayout], numbering: &VertexNumbering, t: u64) -> Option<Vec3> {
    let (g, v) = numbering.locate(t)?;
    let l = &layouts[g];
    let [nx, ny, _] = l.resolution.map(|r| r as usize);
    let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
    Some(l.position(i as u32, j as u32, k as u32))
}

/// The first segments of the paths of vertices `numbers`: origin and unit
/// direction, in vertex then sample order.
pub(crate) fn first_segment_rays(
    layouts: &[GridLayout],
    settings: &BakeSettings,
    numbers: &[u64],
) -> Result<Vec<(Vec3, Vec3)>> {
    let numbering = VertexNumbering::new(layouts);
    let mut rays = Vec::with_capacity(numbers.len() * settings.samples_per_vertex as usize);
    for &t in numbers {
        let (Some((g, v)), Some(p)) = (numbering.locate(t), vertex_point(layouts, &numbering, t))
        else {
            return Err(BakeError::InvalidSetting {
                setting: "vertex index",
                message: format!("{t} is past the last vertex ({})", numbering.total()),
            });
        };
        let mut rng = Rng::for_item(settings.seed, g as u64, v as u64);
        let seq = SphereSequence::new(&mut rng);
        rays.extend((0..settings.samples_per_vertex).map(|i| (p, seq.direction(i))));
    }
    Ok(rays)
}

/// Times one query over `rays` on the current rayon pool.
fn time_query(rays: &[(Vec3, Vec3)], query: &(dyn Fn(Vec3, Vec3) -> bool + Sync)) -> Rate {
    let start = Instant::now();
    let hits = rays.par_iter().filter(|&&(o, d)| query(o, d)).count();
    Rate {
        rays: rays.len() as u64,
        seconds: start.elapsed().as_secs_f64(),
        hits: hits as u64,
    }
}

/// The three queries of the [module doc](super) over `rays`, on the current pool.
pub(crate) fn time_queries(tracer: &Tracer, rays: &[(Vec3, Vec3)]) -> QueryRates {
    let inf = f32::INFINITY;
    let raw = tracer.raw_obvhs();
    QueryRates {
        raw: raw.map_or_else(Rate::default, |raw| {
            time_query(rays, &|o, d| raw.hit(o, d, inf).is_some())
        }),
        closest: time_query(rays, &|o, d| tracer.closest_hit(o, d, inf).is_some()),
        occluded: time_query(rays, &|o, d| tracer.occluded(o, d, inf)),
    }
}

/// Bakes vertices `numbers` on the current pool and times it.
pub fn time_baker(baker: &Baker<'_>, layouts: &[GridLayout], numbers: &[u64]) -> Result<BakerRun> {
    let (start, cpu) = (Instant::now(), process_cpu_seconds());
    let samples = bake_vertices(baker, layouts, numbers, &|_, _| {}, &|| false)?;
    let seconds = start.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let cpu_seconds = match (cpu, process_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => seconds * threads as f64,
    };
    let mut run = BakerRun {
        threads,
        paths: numbers.len() as u64 * u64::from(baker.settings().samples_per_vertex),
        seconds,
        cpu_seconds,
        noise: relative_noise_of(&samples, baker.settings().backface_threshold),
        ..BakerRun::default()
    };
    for s in &samples {
        run.closest_rays += s.stats.closest_rays;
        run.shadow_rays += s.stats.shadow_rays;
    }
    Ok(run)
}

/// Runs `work` on a pool of `threads` threads (0: the caller's pool).
fn on_pool<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> Result<T> {
    if threads == 0 || threads == rayon::current_num_threads() {
        return Ok(work());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BakeError::InvalidSetting {
            setting: "threads",
            message: format!("cannot build a pool of {threads} threads: {e}"),
        })?;
    Ok(pool.install(work))
}

/// Everything of the [module doc](super), on the caller's rayon pool ("all
/// threads").
pub fn run(scene: &Scene, settings: &BakeSettings, options: &BenchOptions) -> Result<BakeBench> {
    let repeats = options.repeats.max(1);
    let layouts = grid_layouts(scene, settings)?;
    let baker = Baker::new(scene, *settings)?;
    let total = VertexNumbering::new(&layouts).total();
    let numbers = sample_vertices(total, options.vertices);
    let rays = first_segment_rays(&layouts, settings, &numbers)?;
    let tracer = baker.path_tracer().tracer();
    let mut queries = QueryRates::default();
    let mut best_baker: Option<BakerRun> = None;
    // Interleaved, so that load changes hit both sides of each ratio.
    for _ in 0..repeats {
        let q = time_queries(tracer, &rays);
        queries.raw = queries.raw.best(q.raw);
        queries.closest = queries.closest.best(q.closest);
        queries.occluded = queries.occluded.best(q.occluded);
        let b = time_baker(&baker, &layouts, &numbers)?;
        best_baker = Some(match best_baker {
            Some(prev) if prev.rate().per_second() >= b.rate().per_second() => prev,
            _ => b,
        });
    }
    let mut scaling = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    for &n in &options.threads {
        let n = if n == 0 {
            rayon::current_num_threads()
        } else {
            n
        };
        if counts.contains(&n) {
            continue;
        }
        counts.push(n);
        let mut best: Option<BakerRun> = None;
        for _ in 0..repeats {
            let r = on_pool(n, || time_baker(&baker, &layouts, &numbers))??;
            best = Some(match best {
                Some(prev) if prev.seconds <= r.seconds => prev,
                _ => r,
            });
        }
        scaling.extend(best);
    }
    let profile = Profile::start();
    let profiled = time_baker(&baker, &layouts, &numbers)?;
    let stages = profile.finish();
    let bvh = if options.bvh_qualities {
        time_bvh_qualities(scene, &rays, repeats)?
    } else {
        Vec::new()
    };
    Ok(BakeBench {
        triangles: tracer.triangle_count(),
        setup_seconds: baker.setup_seconds(),
        vertices: numbers.len(),
        total_vertices: total,
        samples_per_vertex: settings.samples_per_vertex,
        threads: rayon::current_num_threads(),
        queries,
        baker: best_baker.unwrap_or_default(),
        scaling,
        profiled,
        stages,
        bvh,
    })
}

/// Each [`BvhQuality`]'s build time and closest-hit rate on `rays`, the
/// qualities interleaved in every repeat so that a change of load hits all
/// of them alike.
fn time_bvh_qualities(
    scene: &Scene,
    rays: &[(Vec3, Vec3)],
    repeats: usize,
) -> Result<Vec<BvhTrade>> {
    let mut trades = Vec::new();
    let mut tracers = Vec::new();
    for quality in BvhQuality::ALL {
        let start = Instant::now();
        tracers.push(Tracer::with_quality(scene, quality)?);
        trades.push(BvhTrade {
            quality,
            build_seconds: start.elapsed().as_secs_f64(),
            closest: Rate::default(),
        });
    }
    for _ in 0..repeats {
        for (trade, t) in trades.iter_mut().zip(&tracers) {
            let r = time_query(rays, &|o, d| t.closest_hit(o, d, f32::INFINITY).is_some());
            trade.closest = trade.closest.best(r);
        }
    }
    Ok(trades)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rate(mrays_per_second: f64) -> Rate {
        Rate {
            rays: (mrays_per_second * 1e6) as u64,
            seconds: 1.0,
            hits: 0,
        }
    }

    #[test]
    fn tracing_only_weighs_each_query_by_its_share_of_the_rays() {
        let bench = BakeBench {
            triangles: 0,
            setup_seconds: 0.0,
            vertices: 0,
            total_vertices: 0,
            samples_per_vertex: 0,
            threads: 1,
            queries: QueryRates {
                raw: rate(10.0),
                closest: rate(5.0),
                occluded: rate(20.0),
            },
            baker: BakerRun {
                threads: 1,
                paths: 100,
                closest_rays: 300,
                shadow_rays: 100,
                seconds: 1.0,
                cpu_seconds: 2.0,
                noise: 0.05,
            },
            scaling: Vec::new(),
            profiled: BakerRun::default(),
            stages: StageTimes::default(),
            bvh: Vec::new(),
        };
        // 3/4 of the rays at half raw's rate, 1/4 at twice it:
        // 0.75 · 2 + 0.25 · 0.5 = 1.625 raw-ray times per ray.
        assert!((bench.tracing_only_over_raw() - 1.0 / 1.625).abs() < 1e-12);
        // 1 / (0.05² × 2 s) = 200.
        let e = bench.baker.noise_efficiency().unwrap();
        assert!((e - 200.0).abs() < 1e-9, "{e}");
        assert_eq!(BakerRun::default().noise_efficiency(), None);
    }
}
