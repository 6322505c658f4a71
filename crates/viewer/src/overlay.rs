//! The grids drawn over the scene, for seeing what the bake produced: one
//! small sphere per grid vertex shaded by its irradiance, invalid vertices
//! ringed (orange: filled from valid neighbours; red: unassigned), and the
//! cell wireframe.
//!
//! Drawn with egui's painter on top of the scene image, not as a pass of
//! the renderer: it is a diagnostic, and seeing probes *through* the
//! geometry is the point (invalid vertices are the ones inside objects).
//! Points are projected with the renderer's own view-projection
//! ([`ivg_render::direct::camera_view_proj`]) so they sit exactly on the
//! image, and each sphere is shaded with the renderer's CPU twin of the
//! grid lookup ([`ivg_render::grid::CpuGrid::reconstruct`]): the colour at
//! a sphere point with normal `n` is `exposure · (I_n · n) / π` (white
//! albedo), Reinhard-mapped. A sphere is a fan of [`RING`] + 1 vertices,
//! the centre facing the camera and the ring at 60° from it, so the colour
//! varies across it as the irradiance does with the normal.

use std::sync::Arc;

use glam::{Mat4, Vec3, Vec4Swizzles};
use ivg_grid::{BakedGrid, VertexState};
use ivg_render::grid::CpuGrid;
use ivg_scene::Camera;

/// Ring vertices of each probe sphere.
pub const RING: usize = 12;

/// What the overlay draws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct OverlayOptions {
    /// Probe spheres.
    pub probes: bool,
    /// Rings on filled and unassigned vertices.
    pub invalid: bool,
    /// Lines between neighbouring vertices.
    pub wireframe: bool,
}

impl OverlayOptions {
    /// Whether anything is drawn.
    pub fn any(&self) -> bool {
        self.probes || self.invalid || self.wireframe
    }
}

/// Grids prepared for drawing (packed once when they are attached).
pub struct GridOverlay {
    grids: Vec<Prepared>,
}

/// One grid: the attached set it belongs to, its index there, its packed
/// CPU twin and its vertex positions.
struct Prepared {
    set: Arc<Vec<BakedGrid>>,
    index: usize,
    cpu: CpuGrid,
    positions: Vec<Vec3>,
}

impl std::fmt::Debug for GridOverlay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridOverlay")
            .field("grids", &self.grids.len())
            .finish()
    }
}

/// A probe after projection.
struct Probe {
    depth: f32,
    centre: egui::Pos2,
    radius: f32,
    colours: [egui::Color32; RING + 1],
    state: VertexState,
}

impl GridOverlay {
    /// Packs `grids` for CPU lookups; grids that cannot be packed are skipped.
    pub fn new(grids: Arc<Vec<BakedGrid>>) -> GridOverlay {
        let prepared = (0..grids.len())
            .filter_map(|i| {
                let cpu = CpuGrid::new(&grids[i]).ok()?;
                let positions = grids[i].layout.positions();
                Some(Prepared {
                    set: grids.clone(),
                    index: i,
                    cpu,
                    positions,
                })
            })
            .collect();
        GridOverlay { grids: prepared }
    }

    /// Draws into `painter` over the scene image at `rect`, seen by `camera`.
    pub fn paint(
        &self,
        painter: &egui::Painter,
        rect: egui::Rect,
        camera: &Camera,
        exposure: f32,
        options: OverlayOptions,
    ) {
        let view = View::new(camera, rect);
        let mut probes = Vec::new();
        for prepared in &self.grids {
            if options.wireframe {
                wireframe(painter, &view, prepared);
            }
            if options.probes || options.invalid {
                probes.extend(prepared.probes(&view, exposure, options));
            }
        }
        // Far to near, so nearer probes cover farther ones.
        probes.sort_by(|a, b| b.depth.total_cmp(&a.depth));
        for probe in &probes {
            paint_probe(painter, probe, options);
        }
    }
}

/// The camera as the overlay projects with it.
struct View {
    view_proj: Mat4,
    rect: egui::Rect,
    /// Pixels per unit of view-plane size at distance 1.
    focal: f32,
    eye: Vec3,
}

impl View {
    fn new(camera: &Camera, rect: egui::Rect) -> View {
        View {
            view_proj: ivg_render::direct::camera_view_proj(camera, rect.aspect_ratio()),
            rect,
            focal: 0.5 * rect.height() / (0.5 * camera.yfov).tan(),
            eye: camera.position,
        }
    }

    /// [`project`] with this view.
    fn to_screen(&self, p: Vec3) -> Option<(egui::Pos2, f32)> {
        project(self.view_proj, self.rect, p)
    }
}

/// Lines between the neighbouring vertices of one grid.
fn wireframe(painter: &egui::Painter, view: &View, prepared: &Prepared) {
    let line = egui::Stroke::new(
        1.0,
        egui::Color32::from_rgba_unmultiplied(120, 200, 255, 110),
    );
    let positions = &prepared.positions;
    let [nx, ny, nz] = prepared.grid().layout.resolution;
    let at = |i: u32, j: u32, k: u32| positions[(i + nx * (j + ny * k)) as usize];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = at(i, j, k);
                let next = [
                    (i + 1 < nx).then(|| at(i + 1, j, k)),
                    (j + 1 < ny).then(|| at(i, j + 1, k)),
                    (k + 1 < nz).then(|| at(i, j, k + 1)),
                ];
                for q in next.into_iter().flatten() {
                    if let (Some((a, _)), Some((b, _))) = (view.to_screen(p), view.to_screen(q)) {
                        painter.line_segment([a, b], line);
                    }
                }
            }
        }
    }
}

impl Prepared {
    fn grid(&self) -> &BakedGrid {
        &self.set[self.index]
    }

    /// Probe radius in world units: a fraction of the smallest cell side.
    fn world_radius(&self) -> f32 {
        let layout = &self.grid().layout;
        let cell = layout
            .extent
            .to_array()
            .iter()
            .zip(layout.resolution)
            .filter(|(_, n)| *n > 1)
            .map(|(e, n)| e / (n - 1) as f32)
            .fold(f32::INFINITY, f32::min);
        if cell.is_finite() { 0.12 * cell } else { 0.02 }
    }

    /// The probes of this grid in view (only the invalid ones unless
    /// `options.probes`).
    fn probes(&self, view: &View, exposure: f32, options: OverlayOptions) -> Vec<Probe> {
        let grid = self.grid();
        let world_radius = self.world_radius();
        let mut probes = Vec::new();
        for (v, &p) in self.positions.iter().enumerate() {
            let Some((centre, depth)) = view.to_screen(p) else {
                continue;
            };
            let state = grid.state.get(v).copied().unwrap_or(VertexState::Valid);
            if !options.probes && state == VertexState::Valid {
                continue;
            }
            let to_eye = (view.eye - p).normalize_or_zero();
            let colours = if options.probes {
                probe_colours(&self.cpu, p, to_eye, exposure)
            } else {
                [egui::Color32::BLACK; RING + 1]
            };
            probes.push(Probe {
                depth,
                centre,
                radius: (world_radius * view.focal / depth.max(1e-6)).clamp(1.5, 40.0),
                colours,
                state,
            });
        }
        probes
    }
}

/// A probe's centre colour (normal towards the eye) and its ring's
/// (normals tilted 60° from it, around the view direction).
fn probe_colours(cpu: &CpuGrid, p: Vec3, to_eye: Vec3, exposure: f32) -> [egui::Color32; RING + 1] {
    let mut colours = [egui::Color32::BLACK; RING + 1];
    colours[0] = shade(cpu, p, to_eye, exposure);
    let (right, up) = to_eye.any_orthonormal_pair();
    for (r, c) in colours[1..].iter_mut().enumerate() {
        let a = r as f32 * std::f32::consts::TAU / RING as f32;
        let n = to_eye * 0.5 + (right * a.cos() + up * a.sin()) * 0.866;
        *c = shade(cpu, p, n, exposure);
    }
    colours
}

/// One probe: its sphere, and a ring coloured by its state if invalid.
fn paint_probe(painter: &egui::Painter, probe: &Probe, options: OverlayOptions) {
    if options.probes {
        painter.add(sphere_mesh(probe));
    }
    if options.invalid {
        let colour = match probe.state {
            VertexState::Valid => return,
            VertexState::Filled => egui::Color32::from_rgb(255, 160, 40),
            VertexState::Unassigned => egui::Color32::from_rgb(255, 40, 40),
        };
        painter.circle_stroke(
            probe.centre,
            probe.radius + 1.5,
            egui::Stroke::new(2.0, colour),
        );
    }
}

/// Screen position and view depth of `p`, `None` behind the camera or
/// outside the view.
pub fn project(view_proj: Mat4, rect: egui::Rect, p: Vec3) -> Option<(egui::Pos2, f32)> {
    let clip = view_proj * p.extend(1.0);
    if clip.w <= 1e-6 {
        return None;
    }
    let ndc = clip.xyz() / clip.w;
    if ndc.x.abs() > 1.5 || ndc.y.abs() > 1.5 {
        return None;
    }
    let x = rect.left() + (ndc.x * 0.5 + 0.5) * rect.width();
    let y = rect.top() + (0.5 - ndc.y * 0.5) * rect.height();
    Some((egui::pos2(x, y), clip.w))
}

/// Display colour of white albedo lit by the grid at `p` for normal `n`.
fn shade(grid: &CpuGrid, p: Vec3, n: Vec3, exposure: f32) -> egui::Color32 {
    let n = n.normalize_or_zero();
    let radiance = grid.reconstruct(p, n) * (exposure / std::f32::consts::PI);
    let mapped = radiance / (Vec3::ONE + radiance);
    egui::Color32::from(egui::Rgba::from_rgb(mapped.x, mapped.y, mapped.z))
}

fn sphere_mesh(probe: &Probe) -> egui::Shape {
    let mut mesh = egui::Mesh::default();
    mesh.colored_vertex(probe.centre, probe.colours[0]);
    for r in 0..RING {
        let a = r as f32 * std::f32::consts::TAU / RING as f32;
        let at = probe.centre + egui::vec2(a.cos(), -a.sin()) * probe.radius;
        mesh.colored_vertex(at, probe.colours[r + 1]);
    }
    for r in 0..RING as u32 {
        mesh.add_triangle(0, 1 + r, 1 + (r + 1) % RING as u32);
    }
    egui::Shape::mesh(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_matches_the_renderers_convention() {
        let rect = egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(400.0, 300.0));
        let camera = Camera::look_at("c", Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 1.0);
        let vp = ivg_render::direct::camera_view_proj(&camera, rect.aspect_ratio());
        // The target lands in the middle, at its distance.
        let (centre, depth) = project(vp, rect, Vec3::ZERO).unwrap();
        assert!((centre - rect.center()).length() < 1e-3);
        assert!((depth - 5.0).abs() < 1e-4);
        // Up in the world is up on screen (smaller y); right is right.
        assert!(project(vp, rect, Vec3::Y).unwrap().0.y < centre.y);
        assert!(project(vp, rect, Vec3::X).unwrap().0.x > centre.x);
        // Behind the camera: not drawn.
        assert!(project(vp, rect, Vec3::new(0.0, 0.0, 6.0)).is_none());
    }

    #[test]
    fn probes_are_shaded_by_the_grids_irradiance() {
        let mut scene = ivg_scene::default_scene();
        scene
            .objects
            .retain(|o| o.grid.is_some() && o.name == "floor");
        let mut settings = ivg_bake::BakeSettings::preview();
        settings.samples_per_vertex = 8;
        settings.max_bounces = 1;
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let mut grids = ivg_bake::bake_with_progress(&scene, &settings, &|_, _| {}, &cancel)
            .unwrap()
            .grids;
        assert_eq!(grids.len(), 1);
        // A known field: every hemisphere's vector is its axis times 2π, so
        // for a white surface facing any axis the radiance is 2.
        for v in &mut grids[0].irradiance {
            for d in 0..6 {
                let axis = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][d];
                for c in 0..3 {
                    for e in 0..3 {
                        v[d * 9 + c * 3 + e] = axis[e] * std::f32::consts::TAU;
                    }
                }
            }
        }
        let cpu = CpuGrid::new(&grids[0]).unwrap();
        let p = grids[0].layout.positions()[0];
        let up = shade(&cpu, p, Vec3::Y, 1.0);
        // Radiance 2 → Reinhard 2/3 → sRGB ≈ 213.
        assert!((i32::from(up.r()) - 213).abs() <= 2, "{up:?}");
        assert_eq!(up.r(), up.g());
        // Twice the exposure is brighter.
        assert!(shade(&cpu, p, Vec3::Y, 2.0).r() > up.r());
    }
}
