// Reads the site's meshes: binary glTF 2.0 with EXT_meshopt_compression and
// KHR_mesh_quantization (crates/publish/src/glb.rs writes them), decoded
// with meshoptimizer's decoder and dequantised into the renderer's vertex
// layout: 8 floats a vertex (position, normal, uv), tangents 4 floats,
// colours 3 floats, u32 indices with the primitives one after another.

import { MeshoptDecoder } from "./meshopt_decoder.mjs";

/**
 * @typedef {object} DecodedMesh
 * @property {Float32Array} vertices   8 floats a vertex (GpuVertex)
 * @property {Float32Array | null} tangents  4 floats a vertex
 * @property {Float32Array | null} colors    3 floats a vertex
 * @property {Uint32Array} indices
 * @property {{material: number, first: number, count: number}[]} primitives
 * @property {number} vertexCount
 */

/** Parses and decodes one GLB file; errors name `name`.
 * @param {ArrayBuffer} buffer @param {string} name @returns {Promise<DecodedMesh>} */
export async function decodeGlb(buffer, name) {
  const fail = (/** @type {string} */ m) => new Error(`${name}: ${m}`);
  if (buffer.byteLength < 20) throw fail("too short for a GLB file");
  const head = new DataView(buffer);
  if (head.getUint32(0, true) !== 0x46546c67) throw fail("not a GLB file (no glTF magic)");
  const jsonLength = head.getUint32(12, true);
  if (head.getUint32(16, true) !== 0x4e4f534a || 20 + jsonLength > buffer.byteLength) {
    throw fail("no JSON chunk");
  }
  /** @type {any} */
  let doc;
  try {
    doc = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 20, jsonLength)));
  } catch (e) {
    throw fail(`its JSON chunk does not parse: ${e}`);
  }
  const binStart = 20 + jsonLength + 8;
  if (binStart > buffer.byteLength) throw fail("no BIN chunk");
  const bin = new Uint8Array(buffer, binStart, head.getUint32(20 + jsonLength, true));
  await MeshoptDecoder.ready;
  /** @type {Map<number, Uint8Array>} */
  const views = new Map();
  const view = (/** @type {number} */ i) => {
    const cached = views.get(i);
    if (cached) return cached;
    const v = doc.bufferViews?.[i];
    const ext = v?.extensions?.EXT_meshopt_compression;
    if (!ext) throw fail(`buffer view ${i} is not meshopt-compressed`);
    if (ext.byteOffset + ext.byteLength > bin.byteLength) throw fail(`buffer view ${i} lies past the BIN chunk`);
    const out = new Uint8Array(ext.count * ext.byteStride);
    const source = bin.subarray(ext.byteOffset, ext.byteOffset + ext.byteLength);
    try {
      MeshoptDecoder.decodeGltfBuffer(out, ext.count, ext.byteStride, source, ext.mode, ext.filter ?? "NONE");
    } catch (e) {
      throw fail(`buffer view ${i} does not decode: ${e}`);
    }
    views.set(i, out);
    return out;
  };
  const mesh = doc.meshes?.[0];
  const node = doc.nodes?.[0];
  if (!mesh || !node) throw fail("no mesh");
  const prims = mesh.primitives;
  const attributes = prims[0].attributes;
  const accessor = (/** @type {number} */ i) => {
    const a = doc.accessors?.[i];
    if (!a) throw fail(`accessor ${i} is missing`);
    return a;
  };
  const pos = accessor(attributes.POSITION);
  const n = pos.count;
  const f = Math.fround;
  const t = /** @type {number[]} */ (node.translation).map(f);
  const s = /** @type {number[]} */ (node.scale).map(f);
  const q = new Uint16Array(view(pos.bufferView).buffer);
  const normals = new Int16Array(view(accessor(attributes.NORMAL).bufferView).buffer);
  const uv = attributes.TEXCOORD_0 !== undefined ? new Float32Array(view(accessor(attributes.TEXCOORD_0).bufferView).buffer) : null;
  const vertices = new Float32Array(8 * n);
  const snorm = (/** @type {number} */ x) => Math.max(f(x / 32767), -1);
  for (let v = 0; v < n; v++) {
    for (let k = 0; k < 3; k++) {
      vertices[8 * v + k] = f(f(q[4 * v + k] * s[k]) + t[k]);
      vertices[8 * v + 3 + k] = snorm(normals[4 * v + k]);
    }
    if (uv) {
      vertices[8 * v + 6] = uv[2 * v];
      vertices[8 * v + 7] = uv[2 * v + 1];
    }
  }
  let tangents = null;
  if (attributes.TANGENT !== undefined) {
    const raw = new Int16Array(view(accessor(attributes.TANGENT).bufferView).buffer);
    tangents = new Float32Array(4 * n);
    for (let i = 0; i < 4 * n; i++) tangents[i] = snorm(raw[i]);
  }
  let colors = null;
  if (attributes.COLOR_0 !== undefined) {
    const raw = new Uint16Array(view(accessor(attributes.COLOR_0).bufferView).buffer);
    colors = new Float32Array(3 * n);
    for (let v = 0; v < n; v++) for (let k = 0; k < 3; k++) colors[3 * v + k] = f(raw[4 * v + k] / 65535);
  }
  let total = 0;
  for (const p of prims) total += accessor(p.indices).count;
  const indices = new Uint32Array(total);
  const primitives = [];
  let first = 0;
  for (const p of prims) {
    const a = accessor(p.indices);
    const data = new Uint32Array(view(a.bufferView).buffer, a.byteOffset ?? 0, a.count);
    for (const i of data) if (i >= n) throw fail(`index ${i} out of range (${n} vertices)`);
    indices.set(data, first);
    primitives.push({ material: p.material, first, count: a.count });
    first += a.count;
  }
  return { vertices, tangents, colors, indices, primitives, vertexCount: n };
}
