//! The effect plan — what a bake and the renderer will simulate, decided
//! from the scene before any ray — and what each effect measurably
//! contributes and costs.
//!
//! **Plan** ([`EffectPlan::new`]): one [`PlanEntry`] per light source (each
//! punctual light; the emissive triangles; the environment), one per light
//! kind the scene lacks, the bounce depth, the 3D and 2D grids, and the
//! renderer passes the scene calls for (shadow pass, grid lookups, normal
//! maps, APO / atlas detail). Each entry has a [`Status`] — simulated,
//! absent, negligible or off — and says why. A target error
//! ([`crate::adaptive`]) may later mark a light source or the deepest
//! bounces negligible.
//!
//! **Accounting** ([`PathAccount`]): the path tracer
//! ([`crate::path::PathTracer::incoming_accounted`]) reports every
//! contribution with its [`Source`] and bounce, and brackets its work with
//! `start`/`stop`. Bounce `k` is light that scattered `k` times before it
//! reached the grid vertex: emission or environment seen by segment `k+1`,
//! or a light sample taken at scattering point `k`. Work is timed per
//! punctual light (its `incident` evaluation and shadow ray), for the
//! emissive triangles' light sampling (all of it, whatever the bounce) and
//! per bounce for the continuation rays (the closest-hit ray that finds
//! scattering point `k` counts for bounce `k`). [`NoAccount`] compiles all of
//! it away; [`TimedAccount`] fills an [`EffectAccount`]:
//!
//! ```text
//! energy[s]   = Σ_paths Σ_contributions of source s   (RGB sum, equal weight per path)
//! energy_b[k] = Σ_paths Σ_contributions of bounce k
//! seconds[w]  = Σ time between start and stop of work w
//! ```
//!
//! The bake accounts only the first replica of every
//! [`ACCOUNTED_VERTEX_STRIDE`]-th vertex of each grid (1/64 of a fixed-count
//! bake's paths; in an adaptive bake, of round 0's): shares are ratios, so
//! the subset is enough, and the clock reads that timing needs cost 2–3% of
//! the bake when every vertex's first replica was timed. **Table** ([`EffectTable`]): effect · share of energy · share of
//! time · status, sources and bounces as two groups each summing to ≤ 100%
//! (the time left over is shading and sampling).
//!
//! Files: `plan` (the plan), `account` (what the timed replicas measured)
//! and `table` (the measured table).

pub(crate) mod account;
pub(crate) mod plan;
pub(crate) mod table;

pub use crate::path::account::{NoAccount, PathAccount, Source, Work};
pub use account::{ACCOUNTED_VERTEX_STRIDE, EffectAccount, TimedAccount};
pub use plan::{Effect, EffectPlan, PlanEntry, Status, emissive_triangle_count};
pub use table::{EffectRow, EffectTable};
