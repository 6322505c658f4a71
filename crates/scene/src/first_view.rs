//! The first view of a model file that brings no camera: from inside when
//! the model encloses space (a room, a courtyard, a crypt), so that a plain
//! `ivg render sponza.obj` shows the courtyard rather than the outside of
//! its walls; `None` for an object seen from outside (a statue), which
//! keeps [`Camera::framing`].
//!
//! Data layout: the scene's bounds are cut into cubic voxels (edge: the
//! longest side over [`RESOLUTION`], grown to stay under [`MAX_VOXELS`]).
//! Each voxel holds the area-weighted sum of the normals of the triangle
//! points that fall in it; a voxel with a non-zero weight is *occupied*.
//! Points are sampled on each triangle at most half a voxel apart, so a
//! triangle leaves no gap a march could slip through.
//!
//! The search, deterministic and without a BVH (the scene crate has none):
//! from every [`STRIDE`]-th free voxel, [`DIRECTIONS`] fixed directions (a
//! spherical Fibonacci set) are marched through the voxels (Amanatides &
//! Woo's 3D DDA). A direction that meets an occupied voxel whose normals
//! face it is *enclosed*, one that meets normals facing away hits the back
//! of a surface: a point where more than [`MAX_BACK_SHARE`] do so lies
//! inside closed geometry (a closed scan's interior, a thick wall) and is
//! skipped. A point is *inside an enclosure* when at least
//! [`MIN_ENCLOSURE`] of the directions are enclosed and their mean free
//! length is at least [`MIN_ROOM`] of the bounds' diagonal (a crevice of a
//! statue is enclosed, but small). The most spacious such point wins.
//!
//! The eye: that point's column, lowered to [`EYE_HEIGHT`] of the free
//! height between the floor under it and the ceiling (or the bounds' top)
//! over it; then moved back along the longest horizontal line through it,
//! so the camera looks along the room's length from near one end, pitched
//! down to a point at a quarter of the free height on the far side. A room
//! open on one side (a Cornell box) is looked into through its open side
//! instead, from outside it as far as makes its height fill the view. Up is +y, as floors are in the rest of the crate.

use std::f32::consts::PI;

use glam::{IVec3, Vec3};

use crate::{Aabb, Camera, Scene};

/// The name of the camera [`give_inside_view`] adds.
pub const VIEW_NAME: &str = "inside view";

/// Voxels along the bounds' longest side.
pub const RESOLUTION: f32 = 96.0;
/// Most voxels the occupancy grid may have (the edge grows to stay below).
pub const MAX_VOXELS: usize = 1 << 20;
/// Every how many voxels along each axis a candidate eye is tried.
pub const STRIDE: i32 = 3;
/// Directions marched from each candidate.
pub const DIRECTIONS: usize = 64;
/// Least share of the directions that must meet a surface facing them.
pub const MIN_ENCLOSURE: f32 = 0.8;
/// Most share of the directions that may meet the back of a surface.
pub const MAX_BACK_SHARE: f32 = 0.2;
/// Least mean free length of an enclosure, as a share of the diagonal.
pub const MIN_ROOM: f32 = 0.12;
/// Eye height as a share of the free height at the chosen point.
pub const EYE_HEIGHT: f32 = 0.4;
/// Vertical field of view of the inside view.
pub const YFOV_DEGREES: f32 = 60.0;

/// Why an inside view was chosen: for the note `ivg info` prints.
#[derive(Clone, Debug, PartialEq)]
pub struct InsideView {
    /// The camera.
    pub camera: Camera,
    /// Share of the directions around the enclosure's most spacious point
    /// that meet a surface.
    pub enclosure: f32,
    /// Their mean free length, in scene units.
    pub free_length: f32,
}

/// The view from inside the enclosure `scene` forms, if it forms one
/// (module doc).
pub fn inside_view(scene: &Scene) -> Option<InsideView> {
    let voxels = Occupancy::of_scene(scene)?;
    let diagonal = voxels.bounds.size().length();
    let directions = fibonacci_directions(DIRECTIONS);
    let best = voxels
        .candidates()
        .filter_map(|p| {
            let s = voxels.surroundings(p, &directions)?;
            (s.enclosure >= MIN_ENCLOSURE && s.free_length >= MIN_ROOM * diagonal).then_some((p, s))
        })
        .max_by(|a, b| a.1.free_length.total_cmp(&b.1.free_length))?;
    let camera = voxels.eye_at(best.0)?;
    Some(InsideView {
        camera,
        enclosure: best.1.enclosure,
        free_length: best.1.free_length,
    })
}

/// Gives `scene` the inside view as its first camera when it has no
/// camera and forms an enclosure, noting it; returns whether it did.
pub fn give_inside_view(scene: &mut Scene) -> bool {
    if !scene.cameras.is_empty() {
        return false;
    }
    let Some(view) = inside_view(scene) else {
        return false;
    };
    let c = &view.camera;
    scene.notes.push(format!(
        "first view: the file brings no camera and encloses space ({:.0}% of the directions \
         around its most spacious point meet a surface, {:.2} away on average), so the view \
         is from inside, at {:.2} looking along {:.2}",
        100.0 * view.enclosure,
        view.free_length,
        c.position,
        c.forward()
    ));
    scene.cameras.push(view.camera);
    true
}

/// What a point sees around it.
#[derive(Clone, Copy, Debug)]
struct Surroundings {
    enclosure: f32,
    free_length: f32,
}

/// What a march met.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Meets {
    /// A surface facing the ray (or both ways), at this distance.
    Front(f32),
    /// The back of a surface, at this distance.
    Back(f32),
    /// Nothing: the ray left the bounds.
    Nothing,
}

/// Occupancy voxels over a scene (module doc).
struct Occupancy {
    bounds: Aabb,
    voxel: f32,
    dims: IVec3,
    normals: Vec<Vec3>,
}

impl Occupancy {
    /// The scene's triangles voxelised, `None` for an empty or flat scene.
    fn of_scene(scene: &Scene) -> Option<Occupancy> {
        let bounds = scene.bounds();
        let size = bounds.size();
        if bounds.is_empty() || !size.is_finite() || size.min_element() <= 0.0 {
            return None;
        }
        let mut voxel = size.max_element() / RESOLUTION;
        let dims = loop {
            let d = (size / voxel).ceil().as_ivec3().max(IVec3::ONE);
            if (d.x as usize) * (d.y as usize) * (d.z as usize) <= MAX_VOXELS {
                break d;
            }
            voxel *= 1.25;
        };
        let count = (dims.x * dims.y * dims.z) as usize;
        let mut grid = Occupancy {
            bounds,
            voxel,
            dims,
            normals: vec![Vec3::ZERO; count],
        };
        for object in &scene.objects {
            let shift = object.mesh.origin.as_vec3();
            for t in 0..object.mesh.triangle_count() {
                let corners = object.mesh.triangle_positions(t).map(|p| p + shift);
                grid.add_triangle(corners);
            }
        }
        Some(grid)
    }

    /// Marks the voxels `corners`' triangle passes through.
    fn add_triangle(&mut self, [a, b, c]: [Vec3; 3]) {
        let cross = (b - a).cross(c - a);
        if !cross.is_finite() || cross == Vec3::ZERO {
            return;
        }
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        // At most 2·RESOLUTION·√3 steps a side: the triangle lies in the bounds.
        let steps = ((2.0 * longest / self.voxel).ceil() as u32).clamp(1, 400);
        let weight = cross / (steps * steps) as f32;
        for i in 0..=steps {
            for j in 0..=steps - i {
                let (u, v) = (i as f32 / steps as f32, j as f32 / steps as f32);
                if let Some(k) = self.index(self.cell_of(a + u * (b - a) + v * (c - a))) {
                    self.normals[k] += weight;
                }
            }
        }
    }

    fn cell_of(&self, p: Vec3) -> IVec3 {
        ((p - self.bounds.min) / self.voxel)
            .floor()
            .as_ivec3()
            .clamp(IVec3::ZERO, self.dims - 1)
    }

    fn index(&self, c: IVec3) -> Option<usize> {
        let inside = c.cmpge(IVec3::ZERO).all() && c.cmplt(self.dims).all();
        inside.then(|| ((c.z * self.dims.y + c.y) * self.dims.x + c.x) as usize)
    }

    fn occupied(&self, c: IVec3) -> bool {
        self.index(c).is_some_and(|k| self.normals[k] != Vec3::ZERO)
    }

    fn centre(&self, c: IVec3) -> Vec3 {
        self.bounds.min + (c.as_vec3() + 0.5) * self.voxel
    }

    /// Free voxel centres on the candidate lattice, in a fixed order.
    fn candidates(&self) -> impl Iterator<Item = Vec3> + '_ {
        let (d, s) = (self.dims, STRIDE);
        (0..d.z)
            .step_by(s as usize)
            .flat_map(move |z| (0..d.y).step_by(s as usize).map(move |y| (y, z)))
            .flat_map(move |(y, z)| {
                (0..d.x)
                    .step_by(s as usize)
                    .map(move |x| IVec3::new(x, y, z))
            })
            .filter(|&c| !self.occupied(c))
            .map(|c| self.centre(c))
    }

    /// What `p` sees along `directions`; `None` inside closed geometry or
    /// touching a surface.
    fn surroundings(&self, p: Vec3, directions: &[Vec3]) -> Option<Surroundings> {
        let (mut front, mut back, mut length) = (0usize, 0usize, 0.0f32);
        for &d in directions {
            match self.march(p, d) {
                Meets::Front(t) if t < self.voxel => return None,
                Meets::Front(t) => {
                    front += 1;
                    length += t;
                }
                Meets::Back(_) => back += 1,
                Meets::Nothing => {}
            }
        }
        let n = directions.len() as f32;
        if back as f32 > MAX_BACK_SHARE * n || front == 0 {
            return None;
        }
        Some(Surroundings {
            enclosure: front as f32 / n,
            free_length: length / front as f32,
        })
    }

    /// Marches from `p` along unit `d` to the first occupied voxel (3D DDA).
    fn march(&self, p: Vec3, d: Vec3) -> Meets {
        let mut cell = self.cell_of(p);
        let step = IVec3::new(sign(d.x), sign(d.y), sign(d.z));
        let next_edge = |axis: usize| {
            let c = cell[axis] + i32::from(step[axis] > 0);
            self.bounds.min[axis] + c as f32 * self.voxel
        };
        let mut t_max = Vec3::ZERO;
        let mut t_delta = Vec3::ZERO;
        for axis in 0..3 {
            t_max[axis] = if d[axis] == 0.0 {
                f32::INFINITY
            } else {
                (next_edge(axis) - p[axis]) / d[axis]
            };
            t_delta[axis] = self.voxel / d[axis].abs();
        }
        let mut t = 0.0;
        loop {
            if let Some(k) = self.index(cell) {
                let n = self.normals[k];
                if n != Vec3::ZERO {
                    return if n.normalize().dot(d) > 0.2 {
                        Meets::Back(t)
                    } else {
                        Meets::Front(t)
                    };
                }
            } else {
                return Meets::Nothing;
            }
            let axis = t_max.min_position();
            t = t_max[axis];
            t_max[axis] += t_delta[axis];
            cell[axis] += step[axis];
        }
    }

    /// The free distance from `p` along `d` (to a surface of either side,
    /// or out of the bounds).
    fn free(&self, p: Vec3, d: Vec3) -> f32 {
        match self.march(p, d) {
            Meets::Front(t) | Meets::Back(t) => t,
            Meets::Nothing => self.exit_distance(p, d),
        }
    }

    fn exit_distance(&self, p: Vec3, d: Vec3) -> f32 {
        (0..3)
            .filter(|&a| d[a] != 0.0)
            .map(|a| {
                let wall = if d[a] > 0.0 {
                    self.bounds.max[a]
                } else {
                    self.bounds.min[a]
                };
                (wall - p[a]) / d[a]
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// The eye for the enclosure point `p` (module doc).
    fn eye_at(&self, p: Vec3) -> Option<Camera> {
        let below = self.free(p, Vec3::NEG_Y);
        let above = self.free(p, Vec3::Y);
        let height = below + above;
        let floor = p.y - below;
        let centre = Vec3::new(p.x, floor + EYE_HEIGHT * height, p.z);
        let horizontal = |k: usize| {
            let a = 2.0 * PI * k as f32 / 16.0;
            Vec3::new(a.cos(), 0.0, a.sin())
        };
        let lines: Vec<(f32, f32, Vec3, bool)> = (0..16)
            .map(|k| {
                let d = horizontal(k);
                let open_behind = self.march(centre, -d) == Meets::Nothing;
                (self.free(centre, d), self.free(centre, -d), d, open_behind)
            })
            .collect();
        // A room open on one side is seen through that side, looking in
        // square to it (the shortest way out); else along its longest line,
        // the way with more room.
        let (ahead, behind, dir, open) = lines
            .iter()
            .copied()
            .filter(|l| l.3 && self.march(centre, l.2) != Meets::Nothing)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .or_else(|| {
                lines
                    .iter()
                    .copied()
                    .filter(|l| l.0 >= l.1)
                    .max_by(|a, b| (a.0 + a.1).total_cmp(&(b.0 + b.1)))
            })?;
        let (eye, target) = if open {
            // Back out through the opening until the room's height fills
            // the view, looking level at the middle of the far side.
            let yfov = YFOV_DEGREES.to_radians();
            let middle = Vec3::new(centre.x, floor + 0.5 * height, centre.z);
            let back = behind + 0.5 * height / (0.5 * yfov).tan();
            (middle - dir * back, middle + dir * ahead)
        } else {
            // From most of the way back, pitched down to the far floor.
            let back = (0.7 * behind - self.voxel).max(0.0);
            let far = centre + dir * (ahead - self.voxel).max(self.voxel);
            (
                centre - dir * back,
                Vec3::new(far.x, floor + 0.25 * height, far.z),
            )
        };
        let mut camera =
            Camera::look_at(VIEW_NAME, eye, target, Vec3::Y, YFOV_DEGREES.to_radians());
        camera.znear = 0.05 * self.voxel;
        camera.position.is_finite().then_some(camera)
    }
}

fn sign(x: f32) -> i32 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// `n` unit directions spread evenly over the sphere (spherical Fibonacci).
fn fibonacci_directions(n: usize) -> Vec<Vec3> {
    let golden = PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let a = golden * i as f32;
            Vec3::new(r * a.cos(), y, r * a.sin())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mesh, Object, shapes};

    /// The built-in room's walls (faces facing in) stretched to a closed
    /// 8 × 3 × 5 box, as one object.
    fn box_room() -> Scene {
        box_room_without("statue")
    }

    /// [`box_room`] without the object `left_out` of the built-in room.
    fn box_room_without(left_out: &str) -> Scene {
        let scene = crate::default_scene();
        let walls: Vec<Mesh> = scene
            .objects
            .iter()
            .filter(|o| o.name != "statue" && o.name != left_out)
            .map(|o| o.mesh.clone())
            .collect();
        let mut mesh = Mesh::merge("room", walls);
        mesh.transform(glam::Mat4::from_scale(Vec3::new(8.0 / 6.0, 1.0, 5.0 / 6.0)));
        let mut room = Scene::default();
        room.objects.push(Object::new(mesh));
        room
    }

    #[test]
    fn a_closed_room_is_seen_from_inside_looking_along_its_length() {
        let room = box_room();
        let view = inside_view(&room).expect("a closed room is an enclosure");
        let b = room.bounds();
        let eye = view.camera.position;
        assert!(
            eye.cmpgt(b.min).all() && eye.cmplt(b.max).all(),
            "{eye} outside {b:?}"
        );
        assert!(view.enclosure > 0.99, "{view:?}");
        // The longest horizontal axis of the room.
        let f = view.camera.forward();
        let long_axis = if b.size().x >= b.size().z { f.x } else { f.z };
        assert!(long_axis.abs() > 0.9, "forward {f}, room {:?}", b.size());
        assert!(f.y < 0.0, "pitched down to the floor: {f}");
    }

    #[test]
    fn a_room_open_on_one_side_is_seen_through_it_from_outside() {
        let room = box_room_without("front wall");
        let b = room.bounds();
        let view = inside_view(&room).expect("three walls, a floor and a ceiling enclose");
        let (eye, f) = (view.camera.position, view.camera.forward());
        // The open side is the +z one: the camera stands beyond it and
        // looks square into the room, level, at mid-height.
        assert!(eye.z > b.max.z, "{eye} not outside {b:?}");
        assert!(f.z < -0.99, "forward {f}");
        assert!((eye.y - b.center().y).abs() < 0.1 * b.size().y, "{eye}");
    }

    #[test]
    fn a_statue_in_the_open_keeps_the_outside_view() {
        let mut scene = Scene::default();
        let params = shapes::StatueParams {
            triangles: 20_000,
            ..Default::default()
        };
        scene
            .objects
            .push(Object::new(shapes::statue("statue", params)));
        assert_eq!(inside_view(&scene), None);
        // A floor under it changes nothing: half the sky is open.
        scene
            .objects
            .push(Object::new(shapes::quad("floor", 10.0, 10.0)));
        assert_eq!(inside_view(&scene), None);
    }

    #[test]
    fn the_inside_of_a_closed_solid_is_not_a_room() {
        // The box room's faces turned outward: a closed solid box.
        let mut room = box_room();
        for t in &mut room.objects[0].mesh.triangles {
            t.swap(1, 2);
        }
        assert_eq!(inside_view(&room), None);
    }

    #[test]
    fn empty_flat_and_huge_scenes_give_no_view_or_a_finite_one() {
        assert_eq!(inside_view(&Scene::default()), None);
        let mut flat = Scene::default();
        flat.objects
            .push(Object::new(shapes::quad("floor", 1.0, 1.0)));
        assert_eq!(inside_view(&flat), None);
        let mut huge = box_room();
        huge.objects[0]
            .mesh
            .transform(glam::Mat4::from_scale(Vec3::splat(1e6)));
        let view = inside_view(&huge).expect("scale does not matter");
        assert!(view.camera.position.is_finite());
    }
}
