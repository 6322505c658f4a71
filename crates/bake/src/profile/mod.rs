//! Where a bake's time goes, for `ivg bench bake` and the `bench_rays`
//! example: the stage clocks ([`enter`], [`Profile`]: sampling, traversal,
//! shading, next-event estimation, accumulation, at no cost while off) and
//! the baker measured against its own BVH in one run ([`run`]: raw obvhs
//! traversal, the tracer's queries, the whole baker, thread scaling, the
//! stages and each [`BvhQuality`](crate::BvhQuality)).
//!
//! Files: `stages` (the clocks), `bench` (the measurements) and `table`
//! (what `ivg bench bake` prints).

pub(crate) mod bench;
pub(crate) mod stages;
mod table;

pub use bench::{
    BakeBench, BakerRun, BenchOptions, BvhTrade, QueryRates, Rate, run, sample_vertices, time_baker,
};
pub use stages::{Profile, Stage, StageGuard, StageTimes, enter};
