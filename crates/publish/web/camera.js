// Cameras as the renderer has them (ivg_scene::Camera): a position, a
// rotation quaternion (camera space looks down −Z), a vertical field of
// view and near/far planes; the projection of ivg_render::direct::
// camera_view_proj (right-handed, depth in [0, 1], infinite far plane when
// the camera has none); orbit, pan and zoom about a target; and the tween
// between two cameras that tour steps use.

/** @typedef {[number, number, number]} Vec3 */
/** @typedef {[number, number, number, number]} Quat */
/**
 * @typedef {object} Camera
 * @property {Vec3} position
 * @property {Quat} rotation  x, y, z, w
 * @property {number} yfov    radians
 * @property {number} near
 * @property {number | null} far
 * @property {Vec3} target    what orbiting turns about
 */

/** @param {Vec3} a @param {Vec3} b @returns {Vec3} */
export const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
/** @param {Vec3} a @param {Vec3} b @returns {Vec3} */
export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
/** @param {Vec3} a @param {number} s @returns {Vec3} */
export const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
/** @param {Vec3} a @param {Vec3} b */
export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
/** @param {Vec3} a @param {Vec3} b @returns {Vec3} */
export const cross = (a, b) => [
  a[1] * b[2] - a[2] * b[1],
  a[2] * b[0] - a[0] * b[2],
  a[0] * b[1] - a[1] * b[0],
];
/** @param {Vec3} a */
export const length = (a) => Math.hypot(a[0], a[1], a[2]);
/** @param {Vec3} a @returns {Vec3} */
export const normalize = (a) => scale(a, 1 / (length(a) || 1));

/** Rotates `v` by the unit quaternion `q`.
 * @param {Quat} q @param {Vec3} v @returns {Vec3} */
export function rotate(q, v) {
  const u = /** @type {Vec3} */ ([q[0], q[1], q[2]]);
  const t = scale(cross(u, v), 2);
  return add(add(v, scale(t, q[3])), cross(u, t));
}

/** The rotation whose columns are right, up and back (Camera::look_at).
 * @param {Vec3} eye @param {Vec3} target @param {Vec3} upHint @returns {Quat} */
export function lookAtRotation(eye, target, upHint) {
  let forward = normalize(sub(target, eye));
  if (length(sub(target, eye)) === 0) forward = [0, 0, -1];
  let up = upHint;
  if (dot(cross(forward, up), cross(forward, up)) < 1e-12) {
    up = Math.abs(forward[1]) < 0.9 ? [0, 1, 0] : [0, 0, 1];
  }
  const right = normalize(cross(forward, up));
  const trueUp = cross(right, forward);
  const back = scale(forward, -1);
  return quatFromColumns(right, trueUp, back);
}

/** @param {Vec3} x @param {Vec3} y @param {Vec3} z @returns {Quat} */
function quatFromColumns(x, y, z) {
  // glam's Quat::from_mat3 (Shepperd's method).
  const [m00, m10, m20] = x;
  const [m01, m11, m21] = y;
  const [m02, m12, m22] = z;
  if (m22 <= 0) {
    const d = m11 - m00;
    const t = 1 - m22;
    if (d <= 0) {
      const f = t - d;
      const inv = 0.5 / Math.sqrt(f);
      return [f * inv, (m01 + m10) * inv, (m20 + m02) * inv, (m12 - m21) * inv];
    }
    const f = t + d;
    const inv = 0.5 / Math.sqrt(f);
    return [(m01 + m10) * inv, f * inv, (m12 + m21) * inv, (m20 - m02) * inv];
  }
  const s = m11 + m00;
  const t = 1 + m22;
  if (s <= 0) {
    const f = t - s;
    const inv = 0.5 / Math.sqrt(f);
    return [(m20 + m02) * inv, (m12 + m21) * inv, f * inv, (m01 - m10) * inv];
  }
  const f = t + s;
  const inv = 0.5 / Math.sqrt(f);
  return [(m12 - m21) * inv, (m20 - m02) * inv, (m01 - m10) * inv, f * inv];
}

/** Column-major 4×4 product `a · b`.
 * @param {Float64Array | number[]} a @param {Float64Array | number[]} b */
export function mul(a, b) {
  const out = new Float64Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
  }
  return out;
}

/** World to clip for a target of `aspect` (camera_view_proj).
 * @param {Camera} c @param {number} aspect */
export function viewProj(c, aspect) {
  const near = Math.max(c.near, 1e-5);
  const h = Math.cos(0.5 * c.yfov) / Math.sin(0.5 * c.yfov);
  const xx = h / aspect;
  let zz = -1;
  let tz = -near;
  if (c.far !== null && c.far > near) {
    const inv = 1 / (c.far - near);
    zz = -c.far * inv;
    tz = -near * c.far * inv;
  }
  const proj = [xx, 0, 0, 0, 0, h, 0, 0, 0, 0, zz, -1, 0, 0, tz, 0];
  // view = (T(position) · R)⁻¹ = Rᵀ · T(−position)
  const [qx, qy, qz, qw] = c.rotation;
  const r = [
    1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy),
    2 * (qx * qy - qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz + qw * qx),
    2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy),
  ];
  // r holds the rotation's columns; the view's upper 3×3 is its transpose.
  const view = new Float64Array(16);
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) view[j * 4 + i] = r[i * 3 + j];
  const p = c.position;
  for (let i = 0; i < 3; i++) {
    view[12 + i] = -(view[i] * p[0] + view[4 + i] * p[1] + view[8 + i] * p[2]);
  }
  view[15] = 1;
  return mul(proj, view);
}

/** Projects the world point `p` to pixel coordinates of a `w × h` canvas;
 * `null` behind the camera.
 * @param {Float64Array} m @param {Vec3} p @param {number} w @param {number} h
 * @returns {{x: number, y: number, depth: number} | null} */
export function project(m, p, w, h) {
  const x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
  const y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
  const z = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
  const wc = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
  if (wc <= 0) return null;
  return { x: (0.5 + 0.5 * (x / wc)) * w, y: (0.5 - 0.5 * (y / wc)) * h, depth: z / wc };
}

/** @param {Quat} a @param {Quat} b @param {number} t @returns {Quat} */
export function slerp(a, b, t) {
  let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  const bb = d < 0 ? /** @type {Quat} */ (b.map((x) => -x)) : b;
  d = Math.abs(d);
  if (d > 0.9995) {
    const q = a.map((x, i) => x + (bb[i] - x) * t);
    const n = Math.hypot(...q);
    return /** @type {Quat} */ (q.map((x) => x / n));
  }
  const theta = Math.acos(d);
  const s = Math.sin(theta);
  const wa = Math.sin((1 - t) * theta) / s;
  const wb = Math.sin(t * theta) / s;
  return /** @type {Quat} */ (a.map((x, i) => wa * x + wb * bb[i]));
}

/** The camera a fraction `t` of the way from `a` to `b` (eased).
 * @param {Camera} a @param {Camera} b @param {number} t @returns {Camera} */
export function tween(a, b, t) {
  const s = t * t * (3 - 2 * t);
  const mix = (/** @type {number} */ x, /** @type {number} */ y) => x + (y - x) * s;
  return {
    position: [mix(a.position[0], b.position[0]), mix(a.position[1], b.position[1]), mix(a.position[2], b.position[2])],
    rotation: slerp(a.rotation, b.rotation, s),
    yfov: mix(a.yfov, b.yfov),
    near: Math.min(a.near, b.near),
    far: a.far !== null && b.far !== null ? Math.max(a.far, b.far) : null,
    target: [mix(a.target[0], b.target[0]), mix(a.target[1], b.target[1]), mix(a.target[2], b.target[2])],
  };
}

/** Orbits `c` about its target by `yaw` and `pitch` radians (about world
 * +Y and the camera's right axis), keeping the distance.
 * @param {Camera} c @param {number} yaw @param {number} pitch @returns {Camera} */
export function orbit(c, yaw, pitch) {
  const offset = sub(c.position, c.target);
  const r = length(offset);
  let az = Math.atan2(offset[0], offset[2]) - yaw;
  let el = Math.asin(Math.max(-1, Math.min(1, offset[1] / (r || 1)))) + pitch;
  el = Math.max(-1.5, Math.min(1.5, el));
  const position = add(c.target, scale([Math.cos(el) * Math.sin(az), Math.sin(el), Math.cos(el) * Math.cos(az)], r));
  return { ...c, position, rotation: lookAtRotation(position, c.target, [0, 1, 0]) };
}

/** Moves `c` and its target along the view plane by `dx`, `dy` (fractions
 * of the view height at the target's distance).
 * @param {Camera} c @param {number} dx @param {number} dy @returns {Camera} */
export function pan(c, dx, dy) {
  const d = length(sub(c.target, c.position)) * 2 * Math.tan(0.5 * c.yfov);
  const move = add(scale(rotate(c.rotation, [1, 0, 0]), -dx * d), scale(rotate(c.rotation, [0, 1, 0]), dy * d));
  return { ...c, position: add(c.position, move), target: add(c.target, move) };
}

/** Moves `c` towards its target by a factor `f` of the distance (f > 1 away).
 * @param {Camera} c @param {number} f @returns {Camera} */
export function zoom(c, f) {
  const offset = sub(c.position, c.target);
  const r = Math.max(length(offset) * f, 1e-3);
  return { ...c, position: add(c.target, scale(normalize(offset), r)) };
}
