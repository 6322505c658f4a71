//! Where a bake's time goes, for `ivg bench bake` and the `bench_rays`
//! example: the stage clocks and the baker measured against its own BVH.
//!
//! Files: `stages` (the clocks), `bench` (the measurements) and `table`
//! (what `ivg bench bake` prints).
//!
//! # Stage clocks
//!
//! The baker marks its stages with [`enter`], which returns a guard; while
//! profiling is off (always, outside a benchmark) that is one relaxed atomic
//! load and nothing else, so bakes pay nothing measurable and their results
//! never depend on it.
//!
//! While a [`Profile`] is running, each thread keeps a stack of stages in
//! thread-local cells: entering a stage charges the time since the last
//! switch to the stage that was current, and the guard's drop charges the
//! time since to the stage it entered and makes the outer stage current
//! again. So nested stages are exclusive (a shadow ray's traversal inside
//! NEE is traversal, not NEE) and, per thread, the stages partition the time
//! from the outermost `enter` to its guard's drop:
//!
//! ```text
//! Σ_stages ns[s] = Σ_outermost guards (drop time − enter time)
//! ```
//!
//! When the outermost guard drops the thread adds its totals to the global
//! counters (5 atomic adds per grid vertex, not per sample).
//!
//! Timer cost: a guarded region costs two switches, `c` seconds in all
//! ([`Profile::start`] measures it on the calling thread), and each switch
//! charges about half of its cost to the stage before it and half to the
//! stage after. So a stage `s` entered `n_s` times, with `m_s` regions of
//! other stages entered inside it, carries about `(n_s + m_s)·c/2` of
//! overhead; [`StageTimes::corrected`] takes that off. Bakes with tiny
//! stages (a few hundred nanoseconds) spend a good part of a profiled run
//! in the clocks: compare its wall time with a plain run's.
//!
//! One profile at a time per process: [`Profile::start`] zeroes the global
//! counters, [`Profile::finish`] reads them and turns profiling off.
//!
//! # The baker against its own BVH
//!
//! In one run: `ivg bench bake` and the `bench_rays` example print what
//! [`run`] measures.
//!
//! Rays: the bake's own first segments. For an evenly spaced subset of the
//! grid vertices (numbers `t_k = ⌊k·T/K⌋`, `k < K`, of the `T` vertices of
//! [`VertexNumbering`](crate::VertexNumbering)), each vertex's `N` sphere
//! directions exactly as [`Baker::bake_point`](crate::Baker::bake_point)
//! draws them (`Rng::for_item(seed, grid, vertex)`, then its
//! [`SphereSequence`](crate::sampling::SphereSequence)): `K·N` rays
//! `(p_t, ω_i)`, traced
//!
//! 1. by obvhs's `ray_traverse` with its own Möller–Trumbore test (the
//!    speed of the BVH itself),
//! 2. by [`Tracer::closest_hit`](crate::Tracer::closest_hit) (same
//!    traversal, watertight test, ties, barycentrics),
//! 3. as occlusion queries ([`Tracer::occluded`](crate::Tracer::occluded)),
//!
//! and the whole baker on the same vertices (every path from those rays on:
//! shadow rays, bounces, accumulation). Rates are rays per second over all
//! threads; the baker's counts its closest-hit and shadow rays alike, as its
//! report does. Each figure is the best of `repeats` runs, so a burst of
//! load on a shared machine costs one repeat, not the comparison.
//!
//! Beside the baker's rate: its efficiency `1 / (noise² × CPU seconds)`
//! (issue 33's figure of merit), the noise energy-weighted over the sampled
//! vertices as a bake reports it, the CPU seconds the process's own
//! (`/proc/self/stat`), so that comparing two builds or settings on a
//! shared machine compares what a unit of noise costs.
//!
//! Then the baker again on pools of 1, 2 and all threads (efficiency
//! `rate(n) / (n · rate(1))`), once more with the stage clocks of
//! [`Profile`] on, for the per-stage breakdown, and the BVH built at each
//! [`BvhQuality`](crate::BvhQuality): build seconds against closest-hit
//! rays/s on the same rays.

pub(crate) mod bench;
pub(crate) mod stages;
mod table;

pub use bench::{
    BakeBench, BakerRun, BenchOptions, BvhTrade, QueryRates, Rate, run, sample_vertices, time_baker,
};
pub use stages::{Profile, Stage, StageGuard, StageTimes, enter};
