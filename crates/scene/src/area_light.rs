//! Emissive triangles as area lights drawn per frame.
//!
//! Why: a grid vertex serves surfaces up to a cell away. Where an emitter is
//! close to a surface's tangent plane (the Cornell box's ceiling light and
//! the boxes' fronts), the irradiance from it falls steeply along the normal,
//! and no interpolation of vertices a cell away can return the surface's
//! value. So, like punctual lights, a scene's emitters are evaluated per
//! frame at each shaded point when they are few, flat, compact and plain,
//! and the bake keeps only the light they send after at least one bounce.
//!
//! Per-frame irradiance from one emitter triangle at a point `p` with unit
//! normal `n` (Lambert's polygon formula, exact for a Lambertian emitter
//! of uniform radiance `L` with nothing in between):
//!
//! ```text
//! E = L · ½ |Σ_i θ_i (n · Γ_i)|     over the edges of the triangle clipped to n·(x − p) ≥ 0
//! ```
//!
//! with `u_i` the unit directions from `p` to the clipped polygon's corners,
//! `θ_i` the angle between `u_i` and `u_{i+1}` and `Γ_i` the unit normal of
//! their plane. A one-sided emitter lights only points in front of it (right
//! hand rule, as the path tracer's front faces). Visibility comes from one
//! cube shadow map per light, seen from [`AreaLight::position`], filtered
//! into soft shadows as wide as the penumbra of a disc of the emitter's area
//! ([`AreaLight::radius`]) lying in its plane ([`AreaLight::normal`]); the
//! renderer's `direct.wgsl` (`area_visibility`) has the formulas.
//!
//! The plan is all or nothing: either every emissive triangle is drawn per
//! frame or every one stays baked in full, so a grid file records the
//! choice in one word and the renderer cannot count a triangle twice.
//! `irradiance` here and `area_irradiance` in the renderer's `direct.wgsl`
//! are twins: change both or neither.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use glam::Vec3;

use crate::{Light, Scene};

/// At most this many emissive triangles in all are drawn per frame (each
/// shaded pixel integrates every one).
pub const MAX_TRIANGLES: usize = 16;
/// At most this many area lights (each takes a six-layer cube shadow map).
pub const MAX_LIGHTS: usize = 4;
/// An emitter is flat when every triangle normal is within this cosine of
/// the area-weighted mean normal.
const FLAT_COSINE: f32 = 0.999;
/// An emitter is compact when its bounding sphere's radius is at most this
/// fraction of the scene's (one shadow viewpoint stands for all of it).
const COMPACT_FRACTION: f32 = 0.25;
/// The shadow viewpoint sits this fraction of the emitter's radius in front
/// of a one-sided emitter, so the emitter itself is behind it.
const SHADOW_OFFSET: f32 = 1e-3;

/// Where the direct light of emissive surfaces comes from.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum EmissiveDirect {
    /// Drawn per frame by the renderer when the scene's emitters qualify
    /// (module doc); baked in full otherwise.
    #[default]
    PerFrame,
    /// Baked into the grids in full (the paper's model).
    Baked,
}

impl EmissiveDirect {
    /// Its name in scene files, grid files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            EmissiveDirect::PerFrame => "per-frame",
            EmissiveDirect::Baked => "baked",
        }
    }
}

impl fmt::Display for EmissiveDirect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is neither `per-frame` nor `baked`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown emissive direct light `{0}`: expected per-frame or baked")]
pub struct UnknownEmissiveDirect(pub String);

impl FromStr for EmissiveDirect {
    type Err = UnknownEmissiveDirect;

    fn from_str(s: &str) -> Result<EmissiveDirect, UnknownEmissiveDirect> {
        match s {
            "per-frame" => Ok(EmissiveDirect::PerFrame),
            "baked" => Ok(EmissiveDirect::Baked),
            other => Err(UnknownEmissiveDirect(other.to_string())),
        }
    }
}

/// The emissive triangles of one object and material, drawn as one light.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaLight {
    /// `object/material`.
    pub name: String,
    /// Corners relative to the scene origin (the frame of lights and the tracer).
    pub triangles: Vec<[Vec3; 3]>,
    /// Emitted radiance (linear RGB).
    pub radiance: Vec3,
    /// Emits from both faces (a double-sided material).
    pub two_sided: bool,
    /// The shadow viewpoint: the area-weighted centre, just in front of a
    /// one-sided emitter.
    pub position: Vec3,
    /// Unit normal of its plane (the side a one-sided emitter lights).
    pub normal: Vec3,
}

impl AreaLight {
    /// Irradiance (linear RGB) at `p` with unit normal `n`, unoccluded.
    pub fn irradiance(&self, p: Vec3, n: Vec3) -> Vec3 {
        let sum: f32 = self
            .triangles
            .iter()
            .map(|t| triangle_irradiance(p, n, t, self.two_sided))
            .sum();
        self.radiance * sum
    }

    /// The radius of the disc with this light's area (what sets the width
    /// of its soft shadows).
    pub fn radius(&self) -> f32 {
        let area: f32 = self
            .triangles
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).cross(*c - *a).length())
            .sum();
        (area / std::f32::consts::PI).sqrt()
    }

    /// A point light at [`AreaLight::position`] standing for this light in
    /// shadow planning (its cube of shadow views).
    pub fn shadow_proxy(&self) -> Light {
        Light::point(&self.name, self.position, self.radiance, 1.0)
    }
}

/// What happens to a scene's emissive triangles.
#[derive(Clone, Debug, PartialEq)]
pub enum EmitterPlan {
    /// The scene has none.
    None,
    /// All of them drawn per frame, as these lights; the bake leaves out
    /// what a query point sees of them directly.
    PerFrame(Vec<AreaLight>),
    /// All of them baked in full, for this reason.
    Baked(String),
}

impl EmitterPlan {
    /// The plan for `scene`'s emitters under `setting` (module doc).
    pub fn new(scene: &Scene, setting: EmissiveDirect) -> EmitterPlan {
        let groups = emitter_groups(scene);
        if groups.is_empty() {
            return EmitterPlan::None;
        }
        if setting == EmissiveDirect::Baked {
            return EmitterPlan::Baked("turned off (emissive_direct = \"baked\")".into());
        }
        match per_frame_lights(scene, groups) {
            Ok(lights) => EmitterPlan::PerFrame(lights),
            Err(reason) => EmitterPlan::Baked(reason),
        }
    }

    /// The plan for `scene` under its own `[bake] emissive_direct`.
    pub fn of_scene(scene: &Scene) -> EmitterPlan {
        EmitterPlan::new(scene, scene.bake.emissive_direct.unwrap_or_default())
    }

    /// Whether the emitters' direct light is drawn per frame.
    pub fn is_per_frame(&self) -> bool {
        matches!(self, EmitterPlan::PerFrame(_))
    }

    /// The lights drawn per frame (none unless per frame).
    pub fn lights(&self) -> &[AreaLight] {
        match self {
            EmitterPlan::PerFrame(lights) => lights,
            _ => &[],
        }
    }

    /// What the plan does, e.g. `per frame: 2 triangles in 1 area light`.
    pub fn describe(&self) -> String {
        match self {
            EmitterPlan::None => "no emissive triangles".into(),
            EmitterPlan::PerFrame(lights) => {
                let n: usize = lights.iter().map(|l| l.triangles.len()).sum();
                let s = if lights.len() == 1 { "" } else { "s" };
                format!("per frame: {n} triangles in {} area light{s}", lights.len())
            }
            EmitterPlan::Baked(reason) => format!("baked: {reason}"),
        }
    }
}

/// One emitter before the checks: its triangles' corners and the material.
struct Group {
    name: String,
    material: usize,
    triangles: Vec<[Vec3; 3]>,
}

/// The emissive triangles grouped by (object, material), in scene order.
fn emitter_groups(scene: &Scene) -> Vec<Group> {
    let mut groups: BTreeMap<(usize, usize), Group> = BTreeMap::new();
    for (oi, o) in scene.objects.iter().enumerate() {
        let m = &o.mesh;
        let base = m.origin.as_vec3();
        for (t, &id) in m.triangles.iter().zip(&m.material_ids) {
            let Some(material) = scene.materials.get(id as usize) else {
                continue;
            };
            if !material.is_emissive() {
                continue;
            }
            let corner = |i: u32| base + m.positions.get(i as usize).copied().unwrap_or(Vec3::NAN);
            let group = groups.entry((oi, id as usize)).or_insert_with(|| Group {
                name: format!("{}/{}", o.name, material.name),
                material: id as usize,
                triangles: Vec::new(),
            });
            group
                .triangles
                .push([corner(t[0]), corner(t[1]), corner(t[2])]);
        }
    }
    groups.into_values().collect()
}

/// The groups as area lights, or why they must stay baked.
fn per_frame_lights(scene: &Scene, groups: Vec<Group>) -> Result<Vec<AreaLight>, String> {
    let count: usize = groups.iter().map(|g| g.triangles.len()).sum();
    if count > MAX_TRIANGLES {
        return Err(format!(
            "{count} emissive triangles (at most {MAX_TRIANGLES} are drawn per frame)"
        ));
    }
    if groups.len() > MAX_LIGHTS {
        return Err(format!(
            "{} emitters (at most {MAX_LIGHTS} are drawn per frame)",
            groups.len()
        ));
    }
    let scene_radius = 0.5 * scene.bounds().size().length();
    groups
        .into_iter()
        .map(|g| area_light(scene, g, scene_radius))
        .collect()
}

/// One group as an area light, if it is plain, finite, flat and compact.
fn area_light(scene: &Scene, g: Group, scene_radius: f32) -> Result<AreaLight, String> {
    let material = &scene.materials[g.material];
    if material.emission_texture.is_some() {
        return Err(format!("emitter `{}` has an emission texture", g.name));
    }
    let weighted: Vec<(Vec3, Vec3)> = g
        .triangles
        .iter()
        .map(|[a, b, c]| ((*b - *a).cross(*c - *a), (*a + *b + *c) / 3.0))
        .collect();
    let area_normal: Vec3 = weighted.iter().map(|(n, _)| *n).sum();
    let area = area_normal.length();
    if !(area.is_finite() && area > 0.0) {
        return Err(format!("emitter `{}` has no finite area", g.name));
    }
    let normal = area_normal / area;
    let flat = weighted
        .iter()
        .all(|(n, _)| n.length() == 0.0 || n.normalize().dot(normal) >= FLAT_COSINE);
    if !flat {
        return Err(format!("emitter `{}` is not flat", g.name));
    }
    let centre = weighted.iter().map(|(n, c)| *c * n.length()).sum::<Vec3>() / area;
    let radius = g
        .triangles
        .iter()
        .flatten()
        .map(|p| p.distance(centre))
        .fold(0.0, f32::max);
    if radius > COMPACT_FRACTION * scene_radius {
        return Err(format!(
            "emitter `{}` spans {:.0}% of the scene's radius (at most {:.0}%)",
            g.name,
            100.0 * radius / scene_radius,
            100.0 * COMPACT_FRACTION
        ));
    }
    let offset = if material.double_sided {
        0.0
    } else {
        SHADOW_OFFSET * radius
    };
    Ok(AreaLight {
        name: g.name,
        triangles: g.triangles,
        radiance: material.emission,
        two_sided: material.double_sided,
        position: centre + normal * offset,
        normal,
    })
}

/// Irradiance at `p` (unit normal `n`) from the triangle `tri` emitting unit
/// radiance, unoccluded (module doc). Zero behind a one-sided emitter.
pub fn triangle_irradiance(p: Vec3, n: Vec3, tri: &[Vec3; 3], two_sided: bool) -> f32 {
    let [a, b, c] = tri.map(|v| v - p);
    let facing = (b - a).cross(c - a).dot(-a);
    if !(facing > 0.0 || two_sided && facing < 0.0) {
        return 0.0;
    }
    let (corners, count) = clip_to_hemisphere([a, b, c], n);
    let mut sum = 0.0;
    for i in 0..count {
        let u = corners[i].normalize_or_zero();
        let v = corners[(i + 1) % count].normalize_or_zero();
        let cross = u.cross(v);
        let sin = cross.length();
        let theta = sin.atan2(u.dot(v));
        // θ·Γ = (u × v)·θ/sin θ, with θ/sin θ → 1 as the edge shrinks.
        let ratio = if sin > 1e-7 { theta / sin } else { 1.0 };
        sum += n.dot(cross) * ratio;
    }
    0.5 * sum.abs()
}

/// The triangle clipped to the half-space `n·x ≥ 0` (Sutherland–Hodgman):
/// up to four corners and their count (0 when it lies below).
fn clip_to_hemisphere(tri: [Vec3; 3], n: Vec3) -> ([Vec3; 4], usize) {
    let mut out = [Vec3::ZERO; 4];
    let mut count = 0;
    for i in 0..3 {
        let (cur, next) = (tri[i], tri[(i + 1) % 3]);
        let (dc, dn) = (n.dot(cur), n.dot(next));
        if dc >= 0.0 {
            out[count] = cur;
            count += 1;
        }
        if (dc >= 0.0) != (dn >= 0.0) {
            out[count] = cur + (next - cur) * (dc / (dc - dn));
            count += 1;
        }
    }
    (out, count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Material, Object, shapes::quad};
    use glam::Mat4;
    use std::f32::consts::PI;

    /// A 4 m floor and a `size` m lamp at height 2 facing down (material 1,
    /// emitting), split into `2·n²` triangles.
    fn room(size: f32, n: u32) -> Scene {
        let mut parts = Vec::new();
        let step = size / n as f32;
        for i in 0..n {
            for j in 0..n {
                let mut q = quad("lamp", step, step);
                let x = -0.5 * size + (i as f32 + 0.5) * step;
                let z = -0.5 * size + (j as f32 + 0.5) * step;
                q.transform(
                    Mat4::from_translation(glam::Vec3::new(x, 2.0, z)) * Mat4::from_rotation_x(PI),
                );
                parts.push(q);
            }
        }
        let mut lamp = crate::Mesh::merge("lamp", parts);
        lamp.material_ids.fill(1);
        let glow = Material {
            name: "glow".into(),
            emission: Vec3::ONE,
            ..Material::default()
        };
        Scene {
            objects: vec![Object::new(quad("floor", 4.0, 4.0)), Object::new(lamp)],
            materials: vec![Material::default(), glow],
            ..Scene::default()
        }
    }

    fn reason(scene: &Scene) -> String {
        match EmitterPlan::new(scene, EmissiveDirect::PerFrame) {
            EmitterPlan::Baked(why) => why,
            other => panic!("expected baked, got {other:?}"),
        }
    }

    #[test]
    fn the_plan_draws_few_flat_compact_plain_emitters_and_says_why_not_the_others() {
        let small = room(0.5, 1);
        let EmitterPlan::PerFrame(lights) = EmitterPlan::of_scene(&small) else {
            panic!("a small lamp is drawn per frame");
        };
        assert_eq!(lights.len(), 1);
        assert_eq!(lights[0].triangles.len(), 2);
        assert!(lights[0].position.y < 2.0 && lights[0].position.y > 1.99);
        assert_eq!(
            EmitterPlan::of_scene(&small).describe(),
            "per frame: 2 triangles in 1 area light"
        );
        assert!(reason(&room(0.5, 3)).contains("18 emissive triangles"));
        assert!(reason(&room(3.0, 1)).contains("spans"));
        let mut bent = room(0.5, 2);
        let lamp = &mut bent.objects[1].mesh;
        lamp.positions[0].y += 0.2;
        assert!(reason(&bent).contains("not flat"));
        let mut textured = room(0.5, 1);
        textured.materials[1].emission_texture = Some(0);
        assert!(reason(&textured).contains("emission texture"));
        let mut off = room(0.5, 1);
        off.bake.emissive_direct = Some(EmissiveDirect::Baked);
        assert!(matches!(EmitterPlan::of_scene(&off), EmitterPlan::Baked(_)));
        assert!(EmitterPlan::of_scene(&off).lights().is_empty());
        let mut dark = room(0.5, 1);
        dark.materials[1].emission = Vec3::ZERO;
        assert_eq!(EmitterPlan::of_scene(&dark), EmitterPlan::None);
        let mut nan = room(0.5, 1);
        nan.objects[1].mesh.positions[0].x = f32::NAN;
        assert!(!EmitterPlan::of_scene(&nan).is_per_frame());
    }

    /// A unit-radiance square of side `2s` at height `h` above the origin,
    /// facing down (its corners run clockwise seen from above), as two triangles.
    fn square(s: f32, h: f32) -> [[Vec3; 3]; 2] {
        let q = |x: f32, z: f32| Vec3::new(x, h, z);
        [
            [q(-s, -s), q(s, -s), q(s, s)],
            [q(-s, -s), q(s, s), q(-s, s)],
        ]
    }

    fn square_irradiance(p: Vec3, n: Vec3, s: f32, h: f32) -> f32 {
        square(s, h)
            .iter()
            .map(|t| triangle_irradiance(p, n, t, false))
            .sum()
    }

    #[test]
    fn a_square_overhead_gives_the_form_factor_of_a_square() {
        // Irradiance below the centre of a square of side 2s at height h,
        // unit radiance: π × four corner form factors of an s × s rectangle,
        // 4·x/√(1+x²)·atan(x/√(1+x²)) with x = s/h.
        let (s, h) = (0.5f32, 1.0f32);
        let x = s / h;
        let r = x / (1.0 + x * x).sqrt();
        let exact = 4.0 * r * r.atan();
        let got = square_irradiance(Vec3::ZERO, Vec3::Y, s, h);
        assert!((got - exact).abs() < 1e-5 * exact, "{got} vs {exact}");
        // A huge square approaches the whole hemisphere: π.
        let far = square_irradiance(Vec3::ZERO, Vec3::Y, 1e4, 1.0);
        assert!((far - PI).abs() < 1e-3, "{far}");
    }

    #[test]
    fn the_back_of_a_one_sided_emitter_and_points_behind_the_tangent_plane_get_nothing() {
        let [down, _] = square(0.5, 1.0);
        let up = [down[0], down[2], down[1]];
        let below = Vec3::ZERO;
        let above = Vec3::new(0.0, 2.0, 0.0);
        assert!(triangle_irradiance(below, Vec3::Y, &down, false) > 0.0);
        assert_eq!(triangle_irradiance(below, Vec3::Y, &up, false), 0.0);
        assert!(triangle_irradiance(below, Vec3::Y, &up, true) > 0.0);
        assert_eq!(triangle_irradiance(above, Vec3::NEG_Y, &down, false), 0.0);
        // Facing away from the light: nothing. Facing sideways: the clipped part.
        assert_eq!(triangle_irradiance(below, Vec3::NEG_Y, &down, false), 0.0);
        let side = triangle_irradiance(below, Vec3::X, &down, false);
        let full = triangle_irradiance(below, Vec3::Y, &down, false);
        assert!(side > 0.0 && side < full, "{side} vs {full}");
    }

    #[test]
    fn clipped_irradiance_matches_a_numerical_integral() {
        // A tilted normal sees part of the square below its tangent plane:
        // compare with a midpoint quadrature of cos θ cos θ' / r² over it.
        let (s, h) = (1.0, 0.5);
        let n = Vec3::new(0.8, 0.3, 0.1).normalize();
        let p = Vec3::new(0.2, 0.0, -0.1);
        let k = 400;
        let mut quad = 0.0f64;
        let cell = 2.0 * s / k as f32;
        for i in 0..k {
            for j in 0..k {
                let x = -s + (i as f32 + 0.5) * cell;
                let z = -s + (j as f32 + 0.5) * cell;
                let d = Vec3::new(x, h, z) - p;
                let r2 = d.length_squared();
                let cos_r = n.dot(d).max(0.0) / r2.sqrt();
                let cos_e = (d.y / r2.sqrt()).max(0.0);
                quad += f64::from(cos_r * cos_e / r2 * cell * cell);
            }
        }
        let got = square_irradiance(p, n, s, h);
        assert!(
            (f64::from(got) - quad).abs() < 1e-3 * quad,
            "{got} vs {quad}"
        );
    }
}
