//! The stage clocks ([module doc](super)): per-thread stacks of stages,
//! charged on every switch, summed into global counters.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// A stage of the baker's work.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Sphere directions, BSDF directions, Russian roulette.
    Sampling = 0,
    /// BVH traversal and triangle tests (closest-hit and shadow rays).
    Traversal = 1,
    /// Materials, textures, emission and MIS at hits; the path loop itself.
    Shading = 2,
    /// Light sampling: punctual lights and emissive triangles (not their
    /// shadow rays, which are traversal).
    Nee = 3,
    /// Summing samples into irradiance vectors, SH and error estimates.
    Accumulation = 4,
}

impl Stage {
    /// Every stage, in report order.
    pub const ALL: [Stage; 5] = [
        Stage::Sampling,
        Stage::Traversal,
        Stage::Shading,
        Stage::Nee,
        Stage::Accumulation,
    ];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Sampling => "sampling",
            Stage::Traversal => "traversal",
            Stage::Shading => "shading",
            Stage::Nee => "NEE",
            Stage::Accumulation => "accumulation",
        }
    }
}

const STAGES: usize = Stage::ALL.len();

static ENABLED: AtomicBool = AtomicBool::new(false);
static TOTAL_NS: [AtomicU64; STAGES] = [const { AtomicU64::new(0) }; STAGES];
static ENTRIES: [AtomicU64; STAGES] = [const { AtomicU64::new(0) }; STAGES];
static INNER: [AtomicU64; STAGES] = [const { AtomicU64::new(0) }; STAGES];

/// A thread's clock: the current stage (`None`: outside any stage), when it
/// became current, and the totals not yet added to the global counters.
struct ThreadClock {
    current: Cell<Option<Stage>>,
    since: Cell<Option<Instant>>,
    ns: [Cell<u64>; STAGES],
    entries: [Cell<u64>; STAGES],
    /// Regions entered while each stage was current.
    inner: [Cell<u64>; STAGES],
}

thread_local! {
    static CLOCK: ThreadClock = const {
        ThreadClock {
            current: Cell::new(None),
            since: Cell::new(None),
            ns: [const { Cell::new(0) }; STAGES],
            entries: [const { Cell::new(0) }; STAGES],
            inner: [const { Cell::new(0) }; STAGES],
        }
    };
}

impl ThreadClock {
    /// Charges the time since the last switch to the current stage and
    /// makes `next` current.
    fn switch(&self, next: Option<Stage>) {
        let now = Instant::now();
        if let (Some(stage), Some(since)) = (self.current.get(), self.since.get()) {
            let cell = &self.ns[stage as usize];
            cell.set(cell.get() + now.duration_since(since).as_nanos() as u64);
        }
        self.since.set(Some(now));
        self.current.set(next);
    }

    /// Adds this thread's totals to the global counters and clears them.
    fn flush(&self) {
        for s in 0..STAGES {
            TOTAL_NS[s].fetch_add(self.ns[s].replace(0), Ordering::Relaxed);
            ENTRIES[s].fetch_add(self.entries[s].replace(0), Ordering::Relaxed);
            INNER[s].fetch_add(self.inner[s].replace(0), Ordering::Relaxed);
        }
    }
}

/// Restores the stage that was current before [`enter`] when dropped.
#[must_use = "the stage lasts as long as its guard"]
pub struct StageGuard {
    /// `None` when profiling was off at `enter` (the drop does nothing).
    outer: Option<Option<Stage>>,
}

/// Makes `stage` the current stage of this thread until the guard drops.
#[inline]
pub fn enter(stage: Stage) -> StageGuard {
    if !ENABLED.load(Ordering::Relaxed) {
        return StageGuard { outer: None };
    }
    let outer = CLOCK.with(|c| {
        let outer = c.current.get();
        c.switch(Some(stage));
        let n = &c.entries[stage as usize];
        n.set(n.get() + 1);
        if let Some(o) = outer {
            let m = &c.inner[o as usize];
            m.set(m.get() + 1);
        }
        outer
    });
    StageGuard { outer: Some(outer) }
}

impl Drop for StageGuard {
    #[inline]
    fn drop(&mut self) {
        let Some(outer) = self.outer else { return };
        CLOCK.with(|c| {
            c.switch(outer);
            if outer.is_none() {
                c.flush();
            }
        });
    }
}

/// Seconds (summed over threads) and guarded regions entered, per stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Thread-seconds per stage, indexed by `Stage as usize`.
    pub seconds: [f64; STAGES],
    /// Regions entered per stage.
    pub entries: [u64; STAGES],
    /// Regions of other stages entered while each stage was current.
    pub inner: [u64; STAGES],
    /// Seconds one guarded region costs in timer work ([module doc](super)).
    pub region_seconds: f64,
}

impl StageTimes {
    /// Thread-seconds of `stage`.
    pub fn of(&self, stage: Stage) -> f64 {
        self.seconds[stage as usize]
    }

    /// Thread-seconds of all stages.
    pub fn total(&self) -> f64 {
        self.seconds.iter().sum()
    }

    /// Guarded regions entered, all stages.
    pub fn total_entries(&self) -> u64 {
        self.entries.iter().sum()
    }

    /// Thread-seconds of `stage` less its estimated timer overhead
    /// `(n_s + m_s)·c/2` ([module doc](super)), at least 0.
    pub fn corrected(&self, stage: Stage) -> f64 {
        let s = stage as usize;
        let overhead = (self.entries[s] + self.inner[s]) as f64 * self.region_seconds * 0.5;
        (self.seconds[s] - overhead).max(0.0)
    }

    /// Estimated thread-seconds of timer work in all stages.
    pub(crate) fn overhead(&self) -> f64 {
        self.total() - Stage::ALL.iter().map(|&s| self.corrected(s)).sum::<f64>()
    }
}

/// Picoseconds per guarded region, measured by the last [`Profile::start`].
static REGION_PS: AtomicU64 = AtomicU64::new(0);

/// Seconds per empty guarded region on this thread, clocks on: the fastest
/// of a few batches, so a preemption does not inflate it.
fn region_cost() -> f64 {
    const BATCH: u32 = 4096;
    let mut best = f64::INFINITY;
    let _outer = enter(Stage::Shading);
    for _ in 0..8 {
        let start = Instant::now();
        for _ in 0..BATCH {
            drop(std::hint::black_box(enter(Stage::Sampling)));
        }
        best = best.min(start.elapsed().as_secs_f64() / f64::from(BATCH));
    }
    best
}

/// A running profile (see the [module doc](super): one at a time per process).
pub struct Profile {
    _private: (),
}

impl Profile {
    /// Turns the stage clocks on, measures what a region costs, and zeroes
    /// the counters.
    pub fn start() -> Profile {
        ENABLED.store(true, Ordering::SeqCst);
        let region_seconds = region_cost();
        REGION_PS.store((region_seconds * 1e12) as u64, Ordering::Relaxed);
        for s in 0..STAGES {
            TOTAL_NS[s].store(0, Ordering::Relaxed);
            ENTRIES[s].store(0, Ordering::Relaxed);
            INNER[s].store(0, Ordering::Relaxed);
        }
        Profile { _private: () }
    }

    /// Turns the clocks off and returns what they counted. Work still inside
    /// a stage on another thread is not counted.
    pub fn finish(self) -> StageTimes {
        ENABLED.store(false, Ordering::SeqCst);
        let mut t = StageTimes::default();
        for s in 0..STAGES {
            t.seconds[s] = TOTAL_NS[s].load(Ordering::Relaxed) as f64 * 1e-9;
            t.entries[s] = ENTRIES[s].load(Ordering::Relaxed);
            t.inner[s] = INNER[s].load(Ordering::Relaxed);
        }
        t.region_seconds = REGION_PS.load(Ordering::Relaxed) as f64 * 1e-12;
        t
    }
}

impl Drop for Profile {
    fn drop(&mut self) {
        ENABLED.store(false, Ordering::SeqCst);
    }
}
