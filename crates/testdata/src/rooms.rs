//! The small scene files the CLI's and the viewer's tests bake: a statue
//! with a volume grid on a floor with a planar grid, optionally a wall,
//! under one point light at (0, 2, 1).
//!
//! One home for that text, so a test says only what it changes (samples,
//! grid resolutions, the statue's size) and a new scene-file key needs one
//! edit here rather than one per test. [`Room::toml`] writes the keys in a
//! fixed order (name, bake, camera, statue, floor, wall, light), so the
//! same room always parses to the same scene and bakes to the same bytes.

use std::fmt::Write as _;

/// A test room (see the module doc); [`Room::default`] is the CLI tests'
/// small scene without detail.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Room {
    /// The scene's `name`.
    pub name: &'static str,
    /// `[bake] samples_per_vertex`.
    pub samples_per_vertex: u32,
    /// `[bake] max_bounces`.
    pub max_bounces: u32,
    /// Whether a `[camera]` looks at the statue from (0, 1, 3).
    pub camera: bool,
    /// The statue, if any.
    pub statue: Option<Statue>,
    /// The 3×3 floor's planar grid resolution.
    pub floor: [u32; 2],
    /// A 3×2 wall behind the statue with this planar grid resolution.
    pub wall: Option<[u32; 2]>,
}

/// The room's statue: 1 unit tall, with a volume grid (margin 0.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Statue {
    /// Triangles of the generated statue.
    pub triangles: u32,
    /// Volume grid resolution.
    pub grid: [u32; 3],
    /// `Some(n)`: simplified to `n` triangles, asking for an APO and an atlas.
    pub detail: Option<u32>,
}

impl Default for Statue {
    fn default() -> Statue {
        Statue {
            triangles: 2000,
            grid: [3, 4, 3],
            detail: None,
        }
    }
}

impl Default for Room {
    fn default() -> Room {
        Room {
            name: "small",
            samples_per_vertex: 16,
            max_bounces: 2,
            camera: true,
            statue: Some(Statue::default()),
            floor: [4, 4],
            wall: None,
        }
    }
}

impl Room {
    /// The room as a scene file.
    pub fn toml(&self) -> String {
        let mut t = format!(
            "name = \"{}\"\n[bake]\nsamples_per_vertex = {}\nmax_bounces = {}\n",
            self.name, self.samples_per_vertex, self.max_bounces
        );
        if self.camera {
            t += "[camera]\nposition = [0, 1, 3]\ntarget = [0, 0.5, 0]\n";
        }
        if let Some(s) = self.statue {
            let [x, y, z] = s.grid;
            // Writing to a String cannot fail.
            let _ = write!(
                t,
                "[[object]]\nname = \"statue\"\n\
                 shape = {{ kind = \"statue\", triangles = {}, height = 1.0 }}\n\
                 grid = {{ kind = \"volume\", resolution = [{x}, {y}, {z}], margin = 0.1 }}\n",
                s.triangles
            );
            if let Some(n) = s.detail {
                let _ = write!(
                    t,
                    "simplify = {{ triangles = {n} }}\ndetail = [\"apo\", \"atlas\"]\n"
                );
            }
        }
        let [u, v] = self.floor;
        let _ = write!(
            t,
            "[[object]]\nname = \"floor\"\nshape = {{ kind = \"quad\", size = [3, 3] }}\n\
             grid = {{ kind = \"planar\", resolution = [{u}, {v}] }}\n"
        );
        if let Some([u, v]) = self.wall {
            let _ = write!(
                t,
                "[[object]]\nname = \"wall\"\nshape = {{ kind = \"quad\", size = [3, 2] }}\n\
                 rotate_deg = [90, 0, 0]\ntranslate = [0, 1, -1.5]\n\
                 grid = {{ kind = \"planar\", resolution = [{u}, {v}] }}\n"
            );
        }
        t + "[[light]]\nkind = \"point\"\nposition = [0, 2, 1]\nintensity = 10\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text the CLI's tests wrote out by hand before this module.
    #[test]
    fn the_default_room_with_detail_is_the_cli_tests_small_scene() {
        let room = Room {
            statue: Some(Statue {
                detail: Some(500),
                ..Statue::default()
            }),
            ..Room::default()
        };
        assert_eq!(
            room.toml(),
            r#"name = "small"
[bake]
samples_per_vertex = 16
max_bounces = 2
[camera]
position = [0, 1, 3]
target = [0, 0.5, 0]
[[object]]
name = "statue"
shape = { kind = "statue", triangles = 2000, height = 1.0 }
grid = { kind = "volume", resolution = [3, 4, 3], margin = 0.1 }
simplify = { triangles = 500 }
detail = ["apo", "atlas"]
[[object]]
name = "floor"
shape = { kind = "quad", size = [3, 3] }
grid = { kind = "planar", resolution = [4, 4] }
[[light]]
kind = "point"
position = [0, 2, 1]
intensity = 10
"#
        );
    }

    #[test]
    fn the_wall_comes_after_the_floor_and_no_statue_means_none() {
        let room = Room {
            statue: None,
            camera: false,
            wall: Some([4, 3]),
            ..Room::default()
        };
        let t = room.toml();
        assert!(!t.contains("statue") && !t.contains("[camera]"), "{t}");
        let (floor, wall) = (t.find("\"floor\""), t.find("\"wall\""));
        assert!(floor.is_some() && floor < wall, "{t}");
        assert!(t.contains("resolution = [4, 3] }\n[[light]]"), "{t}");
    }
}
