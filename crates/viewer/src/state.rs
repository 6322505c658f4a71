//! The viewer's state: the scene on screen ([`Current`]) and the app
//! around it ([`Viewer`]). The side panel (`panels`) reads and edits it;
//! the per-frame logic (`app`) carries out what the panel asks for. Both import this module and neither imports the other
//! back, so the UI code and the frame logic can be read one at a time.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use ivg_grid::BakedGrid;
use ivg_scene::Light;

use crate::ViewerArgs;
use crate::background::{BakeOutcome, DetailOutcome, LoadedScene};
use crate::camera::OrbitCamera;
use crate::error::Result;
use crate::job::Job;
use crate::settings::Settings;

/// The scene on screen and what goes with it.
pub struct Current {
    /// The loaded scene.
    pub scene: LoadedScene,
    /// The lights as edited in the lighting panel.
    pub lights: Vec<Light>,
    /// Grids attached (cached or baked), shared with renderers built later.
    pub grids: Option<Arc<Vec<BakedGrid>>>,
    /// The grids prepared for the overlay.
    pub overlay: Option<crate::overlay::GridOverlay>,
    /// What the grids panel says about them.
    pub grid_note: String,
    /// The running bake.
    pub bake: Option<Job<Result<BakeOutcome>>>,
    /// The running refinement (rounds after the preview bake).
    pub refine: Option<crate::progressive::RefineJob>,
    /// Rounds combined in the grids shown (0: none yet).
    pub rounds_done: usize,
    /// What the grids panel says about the refinement.
    pub refine_note: String,
    /// Refinement rounds swapped in since the scene was opened.
    pub rounds_swapped: u32,
    /// The refinement ended before its last round, at the scene's target
    /// error: no rounds are left to offer.
    pub refined_to_target: bool,
    /// The running detail build (APO, atlas).
    pub detail_job: Option<Job<Result<DetailOutcome>>>,
    /// Bytes of the APOs and atlases attached, once they are.
    pub detail_bytes: Option<DetailBytes>,
    /// What the detail panel says about the structures.
    pub detail_note: String,
    /// The last detail build was cancelled or failed: it starts again only
    /// when asked (the panel's button), not on every mode change.
    pub detail_stopped: bool,
}

/// Memory of the detail structures attached: APO node arrays and atlas
/// pages, which the renderer uploads as they are (its report's GPU total
/// adds the small chart and uniform buffers).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DetailBytes {
    /// All APOs.
    pub apo: u64,
    /// All atlases.
    pub atlas: u64,
}

/// The app state behind the window.
pub struct Viewer {
    /// What the viewer was started with.
    pub(crate) args: ViewerArgs,
    /// Persisted choices.
    pub settings: Settings,
    /// The settings file (`None`: automated runs, or no home folder).
    pub(crate) settings_path: Option<PathBuf>,
    /// The grid and detail cache ([`crate::cache::cache_root`]).
    pub(crate) cache_root: Option<PathBuf>,
    /// The scene being loaded.
    pub loading: Option<Job<Result<LoadedScene>>>,
    /// The scene shown.
    pub current: Option<Current>,
    /// The camera.
    pub camera: OrbitCamera,
    /// Errors to show until dismissed.
    pub errors: Vec<String>,
    /// Recent frame intervals (seconds).
    pub frame_times: VecDeque<f32>,
    /// When the previous frame started.
    pub(crate) last_frame: Option<Instant>,
    /// When the settings were last saved.
    pub(crate) last_save: Instant,
    /// When the measured exposure was last read back.
    pub(crate) last_exposure_read: Instant,
    /// Seconds since the previous frame (for exposure adaptation).
    pub(crate) frame_dt: f32,
    /// Frames are drawn until then so that the exposure settles.
    pub(crate) adapting_until: Instant,
    /// What the settings file holds now.
    pub(crate) saved: Option<Settings>,
    /// Path typed in the "open" field.
    pub open_path: String,
    /// A new window title, taken by the shell.
    pub(crate) title: Option<String>,
    /// Frames counted towards `--frames`.
    pub(crate) screenshot_frames: u32,
    /// When the `--screenshot` run started (for its time limit).
    pub(crate) screenshot_started: Instant,
    /// When the first frame of the ready scene was drawn (`--screenshot`).
    pub(crate) counting_since: Option<Instant>,
    /// Full-geometry renderer requested but not built yet (built next frame
    /// so that the panel can say so first).
    pub building_full: bool,
    /// The lights were edited: send them to every renderer.
    pub(crate) lights_dirty: bool,
    /// The basis choice changed: attach the grids again in it.
    pub(crate) basis_dirty: bool,
}

impl Viewer {
    /// A `--screenshot` run (fixed layout, no settings file).
    pub fn is_automated(&self) -> bool {
        self.args.screenshot.is_some()
    }
}
