//! A scan placed in survey coordinates (hundreds of kilometres from zero),
//! for the tests that check a far-off scene bakes and draws as it does at
//! the origin: the scan as a binary PLY of doubles (how a georeferenced scan
//! comes) and a small room around it as scene-file text.

use std::path::Path;

/// Writes a binary little-endian PLY: `positions` as `double x, y, z`,
/// `triangles` as `uchar`-counted `int` index lists.
pub fn write_double_ply(
    path: &Path,
    positions: impl ExactSizeIterator<Item = [f64; 3]>,
    triangles: &[[u32; 3]],
) -> std::io::Result<()> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty double x\n\
property double y\nproperty double z\nelement face {}\n\
property list uchar int vertex_indices\nend_header\n",
        positions.len(),
        triangles.len()
    )
    .into_bytes();
    for p in positions {
        for x in p {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    for t in triangles {
        out.push(3);
        for &i in t {
            out.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    std::fs::write(path, out)
}

/// Where the parts of [`room_toml`] stand, in the scene file's frame.
pub struct RoomPlaces {
    /// The camera.
    pub eye: [f64; 3],
    /// What the camera and the spot aim at.
    pub centre: [f64; 3],
    /// The floor's centre.
    pub floor: [f64; 3],
    /// The wall's centre.
    pub wall: [f64; 3],
    /// The spot light.
    pub spot: [f64; 3],
}

/// Scene-file text of a room around `dragon.ply` (beside the file, with a
/// 6×5×4 3D grid): a 0.6 × 0.4 floor with an 8×6 2D grid (base colour
/// `floor_colour`, else the default material), a 0.6 × 0.3 wall, a spot of
/// intensity 2 and 40° aimed at the centre, the camera at `eye`.
pub fn room_toml(at: &RoomPlaces, floor_colour: Option<[f32; 3]>) -> String {
    let v = |p: [f64; 3]| format!("[{}, {}, {}]", p[0], p[1], p[2]);
    let floor_material = floor_colour.map_or(String::new(), |[r, g, b]| {
        format!("material = {{ base_color = [{r}, {g}, {b}] }}\n")
    });
    format!(
        r#"
[camera]
position = {eye}
target = {centre}
[[object]]
name = "dragon"
path = "dragon.ply"
grid = {{ kind = "volume", resolution = [6, 5, 4] }}
[[object]]
name = "floor"
shape = {{ kind = "quad", size = [0.6, 0.4] }}
translate = {floor}
{floor_material}grid = {{ kind = "planar", resolution = [8, 6] }}
[[object]]
name = "wall"
shape = {{ kind = "quad", size = [0.6, 0.3] }}
rotate_deg = [90.0, 0.0, 0.0]
translate = {wall}
material = {{ base_color = [0.8, 0.4, 0.2] }}
[[light]]
kind = "spot"
position = {spot}
target = {centre}
intensity = 2.0
outer_cone_deg = 40.0
"#,
        eye = v(at.eye),
        centre = v(at.centre),
        floor = v(at.floor),
        wall = v(at.wall),
        spot = v(at.spot),
    )
}
