//! The side panel: scene, camera, lighting, detail, grids, statistics and
//! errors. Panels only edit [`Viewer`] state ([`crate::state`]) and return
//! [`Actions`] for what needs the GPU or a thread; the app carries those
//! out, so drawing the UI never blocks.

use std::time::Duration;

use crate::paint::ViewportGpu;
use crate::settings::{Detail, Light};
use crate::state::{Current, Viewer};
use ivg_grid::basis::Basis;

/// Requests from the panel, carried out by the app after the frame's UI.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Actions {
    /// Open this scene (`Some(None)`: the built-in one).
    pub open: Option<Option<std::path::PathBuf>>,
    /// Light intensities were edited.
    pub lights_changed: bool,
    /// The detail mode was changed.
    pub detail_changed: bool,
    /// The reconstruction basis was changed.
    pub basis_changed: bool,
    /// Stop the running bake.
    pub cancel_bake: bool,
    /// Stop the running detail build.
    pub cancel_detail: bool,
    /// Build the detail structures (after a cancel or failure).
    pub build_detail: bool,
    /// Bake again (after a cancel or failure).
    pub rebake: bool,
    /// Stop the refinement.
    pub cancel_refine: bool,
    /// Continue the refinement (after a cancel).
    pub refine: bool,
    /// Frame the scene.
    pub frame: bool,
    /// Back to the scene's own camera.
    pub reset: bool,
    /// Dismiss the errors.
    pub clear_errors: bool,
}

/// Figures from the GPU side for the statistics panel.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuStats {
    /// Bytes in meshes, textures, shadow maps and grids of the renderer drawn.
    pub gpu_bytes: u64,
    /// Passes of its last frame.
    pub passes: Vec<String>,
    /// Its warnings.
    pub warnings: Vec<String>,
    /// CPU time of the last render call.
    pub last_render: Duration,
    /// Whether the full-geometry renderer exists.
    pub has_full: bool,
    /// The last render error.
    pub error: Option<String>,
    /// Objects with a grid attached.
    pub grid_objects: Vec<String>,
    /// Objects drawn from a surface bake, with its basis.
    pub surface_objects: Vec<String>,
    /// Objects that have the structure the current mode draws with.
    pub detail_objects: Vec<String>,
}

impl GpuStats {
    /// The figures of the renderer that draws `detail`.
    pub fn of(gpu: &ViewportGpu, detail: Detail) -> GpuStats {
        let r = gpu.renderer(detail);
        let report = r.report();
        GpuStats {
            gpu_bytes: report.gpu_bytes,
            passes: report.passes,
            warnings: report.warnings,
            last_render: gpu.last_render,
            has_full: gpu.full.is_some(),
            error: gpu.error.clone(),
            grid_objects: r.grid_objects().into_iter().map(str::to_string).collect(),
            surface_objects: r
                .surface_objects()
                .into_iter()
                .map(|(o, b)| format!("{o} ({b})"))
                .collect(),
            detail_objects: r
                .detail_objects(detail.detail_mode())
                .into_iter()
                .map(str::to_string)
                .collect(),
        }
    }
}

/// A light's kind in one word.
fn kind_name(kind: &ivg_scene::LightKind) -> &'static str {
    match kind {
        ivg_scene::LightKind::Point => "point",
        ivg_scene::LightKind::Spot { .. } => "spot",
        ivg_scene::LightKind::Directional => "directional",
    }
}

/// Mebibytes, for display.
fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}

/// `123 456` style grouping for triangle counts.
pub fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push('\u{2009}');
        }
        out.push(c);
    }
    out
}

/// Draws the side panel and returns what it asks for.
pub fn side_panel(ui: &mut egui::Ui, v: &mut Viewer, stats: Option<&GpuStats>) -> Actions {
    let mut a = Actions::default();
    if !v.settings.show_panel {
        egui::Area::new(egui::Id::unique("ivg panel toggle"))
            .fixed_pos(egui::pos2(8.0, 8.0))
            .show(ui.ctx(), |ui| {
                if ui.button("☰ panels").clicked() {
                    v.settings.show_panel = true;
                }
            });
        return a;
    }
    let mut panel = egui::Panel::left("ivg side panel").default_size(300.0);
    if v.is_automated() {
        // A screenshot's scene size must not depend on the panel's text.
        panel = panel.exact_size(300.0);
    }
    panel.show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.heading("ivg");
                if ui.small_button("hide").clicked() {
                    v.settings.show_panel = false;
                }
            });
            scene_section(ui, v, &mut a);
            camera_section(ui, v, &mut a);
            lighting_section(ui, v, &mut a);
            detail_section(ui, v, stats, &mut a);
            grids_section(ui, v, stats, &mut a);
            statistics_section(ui, v, stats);
            errors_section(ui, v, stats, &mut a);
        });
    });
    a
}

fn scene_section(ui: &mut egui::Ui, v: &mut Viewer, a: &mut Actions) {
    egui::CollapsingHeader::new("Scene")
        .default_open(true)
        .show(ui, |ui| {
            match &v.current {
                Some(c) => ui.label(&c.scene.label),
                None => ui.label("none"),
            };
            if let Some(job) = &v.loading {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!(
                        "{}… {:.1} s",
                        job.progress().stage_name(),
                        job.progress().elapsed().as_secs_f32()
                    ));
                });
            }
            ui.horizontal(|ui| {
                let field = ui.add(
                    egui::TextEdit::singleline(&mut v.open_path)
                        .hint_text(".toml / .gltf / .glb / .obj / .ply")
                        .desired_width(170.0),
                );
                let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (ui.button("open").clicked() || enter) && !v.open_path.trim().is_empty() {
                    a.open = Some(Some(v.open_path.trim().into()));
                }
            });
            if ui.button("open the built-in scene").clicked() {
                a.open = Some(None);
            }
        });
}

fn camera_section(ui: &mut egui::Ui, v: &mut Viewer, a: &mut Actions) {
    egui::CollapsingHeader::new("Camera")
        .default_open(false)
        .show(ui, |ui| {
            ui.label("left drag: orbit (fly: look) · middle or shift+left drag: pan · wheel: zoom");
            ui.label("F: frame · Home: reset · Tab: fly mode · WASD/QE: fly");
            ui.checkbox(&mut v.settings.fly, "fly mode");
            ui.add(
                egui::Slider::new(&mut v.settings.fly_speed, 0.02..=5.0)
                    .logarithmic(true)
                    .text("fly speed (radii/s)"),
            );
            ui.add(egui::Slider::new(&mut v.camera.yfov, 0.2..=2.0).text("field of view (rad)"));
            ui.horizontal(|ui| {
                a.frame |= ui.button("frame (F)").clicked();
                a.reset |= ui.button("reset (Home)").clicked();
            });
        });
}

/// The indirect light's reconstruction basis: the grids' default or one
/// they hold; whether it changed.
fn basis_choice(ui: &mut egui::Ui, chosen: &mut Option<String>, bases: &[Basis]) -> bool {
    let before = chosen.clone();
    let label = chosen
        .clone()
        .unwrap_or_else(|| format!("default ({})", Basis::DEFAULT));
    egui::ComboBox::from_label("indirect basis")
        .selected_text(label)
        .show_ui(ui, |ui| {
            ui.selectable_value(chosen, None, format!("default ({})", Basis::DEFAULT));
            for b in bases {
                let text = format!("{b} ({} B/vertex)", 2 * b.coefficients_per_vertex());
                ui.selectable_value(chosen, Some(b.to_string()), text);
            }
        });
    *chosen != before
}

fn lighting_section(ui: &mut egui::Ui, v: &mut Viewer, a: &mut Actions) {
    egui::CollapsingHeader::new("Lighting")
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                for l in Light::ALL {
                    ui.selectable_value(&mut v.settings.light, l, l.label());
                }
            });
            ui.checkbox(
                &mut v.settings.auto_exposure,
                "automatic exposure (log-average, highlights kept)",
            );
            let label = if v.settings.auto_exposure {
                "exposure (measured; drag to override)"
            } else {
                "exposure"
            };
            let slider = ui.add(
                egui::Slider::new(&mut v.settings.exposure, 0.001..=100.0)
                    .logarithmic(true)
                    .text(label),
            );
            if slider.changed() {
                v.settings.auto_exposure = false;
            }
            if let Some(c) = v.current.as_mut() {
                for (light, original) in c.lights.iter_mut().zip(&c.scene.simplified.lights) {
                    let max = (original.intensity * 10.0).max(1.0);
                    let changed = ui
                        .add(
                            egui::Slider::new(&mut light.intensity, 0.0..=max).text(format!(
                                "{} ({})",
                                light.name,
                                kind_name(&light.kind)
                            )),
                        )
                        .changed();
                    a.lights_changed |= changed;
                }
                if c.lights.is_empty() {
                    ui.label("the scene has no punctual light");
                }
                let bases = c.grids.as_ref().and_then(|g| g.first()).map(|g| g.bases());
                if let Some(bases) = bases {
                    a.basis_changed |= basis_choice(ui, &mut v.settings.basis, &bases);
                }
            }
        });
}

fn detail_section(ui: &mut egui::Ui, v: &mut Viewer, stats: Option<&GpuStats>, a: &mut Actions) {
    egui::CollapsingHeader::new("Detail")
        .default_open(true)
        .show(ui, |ui| {
            for d in crate::settings::PANEL_ORDER {
                let asked = v.current.as_ref().is_none_or(|c| c.scene.wants_detail(d));
                let enabled = !d.needs_structures() || asked;
                let response = ui
                    .add_enabled_ui(enabled, |ui| {
                        ui.radio_value(&mut v.settings.detail, d, d.label())
                    })
                    .inner
                    .on_disabled_hover_text(format!(
                        "no object of this scene asks for {}: add `detail = [\"{}\"]` \
                         (with `simplify`) to an object in the scene file",
                        if d == Detail::Apo {
                            "an APO"
                        } else {
                            "an atlas"
                        },
                        if d == Detail::Apo { "apo" } else { "atlas" },
                    ));
                a.detail_changed |= response.changed();
            }
            if v.building_full
                || (v.settings.detail == Detail::Full && stats.is_some_and(|s| !s.has_full))
            {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("uploading the full geometry…");
                });
            }
            if let Some(c) = &v.current {
                for s in &c.scene.simplification {
                    ui.label(format!(
                        "{}: {} triangles, simplified to {}",
                        s.object,
                        thousands(s.source_triangles),
                        thousands(s.triangles)
                    ));
                }
                if !c.detail_note.is_empty() {
                    ui.label(&c.detail_note);
                }
                if let Some(job) = &c.detail_job {
                    a.cancel_detail |= job_progress(ui, job, "cancel detail build");
                } else if v.settings.detail.needs_structures()
                    && c.scene.wants_detail(v.settings.detail)
                    && c.detail_bytes.is_none()
                {
                    a.build_detail |= ui.button("build APO / atlas").clicked();
                }
                if v.settings.detail.needs_structures()
                    && let Some(s) = stats
                {
                    ui.label(format!(
                        "drawn with {}: {}",
                        if v.settings.detail == Detail::Apo {
                            "APO"
                        } else {
                            "atlas"
                        },
                        if s.detail_objects.is_empty() {
                            "none (interpolated normals)".to_string()
                        } else {
                            s.detail_objects.join(", ")
                        }
                    ));
                }
            }
        });
}

/// A running job's progress bar (stage, percent, ETA) and cancel button;
/// true when the button was clicked.
fn job_progress<T: Send + 'static>(
    ui: &mut egui::Ui,
    job: &crate::job::Job<T>,
    cancel: &str,
) -> bool {
    let p = job.progress();
    let fraction = p.fraction().unwrap_or(0.0);
    let eta = p.eta().map_or_else(
        || "ETA …".to_string(),
        |d| format!("ETA {:.0} s", d.as_secs_f32()),
    );
    ui.add(egui::ProgressBar::new(fraction).text(format!(
        "{} {:.0}%  {eta}",
        p.stage_name(),
        fraction * 100.0
    )));
    if job.is_cancelled() {
        ui.label("cancelling…");
        false
    } else {
        ui.button(cancel).clicked()
    }
}

/// The refinement: the last round's error, the running round's progress
/// and ETAs, cancel; a button to go on after a cancel.
fn refine_progress(ui: &mut egui::Ui, c: &Current, a: &mut Actions) {
    if !c.refine_note.is_empty() {
        ui.label(&c.refine_note);
    }
    let Some(r) = &c.refine else {
        let left = c.scene.rounds.len().saturating_sub(c.rounds_done);
        if c.grids.is_some()
            && c.bake.is_none()
            && c.rounds_done > 0
            && left > 0
            && !c.refined_to_target
        {
            a.refine |= ui.button(format!("refine ({left} rounds left)")).clicked();
        }
        return;
    };
    let p = r.job.progress();
    let fraction = p.fraction().unwrap_or(0.0);
    let eta = r.eta().map_or_else(
        || "ETA …".to_string(),
        |(round, all)| {
            format!(
                "ETA {:.0} s, all rounds {:.0} s",
                round.as_secs_f32(),
                all.as_secs_f32()
            )
        },
    );
    ui.add(egui::ProgressBar::new(fraction).text(format!(
        "{} {:.0}%  {eta}",
        p.stage_name(),
        fraction * 100.0
    )));
    if r.job.is_cancelled() {
        ui.label("stopping after the running round's vertices…");
    } else {
        a.cancel_refine |= ui.button("stop refining").clicked();
    }
}

fn grids_section(ui: &mut egui::Ui, v: &mut Viewer, stats: Option<&GpuStats>, a: &mut Actions) {
    egui::CollapsingHeader::new("Grids")
        .default_open(true)
        .show(ui, |ui| {
            let Some(c) = &v.current else {
                return;
            };
            let wanted: Vec<_> = c
                .scene
                .simplified
                .objects
                .iter()
                .filter(|o| o.grid.is_some())
                .map(|o| o.name.as_str())
                .collect();
            ui.label(format!("{} object(s) ask for a grid", wanted.len()));
            let mut show = v.settings.light != Light::Direct;
            if ui.checkbox(&mut show, "show indirect light").changed() {
                v.settings.light = if show { Light::Both } else { Light::Direct };
            }
            ui.horizontal(|ui| {
                ui.label("overlay:");
                ui.checkbox(&mut v.settings.overlay.probes, "probes");
                ui.checkbox(&mut v.settings.overlay.invalid, "invalid");
                ui.checkbox(&mut v.settings.overlay.wireframe, "cells");
            });
            if let Some(s) = stats {
                ui.label(format!(
                    "attached: {}",
                    if s.grid_objects.is_empty() {
                        "none".to_string()
                    } else {
                        s.grid_objects.join(", ")
                    }
                ));
                if !s.surface_objects.is_empty() {
                    ui.label(format!(
                        "drawn from surface bakes: {}",
                        s.surface_objects.join(", ")
                    ));
                }
            }
            if let Some(grids) = &c.grids {
                let vertices: usize = grids.iter().map(|g| g.irradiance.len()).sum();
                ui.label(format!(
                    "{} grid(s), {} vertices",
                    grids.len(),
                    thousands(vertices)
                ));
            }
            ui.label(&c.grid_note);
            if let Some(job) = &c.bake {
                a.cancel_bake |= job_progress(ui, job, "cancel bake");
            } else if !wanted.is_empty() && c.grids.is_none() {
                a.rebake |= ui.button("bake").clicked();
            }
            refine_progress(ui, c, a);
        });
}

fn statistics_section(ui: &mut egui::Ui, v: &mut Viewer, stats: Option<&GpuStats>) {
    egui::CollapsingHeader::new("Statistics")
        .default_open(true)
        .show(ui, |ui| {
            if v.frame_times.is_empty() {
                ui.label("frame interval: turn on continuous redraw to measure");
            } else {
                let mean = v.frame_times.iter().sum::<f32>() / v.frame_times.len() as f32;
                ui.label(format!(
                    "frame interval: {:.1} ms ({:.1} fps, mean of {})",
                    mean * 1e3,
                    1.0 / mean.max(1e-6),
                    v.frame_times.len()
                ));
            }
            if let Some(s) = stats {
                ui.label(format!(
                    "scene render call: {:.2} ms CPU",
                    s.last_render.as_secs_f64() * 1e3
                ));
                ui.label(format!("GPU memory: {}", mib(s.gpu_bytes)));
            }
            if let Some(c) = &v.current {
                let drawn = match v.settings.detail {
                    Detail::Full if stats.is_some_and(|s| s.has_full) => &c.scene.full,
                    _ => &c.scene.simplified,
                };
                ui.label(format!(
                    "triangles drawn: {}",
                    thousands(drawn.triangle_count())
                ));
                let mesh_bytes: usize = drawn.objects.iter().map(|o| o.mesh.memory_bytes()).sum();
                ui.label(format!("meshes (CPU): {}", mib(mesh_bytes as u64)));
                if let Some(grids) = &c.grids {
                    let bytes: usize = grids
                        .iter()
                        .map(|g| std::mem::size_of_val(g.irradiance.as_slice()))
                        .sum();
                    ui.label(format!("grids (CPU, f32): {}", mib(bytes as u64)));
                }
                if let Some(d) = c.detail_bytes {
                    ui.label(format!(
                        "detail: APO {} (nodes), atlas {} (pages)",
                        mib(d.apo),
                        mib(d.atlas)
                    ));
                }
            }
            ui.checkbox(
                &mut v.settings.continuous,
                "redraw continuously (for frame times)",
            );
            if let Some(s) = stats {
                egui::CollapsingHeader::new("passes").show(ui, |ui| {
                    for p in &s.passes {
                        ui.label(p);
                    }
                });
            }
        });
}

fn errors_section(ui: &mut egui::Ui, v: &mut Viewer, stats: Option<&GpuStats>, a: &mut Actions) {
    let render_error = stats.and_then(|s| s.error.clone());
    let warnings = stats.map(|s| s.warnings.clone()).unwrap_or_default();
    if v.errors.is_empty() && render_error.is_none() && warnings.is_empty() {
        return;
    }
    ui.separator();
    for e in v.errors.iter().chain(&render_error) {
        ui.colored_label(egui::Color32::from_rgb(255, 110, 100), e);
    }
    for w in &warnings {
        ui.colored_label(egui::Color32::from_rgb(230, 190, 90), w);
    }
    if !v.errors.is_empty() {
        a.clear_errors |= ui.button("dismiss").clicked();
    }
}
