//! The per-frame logic of the app, [`Viewer`]: each frame it collects
//! finished background jobs, applies them to the GPU state (`attach`),
//! draws the panels and the viewport, and turns viewport input into camera
//! motion. The window around it is `shell`.
//!
//! Redraws happen on input, while a job runs or the camera flies, and every
//! frame in continuous mode or `--screenshot` runs; otherwise the window
//! sleeps.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context as _, anyhow};
use egui_wgpu::RenderState;
use ivg_render::{RenderOptions, Renderer, RendererSettings};

use crate::ViewerArgs;
use crate::attach::{attach_detail, attach_grids, collect_rounds, start_refine, with_gpu};
use crate::background::{DetailParams, LoadedScene};
use crate::camera::{OrbitCamera, sphere};
use crate::error::ViewerError;
use crate::job::Job;
use crate::paint::{SceneCallback, ViewportGpu};
use crate::settings::{Detail, SavedCamera, Settings};
use crate::state::{Current, Viewer};

/// Frames kept for the frame-time average.
const FRAME_WINDOW: usize = 60;
/// How often the settings file is refreshed while the window is open.
const SAVE_EVERY: Duration = Duration::from_secs(5);
/// Time constant of automatic exposure (seconds to move 63% of the way).
const EXPOSURE_ADAPTATION: f32 = 0.4;
/// How often the measured exposure is read back for the panel.
const EXPOSURE_READ_EVERY: Duration = Duration::from_millis(400);
/// Longest wait for background work in a `--screenshot` run.
const SCREENSHOT_WAIT: Duration = Duration::from_secs(600);
/// What a `--screenshot` run does after a frame.
pub(crate) enum Step {
    /// Draw another frame.
    Continue,
    /// The image is saved: close the window.
    Done,
    /// The run failed: close the window with this error.
    Failed(anyhow::Error),
}
impl Viewer {
    pub(crate) fn new(args: ViewerArgs) -> Viewer {
        // Automation runs neither read nor write the user's settings: the
        // image must not depend on the last interactive session.
        let settings_path = if args.screenshot.is_some() {
            None
        } else {
            Settings::default_path()
        };
        let settings = settings_path
            .as_deref()
            .map(Settings::load)
            .unwrap_or_default();
        let mut v = Viewer {
            settings,
            settings_path,
            cache_root: crate::cache::cache_root(),
            loading: None,
            current: None,
            camera: OrbitCamera::framing(&ivg_scene::Aabb::from_points(&[])),
            errors: Vec::new(),
            frame_times: VecDeque::new(),
            last_frame: None,
            last_save: Instant::now(),
            last_exposure_read: Instant::now(),
            frame_dt: 0.0,
            adapting_until: Instant::now(),
            saved: None,
            open_path: String::new(),
            title: None,
            screenshot_frames: 0,
            screenshot_started: Instant::now(),
            counting_since: None,
            building_full: false,
            lights_dirty: false,
            basis_dirty: false,
            args,
        };
        v.open(v.args.scene.clone());
        v
    }

    /// Starts loading `path` (`None`: the built-in scene) in the background.
    pub fn open(&mut self, path: Option<PathBuf>) {
        let root = self.cache_root.clone();
        match Job::spawn("load", move |progress, _| {
            crate::background::load(path, root, progress)
        }) {
            Ok(job) => self.loading = Some(job),
            Err(e) => self.errors.push(e.to_string()),
        }
    }

    /// Puts the current camera into the settings; true if they differ
    /// from the file.
    fn settings_changed(&mut self) -> bool {
        if let Some(c) = &self.current {
            self.settings.camera = Some(SavedCamera {
                scene: c.scene.key,
                camera: self.camera,
            });
        }
        self.settings_path.is_some() && self.saved.as_ref() != Some(&self.settings)
    }

    pub(crate) fn save_settings(&mut self) {
        if !self.settings_changed() {
            return;
        }
        if let Some(path) = &self.settings_path {
            match self.settings.save(path) {
                Ok(()) => self.saved = Some(self.settings.clone()),
                Err(e) => log::warn!("cannot save viewer settings to {}: {e}", path.display()),
            }
        }
    }

    pub(crate) fn title_change(&mut self) -> Option<String> {
        self.title.take()
    }

    /// One frame: jobs, panels, viewport.
    pub(crate) fn frame(&mut self, ui: &mut egui::Ui, rs: &RenderState) {
        let now = Instant::now();
        self.time_frame(now);
        if now.duration_since(self.last_save) > SAVE_EVERY {
            // Also saved on exit; this keeps a killed session's camera.
            self.last_save = now;
            self.save_settings();
        }
        self.collect_jobs(rs);
        self.apply_pending(rs);
        self.read_exposure(rs, now);
        let stats = with_gpu(rs, |gpu| {
            crate::panels::GpuStats::of(gpu, self.settings.detail)
        });
        let actions = crate::panels::side_panel(ui, self, stats.as_ref());
        self.apply(actions);
        self.viewport(ui);
        self.schedule_repaint(ui, now);
    }

    /// Records the interval since the last frame (for exposure adaptation,
    /// and for the frame-time average while measuring).
    fn time_frame(&mut self, now: Instant) {
        // Intervals between frames mean frame time only when nothing waits
        // for input between them.
        let measuring = self.settings.continuous || self.is_automated();
        self.frame_dt = self
            .last_frame
            .map_or(0.0, |last| (now - last).as_secs_f32());
        match self.last_frame.replace(now) {
            Some(last) if measuring => {
                self.frame_times.push_back((now - last).as_secs_f32());
                if self.frame_times.len() > FRAME_WINDOW {
                    self.frame_times.pop_front();
                }
            }
            _ if !measuring => self.frame_times.clear(),
            _ => {}
        }
    }

    /// Carries out what the last frame's panel left for the GPU: the full
    /// renderer, edited lights, another basis.
    fn apply_pending(&mut self, rs: &RenderState) {
        if self.building_full {
            self.build_full(rs);
        }
        if self.lights_dirty {
            self.lights_dirty = false;
            if let Some(c) = &self.current {
                let lights = c.lights.clone();
                with_gpu(rs, |gpu| {
                    gpu.renderers_mut().for_each(|r| r.set_lights(&lights))
                });
            }
        }
        if self.basis_dirty {
            self.basis_dirty = false;
            self.apply_basis(rs);
        }
    }

    /// Every [`EXPOSURE_READ_EVERY`], the measured exposure into the
    /// settings (the slider shows it).
    fn read_exposure(&mut self, rs: &RenderState, now: Instant) {
        if !(self.settings.auto_exposure
            && now.duration_since(self.last_exposure_read) > EXPOSURE_READ_EVERY)
        {
            return;
        }
        self.last_exposure_read = now;
        let detail = self.settings.detail;
        let measured = with_gpu(rs, |gpu| gpu.renderer_mut(detail).measured_exposure());
        if let Some(Ok(m)) = measured
            && m.exposure > 0.0
            && m.exposure.is_finite()
        {
            self.settings.exposure = m.exposure;
        }
    }

    /// When the next frame comes: at once (continuous, `--screenshot`),
    /// soon (exposure adapting, work running), or when the settings are due
    /// for saving; otherwise on input only.
    fn schedule_repaint(&mut self, ui: &egui::Ui, now: Instant) {
        let busy = self.loading.is_some()
            || self
                .current
                .as_ref()
                .is_some_and(|c| c.bake.is_some() || c.refine.is_some() || c.detail_job.is_some())
            || self.building_full;
        // Automatic exposure adapts over frames: keep drawing for a while
        // after anything changed (input, background work).
        if busy || ui.input(|i| !i.events.is_empty() || i.pointer.is_moving()) {
            self.adapting_until = now + Duration::from_secs_f32(5.0 * EXPOSURE_ADAPTATION);
        }
        if self.settings.continuous || self.args.screenshot.is_some() {
            ui.ctx().request_repaint();
        } else if self.settings.auto_exposure && now < self.adapting_until {
            ui.ctx().request_repaint_after(Duration::from_millis(30));
        } else if busy {
            ui.ctx().request_repaint_after(Duration::from_millis(200));
        } else if self.settings_changed() {
            // Come back to save even if no input arrives.
            ui.ctx().request_repaint_after(SAVE_EVERY);
        }
    }

    fn collect_jobs(&mut self, rs: &RenderState) {
        if let Some(result) = self.loading.as_mut().and_then(Job::poll) {
            self.loading = None;
            match result.and_then(|r| r) {
                Ok(scene) => self.show_scene(scene, rs),
                Err(e) => self.errors.push(format!("cannot open the scene: {e}")),
            }
        }
        let Some(current) = self.current.as_mut() else {
            return;
        };
        if let Some(result) = current.detail_job.as_mut().and_then(Job::poll) {
            current.detail_job = None;
            match result.and_then(|r| r) {
                Ok(outcome) => attach_detail(rs, current, outcome, &mut self.errors),
                Err(e) => {
                    current.detail_stopped = true;
                    current.detail_note = format!("detail build stopped: {e}");
                    if !e.is_cancelled() {
                        self.errors.push(format!("detail build failed: {e}"));
                    }
                }
            }
        }
        if let Err(e) = collect_rounds(rs, current, self.args.screenshot.is_some()) {
            self.errors.push(e.to_string());
        }
        let Some(result) = current.bake.as_mut().and_then(Job::poll) else {
            return;
        };
        current.bake = None;
        match result.and_then(|r| r) {
            Ok(outcome) => {
                let cached = match &outcome.cached {
                    Ok(dir) => format!("cached in {}", dir.display()),
                    Err(e) => format!("not cached: {e}"),
                };
                current.grid_note = format!(
                    "baked in {:.1} s ({} samples/vertex); {cached}",
                    outcome.report.seconds, current.scene.bake_settings.samples_per_vertex
                );
                let paths = outcome.report.paths.max(1) as f64;
                current.scene.cached_surfaces = outcome.surfaces;
                let attached = attach_grids(rs, current, outcome.grids)
                    .and_then(|()| crate::attach::attach_surfaces(rs, current));
                match attached {
                    Ok(()) => {
                        current.rounds_done = 1;
                        let rate = outcome.report.seconds / paths;
                        let root = self.cache_root.clone();
                        if let Err(e) = start_refine(current, root, Some(rate)) {
                            self.errors.push(e.to_string());
                        }
                    }
                    Err(e) => self.errors.push(e.to_string()),
                }
            }
            Err(e) => {
                current.grid_note = format!("bake stopped: {e}");
                if !e.is_cancelled() {
                    self.errors.push(format!("bake failed: {e}"));
                }
            }
        }
    }

    fn show_scene(&mut self, mut scene: LoadedScene, rs: &RenderState) {
        let renderer = match Renderer::new(
            &rs.device,
            &rs.queue,
            &scene.simplified,
            RendererSettings::default(),
        ) {
            Ok(mut r) => {
                r.set_grid_basis(self.settings.grid_basis());
                r
            }
            Err(e) => {
                self.errors
                    .push(format!("cannot draw {}: {e}", scene.label));
                return;
            }
        };
        rs.renderer
            .write()
            .callback_resources
            .insert(ViewportGpu::new(&rs.device, rs.target_format, renderer));
        let bounds = scene.simplified.bounds();
        self.camera = self
            .settings
            .camera_for(scene.key)
            .or_else(|| {
                scene
                    .simplified
                    .cameras
                    .first()
                    .map(|c| OrbitCamera::from_camera(c, &bounds))
            })
            .unwrap_or_else(|| OrbitCamera::framing(&bounds));
        self.title = Some(format!("ivg — {}", scene.label));
        let cached = scene.cached.take();
        let mut current = Current {
            lights: scene.simplified.lights.clone(),
            grids: None,
            overlay: None,
            grid_note: scene.cache_note.clone(),
            bake: None,
            refine: None,
            rounds_done: 0,
            refine_note: String::new(),
            rounds_swapped: 0,
            refined_to_target: false,
            detail_job: None,
            detail_bytes: None,
            detail_note: String::new(),
            detail_stopped: false,
            scene,
        };
        if let Some(grids) = cached {
            if let Err(e) = attach_grids(rs, &mut current, grids) {
                self.errors.push(format!(
                    "cached grids do not fit the scene, baking again: {e}"
                ));
                self.start_bake(&mut current);
            } else {
                current.rounds_done = current.scene.cached_rounds;
                self.start_refine(&mut current, None);
            }
        } else if current.scene.wants_grids() {
            self.start_bake(&mut current);
        }
        if let Err(e) = crate::attach::attach_surfaces(rs, &current) {
            self.errors.push(format!("cached surface bakes: {e}"));
        }
        if self.settings.detail == Detail::Full {
            self.building_full = true;
        }
        self.ensure_detail(&mut current);
        self.current = Some(current);
    }

    /// Starts building the detail structures if the mode drawn needs them,
    /// the scene asks for them, and they are neither attached nor being
    /// built. One job builds every structure each object asks for (APO and
    /// atlas alike), so switching between the two modes afterwards is
    /// instant and one cache entry holds both.
    pub fn ensure_detail(&mut self, current: &mut Current) {
        let mode = self.settings.detail;
        if !mode.needs_structures()
            || !current.scene.wants_detail(mode)
            || current.detail_bytes.is_some()
            || current.detail_job.is_some()
        {
            return;
        }
        let full = current.scene.full.clone();
        let simplified = current.scene.simplified.clone();
        let simplification = current.scene.simplification.clone();
        let root = self.cache_root.clone();
        match Job::spawn("detail", move |progress, cancel| {
            crate::background::build_detail(
                &full,
                &simplified,
                &simplification,
                &DetailParams::viewer(),
                root,
                progress,
                cancel,
            )
        }) {
            Ok(job) => {
                current.detail_note =
                    "APO / atlas: from the cache, else built from the full scans…".into();
                current.detail_stopped = false;
                current.detail_job = Some(job);
            }
            Err(e) => self.errors.push(e.to_string()),
        }
    }

    /// Starts refining the current scene's grids from the rounds done, if
    /// rounds are left (`seconds_per_path` seeds the ETA).
    pub fn start_refine(&mut self, current: &mut Current, seconds_per_path: Option<f64>) {
        if let Err(e) = start_refine(current, self.cache_root.clone(), seconds_per_path) {
            self.errors.push(e.to_string());
        }
    }

    /// Starts baking the current scene's grids.
    pub fn start_bake(&mut self, current: &mut Current) {
        let scene = current.scene.simplified.clone();
        let settings = current.scene.bake_settings;
        let key = current.scene.key;
        let root = self.cache_root.clone();
        match Job::spawn("bake", move |progress, cancel| {
            crate::background::bake(&scene, &settings, key, root, progress, cancel)
        }) {
            Ok(job) => {
                current.grid_note = "baking at preview quality…".into();
                current.bake = Some(job);
            }
            Err(e) => self.errors.push(e.to_string()),
        }
    }

    fn build_full(&mut self, rs: &RenderState) {
        self.building_full = false;
        let Some(c) = &self.current else {
            return;
        };
        if with_gpu(rs, |gpu| gpu.full.is_some()).unwrap_or(true) {
            return;
        }
        match Renderer::new(
            &rs.device,
            &rs.queue,
            &c.scene.full,
            RendererSettings::default(),
        ) {
            Ok(mut r) => {
                r.set_lights(&c.lights);
                r.set_grid_basis(self.settings.grid_basis());
                if let Some(grids) = &c.grids
                    && let Err(e) = r.set_grids(grids)
                {
                    self.errors.push(format!("grids on the full geometry: {e}"));
                }
                with_gpu(rs, |gpu| gpu.full = Some(r));
            }
            Err(e) => {
                self.errors
                    .push(format!("cannot draw the full geometry: {e}"));
                self.settings.detail = Detail::Simplified;
            }
        }
    }

    /// Draws the grids in the chosen basis in every renderer.
    fn apply_basis(&mut self, rs: &RenderState) {
        let basis = self.settings.grid_basis();
        let grids = self.current.as_ref().and_then(|c| c.grids.clone());
        let result = with_gpu(rs, |gpu| {
            gpu.renderers_mut().try_for_each(|r| {
                r.set_grid_basis(basis);
                grids.as_ref().map_or(Ok(()), |g| r.set_grids(g))
            })
        });
        if let Some(Err(e)) = result {
            self.errors.push(format!("grids in the chosen basis: {e}"));
        }
    }

    fn apply(&mut self, actions: crate::panels::Actions) {
        if actions.lights_changed {
            self.lights_dirty = true;
        }
        if actions.basis_changed {
            self.basis_dirty = true;
        }
        if actions.detail_changed && self.settings.detail == Detail::Full {
            self.building_full = true;
        }
        if actions.cancel_bake
            && let Some(job) = self.current.as_ref().and_then(|c| c.bake.as_ref())
        {
            job.cancel();
        }
        if actions.cancel_refine
            && let Some(r) = self.current.as_ref().and_then(|c| c.refine.as_ref())
        {
            r.job.cancel();
        }
        if actions.refine
            && let Some(mut c) = self.current.take()
        {
            if c.refine.is_none() && c.bake.is_none() {
                self.start_refine(&mut c, None);
            }
            self.current = Some(c);
        }
        if actions.cancel_detail
            && let Some(job) = self.current.as_ref().and_then(|c| c.detail_job.as_ref())
        {
            job.cancel();
        }
        let stopped = self.current.as_ref().is_some_and(|c| c.detail_stopped);
        if (actions.build_detail || (actions.detail_changed && !stopped))
            && let Some(mut c) = self.current.take()
        {
            self.ensure_detail(&mut c);
            self.current = Some(c);
        }
        if actions.rebake
            && let Some(mut c) = self.current.take()
        {
            if c.bake.is_none() {
                self.start_bake(&mut c);
            }
            self.current = Some(c);
        }
        if actions.frame {
            self.frame_scene();
        }
        if actions.reset {
            self.reset_camera();
        }
        if let Some(path) = actions.open {
            self.open(path);
        }
        if actions.clear_errors {
            self.errors.clear();
        }
    }

    fn frame_scene(&mut self) {
        if let Some(c) = &self.current {
            self.camera.frame(&c.scene.simplified.bounds());
        }
    }

    fn reset_camera(&mut self) {
        if let Some(c) = &self.current {
            let bounds = c.scene.simplified.bounds();
            self.camera = c
                .scene
                .simplified
                .cameras
                .first()
                .map(|cam| OrbitCamera::from_camera(cam, &bounds))
                .unwrap_or_else(|| OrbitCamera::framing(&bounds));
        }
    }

    /// The central viewport: input to camera, and the scene's paint callback.
    fn viewport(&mut self, ui: &mut egui::Ui) {
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                let rect = ui.available_rect_before_wrap();
                let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
                let Some(bounds) = self.current.as_ref().map(|c| c.scene.simplified.bounds())
                else {
                    let text = match &self.loading {
                        Some(job) => format!("{}…", job.progress().stage_name()),
                        None => "no scene: open one in the panel".to_string(),
                    };
                    ui.put(rect, egui::Label::new(text));
                    return;
                };
                self.handle_input(ui, &response, sphere(&bounds).1);
                let ppp = ui.ctx().pixels_per_point();
                let size = [
                    ((rect.width() * ppp).round() as u32).max(1),
                    ((rect.height() * ppp).round() as u32).max(1),
                ];
                // Automated runs take each frame's own exposure (reproducible
                // images); interactive ones adapt smoothly.
                let auto_exposure = self.settings.auto_exposure.then(|| {
                    if self.is_automated() {
                        ivg_render::tonemap::AutoExposure::snap()
                    } else {
                        ivg_render::tonemap::AutoExposure::smoothed(
                            self.frame_dt,
                            EXPOSURE_ADAPTATION,
                        )
                    }
                });
                let options = RenderOptions {
                    exposure: if auto_exposure.is_some() {
                        1.0
                    } else {
                        self.settings.exposure
                    },
                    auto_exposure,
                    light: self.settings.light.mode(),
                    ..RenderOptions::default()
                };
                let camera = self.camera.to_camera(&bounds);
                let callback = SceneCallback {
                    camera: camera.clone(),
                    options,
                    detail: self.settings.detail,
                    size,
                };
                ui.painter()
                    .add(egui_wgpu::Callback::new_paint_callback(rect, callback));
                if self.settings.overlay.any()
                    && let Some(overlay) = self.current.as_ref().and_then(|c| c.overlay.as_ref())
                {
                    overlay.paint(
                        &ui.painter_at(rect),
                        rect,
                        &camera,
                        self.settings.exposure,
                        self.settings.overlay,
                    );
                }
            });
    }

    fn handle_input(&mut self, ui: &egui::Ui, response: &egui::Response, radius: f32) {
        let (shift, scroll, dt) =
            ui.input(|i| (i.modifiers.shift, i.smooth_scroll_delta().y, i.stable_dt));
        let delta = response.drag_delta();
        if response.dragged_by(egui::PointerButton::Middle)
            || (response.dragged_by(egui::PointerButton::Primary) && shift)
        {
            self.camera.pan(delta.x, delta.y, response.rect.height());
        } else if response.dragged_by(egui::PointerButton::Primary) {
            if self.settings.fly {
                self.camera.look(delta.x, delta.y);
            } else {
                self.camera.orbit(delta.x, delta.y);
            }
        }
        if response.hovered() && scroll != 0.0 {
            self.camera.zoom(scroll / 50.0, radius);
        }
        if ui.ctx().egui_wants_keyboard_input() {
            return;
        }
        let (frame, reset, toggle_fly, motion) = ui.input(|i| {
            let axis = |plus: egui::Key, minus: egui::Key| {
                f32::from(u8::from(i.key_down(plus))) - f32::from(u8::from(i.key_down(minus)))
            };
            (
                i.key_pressed(egui::Key::F),
                i.key_pressed(egui::Key::Home),
                i.key_pressed(egui::Key::Tab),
                glam::Vec3::new(
                    axis(egui::Key::D, egui::Key::A),
                    axis(egui::Key::E, egui::Key::Q),
                    axis(egui::Key::W, egui::Key::S),
                ),
            )
        });
        if frame {
            self.frame_scene();
        }
        if reset {
            self.reset_camera();
        }
        if toggle_fly {
            self.settings.fly = !self.settings.fly;
        }
        if self.settings.fly && motion != glam::Vec3::ZERO {
            self.camera
                .fly(motion, self.settings.fly_speed * radius, dt.min(0.1));
            ui.ctx().request_repaint();
        }
    }

    pub(crate) fn screenshot_step(&mut self, rs: &RenderState) -> Step {
        let Some(path) = self.args.screenshot.clone() else {
            return Step::Continue;
        };
        if self.screenshot_started.elapsed() > SCREENSHOT_WAIT {
            return Step::Failed(anyhow!(
                "--screenshot: the scene was not ready after {SCREENSHOT_WAIT:?}"
            ));
        }
        if self.loading.is_some() {
            return Step::Continue;
        }
        let Some(current) = &self.current else {
            return Step::Failed(anyhow!("--screenshot: {}", self.errors.join("; ")));
        };
        // The image shows the scene as a user sees it once the work is done.
        if current.bake.is_some() || current.detail_job.is_some() || self.building_full {
            return Step::Continue;
        }
        if current.refine.is_some() && current.rounds_swapped < self.args.rounds {
            return Step::Continue;
        }
        let Some(frames) = with_gpu(rs, |gpu| gpu.frames) else {
            return Step::Continue;
        };
        if frames == 0 {
            return Step::Continue;
        }
        self.screenshot_frames += 1;
        let counting_since = *self.counting_since.get_or_insert_with(Instant::now);
        if self.screenshot_frames <= self.args.frames.max(1) {
            return Step::Continue;
        }
        let image = with_gpu(rs, |gpu| gpu.read_image(&rs.device, &rs.queue))
            .unwrap_or(Err(ViewerError::NoGpuState));
        let saved = image.map_err(anyhow::Error::from).and_then(|img| {
            img.save(&path)
                .with_context(|| format!("cannot write {}", path.display()))
        });
        match saved {
            Ok(()) => {
                // Frames timed once the scene and its grids were ready.
                let counted = self.screenshot_frames - 1;
                let ms = counting_since.elapsed().as_secs_f64() * 1e3 / f64::from(counted.max(1));
                let size = with_gpu(rs, |gpu| gpu.image_size())
                    .flatten()
                    .map_or_else(String::new, |(w, h)| format!(", scene image {w}×{h}"));
                println!(
                    "saved {}: {ms:.1} ms per frame over {counted} frames{size} (window and panels included)",
                    path.display(),
                );
                println!("grids: {}", current.grid_note);
                if !current.refine_note.is_empty() {
                    println!("refinement: {}", current.refine_note);
                }
                if !current.detail_note.is_empty() {
                    println!("detail: {}", current.detail_note);
                }
                if !self.errors.is_empty() {
                    eprintln!("warnings: {}", self.errors.join("; "));
                }
                Step::Done
            }
            Err(e) => Step::Failed(e),
        }
    }
}
