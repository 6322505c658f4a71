//! Importance sampling of an environment map by luminance ([module
//! doc](super)).

use std::f32::consts::TAU;
use std::sync::Arc;

use glam::Vec3;
use ivg_scene::EnvironmentMap;

use crate::sampling::{Distribution, Rng};

/// The luminance weights of a map and their tables (see the
/// [module doc](crate::sampling)).
#[derive(Clone, Debug)]
pub struct EnvironmentSampler {
    map: Arc<EnvironmentMap>,
    rows: Distribution,
    columns: Vec<Option<Distribution>>,
    /// `Σ w` (before the map's intensity).
    total: f64,
    /// Whether next-event estimation samples the map (else it is found by
    /// BSDF sampling only, for comparisons).
    pub importance: bool,
}

/// One direction drawn from the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentSample {
    /// Unit world direction towards the sky.
    pub direction: Vec3,
    /// Radiance arriving from it (× intensity).
    pub radiance: Vec3,
    /// Its solid-angle density.
    pub pdf: f32,
}

fn luminance(t: [f32; 3]) -> f64 {
    f64::from(0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2])
}

impl EnvironmentSampler {
    /// The tables of `map`; `None` when it is black everywhere (or its
    /// intensity is 0): then it contributes nothing and costs nothing.
    pub fn new(map: Arc<EnvironmentMap>) -> Option<EnvironmentSampler> {
        if map.intensity <= 0.0 {
            return None;
        }
        let (w, h) = (map.width as usize, map.height as usize);
        let mut row_weights = Vec::with_capacity(h);
        let mut columns = Vec::with_capacity(h);
        let mut total = 0.0;
        for y in 0..h {
            let omega = row_solid_angle(y, w, h);
            let weights: Vec<f64> = map.texels[y * w..(y + 1) * w]
                .iter()
                .map(|&t| luminance(t) * omega)
                .collect();
            let sum: f64 = weights.iter().sum();
            total += sum;
            row_weights.push(sum);
            columns.push(Distribution::new(&weights));
        }
        let rows = Distribution::new(&row_weights)?;
        Some(EnvironmentSampler {
            map,
            rows,
            columns,
            total,
            importance: true,
        })
    }

    /// The map.
    pub fn map(&self) -> &EnvironmentMap {
        &self.map
    }

    /// Radiance from the unit world direction `dir`.
    pub fn radiance(&self, dir: Vec3) -> Vec3 {
        self.map.radiance(dir)
    }

    /// The solid-angle density of [`EnvironmentSampler::sample`] at `dir`.
    pub(crate) fn pdf(&self, dir: Vec3) -> f32 {
        let (u, v) = self.map.coordinates(dir);
        let (x, y) = self.map.texel(u, v);
        let t = self.map.texels[y as usize * self.map.width as usize + x as usize];
        (luminance(t) / self.total) as f32
    }

    /// A direction drawn with density ∝ luminance (four random numbers).
    pub fn sample(&self, rng: &mut Rng) -> Option<EnvironmentSample> {
        let (w, h) = (self.map.width as usize, self.map.height as usize);
        let y = self.rows.sample(rng.next_f32());
        let x = self.columns.get(y)?.as_ref()?.sample(rng.next_f32());
        let (cos_top, cos_bottom) = row_cosines(y, h);
        let cos_theta = cos_top + (cos_bottom - cos_top) * rng.next_f32();
        let u = (x as f32 + rng.next_f32()) / w as f32;
        // v from cos θ, clamped into the texel against rounding at its edges.
        let v = (cos_theta.clamp(-1.0, 1.0).acos() / std::f32::consts::PI)
            .clamp(y as f32 / h as f32, ((y + 1) as f32 / h as f32).next_down());
        let direction = self.map.direction(u, v);
        let t = self.map.texels[y * w + x];
        let pdf = (luminance(t) / self.total) as f32;
        (pdf > 0.0 && pdf.is_finite()).then(|| EnvironmentSample {
            direction,
            radiance: self.map.texel_radiance(x as u32, y as u32),
            pdf,
        })
    }

    /// Bytes of the tables (the map's texels are the scene's).
    pub fn memory_bytes(&self) -> usize {
        self.rows.memory_bytes()
            + self
                .columns
                .iter()
                .map(|c| c.as_ref().map_or(0, Distribution::memory_bytes))
                .sum::<usize>()
    }

    /// `"W×H map from FILE (importance-sampled)"`, for the effects line.
    pub fn summary(&self) -> String {
        let name = self
            .map
            .source
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        format!(
            "{}×{} map {name} (intensity {}, rotation {}°, {})",
            self.map.width,
            self.map.height,
            self.map.intensity,
            self.map.rotation_deg,
            if self.importance {
                "importance-sampled, MIS"
            } else {
                "BSDF sampling only"
            }
        )
    }
}

/// `(cos θ_y, cos θ_{y+1})` of row `y` of `h`.
fn row_cosines(y: usize, h: usize) -> (f32, f32) {
    let pi = std::f32::consts::PI;
    (
        (pi * y as f32 / h as f32).cos(),
        (pi * (y + 1) as f32 / h as f32).cos(),
    )
}

/// `Ω_y` of one texel of row `y` (f64 for the tables).
fn row_solid_angle(y: usize, w: usize, h: usize) -> f64 {
    let pi = std::f64::consts::PI;
    let (a, b) = (
        (pi * y as f64 / h as f64).cos(),
        (pi * (y + 1) as f64 / h as f64).cos(),
    );
    f64::from(TAU) / w as f64 * (a - b)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::path::Path;

    fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3], rotation: f32) -> Arc<EnvironmentMap> {
        let texels = (0..w * h).map(|i| f(i % w, i / w)).collect();
        Arc::new(EnvironmentMap::new(Path::new("t.hdr"), w, h, texels, rotation, 1.0).unwrap())
    }

    /// The density integrates to 1 over the sphere, matches the drawn
    /// directions' texels (a χ²-style check per texel) and the samples
    /// land in the texel they claim.
    #[test]
    fn samples_follow_the_stated_density() {
        let m = map(16, 8, |x, y| [(x + 1) as f32, (y * y) as f32, 0.5], 30.0);
        let s = EnvironmentSampler::new(m.clone()).unwrap();
        // ∫ p dω by a fine midpoint rule in (u, v).
        let n = 400;
        let mut integral = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                let (u, v) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let d = m.direction(u, v);
                let domega = TAU / n as f32 * std::f32::consts::PI / n as f32
                    * (v * std::f32::consts::PI).sin();
                integral += f64::from(s.pdf(d) * domega);
            }
        }
        assert!((integral - 1.0).abs() < 2e-3, "∫p = {integral}");
        let mut rng = Rng::new(3);
        let draws = 200_000;
        let mut counts = vec![0u32; 16 * 8];
        for _ in 0..draws {
            let e = s.sample(&mut rng).unwrap();
            assert!((s.pdf(e.direction) / e.pdf - 1.0).abs() < 1e-4);
            assert_eq!(e.radiance, s.radiance(e.direction));
            let (u, v) = m.coordinates(e.direction);
            let (x, y) = m.texel(u, v);
            counts[(y * 16 + x) as usize] += 1;
        }
        for y in 0..8usize {
            for x in 0..16usize {
                let p = luminance(m.texels[y * 16 + x]) * row_solid_angle(y, 16, 8) / s.total;
                let expect = p * draws as f64;
                let got = f64::from(counts[y * 16 + x]);
                assert!(
                    (got - expect).abs() <= 5.0 * expect.sqrt() + 1.0,
                    "texel ({x},{y}): {got} vs {expect}"
                );
            }
        }
    }

    #[test]
    fn a_black_map_builds_nothing() {
        assert!(EnvironmentSampler::new(map(4, 2, |_, _| [0.0; 3], 0.0)).is_none());
    }
}
