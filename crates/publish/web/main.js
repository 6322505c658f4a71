// The viewer's entry point: loads manifest.json, layout.json,
// scene-gpu.json, the WGSL modules and every file they name (with
// progress), builds the renderer, draws on demand, and wires the tour,
// the orbit controls, the switches and the labels.
//
// Query: ?camera=N draws scene camera N, &size=WxH sets the canvas size,
// &ui=0 hides the controls, &step=N starts at tour step N, &exposure=E
// fixes the exposure, &light=both|direct|indirect, &detail=simplified|apo|atlas.
// <html data-ivg> is "loading", then "ready" once the first frame is drawn,
// or "error" with the message in data-ivg-error.

import { decodeGlb } from "./glb.js";
import { Renderer, compileModule } from "./renderer.js";
import { orbit, pan, project, tween, viewProj, zoom } from "./camera.js";
import * as ui from "./ui.js";

/** @typedef {import("./camera.js").Camera} Camera */

const params = new URLSearchParams(location.search);

/** @param {string} path */
async function fetchOk(path) {
  let response;
  try {
    response = await fetch(path);
  } catch (e) {
    throw new Error(`${path}: cannot be fetched (${e})`);
  }
  if (!response.ok) throw new Error(`${path}: ${response.status} ${response.statusText}`);
  return response;
}

/** @param {string} path */
async function fetchJson(path) {
  const text = await (await fetchOk(path)).text();
  try {
    return JSON.parse(text);
  } catch (e) {
    throw new Error(`${path}: not valid JSON (${e})`);
  }
}

/** Decodes a PNG into RGBA8 exactly as stored (no colour management).
 * @param {string} path @param {ArrayBuffer} bytes */
async function decodeImage(path, bytes) {
  let bitmap;
  try {
    bitmap = await createImageBitmap(new Blob([bytes]), { colorSpaceConversion: "none", premultiplyAlpha: "none" });
  } catch (e) {
    throw new Error(`${path}: not a readable image (${e})`);
  }
  const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
  const ctx = canvas.getContext("2d");
  if (!ctx) throw new Error(`${path}: no 2D context to decode it`);
  ctx.drawImage(bitmap, 0, 0);
  const data = ctx.getImageData(0, 0, bitmap.width, bitmap.height).data;
  return { data: new Uint8Array(data.buffer), w: bitmap.width, h: bitmap.height };
}

/** A manifest camera as the renderer's camera. @param {any} c @returns {Camera} */
function sceneCamera(c) {
  return { position: c.position, rotation: c.rotation, yfov: c.yfov, near: c.near, far: c.far, target: c.target };
}

async function main() {
  const manifest = await fetchJson("manifest.json");
  if (manifest.format !== "ivg-tour" || manifest.version !== 1) {
    throw new Error(`manifest.json: format ${manifest.format} version ${manifest.version}; this viewer reads ivg-tour version 1`);
  }
  document.title = manifest.title;
  ui.element("title").textContent = manifest.title;
  ui.credits(manifest);
  const embed = params.get("ui") === "0";
  if (embed) document.documentElement.classList.add("embed");
  const canvas = /** @type {HTMLCanvasElement} */ (ui.element("canvas"));
  const size = params.get("size");
  if (size) {
    const m = /^(\d+)[x×](\d+)$/.exec(size);
    if (!m || +m[1] < 1 || +m[2] < 1 || +m[1] > 8192 || +m[2] > 8192) throw new Error(`?size=${size}: expected WIDTHxHEIGHT, e.g. 800x600`);
    canvas.width = +m[1];
    canvas.height = +m[2];
    canvas.style.width = `${m[1]}px`;
    canvas.style.height = `${m[2]}px`;
  }
  const cameraParam = params.get("camera");
  let cameraIndex = 0;
  if (cameraParam !== null) {
    cameraIndex = Number(cameraParam);
    if (!Number.isInteger(cameraIndex) || cameraIndex < 0 || cameraIndex >= manifest.cameras.length) {
      throw new Error(`?camera=${cameraParam}: the scene has cameras 0 to ${manifest.cameras.length - 1}`);
    }
  }
  if (!navigator.gpu) return ui.fallback("This browser has no WebGPU (navigator.gpu is missing).", manifest);
  const adapter = await navigator.gpu.requestAdapter();
  if (!adapter) return ui.fallback("WebGPU found no graphics adapter.", manifest);
  const device = await adapter.requestDevice({ label: "ivg" });
  /** @type {string[]} */
  const gpuErrors = [];
  device.addEventListener("uncapturederror", (e) => {
    const message = /** @type {GPUUncapturedErrorEvent} */ (e).error.message;
    gpuErrors.push(message);
    ui.fail(`WebGPU error: ${message}`);
  });
  device.lost.then((info) => {
    if (info.reason !== "destroyed") ui.fail(`The WebGPU device was lost: ${info.message}`);
  });

  const [layout, gpu] = await Promise.all([fetchJson(manifest.layout), fetchJson(manifest.gpu)]);
  // Every file the renderer reads, with progress by bytes.
  const wanted = manifest.files.filter((/** @type {any} */ f) => /^(meshes|grids|surfaces|detail|textures)\//.test(f.path));
  const total = wanted.reduce((/** @type {number} */ s, /** @type {any} */ f) => s + f.bytes, 0);
  let loaded = 0;
  ui.progress(0, total);
  /** @type {Map<string, ArrayBuffer>} */
  const files = new Map();
  await Promise.all(
    wanted.map(async (/** @type {any} */ f) => {
      const bytes = await (await fetchOk(f.path)).arrayBuffer();
      if (bytes.byteLength !== f.bytes) throw new Error(`${f.path}: ${bytes.byteLength} bytes, manifest.json says ${f.bytes}`);
      files.set(f.path, bytes);
      loaded += f.bytes;
      ui.progress(loaded, total);
    }),
  );
  const modules = new Map();
  for (const name of ["direct.wgsl", "shadow.wgsl", "tonemap.wgsl", "exposure.wgsl"]) {
    const source = await (await fetchOk(`shaders/${name}`)).text();
    modules.set(name, (await compileModule(device, `shaders/${name}`, source)).module);
  }
  const meshes = new Map();
  const images = new Map();
  for (const [path, bytes] of files) {
    if (path.endsWith(".glb")) meshes.set(path, await decodeGlb(bytes, path));
    if (path.endsWith(".png")) images.set(path, await decodeImage(path, bytes));
  }
  device.pushErrorScope("validation");
  const renderer = new Renderer(device, layout, gpu, { modules, meshes, files, images });
  const setupError = await device.popErrorScope();
  if (setupError) throw new Error(`WebGPU validation error while uploading the scene: ${setupError.message}`);

  const context = canvas.getContext("webgpu");
  if (!context) return ui.fallback("The canvas gives no WebGPU context.", manifest);
  const format = navigator.gpu.getPreferredCanvasFormat();
  context.configure({ device, format, alphaMode: "opaque", usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC });

  const exposureParam = params.get("exposure");
  let exposure = manifest.exposure;
  if (exposureParam !== null) {
    const e = Number(exposureParam);
    if (!(e > 0 && Number.isFinite(e))) throw new Error(`?exposure=${exposureParam}: expected a number > 0`);
    exposure = { mode: "manual", value: e };
  }
  const lightSelect = /** @type {HTMLSelectElement} */ (ui.element("light"));
  const detailSelect = /** @type {HTMLSelectElement} */ (ui.element("detail"));
  for (const d of manifest.detailModes) detailSelect.add(new Option(d === "apo" ? "APO detail" : d === "atlas" ? "atlas detail" : "simplified", d));
  const pick = (/** @type {string} */ name, /** @type {string[]} */ allowed, /** @type {string} */ fallbackValue) => {
    const v = params.get(name);
    if (v === null) return fallbackValue;
    if (!allowed.includes(v)) throw new Error(`?${name}=${v}: expected one of ${allowed.join(", ")}`);
    return v;
  };
  const state = {
    camera: sceneCamera(manifest.cameras[cameraIndex]),
    light: /** @type {import("./renderer.js").LightName} */ (pick("light", ["both", "direct", "indirect"], "both")),
    detail: /** @type {import("./renderer.js").DetailName} */ (pick("detail", manifest.detailModes, manifest.defaultDetail)),
    step: -1,
    /** @type {string[]} */
    shown: [],
    frames: 0,
    /** @type {number[]} */
    frameMs: [],
  };
  lightSelect.value = state.light;
  detailSelect.value = state.detail;

  let pending = false;
  /** @type {{from: Camera, to: Camera, start: number, ms: number} | null} */
  let flight = null;
  const draw = () => {
    pending = false;
    if (flight) {
      const t = Math.min(1, (performance.now() - flight.start) / flight.ms);
      state.camera = tween(flight.from, flight.to, t);
      if (t >= 1) {
        state.camera = flight.to;
        flight = null;
      } else request();
    }
    const started = performance.now();
    renderer.render(state.camera, { light: state.light, detail: state.detail, exposure }, context.getCurrentTexture().createView(), format, canvas.width, canvas.height);
    state.frames++;
    const m = viewProj(state.camera, canvas.width / canvas.height);
    const rect = canvas.getBoundingClientRect();
    ui.placeLabels(manifest.annotations, state.shown, (p) => {
      const q = project(m, p, rect.width, rect.height);
      return q && q.x >= 0 && q.y >= 0 && q.x <= rect.width && q.y <= rect.height && q.depth <= 1 ? q : null;
    });
    return device.queue.onSubmittedWorkDone().then(() => state.frameMs.push(performance.now() - started));
  };
  const request = () => {
    if (!pending) {
      pending = true;
      requestAnimationFrame(draw);
    }
  };
  /** @param {number} i @param {boolean} animate */
  const goTo = (i, animate) => {
    const steps = manifest.steps;
    if (!steps.length) return;
    state.step = ((i % steps.length) + steps.length) % steps.length;
    const s = steps[state.step];
    const to = sceneCamera(manifest.cameras[s.camera]);
    flight = animate ? { from: state.camera, to, start: performance.now(), ms: 900 } : null;
    if (!animate) state.camera = to;
    state.light = s.light;
    lightSelect.value = s.light;
    state.shown = s.annotations;
    ui.showStep(steps, state.step);
    request();
  };
  ui.element("prev").addEventListener("click", () => goTo(state.step - 1, true));
  ui.element("next").addEventListener("click", () => goTo(state.step + 1, true));
  lightSelect.addEventListener("change", () => {
    state.light = /** @type {any} */ (lightSelect.value);
    request();
  });
  detailSelect.addEventListener("change", () => {
    state.detail = /** @type {any} */ (detailSelect.value);
    request();
  });
  addEventListener("keydown", (e) => {
    if (e.key === "ArrowRight") goTo(state.step + 1, true);
    if (e.key === "ArrowLeft") goTo(state.step - 1, true);
  });

  // Orbit (left drag, one finger), pan (right or shift drag, two fingers), zoom (wheel, pinch).
  /** @type {Map<number, {x: number, y: number}>} */
  const pointers = new Map();
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    flight = null;
  });
  canvas.addEventListener("pointerup", (e) => pointers.delete(e.pointerId));
  canvas.addEventListener("pointercancel", (e) => pointers.delete(e.pointerId));
  canvas.addEventListener("pointermove", (e) => {
    const last = pointers.get(e.pointerId);
    if (!last) return;
    const h = canvas.getBoundingClientRect().height || 1;
    const dx = (e.clientX - last.x) / h;
    const dy = (e.clientY - last.y) / h;
    if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      const other = a === last ? b : a;
      const before = Math.hypot(last.x - other.x, last.y - other.y);
      const after = Math.hypot(e.clientX - other.x, e.clientY - other.y);
      if (before > 0 && after > 0) state.camera = zoom(state.camera, before / after);
      state.camera = pan(state.camera, dx / 2, dy / 2);
    } else if (e.buttons & 2 || e.shiftKey) {
      state.camera = pan(state.camera, dx, dy);
    } else {
      state.camera = orbit(state.camera, dx * Math.PI, dy * Math.PI);
    }
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    request();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    state.camera = zoom(state.camera, Math.exp(e.deltaY * 0.001));
    request();
  }, { passive: false });

  const stepParam = params.get("step");
  if (stepParam !== null) {
    const s = Number(stepParam);
    if (!Number.isInteger(s) || s < 0 || s >= manifest.steps.length) throw new Error(`?step=${stepParam}: the tour has steps 0 to ${manifest.steps.length - 1}`);
    goTo(s, false);
  } else if (cameraParam === null && manifest.steps.length) {
    goTo(0, false);
  } else {
    ui.showStep(manifest.steps, -1);
  }
  /** Renders the current view into an rgba8unorm-srgb texture of
   * `width × height` and reads it back: rows top first, 4 bytes a pixel.
   * @param {number} width @param {number} height */
  const capture = async (width, height) => {
    const texture = device.createTexture({ size: [width, height], format: "rgba8unorm-srgb", usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC });
    renderer.render(state.camera, { light: state.light, detail: state.detail, exposure }, texture.createView(), "rgba8unorm-srgb", width, height);
    const row = Math.ceil((4 * width) / 256) * 256;
    const buffer = device.createBuffer({ size: row * height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
    const encoder = device.createCommandEncoder();
    encoder.copyTextureToBuffer({ texture }, { buffer, bytesPerRow: row }, [width, height]);
    device.queue.submit([encoder.finish()]);
    await buffer.mapAsync(GPUMapMode.READ);
    const mapped = new Uint8Array(buffer.getMappedRange());
    const out = new Uint8Array(4 * width * height);
    for (let y = 0; y < height; y++) out.set(mapped.subarray(y * row, y * row + 4 * width), 4 * width * y);
    buffer.unmap();
    return out;
  };
  if (!size) {
    const fit = () => {
      const r = canvas.getBoundingClientRect();
      const dpr = Math.min(devicePixelRatio || 1, 2);
      canvas.width = Math.max(1, Math.round(r.width * dpr));
      canvas.height = Math.max(1, Math.round(r.height * dpr));
      request();
    };
    new ResizeObserver(fit).observe(canvas);
    fit();
  }
  ui.element("loading").hidden = true;
  await draw();
  if (gpuErrors.length) throw new Error(`WebGPU error: ${gpuErrors[0]}`);

  // For tests and embedding pages: the viewer's state and a few handles.
  /** @type {any} */ (window).ivg = {
    manifest, layout, gpu, device, renderer, state, canvas, format,
    goTo, request, draw,
    viewProj: () => viewProj(state.camera, canvas.width / canvas.height),
    capture,
  };
  document.documentElement.dataset.ivg = "ready";
}

main().catch((e) => ui.fail(e instanceof Error ? e.message : String(e)));
