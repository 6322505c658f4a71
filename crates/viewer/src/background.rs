//! Work that must not freeze the window: loading and simplifying a scene,
//! and baking its grids, each on its own thread with progress, an ETA and
//! cancellation.
//!
//! A [`Job`] is a thread plus a channel for its one result, a shared
//! [`Progress`] the UI reads every frame, and a cancel flag the work polls
//! (the bake's own `cancel` argument). The UI never blocks on a job: it
//! polls [`Job::poll`] and repaints a few times a second while one runs. A
//! job whose thread dies without sending (a panic inside a library) reports
//! that as an error rather than taking the viewer down.
//!
//! The three jobs:
//! - [`load`]: read the file (or build the default scene), simplify the
//!   objects that ask for it, compute the cache key and read cached grids.
//! - [`bake`]: bake the simplified scene at preview quality and store the
//!   grids in the cache ([`crate::cache`]).
//! - [`build_detail`]: read the APO and atlas of every object that asks for
//!   them from the cache, or build them from its full scan over its
//!   simplified mesh (the sequence of `ivg detail`) and cache them. The
//!   builders report progress but take no cancel flag, so a cancel takes
//!   effect at the next stage (transfer setup, APO, atlas, next object).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ivg_apo::{ApoParams, AtlasParams};
use ivg_bake::{BakeReport, BakeSettings, BakedGrid};
use ivg_scene::Scene;
use ivg_scene::simplify::ObjectSimplification;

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

    /// Waits for the result (for `--screenshot` runs and tests).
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

/// A scene ready for the GPU.
#[derive(Debug)]
pub struct LoadedScene {
    /// What the title bar and panels call it.
    pub label: String,
    /// The file, `None` for the built-in scene.
    pub path: Option<PathBuf>,
    /// As loaded (full scans).
    pub full: Arc<Scene>,
    /// What the bake and the fast view use.
    pub simplified: Arc<Scene>,
    /// Per simplified object: triangles before and after.
    pub simplification: Vec<ObjectSimplification>,
    /// Settings of the viewer's bake.
    pub bake_settings: BakeSettings,
    /// [`crate::cache::scene_key`] of the simplified scene.
    pub key: u64,
    /// Grids read from the cache, when there were some.
    pub cached: Option<Vec<BakedGrid>>,
    /// Refinement rounds the cached grids combine (1: the preview only).
    pub cached_rounds: usize,
    /// Per-round paths per vertex, the preview first
    /// ([`crate::progressive::schedule`]).
    pub rounds: Vec<u32>,
    /// What happened with the cache, for the grids panel.
    pub cache_note: String,
}

impl LoadedScene {
    /// Whether any object asks for the structure `detail` draws with
    /// (`false` for the modes that need none).
    pub fn wants_detail(&self, detail: crate::settings::Detail) -> bool {
        use crate::settings::Detail;
        self.full.objects.iter().any(|o| match detail {
            Detail::Apo => o.detail.apo,
            Detail::Atlas => o.detail.atlas,
            Detail::Simplified | Detail::Full => false,
        })
    }

    /// Whether any object asks for a grid.
    pub fn wants_grids(&self) -> bool {
        self.simplified.objects.iter().any(|o| o.grid.is_some())
    }
}

/// The bake the viewer runs: preview quality (interactive use) in place of
/// the scene's preset. Samples and bounces the scene's bake section sets are
/// kept when they are below preview's (a quick test scene), capped at
/// preview's otherwise (a scene set up for a 16K-sample production bake
/// would keep the viewer waiting for minutes); its seed and environment are
/// kept. `ivg bake` makes the production grids.
pub fn viewer_bake_settings(scene: &Scene) -> BakeSettings {
    let mut config = scene.bake.clone();
    config.preset = ivg_scene::BakePreset::Preview;
    let preview = BakeSettings::preview();
    let mut s = BakeSettings::from_config(&config);
    s.samples_per_vertex = s.samples_per_vertex.min(preview.samples_per_vertex);
    s.max_bounces = s.max_bounces.min(preview.max_bounces);
    s
}

/// Loads `path` (or the default scene), simplifies it and looks in the cache.
pub fn load(
    path: Option<PathBuf>,
    cache_root: Option<PathBuf>,
    progress: &Progress,
) -> Result<LoadedScene> {
    progress.stage("loading");
    let full = match &path {
        Some(p) => ivg_scene::load(p)?,
        None => ivg_scene::default_scene(),
    };
    progress.stage("simplifying");
    let (simplified, simplification) = ivg_scene::simplify::simplify_scene(&full);
    let bake_settings = viewer_bake_settings(&simplified);
    progress.stage("looking for cached grids");
    let key = crate::cache::scene_key(&simplified, &bake_settings);
    let wants = simplified.objects.iter().any(|o| o.grid.is_some());
    let rounds = crate::progressive::schedule(
        bake_settings.samples_per_vertex,
        crate::progressive::refinement_target(&simplified),
    );
    let refined = match (&cache_root, wants) {
        (Some(root), true) => crate::progressive::best_refined(root, key, &rounds),
        _ => None,
    };
    let mut cached_rounds = 1;
    let (cached, cache_note) = match (&cache_root, wants, refined) {
        (Some(root), true, Some((done, grids))) => {
            cached_rounds = done;
            let n = crate::progressive::cumulative(&rounds)[done - 1];
            let dir = crate::cache::entry_dir(root, crate::progressive::round_key(key, n));
            (
                Some(grids),
                format!(
                    "from the cache: {done} of {} rounds ({n} paths/vertex), {}",
                    rounds.len(),
                    dir.display()
                ),
            )
        }
        (_, false, _) => (None, "the scene asks for no grid".to_string()),
        (None, true, _) => (
            None,
            "no cache folder (neither XDG_CACHE_HOME nor HOME is set)".to_string(),
        ),
        (Some(root), true, None) => match crate::cache::read(root, key) {
            Ok(Some(grids)) => (
                Some(grids),
                format!(
                    "from the cache: {}",
                    crate::cache::entry_dir(root, key).display()
                ),
            ),
            Ok(None) => (None, "not in the cache yet".to_string()),
            Err(e) => (None, format!("cache entry unreadable, baking again: {e}")),
        },
    };
    let label = match &path {
        Some(p) => p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
        None => format!("{} (built-in)", full.name),
    };
    Ok(LoadedScene {
        label,
        path,
        full: Arc::new(full),
        simplified: Arc::new(simplified),
        simplification,
        bake_settings,
        key,
        cached,
        cached_rounds,
        rounds,
        cache_note,
    })
}

/// A finished viewer bake.
#[derive(Debug)]
pub struct BakeOutcome {
    /// One grid per object that asks for one.
    pub grids: Vec<BakedGrid>,
    /// The bake's figures.
    pub report: BakeReport,
    /// Where the grids were cached, or why they were not.
    pub cached: Result<PathBuf>,
}

/// Bakes `scene` and caches the grids under `cache_root`.
pub fn bake(
    scene: &Scene,
    settings: &BakeSettings,
    key: u64,
    cache_root: Option<PathBuf>,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<BakeOutcome> {
    progress.stage("baking");
    let report_progress = |done: u64, total: u64| progress.set(done, total);
    let baked = ivg_bake::bake_with_progress(scene, settings, &report_progress, cancel)?;
    progress.stage("writing the cache");
    let cached = match cache_root {
        Some(root) => crate::cache::write(&root, key, &baked.grids),
        None => Err(ViewerError::NoCacheFolder),
    };
    Ok(BakeOutcome {
        grids: baked.grids,
        report: baked.report,
        cached,
    })
}

/// What the viewer builds detail structures with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetailParams {
    /// APO depth and splitting.
    pub apo: ApoParams,
    /// Atlas budget and page size.
    pub atlas: AtlasParams,
}

impl DetailParams {
    /// The defaults of `ivg detail` (so its files and the viewer's agree).
    pub fn viewer() -> DetailParams {
        DetailParams {
            apo: ApoParams::standard(),
            atlas: AtlasParams::default(),
        }
    }
}

/// A finished detail job.
#[derive(Debug)]
pub struct DetailOutcome {
    /// One entry per object that got structures.
    pub objects: Vec<ivg_apo::DetailStructures>,
    /// Objects that ask for detail and could not get it, and why.
    pub skipped: Vec<String>,
    /// Wall-clock seconds of the job.
    pub seconds: f64,
    /// Whether the structures came from the cache.
    pub from_cache: bool,
    /// Where they are cached, or why they are not.
    pub cached: Result<PathBuf>,
}

/// Reads or builds the detail structures of the objects of `full` that ask
/// for them, over their meshes in `simplified` (`simplification` gives each
/// one's error, which sets the normal transfer's search distance).
pub fn build_detail(
    full: &Scene,
    simplified: &Scene,
    simplification: &[ObjectSimplification],
    params: &DetailParams,
    cache_root: Option<PathBuf>,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<DetailOutcome> {
    let start = Instant::now();
    progress.stage("looking for cached detail");
    let key = crate::cache::detail_key(full, simplified, &params.apo, &params.atlas);
    let mut skipped = Vec::new();
    let mut wanted = Vec::new();
    for (f, s) in full.objects.iter().zip(&simplified.objects) {
        if !(f.detail.apo || f.detail.atlas) {
            continue;
        }
        match simplification.iter().find(|x| x.object == f.name) {
            Some(info) if f.simplify.is_some() => wanted.push((f, s, info.error)),
            _ => skipped.push(format!(
                "`{}` asks for detail but not for simplification \
                 (`simplify = {{ triangles = N }}`): drawn without",
                f.name
            )),
        }
    }
    let names: Vec<&str> = wanted.iter().map(|(f, _, _)| f.name.as_str()).collect();
    let mut cache_error = None;
    if let Some(root) = &cache_root {
        match crate::cache::read_detail(root, key, &names) {
            Ok(Some(objects)) => {
                return Ok(DetailOutcome {
                    objects,
                    skipped,
                    seconds: start.elapsed().as_secs_f64(),
                    from_cache: true,
                    cached: Ok(crate::cache::detail_dir(root, key)),
                });
            }
            Ok(None) => {}
            Err(e) => cache_error = Some(e),
        }
    }
    let mut objects = Vec::new();
    for (f, s, error) in wanted {
        progress.stage(&format!("{}: full-mesh BVH", f.name));
        let report = |structure: &str, p: ivg_apo::Progress| {
            let stage = format!("{}: {structure} {}", f.name, p.stage);
            if progress.stage_name() != stage {
                progress.stage(&stage);
            }
            progress.set((p.fraction.clamp(0.0, 1.0) * 1000.0) as u64, 1000);
        };
        let params = (&params.apo, &params.atlas);
        let built = ivg_apo::build_object_detail(f, &s.mesh, error, params, &report, cancel)?;
        objects.push(built.into_structures(&f.name));
    }
    progress.stage("writing the cache");
    let cached = match &cache_root {
        Some(root) => {
            if let Some(e) = cache_error {
                // Rebuilt because the entry was unreadable: replace it.
                log::warn!("detail cache entry unreadable, rebuilt: {e}");
                let _ = std::fs::remove_dir_all(crate::cache::detail_dir(root, key));
            }
            crate::cache::write_detail(root, key, &objects)
        }
        None => Err(ViewerError::NoCacheFolder),
    };
    Ok(DetailOutcome {
        objects,
        skipped,
        seconds: start.elapsed().as_secs_f64(),
        from_cache: false,
        cached,
    })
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
    fn viewer_bakes_at_most_at_preview_quality() {
        let preview = BakeSettings::preview();
        let mut scene = Scene::default();
        scene.bake.preset = ivg_scene::BakePreset::Production;
        assert_eq!(viewer_bake_settings(&scene), preview);
        scene.bake.samples_per_vertex = Some(16384);
        scene.bake.max_bounces = Some(16);
        scene.bake.seed = Some(7);
        let s = viewer_bake_settings(&scene);
        assert_eq!(
            (s.samples_per_vertex, s.max_bounces, s.seed),
            (preview.samples_per_vertex, preview.max_bounces, 7)
        );
        scene.bake.samples_per_vertex = Some(16);
        assert_eq!(viewer_bake_settings(&scene).samples_per_vertex, 16);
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

    #[test]
    fn a_cancelled_bake_stops_with_an_error() {
        let scene = ivg_scene::default_scene();
        let (scene, _) = ivg_scene::simplify::simplify_scene(&scene);
        let settings = viewer_bake_settings(&scene);
        let cancel = AtomicBool::new(true);
        let r = bake(&scene, &settings, 1, None, &Progress::new("t"), &cancel);
        assert!(r.as_ref().is_err_and(ViewerError::is_cancelled), "{r:?}");
    }

    /// A small default scene (a 20K-triangle statue simplified to 2K, the
    /// statue asking for both structures) and cheap detail parameters.
    fn tiny_detail_scene() -> (Scene, Scene, Vec<ObjectSimplification>, DetailParams) {
        let full = ivg_scene::default_scene::build(ivg_scene::default_scene::DefaultSceneOptions {
            statue_triangles: 20_000,
            simplified_triangles: 2_000,
        });
        let (simplified, simplification) = ivg_scene::simplify::simplify_scene(&full);
        let params = DetailParams {
            apo: ApoParams {
                max_depth: 6,
                ..ApoParams::preview()
            },
            atlas: AtlasParams {
                budget_bytes: 1 << 20,
                page_size: 256,
                ..AtlasParams::default()
            },
        };
        (full, simplified, simplification, params)
    }

    /// The detail job builds what the statue asks for, caches it, and a
    /// second run reads the same structures back from the cache; on a GPU
    /// (lavapipe in CI) the simplified renderer accepts them with
    /// `set_detail` and then draws the statue in both detail modes.
    #[test]
    fn detail_job_builds_caches_and_the_renderer_accepts_it() {
        let (full, simplified, simplification, params) = tiny_detail_scene();
        let root = std::env::temp_dir().join(format!("ivg-detail-job-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let cancel = AtomicBool::new(false);
        let p = Progress::new("t");
        let run = || {
            build_detail(
                &full,
                &simplified,
                &simplification,
                &params,
                Some(root.clone()),
                &p,
                &cancel,
            )
            .unwrap()
        };
        let built = run();
        assert!(!built.from_cache);
        assert!(built.skipped.is_empty(), "{:?}", built.skipped);
        assert_eq!(built.objects.len(), 1);
        let statue = &built.objects[0];
        assert_eq!(statue.object, "statue");
        assert!(statue.apo.is_some() && statue.atlas.is_some());
        let dir = built.cached.as_ref().unwrap().clone();
        let again = run();
        assert!(again.from_cache);
        assert_eq!(again.cached.ok(), Some(dir));
        assert_eq!(again.objects, built.objects);

        // A cancelled job stops with an error before building anything.
        let stop = AtomicBool::new(true);
        let r = build_detail(
            &full,
            &simplified,
            &simplification,
            &params,
            None,
            &p,
            &stop,
        );
        assert!(r.as_ref().is_err_and(ViewerError::is_cancelled), "{r:?}");
        std::fs::remove_dir_all(&root).unwrap();

        let gpu = match ivg_render::GpuContext::headless() {
            Ok(gpu) => gpu,
            Err(e) if std::env::var_os("IVG_REQUIRE_GPU").is_none() => {
                eprintln!("skipping the GPU half: no adapter ({e})");
                return;
            }
            Err(e) => panic!("IVG_REQUIRE_GPU is set but there is no adapter: {e}"),
        };
        let mut renderer =
            ivg_render::Renderer::new(&gpu.device, &gpu.queue, &simplified, Default::default())
                .unwrap();
        renderer
            .set_detail(&statue.object, statue.apo.as_ref(), statue.atlas.as_ref())
            .unwrap();
        for mode in [crate::settings::Detail::Apo, crate::settings::Detail::Atlas] {
            assert_eq!(renderer.detail_objects(mode.detail_mode()), ["statue"]);
            let mut view = crate::paint::ViewportGpu::new(
                &gpu.device,
                wgpu::TextureFormat::Rgba8Unorm,
                renderer,
            );
            let camera = ivg_scene::Camera::framing(&simplified.bounds());
            view.draw(&gpu.device, [32, 24], &camera, &Default::default(), mode);
            assert_eq!(view.error, None, "{mode:?}");
            renderer = view.simplified;
        }
    }

    /// What the detail panel enables: a mode only when some object asks
    /// for its structure, the modes that need none always.
    #[test]
    fn detail_modes_are_wanted_only_where_an_object_asks() {
        use crate::settings::Detail;
        let (full, simplified, simplification, _) = tiny_detail_scene();
        let mut loaded = LoadedScene {
            label: "t".into(),
            path: None,
            full: Arc::new(full),
            simplified: Arc::new(simplified),
            simplification,
            bake_settings: BakeSettings::preview(),
            key: 0,
            cached: None,
            cached_rounds: 0,
            rounds: vec![256],
            cache_note: String::new(),
        };
        assert!(loaded.wants_detail(Detail::Apo) && loaded.wants_detail(Detail::Atlas));
        assert!(!loaded.wants_detail(Detail::Simplified) && !loaded.wants_detail(Detail::Full));
        let mut apo_only = (*loaded.full).clone();
        for o in &mut apo_only.objects {
            o.detail.atlas = false;
        }
        loaded.full = Arc::new(apo_only);
        assert!(loaded.wants_detail(Detail::Apo) && !loaded.wants_detail(Detail::Atlas));
    }

    #[test]
    fn a_bad_file_is_an_error_naming_it() {
        let path = std::env::temp_dir().join(format!("ivg-viewer-bad-{}.obj", std::process::id()));
        std::fs::write(&path, "this is not an obj file\nf 1 2 99\n").unwrap();
        let r = load(Some(path.clone()), None, &Progress::new("t"));
        std::fs::remove_file(&path).unwrap();
        let e = r.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            e.contains(&*path.file_name().unwrap().to_string_lossy()),
            "{e}"
        );
    }
}
