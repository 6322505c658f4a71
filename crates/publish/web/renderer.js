// The desktop renderer's frame in WebGPU: the same WGSL modules (fetched
// verbatim from shaders/), the bind-group layouts, pipelines and struct
// offsets of layout.json, and the static data Rust packed into
// scene-gpu.json. A frame is the shadow pass (once, when the lights cast
// shadows), the direct pass into an rgba16float target, the automatic
// exposure measurement (when the tour asks for it) and the tone-map pass
// into the canvas (ivg_render's Renderer::render, without its optional
// depth pre-pass).

import { viewProj } from "./camera.js";

/** @typedef {import("./camera.js").Camera} Camera */
/** @typedef {"both" | "direct" | "indirect"} LightName */
/** @typedef {"simplified" | "apo" | "atlas"} DetailName */
/**
 * @typedef {object} FrameOptions
 * @property {LightName} light
 * @property {DetailName} detail
 * @property {{mode: "auto"} | {mode: "manual", value: number}} exposure
 */

/** @param {string} s @returns {Uint8Array} */
export function fromBase64(s) {
  const bin = atob(s);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

/** A compile message as `file:line:column: kind: text`.
 * @param {string} file @param {GPUCompilationMessage} m */
export function formatMessage(file, m) {
  return `${file}:${m.lineNum}:${m.linePos}: ${m.type}: ${m.message}`;
}

/** Compiles `source` and rejects with every error message, naming `file`
 * and the line; resolves with all messages (warnings included).
 * @param {GPUDevice} device @param {string} file @param {string} source */
export async function compileModule(device, file, source) {
  const module = device.createShaderModule({ label: file, code: source });
  const info = await module.getCompilationInfo();
  const errors = info.messages.filter((m) => m.type === "error");
  if (errors.length) throw new Error(errors.map((m) => formatMessage(file, m)).join("\n"));
  return { module, messages: info.messages.map((m) => formatMessage(file, m)) };
}

/** The linear mip chain of an RGBA8 image (ivg_render's material::mip_chain:
 * 2×2 box filter, edges repeated, averaged in linear light for sRGB).
 * @param {Uint8Array} rgba @param {number} w @param {number} h @param {boolean} srgb */
export function mipChain(rgba, w, h, srgb) {
  const toLinear = (/** @type {number} */ v) => (v <= 0.04045 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4));
  const toSrgb = (/** @type {number} */ v) => (v <= 0.0031308 ? v * 12.92 : 1.055 * Math.pow(v, 1 / 2.4) - 0.055);
  const f = Math.fround;
  const levels = [{ data: rgba, w, h }];
  let linear = new Float32Array(rgba.length);
  for (let i = 0; i < rgba.length; i++) {
    const v = f(rgba[i] / 255);
    linear[i] = srgb && i % 4 < 3 ? toLinear(v) : v;
  }
  while (w > 1 || h > 1) {
    const nw = Math.max(1, w >> 1);
    const nh = Math.max(1, h >> 1);
    const next = new Float32Array(4 * nw * nh);
    const bytes = new Uint8Array(4 * nw * nh);
    for (let y = 0; y < nh; y++) {
      for (let x = 0; x < nw; x++) {
        for (let c = 0; c < 4; c++) {
          let sum = 0;
          for (const [dx, dy] of [[0, 0], [1, 0], [0, 1], [1, 1]]) {
            const sx = Math.min(2 * x + dx, w - 1);
            const sy = Math.min(2 * y + dy, h - 1);
            sum = f(sum + linear[4 * (sy * w + sx) + c]);
          }
          const v = f(0.25 * sum);
          const i = 4 * (y * nw + x) + c;
          next[i] = v;
          const e = srgb && c < 3 ? toSrgb(v) : v;
          bytes[i] = Math.round(Math.min(1, Math.max(0, e)) * 255);
        }
      }
    }
    levels.push({ data: bytes, w: nw, h: nh });
    linear = next;
    w = nw;
    h = nh;
  }
  return levels;
}

export class Renderer {
  /**
   * @param {GPUDevice} device
   * @param {any} layout   layout.json
   * @param {any} gpu      scene-gpu.json
   * @param {{modules: Map<string, GPUShaderModule>, meshes: Map<string, import("./glb.js").DecodedMesh>,
   *          files: Map<string, ArrayBuffer>, images: Map<string, {data: Uint8Array, w: number, h: number}>}} assets
   */
  constructor(device, layout, gpu, assets) {
    this.device = device;
    this.layout = layout;
    this.gpu = gpu;
    this.assets = assets;
    /** @type {Map<string, GPUBindGroupLayout>} */
    this.groups = new Map();
    for (const [name, entries] of Object.entries(layout.groups)) {
      this.groups.set(name, device.createBindGroupLayout({ label: `ivg ${name}`, entries: /** @type {any} */ (entries) }));
    }
    /** @type {Map<number, GPURenderPipeline>} */
    this.variants = new Map();
    /** @type {Map<string, GPURenderPipeline>} */
    this.tonemaps = new Map();
    this.shadowsDirty = gpu.shadow.layers > 0;
    this.buildFrame();
    this.buildMaterials();
    this.buildObjects();
    this.buildPasses();
    /** @type {{width: number, height: number, hdr: GPUTexture, depth: GPUTexture, tonemap: GPUBindGroup, exposure: GPUBindGroup} | null} */
    this.targets = null;
  }

  /** @param {string} name */
  module(name) {
    const m = this.assets.modules.get(name);
    if (!m) throw new Error(`shaders/${name} was not loaded`);
    return m;
  }

  /** @param {string} group */
  groupLayout(group) {
    const g = this.groups.get(group);
    if (!g) throw new Error(`layout.json has no group ${group}`);
    return g;
  }

  /** @param {string} label @param {Uint8Array | ArrayBuffer} data @param {number} usage */
  buffer(label, data, usage) {
    const bytes = data instanceof Uint8Array ? data : new Uint8Array(data);
    const size = Math.max(4, Math.ceil(bytes.byteLength / 4) * 4);
    const b = this.device.createBuffer({ label, size, usage, mappedAtCreation: true });
    new Uint8Array(b.getMappedRange()).set(bytes);
    b.unmap();
    return b;
  }

  /** @param {string} label @param {number} size @param {number} usage */
  emptyBuffer(label, size, usage) {
    return this.device.createBuffer({ label, size, usage });
  }

  buildFrame() {
    const d = this.device;
    const U = GPUBufferUsage;
    const s = this.gpu.shadow;
    this.frameBuffer = this.emptyBuffer("ivg frame", this.layout.structs.GpuFrame.size, U.UNIFORM | U.COPY_DST);
    this.tonemapBuffer = this.emptyBuffer("ivg tonemap", this.layout.structs.GpuTonemap.size, U.UNIFORM | U.COPY_DST);
    this.lightBuffer = this.buffer("ivg lights", fromBase64(this.gpu.lights), U.STORAGE);
    this.matrixBuffer = this.buffer("ivg shadow matrices", fromBase64(s.matrices), U.STORAGE);
    this.areaBuffer = this.buffer("ivg area triangles", fromBase64(this.gpu.areaTriangles), U.STORAGE);
    const layers = Math.max(1, s.layers);
    this.shadowMaps = d.createTexture({
      label: "ivg shadow maps",
      size: [s.mapSize, s.mapSize, layers],
      format: "depth32float",
      usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.RENDER_ATTACHMENT,
    });
    this.shadowSampler = d.createSampler({ magFilter: "linear", minFilter: "linear", compare: "less-equal" });
    this.frameGroup = d.createBindGroup({
      label: "ivg frame",
      layout: this.groupLayout("frame"),
      entries: [
        { binding: 0, resource: { buffer: this.frameBuffer } },
        { binding: 1, resource: { buffer: this.lightBuffer } },
        { binding: 2, resource: { buffer: this.matrixBuffer } },
        { binding: 3, resource: this.shadowMaps.createView({ dimension: "2d-array" }) },
        { binding: 4, resource: this.shadowSampler },
        { binding: 5, resource: { buffer: this.areaBuffer } },
      ],
    });
  }

  /** @param {string} path @param {boolean} srgb */
  texture(path, srgb) {
    const image = this.assets.images.get(path);
    if (!image) throw new Error(`${path} was not loaded`);
    const levels = mipChain(image.data, image.w, image.h, srgb);
    const t = this.device.createTexture({
      label: path,
      size: [image.w, image.h],
      mipLevelCount: levels.length,
      format: srgb ? "rgba8unorm-srgb" : "rgba8unorm",
      usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST,
    });
    levels.forEach((l, i) => {
      this.device.queue.writeTexture({ texture: t, mipLevel: i }, /** @type {Uint8Array<ArrayBuffer>} */ (l.data), { bytesPerRow: 4 * l.w, rowsPerImage: l.h }, [l.w, l.h]);
    });
    return t.createView();
  }

  /** @param {number[]} rgba */
  solid(rgba) {
    const t = this.device.createTexture({ size: [1, 1], format: "rgba8unorm", usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST });
    this.device.queue.writeTexture({ texture: t }, new Uint8Array(rgba), { bytesPerRow: 4 }, [1, 1]);
    return t.createView();
  }

  buildMaterials() {
    const white = this.solid([255, 255, 255, 255]);
    const flat = this.solid([128, 128, 255, 255]);
    const sampler = this.device.createSampler({
      addressModeU: "repeat", addressModeV: "repeat", addressModeW: "repeat",
      magFilter: "linear", minFilter: "linear", mipmapFilter: "linear", maxAnisotropy: 8,
    });
    /** @type {Map<string, GPUTextureView>} */
    const cache = new Map();
    const view = (/** @type {string | null} */ path, /** @type {boolean} */ srgb, /** @type {GPUTextureView} */ fallback) => {
      if (!path) return fallback;
      const key = `${path}|${srgb}`;
      let v = cache.get(key);
      if (!v) {
        v = this.texture(path, srgb);
        cache.set(key, v);
      }
      return v;
    };
    this.materials = this.gpu.materials.map((/** @type {any} */ m) =>
      this.device.createBindGroup({
        label: `material ${m.name}`,
        layout: this.groupLayout("material"),
        entries: [
          { binding: 0, resource: { buffer: this.buffer(`material ${m.name}`, fromBase64(m.uniform), GPUBufferUsage.UNIFORM) } },
          { binding: 1, resource: view(m.baseColor, true, white) },
          { binding: 2, resource: view(m.emission, true, white) },
          { binding: 3, resource: view(m.normal, false, flat) },
          { binding: 4, resource: sampler },
        ],
      }),
    );
  }

  buildObjects() {
    const d = this.device;
    const U = GPUBufferUsage;
    const word = this.emptyBuffer("ivg draw dummy", 4, U.STORAGE);
    const apoUniform = this.emptyBuffer("ivg apo dummy uniform", 32, U.UNIFORM | U.STORAGE);
    const apoNodes = this.emptyBuffer("ivg apo dummy nodes", 4, U.UNIFORM | U.STORAGE);
    const charts = this.emptyBuffer("ivg atlas dummy charts", this.layout.structs.GpuAtlasChart.size, U.UNIFORM | U.STORAGE);
    const page = d.createTexture({ size: [1, 1, 1], format: "rgba8snorm", usage: GPUTextureUsage.TEXTURE_BINDING });
    const pageView = page.createView({ dimension: "2d-array" });
    const defaultSampler = d.createSampler();
    const atlasSampler = d.createSampler({ magFilter: "linear", minFilter: "linear", mipmapFilter: "nearest" });
    // The grid bound for objects that read none (never sampled).
    const slabs = 14;
    const noGridUniform = new Float32Array(this.layout.structs.GpuGrid.size / 4);
    noGridUniform.set([1, 1, 1, slabs], this.layout.structs.GpuGrid.members.resolution / 4);
    const noGrid = {
      uniform: this.buffer("ivg no grid", new Uint8Array(noGridUniform.buffer), U.UNIFORM),
      view: d.createTexture({ size: [1, 1, Math.ceil((slabs + 1) / 2)], dimension: "3d", format: "rgba32uint", usage: GPUTextureUsage.TEXTURE_BINDING }).createView(),
    };
    this.gridTextures = this.gpu.grids.map((/** @type {any} */ g) => {
      const data = this.assets.files.get(g.texels);
      if (!data) throw new Error(`${g.texels} was not loaded`);
      const [w, h, depth] = g.extent;
      if (data.byteLength !== w * h * depth * 16) {
        throw new Error(`${g.texels}: ${data.byteLength} bytes, expected ${w * h * depth * 16} for ${w}×${h}×${depth} rgba32uint texels`);
      }
      const t = d.createTexture({ label: `${g.object} grid`, size: [w, h, depth], dimension: "3d", format: "rgba32uint", usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST });
      d.queue.writeTexture({ texture: t }, data, { bytesPerRow: 16 * w, rowsPerImage: h }, [w, h, depth]);
      return { uniform: this.buffer(`${g.object} grid`, fromBase64(g.uniform), U.UNIFORM), view: t.createView() };
    });
    this.objects = this.gpu.objects.map((/** @type {any} */ o) => {
      const mesh = this.assets.meshes.get(o.mesh);
      if (!mesh) throw new Error(`${o.mesh} was not loaded`);
      if (mesh.indices.length !== o.indexCount) {
        throw new Error(`${o.mesh}: ${mesh.indices.length} indices, scene-gpu.json expects ${o.indexCount}`);
      }
      const vertices = this.buffer(`${o.name} vertices`, new Uint8Array(mesh.vertices.buffer), U.VERTEX | U.STORAGE);
      const indices = this.buffer(`${o.name} indices`, new Uint8Array(mesh.indices.buffer), U.INDEX | U.STORAGE);
      const tangents = o.tangents && mesh.tangents ? this.buffer(`${o.name} tangents`, new Uint8Array(mesh.tangents.buffer), U.VERTEX) : null;
      const colors = o.colors && mesh.colors ? this.buffer(`${o.name} colours`, new Uint8Array(mesh.colors.buffer), U.STORAGE) : word;
      const grid = o.grid === null ? noGrid : this.gridTextures[o.grid];
      const file = (/** @type {string} */ path) => {
        const f = this.assets.files.get(path);
        if (!f) throw new Error(`${path} was not loaded`);
        return f;
      };
      let [uniform, nodes] = [apoUniform, apoNodes];
      if (o.detail.apo) {
        uniform = this.buffer(`${o.name} apo`, fromBase64(o.detail.apo.uniform), U.UNIFORM);
        nodes = this.buffer(`${o.name} apo nodes`, file(o.detail.apo.nodes), U.STORAGE);
      }
      let [atlasView, sampler, chartBuffer, order] = [pageView, defaultSampler, charts, word];
      let [drawVertices, drawIndices] = [word, word];
      if (o.detail.atlas) {
        const a = o.detail.atlas;
        const t = d.createTexture({ label: `${o.name} atlas`, size: [a.pageSize, a.pageSize, a.layers], format: "rgba8snorm", usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST });
        d.queue.writeTexture({ texture: t }, file(a.pages), { bytesPerRow: 4 * a.pageSize, rowsPerImage: a.pageSize }, [a.pageSize, a.pageSize, a.layers]);
        atlasView = t.createView({ dimension: "2d-array" });
        sampler = atlasSampler;
        chartBuffer = this.buffer(`${o.name} charts`, file(a.charts), U.STORAGE);
        order = this.buffer(`${o.name} triangle order`, file(a.triangleOrder), U.STORAGE);
        [drawVertices, drawIndices] = [vertices, indices];
      }
      const inputEntries = [
          { binding: 0, resource: { buffer: grid.uniform } },
          { binding: 1, resource: grid.view },
          { binding: 8, resource: { buffer: uniform } },
          { binding: 9, resource: { buffer: nodes } },
          { binding: 10, resource: atlasView },
          { binding: 11, resource: sampler },
          { binding: 12, resource: { buffer: chartBuffer } },
          { binding: 13, resource: { buffer: drawVertices } },
          { binding: 14, resource: { buffer: drawIndices } },
          { binding: 15, resource: { buffer: order } },
          { binding: 16, resource: { buffer: colors } },
      ];
      const inputs = d.createBindGroup({ label: `${o.name} light inputs`, layout: this.groupLayout("inputs"), entries: inputEntries });
      // A surface-baked object: the same inputs and its coefficients at
      // binding 17, for the variants of the direct_surface pipeline (frames
      // without indirect light draw it with the plain inputs, as the
      // renderer's variant keys say).
      let surfaceInputs = null;
      if (o.surface) {
        const s = o.surface;
        const data = file(s.file);
        const stride = this.layout.pipelines.direct.vertexBuffers[0].arrayStride;
        const vertexCount = mesh.vertices.byteLength / stride;
        if (vertexCount !== s.vertexCount) {
          throw new Error(`${s.file}: coefficients for ${s.vertexCount} vertices, but ${o.mesh} has ${vertexCount}`);
        }
        if (data.byteLength !== 8 * s.slabs * s.vertexCount) {
          throw new Error(`${s.file}: ${data.byteLength} bytes, expected ${8 * s.slabs * s.vertexCount} for ${s.vertexCount} vertices of ${s.slabs} slabs (${s.basis})`);
        }
        const coefficients = this.buffer(`${o.name} surface`, data, U.STORAGE);
        surfaceInputs = d.createBindGroup({
          label: `${o.name} light inputs with surface bake`,
          layout: this.groupLayout("surface_inputs"),
          entries: [...inputEntries, { binding: 17, resource: { buffer: coefficients } }],
        });
      }
      const objectGroup = d.createBindGroup({
        label: `${o.name} object`,
        layout: this.groupLayout("object"),
        entries: [{ binding: 0, resource: { buffer: this.buffer(`${o.name} object`, fromBase64(o.uniform), U.UNIFORM) } }],
      });
      return { info: o, vertices, indices, tangents, inputs, surfaceInputs, objectGroup };
    });
  }

  buildPasses() {
    const d = this.device;
    const P = this.layout.pipelines;
    const pipelineLayout = (/** @type {string} */ name) =>
      d.createPipelineLayout({ label: `ivg ${name}`, bindGroupLayouts: P[name].groups.map((/** @type {string} */ g) => this.groupLayout(g)) });
    this.directLayout = pipelineLayout("direct");
    this.directSurfaceLayout = pipelineLayout("direct_surface");
    this.tonemapLayout = pipelineLayout("tonemap");
    this.exposurePipeline = d.createComputePipeline({
      label: "ivg exposure",
      layout: pipelineLayout("exposure"),
      compute: { module: this.module("exposure.wgsl"), entryPoint: "cs_main" },
    });
    this.exposureParams = this.emptyBuffer("ivg exposure params", this.layout.structs.GpuAutoExposure.size, GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST);
    this.exposureState = this.emptyBuffer("ivg exposure state", this.layout.structs.ExposureState.size, GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST);
    const s = this.gpu.shadow;
    if (s.layers > 0) {
      const depth = P.shadow.depth;
      this.shadowPipeline = d.createRenderPipeline({
        label: "ivg shadow",
        layout: pipelineLayout("shadow"),
        vertex: { module: this.module("shadow.wgsl"), entryPoint: "vs_main", buffers: P.shadow.vertexBuffers },
        primitive: { cullMode: "none" },
        depthStencil: { format: depth.format, depthWriteEnabled: depth.write, depthCompare: depth.compare, depthBias: depth.bias, depthBiasSlopeScale: depth.slopeBias },
      });
      const views = this.buffer("ivg shadow views", fromBase64(s.views), GPUBufferUsage.UNIFORM);
      this.shadowViews = d.createBindGroup({
        label: "ivg shadow view",
        layout: this.groupLayout("shadow_view"),
        entries: [{ binding: 0, resource: { buffer: views, offset: 0, size: this.layout.structs.GpuShadowView.wgslSize } }],
      });
    }
  }

  /** The pipeline of variant `i` of scene-gpu.json, created on first use.
   * @param {number} i */
  variant(i) {
    let p = this.variants.get(i);
    if (p) return p;
    const v = this.gpu.variants[i];
    const P = this.layout.pipelines.direct;
    const depth = P.depth;
    const module = this.module("direct.wgsl");
    p = this.device.createRenderPipeline({
      label: v.name,
      layout: v.pipeline === "direct_surface" ? this.directSurfaceLayout : this.directLayout,
      vertex: { module, entryPoint: v.vertexEntry, constants: v.constants, buffers: P.vertexBuffers.slice(0, v.vertexBuffers) },
      primitive: { cullMode: v.cullBack ? "back" : "none" },
      depthStencil: { format: depth.format, depthWriteEnabled: depth.write, depthCompare: depth.compare },
      fragment: { module, entryPoint: v.fragmentEntry, constants: v.constants, targets: [{ format: P.colorFormat }] },
    });
    this.variants.set(i, p);
    return p;
  }

  /** The tone-map pipeline for `format` (ENCODE_SRGB where the format is
   * not an sRGB one, as ivg_render::tonemap::encoding decides).
   * @param {GPUTextureFormat} format */
  tonemap(format) {
    let p = this.tonemaps.get(format);
    if (p) return p;
    const module = this.module("tonemap.wgsl");
    const constants = { ENCODE_SRGB: format.endsWith("-srgb") || format.includes("float") ? 0 : 1 };
    p = this.device.createRenderPipeline({
      label: `tonemap[${format}]`,
      layout: this.tonemapLayout,
      vertex: { module, entryPoint: "vs_main", constants },
      fragment: { module, entryPoint: "fs_main", constants, targets: [{ format }] },
    });
    this.tonemaps.set(format, p);
    return p;
  }

  /** @param {number} width @param {number} height */
  ensureTargets(width, height) {
    if (this.targets && this.targets.width === width && this.targets.height === height) return this.targets;
    const d = this.device;
    const usage = GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.TEXTURE_BINDING;
    const hdr = d.createTexture({ label: "ivg hdr", size: [width, height], format: this.layout.pipelines.direct.colorFormat, usage });
    const depth = d.createTexture({ label: "ivg depth", size: [width, height], format: this.layout.pipelines.direct.depth.format, usage });
    const hdrView = hdr.createView();
    const group = (/** @type {string} */ name, /** @type {GPUBuffer} */ params) =>
      d.createBindGroup({
        layout: this.groupLayout(name),
        entries: [
          { binding: 0, resource: hdrView },
          { binding: 1, resource: { buffer: params } },
          { binding: 2, resource: { buffer: this.exposureState } },
        ],
      });
    this.targets = { width, height, hdr, depth, tonemap: group("tonemap", this.tonemapBuffer), exposure: group("exposure", this.exposureParams) };
    return this.targets;
  }

  /** Every variant scene-gpu.json lists (the browser test creates them all). */
  createAllVariants() {
    this.gpu.variants.forEach((/** @type {any} */ _, /** @type {number} */ i) => this.variant(i));
    this.tonemap("rgba8unorm");
  }

  /** Draws one frame of `camera` into `view` (a `width × height` texture of `format`).
   * @param {Camera} camera @param {FrameOptions} options
   * @param {GPUTextureView} view @param {GPUTextureFormat} format @param {number} width @param {number} height */
  render(camera, options, view, format, width, height) {
    const d = this.device;
    const L = this.layout;
    const t = this.ensureTargets(width, height);
    const frame = new ArrayBuffer(L.structs.GpuFrame.size);
    const m = L.structs.GpuFrame.members;
    new Float32Array(frame, m.view_proj, 16).set(viewProj(camera, width / height));
    new Float32Array(frame, m.camera_position, 4).set([...camera.position, 1]);
    new Uint32Array(frame, m.light_count, 1)[0] = this.gpu.lightCount;
    new Float32Array(frame, m.shadow_map_size, 1)[0] = this.gpu.shadow.mapSize;
    new Uint32Array(frame, m.light_mode, 1)[0] = L.lightModes[options.light];
    d.queue.writeBuffer(this.frameBuffer, 0, frame);
    const auto = options.exposure.mode === "auto";
    const tm = new ArrayBuffer(L.structs.GpuTonemap.size);
    const tmm = L.structs.GpuTonemap.members;
    new Float32Array(tm, tmm.exposure, 1)[0] = options.exposure.mode === "manual" ? options.exposure.value : 1;
    new Uint32Array(tm, tmm.tone_map, 1)[0] = L.toneMaps.aces;
    new Uint32Array(tm, tmm.auto_exposure, 1)[0] = auto ? 1 : 0;
    // AutoExposure::snap(): key 0.18, blend 1, percentile 0.98, headroom 1.4.
    new Float32Array(tm, tmm.highlight, 1)[0] = auto ? 1.4 : 0;
    d.queue.writeBuffer(this.tonemapBuffer, 0, tm);
    const encoder = d.createCommandEncoder({ label: "ivg frame" });
    if (this.shadowsDirty && this.shadowPipeline && this.shadowViews) {
      const stride = L.structs.GpuShadowView.size;
      for (let layer = 0; layer < this.gpu.shadow.layers; layer++) {
        const pass = encoder.beginRenderPass({
          label: "ivg shadow",
          colorAttachments: [],
          depthStencilAttachment: {
            view: this.shadowMaps.createView({ dimension: "2d", baseArrayLayer: layer, arrayLayerCount: 1 }),
            depthClearValue: 1, depthLoadOp: "clear", depthStoreOp: "store",
          },
        });
        pass.setPipeline(this.shadowPipeline);
        pass.setBindGroup(0, this.shadowViews, [layer * stride]);
        for (const o of this.objects) {
          pass.setBindGroup(1, o.objectGroup);
          pass.setVertexBuffer(0, o.vertices);
          pass.setIndexBuffer(o.indices, "uint32");
          const draws = o.info.draws;
          if (draws.length) {
            const first = draws[0].first;
            const last = draws[draws.length - 1];
            pass.drawIndexed(last.first + last.count - first, 1, first);
          }
        }
        pass.end();
      }
      this.shadowsDirty = false;
    }
    const bg = [0, 0, 0];
    const pass = encoder.beginRenderPass({
      label: "ivg direct",
      colorAttachments: [{ view: t.hdr.createView(), clearValue: { r: bg[0], g: bg[1], b: bg[2], a: 1 }, loadOp: "clear", storeOp: "store" }],
      depthStencilAttachment: { view: t.depth.createView(), depthClearValue: 1, depthLoadOp: "clear", depthStoreOp: "discard" },
    });
    pass.setBindGroup(0, this.frameGroup);
    for (const o of this.objects) {
      pass.setBindGroup(2, o.objectGroup);
      let inputs = null;
      pass.setVertexBuffer(0, o.vertices);
      if (o.tangents) pass.setVertexBuffer(1, o.tangents);
      pass.setIndexBuffer(o.indices, "uint32");
      for (const draw of o.info.draws) {
        const index = draw.variants[options.detail][options.light];
        const v = this.gpu.variants[index];
        pass.setPipeline(this.variant(index));
        const want = v.pipeline === "direct_surface" ? o.surfaceInputs : o.inputs;
        if (!want) throw new Error(`${o.info.name}: variant ${v.name} reads a surface bake the object does not have`);
        if (want !== inputs) pass.setBindGroup(3, (inputs = want));
        pass.setBindGroup(1, this.materials[draw.material]);
        if (v.vertexBuffers === 0) pass.draw(draw.count, 1, draw.first);
        else pass.drawIndexed(draw.count, 1, draw.first);
      }
    }
    pass.end();
    if (auto) {
      const params = new ArrayBuffer(L.structs.GpuAutoExposure.size);
      const pm = L.structs.GpuAutoExposure.members;
      new Float32Array(params, pm.key, 1)[0] = 0.18;
      new Float32Array(params, pm.blend, 1)[0] = 1;
      new Float32Array(params, pm.percentile, 1)[0] = 0.98;
      d.queue.writeBuffer(this.exposureParams, 0, params);
      const c = encoder.beginComputePass({ label: "ivg exposure" });
      c.setPipeline(this.exposurePipeline);
      c.setBindGroup(0, t.exposure);
      c.dispatchWorkgroups(1, 1, 1);
      c.end();
    }
    const tp = encoder.beginRenderPass({
      label: "ivg tonemap",
      colorAttachments: [{ view, clearValue: { r: 0, g: 0, b: 0, a: 1 }, loadOp: "clear", storeOp: "store" }],
    });
    tp.setPipeline(this.tonemap(format));
    tp.setBindGroup(0, t.tonemap);
    tp.draw(3);
    tp.end();
    d.queue.submit([encoder.finish()]);
  }
}
