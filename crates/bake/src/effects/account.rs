//! What the timed replicas measured: energy and seconds by source and
//! bounce ([module doc](super)).

use std::time::Instant;

use glam::Vec3;

use crate::path::account::{PathAccount, Source, Work};

/// The bake accounts the first replica of vertices `0, S, 2S, …` of each
/// grid, `S` this stride (see the [module doc](super)).
pub const ACCOUNTED_VERTEX_STRIDE: u64 = 8;

/// Energy and seconds by source and bounce ([module doc](super)), summable.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EffectAccount {
    /// Paths accounted.
    pub paths: u64,
    /// Energy per punctual light (index of `Scene::lights`).
    pub punctual_energy: Vec<f64>,
    /// Energy of the emissive triangles.
    pub emissive_energy: f64,
    /// Energy of the environment.
    pub environment_energy: f64,
    /// Energy per bounce (index = bounce).
    pub bounce_energy: Vec<f64>,
    /// Seconds per punctual light.
    pub punctual_seconds: Vec<f64>,
    /// Seconds of emissive light sampling.
    pub emissive_seconds: f64,
    /// Seconds of environment-map light sampling.
    pub environment_seconds: f64,
    /// Seconds of continuation rays per bounce (index = bounce).
    pub bounce_seconds: Vec<f64>,
    /// Seconds of whole paths.
    pub path_seconds: f64,
    /// Light samples taken of the emissive triangles.
    pub emissive_samples: u64,
    /// Shadow-ray evaluations per punctual light.
    pub punctual_samples: Vec<u64>,
}

fn add_at<T: Copy + Default + std::ops::AddAssign>(v: &mut Vec<T>, i: usize, x: T) {
    if v.len() <= i {
        v.resize(i + 1, T::default());
    }
    v[i] += x;
}

impl EffectAccount {
    /// Adds `o` into `self`.
    pub fn merge(&mut self, o: &EffectAccount) {
        self.paths += o.paths;
        for (i, &x) in o.punctual_energy.iter().enumerate() {
            add_at(&mut self.punctual_energy, i, x);
        }
        self.emissive_energy += o.emissive_energy;
        self.environment_energy += o.environment_energy;
        for (i, &x) in o.bounce_energy.iter().enumerate() {
            add_at(&mut self.bounce_energy, i, x);
        }
        for (i, &x) in o.punctual_seconds.iter().enumerate() {
            add_at(&mut self.punctual_seconds, i, x);
        }
        self.emissive_seconds += o.emissive_seconds;
        self.environment_seconds += o.environment_seconds;
        for (i, &x) in o.bounce_seconds.iter().enumerate() {
            add_at(&mut self.bounce_seconds, i, x);
        }
        self.path_seconds += o.path_seconds;
        self.emissive_samples += o.emissive_samples;
        for (i, &x) in o.punctual_samples.iter().enumerate() {
            add_at(&mut self.punctual_samples, i, x);
        }
    }

    /// All energy (sources; equals the sum over bounces).
    pub(crate) fn total_energy(&self) -> f64 {
        self.punctual_energy.iter().sum::<f64>() + self.emissive_energy + self.environment_energy
    }

    /// The energy of `source`.
    pub fn energy(&self, source: Source) -> f64 {
        match source {
            Source::Punctual(i) => self.punctual_energy.get(i).copied().unwrap_or(0.0),
            Source::Emissive => self.emissive_energy,
            Source::Environment => self.environment_energy,
        }
    }

    /// `source`'s share of the energy (0 when there is none).
    pub fn energy_share(&self, source: Source) -> f64 {
        let t = self.total_energy();
        if t > 0.0 {
            self.energy(source) / t
        } else {
            0.0
        }
    }
}

/// Fills an [`EffectAccount`], timing work with [`Instant`].
#[derive(Clone, Debug)]
pub struct TimedAccount {
    /// What was accounted so far.
    pub account: EffectAccount,
    path_start: Instant,
    work_start: Instant,
}

impl Default for TimedAccount {
    fn default() -> Self {
        let now = Instant::now();
        TimedAccount {
            account: EffectAccount::default(),
            path_start: now,
            work_start: now,
        }
    }
}

impl PathAccount for TimedAccount {
    fn begin_path(&mut self) {
        self.path_start = Instant::now();
    }

    fn end_path(&mut self) {
        self.account.paths += 1;
        self.account.path_seconds += self.path_start.elapsed().as_secs_f64();
    }

    fn light(&mut self, source: Source, bounce: u32, value: Vec3) {
        let e = f64::from(value.element_sum());
        if !e.is_finite() {
            return;
        }
        let a = &mut self.account;
        match source {
            Source::Punctual(i) => add_at(&mut a.punctual_energy, i, e),
            Source::Emissive => a.emissive_energy += e,
            Source::Environment => a.environment_energy += e,
        }
        add_at(&mut a.bounce_energy, bounce as usize, e);
    }

    fn start(&mut self) {
        self.work_start = Instant::now();
    }

    fn stop(&mut self, work: Work) {
        let s = self.work_start.elapsed().as_secs_f64();
        let a = &mut self.account;
        match work {
            Work::Continuation { bounce } => add_at(&mut a.bounce_seconds, bounce as usize, s),
            Work::Punctual { light } => {
                add_at(&mut a.punctual_seconds, light, s);
                add_at(&mut a.punctual_samples, light, 1);
            }
            Work::Emissive => {
                a.emissive_seconds += s;
                a.emissive_samples += 1;
            }
            Work::Environment => a.environment_seconds += s,
        }
    }
}
