//! Triangle meshes: the one geometry type every loader produces.
//!
//! Layout: indexed triangles over per-vertex attribute arrays of equal length
//! (`positions[i]`, `normals[i]`, `uvs[i]`, ...), plus one material id per
//! triangle (`material_ids[t]` indexes [`crate::Scene::materials`]). Positions
//! are `f32` relative to [`Mesh::origin`] (`f64`): scans in survey coordinates
//! are recentred on load, because f32 spacing at 1e5 is ~0.008 and BVHs and
//! grids need millimetres. World position = `origin + position` for a loaded
//! file; inside a [`crate::Scene`] `origin` is relative to the scene's own
//! origin (world = `scene.origin + origin + position`), and zero once the
//! scene is loaded ([`crate::Scene::set_origin`] folds it into the positions).
//!
//! Every loader ends with [`Mesh::finish`], the one place that checks indices
//! and coordinates, drops zero-area triangles (a documented repair, reported as
//! a warning) and fills in normals where the file had none.

use std::ops::Range;
use std::path::Path;

use glam::{DVec3, Vec2, Vec3, Vec4};

use crate::error::{Result, SceneError};

/// Axis-aligned bounds. An empty box has `min > max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box, identity for [`Aabb::grow`] and [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// Bounds of a set of points.
    pub fn from_points(points: &[Vec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    /// This box grown to contain `p`.
    pub fn grow(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box containing both.
    pub fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// True when the box contains no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Edge lengths (zero for an empty box).
    pub fn size(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// Centre point.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

/// The entries of `values` at `indices`, in that order.
fn pick<T: Copy>(values: &[T], indices: &[usize]) -> Vec<T> {
    indices.iter().map(|&i| values[i]).collect()
}

/// A named run of consecutive triangles: a glTF primitive, an OBJ group.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshGroup {
    /// Name from the file (or generated).
    pub name: String,
    /// Triangle indices `[start, end)` in [`Mesh::triangles`].
    pub triangles: Range<u32>,
}

/// An indexed triangle mesh in scene units (metres unless a file says otherwise).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Name from the file or scene file.
    pub name: String,
    /// Position of the local origin (non-zero after recentring): world for a
    /// loaded file, relative to [`crate::Scene::origin`] inside a scene.
    pub origin: DVec3,
    /// Vertex positions relative to `origin`.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position (computed when the file has none).
    pub normals: Vec<Vec3>,
    /// Texture coordinates (glTF convention: v down), one per position.
    pub uvs: Option<Vec<Vec2>>,
    /// Tangents with handedness in `w` (glTF convention), one per position.
    pub tangents: Option<Vec<Vec4>>,
    /// Linear RGB vertex colours in [0, 1] (PLY scans often carry them).
    pub colors: Option<Vec<Vec3>>,
    /// Counter-clockwise triangles (front face by the right-hand rule).
    pub triangles: Vec<[u32; 3]>,
    /// Material id per triangle, indexing the scene's material list.
    pub material_ids: Vec<u32>,
    /// Named sub-ranges of `triangles`; they cover it in order.
    pub groups: Vec<MeshGroup>,
}

/// What [`Mesh::finish`] repaired.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Repairs {
    /// Triangles dropped because their area was zero (or two indices equal).
    pub zero_area_triangles: usize,
    /// True when vertex normals were computed from the faces.
    pub computed_normals: bool,
    /// Vertex normals that were zero or not finite and were replaced by face normals.
    pub replaced_normals: usize,
}

impl Repairs {
    /// Human-readable warnings for a loader's report, naming `path`.
    pub fn warnings(&self, path: &Path) -> Vec<String> {
        let mut out = Vec::new();
        if self.zero_area_triangles > 0 {
            out.push(format!(
                "{}: dropped {} zero-area triangle(s)",
                path.display(),
                self.zero_area_triangles
            ));
        }
        if self.replaced_normals > 0 {
            out.push(format!(
                "{}: replaced {} zero or non-finite vertex normal(s) by face normals",
                path.display(),
                self.replaced_normals
            ));
        }
        out
    }
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Bounds of the positions (relative to `origin`).
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }

    /// The three corner positions of triangle `t`.
    pub fn triangle_positions(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Total surface area.
    pub fn surface_area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle_positions(t);
                0.5 * f64::from((b - a).cross(c - a).length())
            })
            .sum()
    }

    /// Bytes of the attribute and index arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.positions.len() * size_of::<Vec3>()
            + self.normals.len() * size_of::<Vec3>()
            + self.uvs.as_ref().map_or(0, |v| v.len() * size_of::<Vec2>())
            + self
                .tangents
                .as_ref()
                .map_or(0, |v| v.len() * size_of::<Vec4>())
            + self
                .colors
                .as_ref()
                .map_or(0, |v| v.len() * size_of::<Vec3>())
            + self.triangles.len() * size_of::<[u32; 3]>()
            + self.material_ids.len() * size_of::<u32>()
    }

    /// Checks a freshly loaded mesh and makes it usable: every index in
    /// range, every coordinate finite, attribute arrays of matching length
    /// (errors, naming `path` and the element); zero-area triangles dropped
    /// and missing or broken normals computed (repairs, returned for the
    /// warning list). Empty `material_ids` means material 0 throughout; empty
    /// `groups` means one group named after the mesh.
    pub fn finish(mut self, path: &Path) -> Result<(Mesh, Repairs)> {
        self.check_coordinates(path, "")?;
        self.check_attributes(path)?;
        self.fill_materials_and_groups(path)?;
        self.check_indices(path)?;
        let mut repairs = Repairs {
            zero_area_triangles: self.drop_zero_area_triangles(),
            ..Repairs::default()
        };
        self.repair_normals(&mut repairs);
        Ok((self, repairs))
    }

    /// Every attribute array present has one entry per vertex; texture
    /// coordinates are finite.
    fn check_attributes(&self, path: &Path) -> Result<()> {
        let n = self.positions.len();
        let check_len = |what: &str, len: usize| {
            if len != n {
                Err(SceneError::parse(
                    path,
                    format!("mesh `{}`", self.name),
                    format!("{len} {what} for {n} vertices"),
                ))
            } else {
                Ok(())
            }
        };
        if !self.normals.is_empty() {
            check_len("normals", self.normals.len())?;
        }
        if let Some(uvs) = &self.uvs {
            check_len("texture coordinates", uvs.len())?;
            if let Some(i) = uvs.iter().position(|uv| !uv.is_finite()) {
                return Err(SceneError::parse(
                    path,
                    format!("vertex {i}"),
                    "texture coordinate is not finite",
                ));
            }
        }
        if let Some(t) = &self.tangents {
            check_len("tangents", t.len())?;
        }
        if let Some(c) = &self.colors {
            check_len("colours", c.len())?;
        }
        Ok(())
    }

    /// Material 0 throughout when `material_ids` is empty (else one id per
    /// triangle), one group named after the mesh when `groups` is empty.
    fn fill_materials_and_groups(&mut self, path: &Path) -> Result<()> {
        if self.material_ids.is_empty() {
            self.material_ids = vec![0; self.triangles.len()];
        } else if self.material_ids.len() != self.triangles.len() {
            return Err(SceneError::parse(
                path,
                format!("mesh `{}`", self.name),
                format!(
                    "{} material ids for {} triangles",
                    self.material_ids.len(),
                    self.triangles.len()
                ),
            ));
        }
        if self.groups.is_empty() {
            self.groups.push(MeshGroup {
                name: self.name.clone(),
                triangles: 0..self.triangles.len() as u32,
            });
        }
        Ok(())
    }

    /// Every vertex index is in range.
    fn check_indices(&self, path: &Path) -> Result<()> {
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(SceneError::parse(
                    path,
                    format!("face {t}"),
                    format!("vertex index {i} out of range (the mesh has {n} vertices)"),
                ));
            }
        }
        Ok(())
    }

    /// Computes missing normals, normalises the given ones and replaces
    /// broken ones (zero, infinite, NaN) by face-weighted normals.
    fn repair_normals(&mut self, repairs: &mut Repairs) {
        let n = self.positions.len();
        if self.normals.is_empty() {
            self.normals = self.face_weighted_normals();
            repairs.computed_normals = true;
        } else {
            let mut face_normals = None;
            for i in 0..n {
                let v = self.normals[i];
                let len = v.length();
                if len.is_finite() && len > 1e-12 {
                    self.normals[i] = v / len;
                } else {
                    let computed = face_normals.get_or_insert_with(|| self.face_weighted_normals());
                    self.normals[i] = computed[i];
                    repairs.replaced_normals += 1;
                }
            }
        }
    }

    /// Removes triangles with repeated indices or zero area, keeping
    /// `material_ids` and `groups` consistent. Returns how many were removed.
    fn drop_zero_area_triangles(&mut self) -> usize {
        let degenerate = |tri: &[u32; 3]| {
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return true;
            }
            let [a, b, c] = tri.map(|i| self.positions[i as usize]);
            (b - a).cross(c - a).length_squared() == 0.0
        };
        let keep: Vec<bool> = self.triangles.iter().map(|t| !degenerate(t)).collect();
        let dropped = keep.iter().filter(|&&k| !k).count();
        if dropped == 0 {
            return 0;
        }
        let mut kept_before = Vec::with_capacity(keep.len() + 1);
        kept_before.push(0u32);
        for &k in &keep {
            let last = kept_before[kept_before.len() - 1];
            kept_before.push(last + u32::from(k));
        }
        let mut t = 0;
        self.triangles.retain(|_| {
            t += 1;
            keep[t - 1]
        });
        let mut t = 0;
        self.material_ids.retain(|_| {
            t += 1;
            keep[t - 1]
        });
        for g in &mut self.groups {
            g.triangles =
                kept_before[g.triangles.start as usize]..kept_before[g.triangles.end as usize];
        }
        dropped
    }

    /// Area-weighted vertex normals; vertices on no triangle get +Y.
    pub fn face_weighted_normals(&self) -> Vec<Vec3> {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for tri in &self.triangles {
            let [a, b, c] = tri.map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a); // length = 2 × area
            for &i in tri {
                acc[i as usize] += n;
            }
        }
        acc.into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
            .collect()
    }

    /// The triangles `triangles` of this mesh as a mesh of their own named
    /// `name`: only the vertices they use, in first-use order, every
    /// attribute and material id kept, the origin kept; one group.
    pub fn subset(&self, name: &str, triangles: &[u32]) -> Mesh {
        let mut remap = vec![u32::MAX; self.positions.len()];
        let mut used: Vec<usize> = Vec::new();
        let mut out_triangles = Vec::with_capacity(triangles.len());
        for &t in triangles {
            let tri = self.triangles[t as usize].map(|i| {
                let slot = &mut remap[i as usize];
                if *slot == u32::MAX {
                    *slot = used.len() as u32;
                    used.push(i as usize);
                }
                *slot
            });
            out_triangles.push(tri);
        }
        Mesh {
            name: name.to_string(),
            origin: self.origin,
            positions: pick(&self.positions, &used),
            normals: pick(&self.normals, &used),
            uvs: self.uvs.as_ref().map(|v| pick(v, &used)),
            tangents: self.tangents.as_ref().map(|v| pick(v, &used)),
            colors: self.colors.as_ref().map(|v| pick(v, &used)),
            material_ids: triangles
                .iter()
                .map(|&t| self.material_ids[t as usize])
                .collect(),
            groups: vec![MeshGroup {
                name: name.to_string(),
                triangles: 0..triangles.len() as u32,
            }],
            triangles: out_triangles,
        }
    }

    /// Concatenates meshes into one (their groups kept, material ids kept),
    /// re-expressing positions relative to the first mesh's origin. Attributes
    /// present in some meshes only are filled (zero UVs, zero tangents, white).
    pub fn merge(name: &str, meshes: Vec<Mesh>) -> Mesh {
        let origin = meshes.first().map_or(DVec3::ZERO, |m| m.origin);
        let any_uvs = meshes.iter().any(|m| m.uvs.is_some());
        let all_tangents = !meshes.is_empty() && meshes.iter().all(|m| m.tangents.is_some());
        let any_colors = meshes.iter().any(|m| m.colors.is_some());
        let mut out = Mesh {
            name: name.to_string(),
            origin,
            uvs: any_uvs.then(Vec::new),
            tangents: all_tangents.then(Vec::new),
            colors: any_colors.then(Vec::new),
            ..Mesh::default()
        };
        for m in meshes {
            let base = out.positions.len() as u32;
            let tri_base = out.triangles.len() as u32;
            let shift = (m.origin - origin).as_vec3();
            let n = m.positions.len();
            out.positions.extend(m.positions.iter().map(|&p| p + shift));
            out.normals.extend_from_slice(&m.normals);
            if let Some(uvs) = &mut out.uvs {
                match &m.uvs {
                    Some(v) => uvs.extend_from_slice(v),
                    None => uvs.extend(std::iter::repeat_n(Vec2::ZERO, n)),
                }
            }
            if let (Some(t), Some(v)) = (&mut out.tangents, &m.tangents) {
                t.extend_from_slice(v);
            }
            if let Some(c) = &mut out.colors {
                match &m.colors {
                    Some(v) => c.extend_from_slice(v),
                    None => c.extend(std::iter::repeat_n(Vec3::ONE, n)),
                }
            }
            out.triangles
                .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
            out.material_ids.extend_from_slice(&m.material_ids);
            out.groups.extend(m.groups.into_iter().map(|g| MeshGroup {
                name: g.name,
                triangles: g.triangles.start + tri_base..g.triangles.end + tri_base,
            }));
        }
        out
    }

    /// Checks every position and the origin against [`MAX_COORDINATE`]
    /// (NaN and infinity included): loaders call it through
    /// [`Mesh::finish`], and whoever transforms a mesh calls it again after,
    /// since a `scale` or `fit_height` can overflow what was finite before.
    /// `context` (e.g. "after placement by `object[2]`") ends the message.
    pub(crate) fn check_coordinates(&self, path: &Path, context: &str) -> Result<()> {
        let bad = |v: f64| !in_range(v);
        let suffix = if context.is_empty() {
            String::new()
        } else {
            format!(" {context}")
        };
        if let Some(i) = self
            .positions
            .iter()
            .position(|p| p.to_array().into_iter().any(|v| bad(f64::from(v))))
        {
            return Err(SceneError::parse(
                path,
                format!("vertex {i}"),
                format!(
                    "coordinate {} is not finite or beyond ±{MAX_COORDINATE:e}{suffix}",
                    self.positions[i]
                ),
            ));
        }
        if self.origin.to_array().into_iter().any(bad) {
            return Err(SceneError::parse(
                path,
                format!("mesh `{}`", self.name),
                format!(
                    "origin {} is not finite or beyond ±{MAX_COORDINATE:e}{suffix}",
                    self.origin
                ),
            ));
        }
        Ok(())
    }

    /// Applies an affine transform given in f64 to the mesh's own frame
    /// (world = `origin + position`): the origin moves by the whole
    /// transform, the f32 positions by its linear part only (computed in
    /// f64), so a translation to survey coordinates loses nothing. Normals,
    /// tangents and winding as in [`Mesh::transform`].
    pub(crate) fn transform_f64(&mut self, m: glam::DMat4) {
        self.origin = m.transform_point3(self.origin);
        let linear = glam::DMat3::from_mat4(m);
        let positions: Vec<Vec3> = self
            .positions
            .iter()
            .map(|p| (linear * p.as_dvec3()).as_vec3())
            .collect();
        self.transform(glam::Mat4::from_mat3(linear.as_mat3()));
        self.positions = positions;
    }

    /// Applies an affine transform (positions, normals by the inverse
    /// transpose, tangents by the linear part). A mirroring transform flips
    /// the winding so that front faces stay front faces.
    pub fn transform(&mut self, m: glam::Mat4) {
        let normal_m = glam::Mat3::from_mat4(m).inverse().transpose();
        let linear = glam::Mat3::from_mat4(m);
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = (normal_m * *n).try_normalize().unwrap_or(Vec3::Y);
        }
        if let Some(ts) = &mut self.tangents {
            for t in ts {
                let xyz = (linear * t.truncate()).try_normalize().unwrap_or(Vec3::X);
                *t = xyz.extend(t.w);
            }
        }
        if linear.determinant() < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }
}

/// The largest coordinate magnitude accepted, in scene units, for positions
/// and mesh origins alike. Beyond it, squared distances and bounding-box
/// arithmetic in f32 (`(1e18)² · 3 < 3.4e38`) could overflow to infinity and
/// the BVH build would see infinite or NaN bounds. Survey coordinates
/// (~10⁷ m) are eleven orders of magnitude below it.
pub const MAX_COORDINATE: f32 = 1.0e18;

/// Whether `|v| ≤` [`MAX_COORDINATE`] (false for NaN).
pub(crate) fn in_range(v: f64) -> bool {
    v.abs() <= f64::from(MAX_COORDINATE)
}

/// Converts f64 positions (as read from a PLY or OBJ) to f32 relative to an
/// origin. The origin is the bounds' centre when the mesh lies far from the
/// world origin relative to its own size (survey coordinates), else zero, so
/// ordinary models keep their authored coordinates.
pub(crate) fn recentre(points: &[DVec3]) -> (Vec<Vec3>, DVec3) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let origin = if points.is_empty() || !lo.is_finite() || !hi.is_finite() {
        DVec3::ZERO
    } else {
        far_origin(lo, hi)
    };
    let local = points.iter().map(|&p| (p - origin).as_vec3()).collect();
    (local, origin)
}

/// The origin to make f64 bounds `lo..hi` relative to: their centre,
/// rounded to whole units so the offset is exact, when the box lies more than
/// 1000 diagonals from zero (f32 keeps ~7 digits: beyond that a scan loses
/// detail finer than 1e-4 of its size); else zero, so ordinary models keep
/// their authored coordinates. Meshes ([`recentre`]) and scenes
/// ([`crate::Scene::choose_origin`]) use the same rule.
pub(crate) fn far_origin(lo: DVec3, hi: DVec3) -> DVec3 {
    let centre = (lo + hi) * 0.5;
    let diagonal = (hi - lo).length().max(1e-9);
    if centre.abs().max_element() > 1000.0 * diagonal {
        centre.round()
    } else {
        DVec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh {
            name: "quad".into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..Mesh::default()
        }
    }

    #[test]
    fn finish_computes_normals_and_defaults() {
        let (m, r) = quad().finish(Path::new("q")).unwrap();
        assert!(r.computed_normals);
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        assert_eq!(m.material_ids, vec![0, 0]);
        assert_eq!(m.groups.len(), 1);
    }

    #[test]
    fn finish_drops_zero_area_and_keeps_groups_consistent() {
        let mut m = quad();
        m.positions.push(Vec3::new(2.0, 0.0, 0.0));
        m.triangles.insert(1, [0, 1, 4]); // collinear: zero area
        m.triangles.push([3, 3, 1]); // repeated index
        m.groups = vec![
            MeshGroup {
                name: "a".into(),
                triangles: 0..2,
            },
            MeshGroup {
                name: "b".into(),
                triangles: 2..4,
            },
        ];
        let (m, r) = m.finish(Path::new("q")).unwrap();
        assert_eq!(r.zero_area_triangles, 2);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.groups[0].triangles, 0..1);
        assert_eq!(m.groups[1].triangles, 1..2);
        assert_eq!(r.warnings(Path::new("q.ply")).len(), 1);
    }

    #[test]
    fn finish_rejects_out_of_range_and_nan() {
        let mut m = quad();
        m.triangles.push([0, 1, 9]);
        let e = m.finish(Path::new("bad.ply")).unwrap_err().to_string();
        assert!(
            e.contains("bad.ply") && e.contains("face 2") && e.contains("9"),
            "{e}"
        );
        let mut m = quad();
        m.positions[2].y = f32::NAN;
        let e = m.finish(Path::new("nan.ply")).unwrap_err().to_string();
        assert!(e.contains("vertex 2") && e.contains("not finite"), "{e}");
    }

    #[test]
    fn recentre_only_far_meshes() {
        let near = [DVec3::new(-1.0, 0.0, 0.0), DVec3::new(1.0, 2.0, 3.0)];
        assert_eq!(recentre(&near).1, DVec3::ZERO);
        let far = [
            DVec3::new(500_000.25, 4_000_000.5, 10.0),
            DVec3::new(500_001.25, 4_000_001.5, 11.0),
        ];
        let (local, origin) = recentre(&far);
        assert_eq!(origin, DVec3::new(500_001.0, 4_000_001.0, 11.0));
        // Millimetre detail survives only because of the recentring.
        assert!((local[1] - local[0] - Vec3::ONE).abs().max_element() < 1e-6);
    }

    #[test]
    fn merge_offsets_indices_and_groups() {
        let a = quad().finish(Path::new("a")).unwrap().0;
        let mut b = quad().finish(Path::new("b")).unwrap().0;
        b.material_ids = vec![1, 1];
        b.origin = DVec3::new(10.0, 0.0, 0.0);
        let m = Mesh::merge("ab", vec![a, b]);
        assert_eq!(m.triangle_count(), 4);
        assert_eq!(m.triangles[2], [4, 5, 6]);
        assert_eq!(m.material_ids, vec![0, 0, 1, 1]);
        assert_eq!(m.groups[1].triangles, 2..4);
        assert_eq!(m.positions[4], Vec3::new(10.0, 0.0, 0.0));
    }

    #[test]
    fn mirror_transform_keeps_front_faces() {
        let (mut m, _) = quad().finish(Path::new("q")).unwrap();
        m.transform(glam::Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
        let [a, b, c] = m.triangle_positions(0);
        let face = (b - a).cross(c - a).normalize();
        assert!((face - m.normals[0]).length() < 1e-6);
    }
}
