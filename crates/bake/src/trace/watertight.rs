//! Woop, Benthin & Wald's watertight ray/triangle test on a slot's SIMD
//! rows, the tie width between coincident hits, and the touching rule for
//! query points on a surface (the [module doc](super) gives the rules).

use glam::{Vec2, Vec3, Vec3A, Vec3Swizzles};

use super::slot::Slot;

/// Per-ray constants of the watertight test: the axis permutation that makes
/// the largest direction component `z` and the shear that maps the ray onto
/// the `+z` axis.
///
/// The test runs on a [`Slot`]'s coordinate rows, one corner per SIMD lane:
/// every lane operation is the scalar operation of the paper's test on that
/// corner, in the same order, so results are bit-identical to the scalar
/// form.
pub(super) struct WatertightRay {
    org: Vec3,
    dir: Vec3,
    k: [usize; 3],
    shear: Vec3,
    /// `org[i]` in every lane, per coordinate.
    org_rows: [Vec3A; 3],
    /// Whether a hit at exactly `t = 0` counts. A grid vertex lying exactly
    /// on a surface (a margin-0 grid's vertex on a wall) belongs to the
    /// surface's front side: rays into the surface see its front face at
    /// `t = 0`, rays leaving it pass its back face, which the caller drops.
    /// Without this the rays into the wall would leak through it unseen.
    pub(super) touch: bool,
}

impl WatertightRay {
    pub(super) fn new(org: Vec3, dir: Vec3) -> WatertightRay {
        // The two axes after `kz` in cyclic order (a table and array
        // indexing: this runs once per ray).
        const NEXT: [[usize; 2]; 3] = [[1, 2], [2, 0], [0, 1]];
        let a = dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let d = dir.to_array();
        let dz = d[kz];
        let [mut kx, mut ky] = NEXT[kz];
        if dz < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay {
            org,
            dir,
            k: [kx, ky, kz],
            shear: Vec3::new(d[kx] / dz, d[ky] / dz, 1.0 / dz),
            org_rows: [0, 1, 2].map(|i| Vec3A::splat(org[i])),
            touch: false,
        }
    }

    /// Corner `c` of `slot` relative to the origin (rare paths only).
    fn relative_corner(&self, slot: &Slot, c: usize) -> Vec3 {
        let r = |i: usize| (slot.row(i) - self.org_rows[i])[c];
        Vec3::new(r(0), r(1), r(2))
    }

    /// Distance in `(0, tmax]` and barycentrics of corners 1 and 2, if hit.
    ///
    /// Lanes: `x = (ax, bx, cx)` and `y = (ay, by, cy)` are the sheared
    /// corners, `e = x.zxy·y.yzx − y.zxy·x.yzx = (u, v, w)` the edge
    /// functions, `z = (az, bz, cz)` the scaled depths.
    #[inline(always)]
    pub(super) fn intersect(&self, slot: &Slot, tmax: f32) -> Option<(f32, Vec2)> {
        let [kx, ky, kz] = self.k;
        let rx = slot.row(kx) - self.org_rows[kx];
        let ry = slot.row(ky) - self.org_rows[ky];
        let rz = slot.row(kz) - self.org_rows[kz];
        let x = rx - rz * self.shear.x;
        let y = ry - rz * self.shear.y;
        let mut e = x.zxy() * y.yzx() - y.zxy() * x.yzx();
        if e.cmpeq(Vec3A::ZERO).any() {
            let d = |p: f32, q: f32, r: f32, s: f32| {
                (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(s)) as f32
            };
            e = Vec3A::new(
                d(x.z, y.y, y.z, x.y),
                d(x.x, y.z, y.x, x.z),
                d(x.y, y.x, y.y, x.x),
            );
        }
        if e.cmplt(Vec3A::ZERO).any() && e.cmpgt(Vec3A::ZERO).any() {
            return None;
        }
        let (u, vv, w) = (e.x, e.y, e.z);
        let det = u + vv + w;
        if det == 0.0 {
            return None;
        }
        let p = e * (rz * self.shear.z);
        let t_scaled = p.x + p.y + p.z;
        if self.touch && self.near_plane(t_scaled / det) {
            let [a, b, c] = [0, 1, 2].map(|c| self.relative_corner(slot, c));
            if let Some(hit) = self.touching(&a, &b, &c, tmax) {
                return hit.map(|t| (t, Vec2::new(vv / det, w / det)));
            }
        }
        self.finish(
            [det, t_scaled, vv, w],
            tmax,
            || rx.abs().max(ry.abs()).max(rz.abs()).max_element(),
            || [0, 1, 2].map(|c| self.relative_corner(slot, c)),
        )
    }

    /// The end of the watertight test, shared by the SIMD form and its
    /// scalar twin: from the determinant, the scaled distance and the edge
    /// functions `[det, t_scaled, v, w]`, the sign test against
    /// `(0, tmax]·det`, then the f64 recomputation of a near hit from the
    /// plane of `corners()` (relative to the origin; `reach()` their largest
    /// coordinate magnitude). Both closures run only when needed.
    #[inline(always)]
    fn finish(
        &self,
        [det, t_scaled, vv, w]: [f32; 4],
        tmax: f32,
        reach: impl FnOnce() -> f32,
        corners: impl FnOnce() -> [Vec3; 3],
    ) -> Option<(f32, Vec2)> {
        let inside = if det > 0.0 {
            t_scaled > 0.0 && t_scaled <= tmax * det
        } else {
            t_scaled < 0.0 && t_scaled >= tmax * det
        };
        if !inside {
            return None;
        }
        let inv = 1.0 / det;
        let mut t = t_scaled * inv;
        // The f32 distance carries an error of a few ulps of the corners'
        // offsets from the origin: for a hit much nearer than the triangle is
        // large (leaving a huge floor), recompute it in f64 from the plane
        // equation. Only the distance changes; the watertight inside/outside
        // decision above stands.
        if t < 1e-3 * reach() {
            let [a, b, c] = corners().map(|c| c.as_dvec3());
            let n = (b - a).cross(c - a);
            let dn = n.dot(self.dir.as_dvec3());
            if dn == 0.0 {
                return None;
            }
            let t64 = n.dot(a) / dn;
            if t64.is_nan() || t64 <= 0.0 || t64 > f64::from(tmax) {
                return None;
            }
            t = t64 as f32;
        }
        if t.is_nan() || t <= 0.0 {
            return None;
        }
        Some((t, Vec2::new(vv * inv, w * inv)))
    }

    /// The tie width at the origin, the band of [`WatertightRay::touching`].
    #[inline]
    fn touch_band(&self) -> f32 {
        tie_width(0.0, self.org.abs().max_element())
    }

    /// Whether the f32 distance `t_approx` is near enough to zero for
    /// [`WatertightRay::touching`] to decide (clear hits and misses skip its
    /// f64 work and the corners it needs).
    #[inline]
    fn near_plane(&self, t_approx: f32) -> bool {
        !(t_approx.is_nan() || t_approx.abs() > 4.0 * self.touch_band())
    }

    /// For a query from a free point ([`WatertightRay::touch`]) whose ray
    /// passes inside the triangle's edges: decides the case of an origin
    /// lying on the triangle's plane, within the tie width `w`
    /// ([`tie_width`] at `t = 0`), from the plane distance `t64` in f64,
    /// where f32 rounding alone would decide at random:
    ///
    /// - `|t64| ≤ w`, front face: hit at `max(t64, 0)`;
    /// - `0 < t64 ≤ w`, back face: hit at `t64` (a vertex just behind a
    ///   surface sees its back, and is flagged);
    /// - `t64 ≤ 0`, back face, or `t64 < −w`: no hit.
    ///
    /// `None` leaves `t64 > w` to the usual test. Called only where
    /// [`WatertightRay::near_plane`] holds.
    #[inline]
    fn touching(&self, a: &Vec3, b: &Vec3, c: &Vec3, tmax: f32) -> Option<Option<f32>> {
        let band = self.touch_band();
        let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        let n = (b - a).cross(c - a);
        let dn = n.dot(self.dir.as_dvec3());
        if dn == 0.0 {
            return Some(None);
        }
        let t64 = n.dot(a) / dn;
        let band = f64::from(band);
        if t64.is_nan() || t64 > band {
            return None;
        }
        let front = dn < 0.0;
        let hit = (t64 >= -band && (front || t64 > 0.0)).then_some(t64.max(0.0) as f32);
        Some(hit.filter(|&t| t <= tmax))
    }
}

/// The width of a distance tie in [`Tracer::closest_hit_from`]: two hits
/// whose distances differ by at most `w = 2⁻¹⁶ · max(t, |origin|∞, 2⁻¹⁰)`
/// (scene units) are the same surface as far as f32 can tell. That is the case of
/// coincident, coplanar, opposite-facing triangles (a scan's second skin
/// lying in a ceiling, a room exported with both sides of each wall): their
/// f32 distances differ only by rounding, a few ulps of the corners'
/// coordinates relative to the origin. Tie rule: **the face that faces the
/// ray wins**, so light arriving from the front is never blocked by the
/// back side of its own twin, whichever of the two the BVH happens to visit
/// first; between two faces of the same facing the nearer wins.
///
/// `2⁻¹⁶` relative is 128 ulps of f32: above the rounding of the two
/// distances (a few ulps of `t` and of the origin's coordinates), and half
/// of Wächter–Binder's 256-ulp ray offset, so the band is no wider than the
/// offset that already treats nearer surfaces as the one a ray leaves.
pub(super) fn tie_width(t: f32, reach: f32) -> f32 {
    const TIE: f32 = 1.0 / 65536.0;
    TIE * t.max(reach).max(1.0 / 1024.0)
}
#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::trace::canonical;

    impl WatertightRay {
        /// The scalar test the SIMD one must match bit for bit (the form of
        /// the paper, one corner at a time).
        fn intersect_scalar(&self, v: &[Vec3; 3], tmax: f32) -> Option<(f32, Vec2)> {
            let [kx, ky, kz] = self.k;
            let (sx, sy, sz) = (self.shear.x, self.shear.y, self.shear.z);
            let a = v[0] - self.org;
            let b = v[1] - self.org;
            let c = v[2] - self.org;
            let ax = a[kx] - sx * a[kz];
            let ay = a[ky] - sy * a[kz];
            let bx = b[kx] - sx * b[kz];
            let by = b[ky] - sy * b[kz];
            let cx = c[kx] - sx * c[kz];
            let cy = c[ky] - sy * c[kz];
            let mut u = cx * by - cy * bx;
            let mut vv = ax * cy - ay * cx;
            let mut w = bx * ay - by * ax;
            if u == 0.0 || vv == 0.0 || w == 0.0 {
                let d = |p: f32, q: f32, r: f32, s: f32| {
                    (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(s)) as f32
                };
                u = d(cx, by, cy, bx);
                vv = d(ax, cy, ay, cx);
                w = d(bx, ay, by, ax);
            }
            if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
                return None;
            }
            let det = u + vv + w;
            if det == 0.0 {
                return None;
            }
            let az = sz * a[kz];
            let bz = sz * b[kz];
            let cz = sz * c[kz];
            let t_scaled = u * az + vv * bz + w * cz;
            if self.touch
                && self.near_plane(t_scaled / det)
                && let Some(hit) = self.touching(&a, &b, &c, tmax)
            {
                return hit.map(|t| (t, Vec2::new(vv / det, w / det)));
            }
            self.finish(
                [det, t_scaled, vv, w],
                tmax,
                || a.abs().max(b.abs()).max(c.abs()).max_element(),
                || [a, b, c],
            )
        }
    }

    /// Bit-equality of two results (`-0.0` and `+0.0` are told apart).
    fn same(a: Option<(f32, Vec2)>, b: Option<(f32, Vec2)>) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some((t, p)), Some((u, q))) => {
                t.to_bits() == u.to_bits()
                    && p.x.to_bits() == q.x.to_bits()
                    && p.y.to_bits() == q.y.to_bits()
            }
            _ => false,
        }
    }

    #[test]
    fn simd_test_matches_the_scalar_form_bit_for_bit() {
        // Random triangles and rays, grid-snapped so that shared edges,
        // corners on the ray and origins on the plane (the f64 and touching
        // paths) all occur, from free points and from surfaces.
        let mut rng = crate::sampling::Rng::new(21);
        let mut snap = |scale: f32| (rng.next_f32() * 8.0).floor() * scale - 2.0 * scale;
        let (mut hits, mut misses) = (0, 0);
        for i in 0..200_000 {
            let scale = [0.25, 1.0, 1000.0][i % 3];
            let v: [Vec3; 3] =
                std::array::from_fn(|_| Vec3::new(snap(scale), snap(scale), snap(scale)));
            let o = Vec3::new(snap(scale), snap(scale), snap(scale)) * 0.5;
            let target = v[0] * 0.25
                + v[1] * 0.25
                + v[2] * 0.5
                + Vec3::new(snap(1.0), snap(1.0), snap(1.0)) * 0.01;
            let Some(d) = (target - o).try_normalize() else {
                continue;
            };
            let mut wt = WatertightRay::new(o, canonical(d));
            wt.touch = i % 2 == 0;
            for tmax in [f32::INFINITY, 0.5 * scale] {
                let simd = wt.intersect(&Slot::new(v, 0), tmax);
                let scalar = wt.intersect_scalar(&v, tmax);
                assert!(same(simd, scalar), "{v:?} {o} {d}: {simd:?} vs {scalar:?}");
                if simd.is_some() {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
            assert_eq!(
                Slot::new(v, 0).faces(d),
                d.dot((v[1] - v[0]).cross(v[2] - v[0])) < 0.0
            );
            assert_eq!(Slot::new(v, 0).corners(), v);
        }
        assert!(
            hits > 10_000 && misses > 10_000,
            "{hits} hits, {misses} misses"
        );
    }
}
