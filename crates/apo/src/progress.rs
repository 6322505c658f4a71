//! Progress reports from long builds, through a callback (the CLI and the
//! viewer draw their own bars).

use std::sync::atomic::{AtomicUsize, Ordering};

/// One progress report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The stage running: `"apo transfer"`, `"atlas bake"`.
    pub stage: &'static str,
    /// Fraction of the stage's work done, in (0, 1]. Reports come from
    /// worker threads and may arrive slightly out of order.
    pub fraction: f32,
}

/// A callback that ignores every report.
pub fn silent(_: Progress) {}

/// Counts finished work items and reports about every 1% of `total`.
pub(crate) struct Counter<'a> {
    done: AtomicUsize,
    total: usize,
    step: usize,
    stage: &'static str,
    callback: &'a (dyn Fn(Progress) + Sync),
}

impl<'a> Counter<'a> {
    pub(crate) fn new(
        stage: &'static str,
        total: usize,
        callback: &'a (dyn Fn(Progress) + Sync),
    ) -> Self {
        Counter {
            done: AtomicUsize::new(0),
            total,
            step: (total / 100).max(1),
            stage,
            callback,
        }
    }

    pub(crate) fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if done.is_multiple_of(self.step) || done == self.total {
            (self.callback)(Progress {
                stage: self.stage,
                fraction: done as f32 / self.total.max(1) as f32,
            });
        }
    }
}
