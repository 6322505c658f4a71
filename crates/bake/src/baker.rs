//! A scene prepared for baking: the BVH and light tables built once, then
//! any point estimated as a grid vertex is (the estimator of
//! [`crate::bake`]'s module doc).

use std::sync::Mutex;
use std::time::Instant;

use glam::Vec3;
use ivg_scene::Scene;
use rayon::prelude::*;

use crate::effects::account::{ACCOUNTED_VERTEX_STRIDE, EffectAccount, TimedAccount};
use crate::error::Result;
use crate::path::PathTracer;
use crate::path::account::NoAccount;
use crate::profile::stages::{self, Stage};
use crate::settings::BakeSettings;
use crate::vertex::replica::{VertexEstimate, VertexStream, fixed_replica_sizes};
use crate::vertex::sample::VertexSample;

/// A scene prepared for baking (BVH built once), for callers that bake
/// arbitrary points as well as grids.
pub struct Baker<'a> {
    tracer: PathTracer<'a>,
    settings: BakeSettings,
    setup_seconds: f64,
    /// Per grid (RNG group), what the timed replicas measured.
    accounts: Mutex<Vec<EffectAccount>>,
}

impl<'a> Baker<'a> {
    /// Validates `settings` and builds the BVH (and light tables if needed).
    pub fn new(scene: &'a Scene, settings: BakeSettings) -> Result<Baker<'a>> {
        settings.validate()?;
        let start = Instant::now();
        let mut tracer = PathTracer::new(scene)?;
        tracer.leave_to_renderer(&settings.emitter_plan(scene));
        Ok(Baker {
            tracer,
            settings,
            setup_seconds: start.elapsed().as_secs_f64(),
            accounts: Mutex::new(Vec::new()),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &BakeSettings {
        &self.settings
    }

    /// Changes the depth and environment of later paths (a target error's
    /// depth cutoff or negligible environment, [`crate::adaptive`]).
    pub(crate) fn set_path_settings(&mut self, max_bounces: u32, environment: Vec3) {
        self.settings.max_bounces = max_bounces;
        self.settings.environment = environment;
    }

    /// The path tracer, to leave negligible sources out.
    pub(crate) fn path_tracer_mut(&mut self) -> &mut PathTracer<'a> {
        &mut self.tracer
    }

    /// What the timed replicas measured so far, per grid (index = RNG group).
    pub fn accounts(&self) -> Vec<EffectAccount> {
        self.accounts.lock().map(|a| a.clone()).unwrap_or_default()
    }

    /// Forgets what was measured (before a new bake with the same baker).
    pub fn clear_accounts(&self) {
        if let Ok(mut a) = self.accounts.lock() {
            a.clear();
        }
    }

    /// Adds `account` to grid `group`'s.
    pub(crate) fn record(&self, group: u64, account: &EffectAccount) {
        if let Ok(mut a) = self.accounts.lock() {
            let g = group as usize;
            if a.len() <= g {
                a.resize(g + 1, EffectAccount::default());
            }
            a[g].merge(account);
        }
    }

    /// Adds the next replica of `m` paths to `estimate`, timing it (and
    /// recording what it measured) when it is the first of an accounted
    /// vertex ([`ACCOUNTED_VERTEX_STRIDE`]).
    pub(crate) fn add_replica(&self, estimate: &mut VertexEstimate, at: &VertexStream, m: u32) {
        let params = self.settings.path_params();
        if estimate.replicas() == 0 && at.index.is_multiple_of(ACCOUNTED_VERTEX_STRIDE) {
            let mut acc = TimedAccount::default();
            estimate.add_replica(&self.tracer, &params, at, m, &mut acc);
            self.record(at.group, &acc.account);
        } else {
            estimate.add_replica(&self.tracer, &params, at, m, &mut NoAccount);
        }
    }

    /// The streams of vertex `index` of grid `group` at `point`.
    pub(crate) fn stream(&self, point: Vec3, group: u64, index: u64) -> VertexStream {
        VertexStream {
            point,
            seed: self.settings.seed,
            group,
            index,
        }
    }

    /// The path tracer.
    pub fn path_tracer(&self) -> &PathTracer<'a> {
        &self.tracer
    }

    /// Seconds it took to build the BVH and light tables.
    pub fn setup_seconds(&self) -> f64 {
        self.setup_seconds
    }

    /// Estimates one point, as vertex `index` of grid `group` (the RNG
    /// streams): `samples_per_vertex` paths in [`FIXED_REPLICAS`](crate::FIXED_REPLICAS)
    /// replicas whose sizes are within one path of each other.
    pub fn bake_point(&self, point: Vec3, group: u64, index: u64) -> VertexSample {
        let _stage = stages::enter(Stage::Accumulation);
        let at = self.stream(point, group, index);
        let mut estimate = VertexEstimate::default();
        for m in fixed_replica_sizes(self.settings.samples_per_vertex) {
            self.add_replica(&mut estimate, &at, m);
        }
        estimate.sample()
    }

    /// Estimates one surface sample point ([`crate::surface`]): one replica
    /// of `spec.paths_per_point` paths, as point `index` of RNG group `group`
    /// (not in the per-grid effect accounts).
    pub(crate) fn bake_surface_point(
        &self,
        point: Vec3,
        group: u64,
        index: u64,
        spec: ivg_scene::SurfaceSpec,
    ) -> VertexSample {
        let _stage = stages::enter(Stage::Accumulation);
        let at = self.stream(point, group, index);
        let mut estimate = VertexEstimate::default();
        let params = self.settings.path_params();
        estimate.add_replica(
            &self.tracer,
            &params,
            &at,
            spec.paths_per_point,
            &mut NoAccount,
        );
        estimate.sample()
    }

    /// Estimates many points in parallel (results in input order).
    pub fn bake_points(&self, points: &[Vec3], group: u64) -> Vec<VertexSample> {
        points
            .par_iter()
            .enumerate()
            .map(|(i, &p)| self.bake_point(p, group, i as u64))
            .collect()
    }
}
