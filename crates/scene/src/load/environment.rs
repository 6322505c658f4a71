//! Equirectangular HDR environment maps: the sky a scene is lit by, read
//! from OpenEXR ([`super::openexr`]) or Radiance `.hdr` ([`super::radiance`]).
//!
//! Layout: `width × height` linear RGB texels, row-major, row 0 at the top.
//! Texel `(x, y)` covers the directions with
//!
//! ```text
//! φ ∈ 2π·[x, x+1)/W,   θ ∈ π·[y, y+1)/H,
//! d_map = (sin θ cos φ, cos θ, sin θ sin φ)        (θ from +Y, the zenith)
//! ```
//!
//! and the world direction is `d = R_y(rotation) · d_map` (degrees,
//! counter-clockwise seen from above). The radiance of a direction is its
//! texel's value × `intensity` (piecewise constant: the importance sampler
//! of the bake draws exactly this density). Every texel must be finite and
//! non-negative; a file breaking that is refused, naming the texel.

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::{Result, SceneError};

/// An equirectangular environment map (see the module doc).
#[derive(Clone, PartialEq)]
pub struct EnvironmentMap {
    /// The file it was read from.
    pub source: PathBuf,
    /// Texels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Linear RGB, row-major, top row first.
    pub texels: Vec<[f32; 3]>,
    /// Rotation about +Y in degrees.
    pub rotation_deg: f32,
    /// Multiplier on every texel.
    pub intensity: f32,
    /// FNV-1a of the size and texels, for cache keys (see `Debug`).
    content_hash: u64,
}

impl std::fmt::Debug for EnvironmentMap {
    /// Size, placement and a hash of the texels (not the texels): the
    /// `Debug` text stands for the content in cache keys.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "EnvironmentMap {{ {}×{}, rotation {:?}°, intensity {:?}, texels {:016x} }}",
            self.width, self.height, self.rotation_deg, self.intensity, self.content_hash
        )
    }
}

impl EnvironmentMap {
    /// A map of `width × height` `texels`, checked: sizes match, every
    /// texel finite and ≥ 0, `intensity` finite and ≥ 0, rotation finite.
    pub fn new(
        source: &Path,
        width: u32,
        height: u32,
        texels: Vec<[f32; 3]>,
        rotation_deg: f32,
        intensity: f32,
    ) -> Result<EnvironmentMap> {
        if width == 0 || height == 0 || texels.len() as u64 != u64::from(width) * u64::from(height)
        {
            return Err(SceneError::invalid(
                source,
                format!(
                    "{} texels for a {width}×{height} environment map",
                    texels.len()
                ),
            ));
        }
        if let Some(i) = texels
            .iter()
            .position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0))
        {
            let (x, y) = (i as u32 % width, i as u32 / width);
            return Err(SceneError::parse(
                source,
                format!("texel ({x}, {y})"),
                format!("{:?}: expected finite radiance ≥ 0", texels[i]),
            ));
        }
        if !(intensity.is_finite() && intensity >= 0.0 && rotation_deg.is_finite()) {
            return Err(SceneError::invalid(
                source,
                format!(
                    "intensity {intensity} (finite, ≥ 0) or rotation {rotation_deg}° (finite) out of range"
                ),
            ));
        }
        let mut h = crate::content_hash::Fnv64::default();
        h.bytes(&width.to_le_bytes()).bytes(&height.to_le_bytes());
        for t in &texels {
            for c in t {
                h.bytes(&c.to_bits().to_le_bytes());
            }
        }
        Ok(EnvironmentMap {
            source: source.to_path_buf(),
            width,
            height,
            texels,
            rotation_deg,
            intensity,
            content_hash: h.finish(),
        })
    }

    /// Reads `path` by its extension (`.exr` or `.hdr`).
    pub fn read(path: &Path, rotation_deg: f32, intensity: f32) -> Result<EnvironmentMap> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let (width, height, texels) = match ext.as_str() {
            "exr" => super::openexr::read_rgb(path)?,
            "hdr" | "pic" => super::radiance::read_rgbe(path)?,
            _ => {
                return Err(SceneError::invalid(
                    path,
                    "environment maps are OpenEXR (.exr) or Radiance (.hdr) files",
                ));
            }
        };
        EnvironmentMap::new(path, width, height, texels, rotation_deg, intensity)
    }

    /// The unrotated map direction of map coordinates `(u, v) ∈ [0, 1]²`
    /// (`u = φ / 2π`, `v = θ / π`).
    pub fn map_direction(u: f32, v: f32) -> Vec3 {
        let (phi, theta) = (u * std::f32::consts::TAU, v * std::f32::consts::PI);
        let s = theta.sin();
        Vec3::new(s * phi.cos(), theta.cos(), s * phi.sin())
    }

    /// World direction of map coordinates `(u, v)`.
    pub fn direction(&self, u: f32, v: f32) -> Vec3 {
        let d = Self::map_direction(u, v);
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        // R_y(α): x' = c x + s z, z' = −s x + c z.
        Vec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
    }

    /// Map coordinates `(u, v)` of a unit world direction.
    pub fn coordinates(&self, dir: Vec3) -> (f32, f32) {
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        // The inverse rotation R_y(−α).
        let d = Vec3::new(c * dir.x - s * dir.z, dir.y, s * dir.x + c * dir.z);
        let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        let u = d.z.atan2(d.x).rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU;
        (u, v)
    }

    /// The texel `(x, y)` holding map coordinates `(u, v)`.
    pub fn texel(&self, u: f32, v: f32) -> (u32, u32) {
        let x = ((u * self.width as f32) as u32).min(self.width - 1);
        let y = ((v * self.height as f32) as u32).min(self.height - 1);
        (x, y)
    }

    /// Radiance (× intensity) of texel `(x, y)`.
    pub fn texel_radiance(&self, x: u32, y: u32) -> Vec3 {
        let i = (y as usize) * self.width as usize + x as usize;
        self.texels
            .get(i)
            .map_or(Vec3::ZERO, |t| Vec3::from_array(*t) * self.intensity)
    }

    /// Radiance arriving from the unit world direction `dir`.
    pub fn radiance(&self, dir: Vec3) -> Vec3 {
        let (u, v) = self.coordinates(dir);
        let (x, y) = self.texel(u, v);
        self.texel_radiance(x, y)
    }

    /// Bytes of the texels.
    pub fn memory_bytes(&self) -> usize {
        self.texels.len() * 12
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn directions_and_coordinates_are_inverse_and_rotation_turns_about_y() {
        let texels: Vec<[f32; 3]> = (0..8 * 4).map(|i| [i as f32, 0.0, 0.0]).collect();
        for rotation in [0.0, 90.0, -33.0] {
            let m = EnvironmentMap::new(Path::new("t.hdr"), 8, 4, texels.clone(), rotation, 1.0)
                .unwrap();
            for (u, v) in [(0.1, 0.2), (0.6, 0.7), (0.95, 0.5)] {
                let d = m.direction(u, v);
                assert!((d.length() - 1.0).abs() < 1e-5);
                let (u2, v2) = m.coordinates(d);
                assert!(
                    (u - u2).abs() < 1e-5 && (v - v2).abs() < 1e-5,
                    "{u},{v} → {u2},{v2}"
                );
            }
        }
        let m = EnvironmentMap::new(Path::new("t.hdr"), 8, 4, texels, 90.0, 2.0).unwrap();
        // The zenith is row 0 whatever the rotation.
        assert_eq!(
            m.texel(m.coordinates(Vec3::Y).0, m.coordinates(Vec3::Y).1)
                .1,
            0
        );
        // Map +X (u = 0) turns to −Z under +90°.
        assert!((m.direction(0.0, 0.5) - Vec3::NEG_Z).length() < 1e-5);
        // Texel (0, 2) holds 16, times intensity 2.
        assert_eq!(m.radiance(m.direction(0.01, 0.6)).x, 32.0);
    }

    #[test]
    fn bad_texels_are_refused_naming_the_texel() {
        let mut texels = vec![[1.0f32; 3]; 6];
        texels[4] = [f32::NAN, 0.0, 0.0];
        let e = EnvironmentMap::new(Path::new("sky.exr"), 3, 2, texels, 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sky.exr") && e.contains("texel (1, 1)"), "{e}");
        let e = EnvironmentMap::new(Path::new("sky.exr"), 3, 2, vec![[-1.0; 3]; 6], 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("texel (0, 0)"), "{e}");
        assert!(
            EnvironmentMap::new(Path::new("sky.exr"), 3, 2, vec![[1.0; 3]; 5], 0.0, 1.0).is_err()
        );
        let e = EnvironmentMap::read(Path::new("sky.png"), 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains(".hdr"), "{e}");
    }

    /// `[bake] environment_map` in a scene file: a plain file name or a
    /// table with rotation and intensity, relative to the scene file; a
    /// bad map is an error naming the scene file, the key and the map file.
    #[test]
    fn scene_files_name_a_map_with_rotation_and_intensity() {
        let dir = std::env::temp_dir().join(format!("ivg-envmap-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let texels: Vec<[f32; 3]> = (0..16 * 8).map(|i| [i as f32 + 1.0, 1.0, 0.5]).collect();
        std::fs::write(
            dir.join("sky.hdr"),
            crate::load::radiance::encode(16, 8, &texels),
        )
        .unwrap();
        let scene = |bake: &str| {
            let path = dir.join("s.toml");
            crate::scene_file::parse(&path, &format!("name = \"s\"\n[bake]\n{bake}\n"))
        };
        let plain = scene("environment_map = \"sky.hdr\"").unwrap();
        let m = plain.bake.environment_map.unwrap();
        assert_eq!(
            (m.width, m.height, m.rotation_deg, m.intensity),
            (16, 8, 0.0, 1.0)
        );
        let table =
            scene("environment_map = { file = \"sky.hdr\", rotation = 90.0, intensity = 2.5 }")
                .unwrap();
        let t = table.bake.environment_map.unwrap();
        assert_eq!((t.rotation_deg, t.intensity), (90.0, 2.5));
        // Equal content, different placement: different Debug text (cache keys).
        assert_ne!(format!("{m:?}"), format!("{t:?}"));
        let missing = scene("environment_map = \"nope.hdr\"")
            .unwrap_err()
            .to_string();
        assert!(
            missing.contains("s.toml")
                && missing.contains("environment_map")
                && missing.contains("nope.hdr"),
            "{missing}"
        );
        let bytes = std::fs::read(dir.join("sky.hdr")).unwrap();
        std::fs::write(dir.join("cut.hdr"), &bytes[..bytes.len() - 10]).unwrap();
        let cut = scene("environment_map = \"cut.hdr\"")
            .unwrap_err()
            .to_string();
        assert!(
            cut.contains("cut.hdr") && cut.contains("truncated"),
            "{cut}"
        );
        let bad = scene("environment_map = { file = \"sky.hdr\", intensity = -1.0 }")
            .unwrap_err()
            .to_string();
        assert!(bad.contains("intensity"), "{bad}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
