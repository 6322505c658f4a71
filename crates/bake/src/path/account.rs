//! The path tracer's accounting interface:
//! [`PathTracer::incoming_accounted`](super::PathTracer::incoming_accounted)
//! tells a [`PathAccount`] which [`Source`] and bounce each contribution
//! comes from and brackets each stretch of [`Work`] with `start`/`stop`;
//! [`NoAccount`] compiles all of it away. What counts as bounce `k`, what is
//! timed and what the accounts are for: [`crate::effects`].

use glam::Vec3;

/// Where a contribution comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Punctual light `i` of `Scene::lights` (through next-event estimation).
    Punctual(usize),
    /// The emissive triangles (hit or light-sampled).
    Emissive,
    /// The environment.
    Environment,
}

/// What a timed stretch of path tracing was spent on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Work {
    /// The closest-hit ray finding scattering point `bounce` (or missing).
    Continuation {
        /// 1 for the vertex's own sphere sample.
        bounce: u32,
    },
    /// Punctual light `light`'s evaluation and shadow ray.
    Punctual {
        /// Index in `Scene::lights`.
        light: usize,
    },
    /// One light sample of the emissive triangles (with its shadow ray).
    Emissive,
    /// One light sample of the environment map (with its shadow ray).
    Environment,
}

/// Receives a path's contributions and time (what counts as bounce `k` and
/// what is timed: [`crate::effects`]).
pub trait PathAccount {
    /// A path starts.
    fn begin_path(&mut self);
    /// The path ended.
    fn end_path(&mut self);
    /// `value` (radiance times throughput) reached the vertex from `source`
    /// after `bounce` scattering events.
    fn light(&mut self, source: Source, bounce: u32, value: Vec3);
    /// A stretch of work starts.
    fn start(&mut self);
    /// The stretch started last ends; it was `work`.
    fn stop(&mut self, work: Work);
}

/// Accounts nothing, at no cost.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoAccount;

impl PathAccount for NoAccount {
    #[inline(always)]
    fn begin_path(&mut self) {}
    #[inline(always)]
    fn end_path(&mut self) {}
    #[inline(always)]
    fn light(&mut self, _: Source, _: u32, _: Vec3) {}
    #[inline(always)]
    fn start(&mut self) {}
    #[inline(always)]
    fn stop(&mut self, _: Work) {}
}
