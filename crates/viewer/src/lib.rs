//! The egui desktop viewer of ivg: opens a scene in a window, draws it
//! through `ivg-render` (the renderer of headless renders and image tests,
//! never a second one), and bakes missing grids and builds missing detail
//! structures in the background.
//!
//! What a user gets:
//! - the scene at once with direct light; indirect light as soon as the
//!   grids are read from the cache or baked (preview quality, on a
//!   background thread, with progress, ETA and cancel), swapped in live;
//! - orbit (left drag), pan (middle or shift+left drag), zoom (wheel), fly
//!   mode (WASD/QE + mouse), frame the scene (F), reset (Home);
//! - normal detail: simplified geometry, simplified + APO, simplified +
//!   atlas, or full geometry; the APO and atlas of objects that ask for
//!   them are read from the cache or built from the full scans in the
//!   background (progress, ETA, cancel) and swapped in live;
//! - panels for light (direct/indirect/both, exposure, each light's
//!   intensity), detail, grids (with an
//!   overlay of probe spheres, invalid vertices and cell wireframe,
//!   `overlay`) and statistics (frame time, triangles, GPU memory, APO
//!   and atlas bytes);
//! - after the preview bake, refinement in the background in rounds of
//!   doubling size up to the scene's target, each swapped in live, with the
//!   estimated error and ETA in the grids panel (`progressive`);
//! - automatic exposure (log-average luminance, highlights protected,
//!   smoothed over frames), the manual slider as an override;
//! - camera and panel choices remembered between runs (`settings`).
//!
//! `--screenshot out.png --frames N` draws N frames in a real window (after
//! the scene and its grids are ready), saves the scene image and exits, for
//! automation and the smoke test; `--rounds R` waits for R refinement
//! rounds to be swapped in first (each printed with its estimated error).
//!
//! Module map (the modules are private: the crate's interface is [`run`]
//! and [`ViewerArgs`]): `shell` (window and event loop), `app` (per-frame
//! logic), `attach` (finished jobs onto the GPU), `state` (what the app
//! and the panels share), `camera` (orbit/fly
//! maths), `overlay` (grids drawn over the scene), `panels` (the side
//! panel), `paint` (the egui_wgpu paint callback), `background` (load, bake
//! and detail threads), `job` (a thread with progress and cancel),
//! `progressive` (refinement rounds), `cache` (grids and detail structures
//! on disk), `settings` (persistence), `error` ([`ViewerError`], what the
//! jobs, the cache and the app fail with).
//!
//! ```no_run
//! ivg_viewer::run(ivg_viewer::ViewerArgs {
//!     scene: None, // the built-in scene
//!     screenshot: Some("frame.png".into()),
//!     frames: 10,
//!     rounds: 0,
//! })?;
//! # Ok::<(), anyhow::Error>(())
//! ```

mod app;
mod attach;
mod background;
mod cache;
mod camera;
mod error;
mod job;
mod overlay;
mod paint;
mod panels;
mod progressive;
mod settings;
mod shell;
mod state;

use std::path::PathBuf;

pub use error::ViewerError;

/// What the viewer is started with.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ViewerArgs {
    /// A .toml scene or a .gltf/.glb/.obj/.ply model; `None` for the built-in scene.
    pub scene: Option<PathBuf>,
    /// Save the scene image here after `frames` frames and exit.
    pub screenshot: Option<PathBuf>,
    /// Frames to draw before the screenshot (at least 1).
    pub frames: u32,
    /// With `screenshot`: refinement rounds to wait for before counting
    /// frames (0: none; fewer if the schedule has fewer).
    pub rounds: u32,
}

/// Opens the window and runs until it is closed (or the screenshot is
/// saved). Errors: no display or GPU, or — with `--screenshot` — a scene
/// that failed to load or an image that could not be saved. Errors of an
/// interactive session (bad file, failed bake) are shown in the window.
/// A failure of the viewer's own work (reading back the image) is a
/// [`ViewerError`] inside the `anyhow::Error`.
pub fn run(args: ViewerArgs) -> anyhow::Result<()> {
    shell::run(args)
}
