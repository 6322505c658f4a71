//! Work that must not freeze the window: loading and simplifying a scene,
//! and baking its grids, each on its own thread with progress, an ETA and
//! cancellation.
//!
//! Each runs as a [`Job`](crate::job::Job) (a thread, its [`Progress`] and
//! a cancel flag). The UI never blocks on a job: it polls
//! [`Job::poll`](crate::job::Job::poll) and repaints a few times a second
//! while one runs.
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
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use ivg_apo::{ApoParams, AtlasParams};
use ivg_bake::{BakeReport, BakeSettings};
use ivg_grid::BakedGrid;
use ivg_scene::Scene;
use ivg_scene::simplify::ObjectSimplification;

use crate::error::{Result, ViewerError};
use crate::job::Progress;

/// A scene ready for the GPU.
#[derive(Debug)]
pub struct LoadedScene {
    /// What the title bar and panels call it.
    pub label: String,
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
    /// Surface bakes of the cache entry, drawn on the simplified geometry
    /// instead of their objects' grids.
    pub cached_surfaces: Vec<ivg_grid::SurfaceBake>,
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

    /// Whether any object asks for a grid or a surface bake.
    pub fn wants_grids(&self) -> bool {
        self.simplified.objects.iter().any(|o| o.bakes())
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
    let wants = simplified.objects.iter().any(|o| o.bakes());
    let rounds = crate::progressive::schedule(
        bake_settings.samples_per_vertex,
        crate::progressive::refinement_target(&simplified),
    );
    let refined = match (&cache_root, wants) {
        (Some(root), true) => crate::progressive::best_refined(root, key, &rounds),
        _ => None,
    };
    let mut cached_rounds = 1;
    // The surface bakes of the entry the grids come from.
    let mut surface_key = key;
    let (cached, cache_note) = match (&cache_root, wants, refined) {
        (Some(root), true, Some((done, grids))) => {
            cached_rounds = done;
            let n = crate::progressive::cumulative(&rounds)[done - 1];
            surface_key = crate::progressive::round_key(key, n);
            let dir = crate::cache::entry_dir(root, surface_key);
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
    // A refined entry from before rounds refined surface bakes has none:
    // the preview's then.
    let read_surfaces = |root: &std::path::Path| {
        let refined = crate::cache::read_surfaces(root, surface_key)?;
        if refined.is_empty() && surface_key != key {
            return crate::cache::read_surfaces(root, key);
        }
        Ok(refined)
    };
    let (cached_surfaces, cache_note) = match cache_root.as_deref() {
        Some(root) => match read_surfaces(root) {
            Ok(s) => (s, cache_note),
            Err(e) => (
                Vec::new(),
                format!("{cache_note}; surface bakes unreadable: {e}"),
            ),
        },
        None => (Vec::new(), cache_note),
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
        full: Arc::new(full),
        simplified: Arc::new(simplified),
        simplification,
        bake_settings,
        key,
        cached,
        cached_rounds,
        cached_surfaces,
        rounds,
        cache_note,
    })
}

/// A finished viewer bake.
#[derive(Debug)]
pub struct BakeOutcome {
    /// One grid per object that asks for one.
    pub grids: Vec<BakedGrid>,
    /// One surface bake per object that asks for one.
    pub surfaces: Vec<ivg_grid::SurfaceBake>,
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
        Some(root) => crate::cache::write(&root, key, &baked.grids, &baked.surfaces),
        None => Err(ViewerError::NoCacheFolder),
    };
    Ok(BakeOutcome {
        grids: baked.grids,
        surfaces: baked.surfaces,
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
            full: Arc::new(full),
            simplified: Arc::new(simplified),
            simplification,
            bake_settings: BakeSettings::preview(),
            key: 0,
            cached: None,
            cached_rounds: 0,
            cached_surfaces: Vec::new(),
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
