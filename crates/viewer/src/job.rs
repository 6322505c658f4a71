//! A background job: a thread computing one result, with progress, an ETA
//! and cancellation, that the UI polls without ever blocking.
//!
//! A [`Job`] is a thread plus a channel for its one result, a shared
//! [`Progress`] the UI reads every frame, and a cancel flag the work polls
//! (a bake's own `cancel` argument). A job whose thread dies without
//! sending (a panic inside a library) reports that as an error rather than
//! taking the viewer down. The jobs themselves are in [`crate::background`]
//! and [`crate::progressive`].

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::error::{Result, ViewerError};

/// Progress shared between a job and the UI.
#[derive(Debug)]
pub struct Progress {
    done: AtomicU64,
    total: AtomicU64,
    stage: Mutex<String>,
    started: Instant,
}

impl Progress {
    pub(crate) fn new(stage: &str) -> Progress {
        Progress {
            done: AtomicU64::new(0),
            total: AtomicU64::new(0),
            stage: Mutex::new(stage.to_string()),
            started: Instant::now(),
        }
    }

    /// Records `done` of `total` units (`done` only ever grows).
    pub fn set(&self, done: u64, total: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.done.fetch_max(done, Ordering::Relaxed);
    }

    /// Names the current step and resets the count.
    pub fn stage(&self, stage: &str) {
        if let Ok(mut s) = self.stage.lock() {
            *s = stage.to_string();
        }
        self.done.store(0, Ordering::Relaxed);
        self.total.store(0, Ordering::Relaxed);
    }

    /// The current step's name.
    pub fn stage_name(&self) -> String {
        self.stage.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Fraction done in 0..=1, `None` while the total is unknown.
    pub fn fraction(&self) -> Option<f32> {
        let total = self.total.load(Ordering::Relaxed);
        (total > 0)
            .then(|| (self.done.load(Ordering::Relaxed) as f64 / total as f64).min(1.0) as f32)
    }

    /// Time since the job started.
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// Remaining time at the rate so far, once some work is done.
    pub fn eta(&self) -> Option<Duration> {
        eta(self.elapsed(), self.fraction()?)
    }
}

/// Remaining time after `elapsed` for a fraction `done` of the work, at a
/// constant rate; `None` before any work is done.
pub fn eta(elapsed: Duration, done: f32) -> Option<Duration> {
    (done > 0.0 && done.is_finite())
        .then(|| elapsed.mul_f64(f64::from((1.0 - done.min(1.0)) / done)))
}

/// A thread computing one `T`.
#[derive(Debug)]
pub struct Job<T> {
    receiver: Receiver<T>,
    progress: Arc<Progress>,
    cancel: Arc<AtomicBool>,
    finished: bool,
}

impl<T: Send + 'static> Job<T> {
    /// Starts `work` on a new thread named `name`.
    pub fn spawn(
        name: &str,
        work: impl FnOnce(&Progress, &AtomicBool) -> T + Send + 'static,
    ) -> Result<Job<T>> {
        let (sender, receiver) = std::sync::mpsc::channel();
        let progress = Arc::new(Progress::new(name));
        let cancel = Arc::new(AtomicBool::new(false));
        let (p, c) = (progress.clone(), cancel.clone());
        std::thread::Builder::new()
            .name(format!("ivg {name}"))
            .spawn(move || {
                // The UI may have dropped the job (a new scene was opened): nothing to tell.
                let _ = sender.send(work(&p, &c));
            })
            .map_err(|source| ViewerError::ThreadStart {
                name: name.to_string(),
                source,
            })?;
        Ok(Job {
            receiver,
            progress,
            cancel,
            finished: false,
        })
    }

    /// The result once the job is done (once), `Some(Err)` if its thread died.
    pub fn poll(&mut self) -> Option<Result<T>> {
        if self.finished {
            return None;
        }
        match self.receiver.try_recv() {
            Ok(t) => {
                self.finished = true;
                Some(Ok(t))
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.finished = true;
                Some(Err(self.died()))
            }
        }
    }

    /// Waits for the result (for tests).
    #[cfg(test)]
    pub fn wait(&mut self, timeout: Duration) -> Option<Result<T>> {
        if self.finished {
            return None;
        }
        let r = match self.receiver.recv_timeout(timeout) {
            Ok(t) => Some(Ok(t)),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => return None,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Some(Err(self.died())),
        };
        self.finished = true;
        r
    }

    /// The error of a thread that ended without sending its result.
    fn died(&self) -> ViewerError {
        ViewerError::ThreadDied {
            stage: self.progress.stage_name(),
        }
    }

    /// Asks the work to stop; its result (an error) still arrives.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether [`Job::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// The job's progress.
    pub fn progress(&self) -> &Progress {
        &self.progress
    }
}

impl<T> Drop for Job<T> {
    /// A dropped job (another scene was opened) stops its work.
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_scales_elapsed_time_by_the_work_left() {
        let ten = Duration::from_secs(10);
        assert_eq!(eta(ten, 0.0), None);
        assert_eq!(eta(ten, 0.5), Some(ten));
        assert_eq!(eta(ten, 0.25), Some(Duration::from_secs(30)));
        assert_eq!(eta(ten, 1.0), Some(Duration::ZERO));
    }

    #[test]
    fn progress_reports_fractions_and_only_grows_within_a_stage() {
        let p = Progress::new("x");
        assert_eq!(p.fraction(), None);
        p.set(5, 20);
        p.set(3, 20); // an out-of-order callback from another worker
        assert_eq!(p.fraction(), Some(0.25));
        p.stage("next");
        assert_eq!(p.fraction(), None);
        assert_eq!(p.stage_name(), "next");
    }

    #[test]
    fn job_delivers_its_result_once_and_reports_a_dead_thread() {
        let mut job = Job::spawn("sum", |p, _| {
            p.set(1, 1);
            2 + 2
        })
        .unwrap();
        assert!(matches!(job.wait(Duration::from_secs(10)), Some(Ok(4))));
        assert!(job.poll().is_none());

        let mut dead: Job<u32> = Job::spawn("doomed", |_, _| panic!("boom")).unwrap();
        let r = dead.wait(Duration::from_secs(10));
        assert!(
            matches!(&r, Some(Err(ViewerError::ThreadDied { stage })) if stage == "doomed"),
            "{r:?}"
        );
    }

    #[test]
    fn dropping_a_job_cancels_its_work() {
        let (tx, rx) = std::sync::mpsc::channel();
        let job = Job::spawn("spin", move |_, cancel| {
            let start = std::time::Instant::now();
            while !cancel.load(Ordering::Relaxed) && start.elapsed() < Duration::from_secs(30) {
                std::thread::sleep(Duration::from_millis(5));
            }
            let _ = tx.send(cancel.load(Ordering::Relaxed));
        })
        .unwrap();
        drop(job);
        assert_eq!(rx.recv_timeout(Duration::from_secs(10)), Ok(true));
    }
}
