// ivg's browser tests: published sites in Debian's Chromium through
// playwright-core, driven by tests/tests/browser.rs, which publishes the
// sites, writes config.json and checks the numbers this script writes to
// results.json (pixels and compute results as files beside it).
//
//   node run.mjs CONFIG.json
//
// CONFIG: { chromium, root (a folder holding the sites), out (results and
// artefacts), sites: {NAME: folder under root}, size: [w, h], twinGrid (the
// grid of the compute twin), exposures: {SITE: exposure of its frame check},
// lights: {SITE: light mode of its frame check, "both" where not named} }.

import { createServer } from "node:http";
import { readFile, writeFile, mkdir, cp, rm } from "node:fs/promises";
import { join, extname, normalize } from "node:path";
import { chromium } from "playwright-core";
import Ajv from "ajv";

const config = JSON.parse(await readFile(process.argv[2], "utf8"));
await mkdir(config.out, { recursive: true });
const results = {};
const failures = [];
const started = Date.now();

const types = { ".html": "text/html", ".js": "text/javascript", ".mjs": "text/javascript", ".css": "text/css", ".json": "application/json", ".png": "image/png", ".wgsl": "text/plain" };
const server = createServer(async (req, res) => {
  const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname)).replace(/^\/+/, "");
  if (path.startsWith("..")) return res.writeHead(403).end();
  try {
    const file = join(config.root, path.endsWith("/") || path === "" ? join(path, "index.html") : path);
    const body = await readFile(file);
    res.writeHead(200, { "content-type": types[extname(file)] ?? "application/octet-stream" }).end(body);
  } catch {
    res.writeHead(404).end("not found");
  }
});
await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
const base = `http://127.0.0.1:${server.address().port}`;

const userDataDir = join(config.out, "chromium-profile");
await rm(userDataDir, { recursive: true, force: true });
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: config.chromium,
  headless: true,
  args: [
    "--headless=new", "--no-sandbox", "--disable-gpu-sandbox",
    "--enable-unsafe-webgpu", "--enable-unsafe-swiftshader", "--enable-features=Vulkan",
    "--use-vulkan=swiftshader", "--use-angle=swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
  ],
  viewport: { width: 1000, height: 700 },
  deviceScaleFactor: 1,
});

/** Runs one named check; a throw is its failure. */
async function check(name, fn) {
  const t0 = Date.now();
  try {
    results[name] = { ok: true, ...(await fn()), ms: Date.now() - t0 };
  } catch (e) {
    results[name] = { ok: false, error: String(e?.stack ?? e), ms: Date.now() - t0 };
    failures.push(name);
  }
  console.log(`${results[name].ok ? "ok  " : "FAIL"} ${name} (${results[name].ms} ms)${results[name].ok ? "" : `: ${results[name].error}`}`);
}

/** Opens `site` with `query`, waits for data-ivg to leave "loading". */
async function open(site, query = "") {
  const page = await context.newPage();
  const logs = [];
  page.on("console", (m) => logs.push(`${m.type()}: ${m.text()}`));
  page.on("pageerror", (e) => logs.push(`pageerror: ${e}`));
  const t0 = Date.now();
  await page.goto(`${base}/${config.sites[site]}/index.html${query}`);
  await page.waitForFunction(() => document.documentElement.dataset.ivg !== "loading", null, { timeout: 120000 });
  const state = await page.evaluate(() => ({ state: document.documentElement.dataset.ivg, error: document.documentElement.dataset.ivgError ?? null }));
  return { page, logs, loadMs: Date.now() - t0, ...state };
}

async function ready(site, query) {
  const p = await open(site, query);
  if (p.state !== "ready") throw new Error(`${site}${query}: ${p.state}: ${p.error}\n${p.logs.join("\n")}`);
  return p;
}

const b64 = (bytes) => Buffer.from(bytes).toString("base64");
const [W, H] = config.size;

await check("adapter", async () => {
  const p = await ready("room", `?ui=0&size=64x64`);
  const info = await p.page.evaluate(async () => {
    const a = await navigator.gpu.requestAdapter();
    const i = a.info;
    return { vendor: i.vendor, architecture: i.architecture, description: i.description, device: i.device, lost: false };
  });
  const lost = await p.page.evaluate(() => Promise.race([window.ivg.device.lost.then(() => true), new Promise((ok) => setTimeout(() => ok(false), 200))]));
  if (lost) throw new Error("the device was lost");
  await p.page.close();
  return { adapter: info };
});

await check("modules", async () => {
  const p = await ready("room", `?ui=0&size=64x64`);
  const out = await p.page.evaluate(async () => {
    const { compileModule } = await import("./viewer/renderer.js");
    const messages = {};
    for (const name of window.ivg.layout.modules) {
      const source = await (await fetch(`shaders/${name}`)).text();
      messages[name] = (await compileModule(window.ivg.device, `shaders/${name}`, source)).messages;
    }
    return messages;
  });
  await p.page.close();
  const noisy = Object.entries(out).filter(([, m]) => m.length);
  if (noisy.length) throw new Error(`modules with messages: ${JSON.stringify(noisy)}`);
  return { modules: Object.keys(out) };
});

await check("broken module", async () => {
  const p = await ready("room", `?ui=0&size=64x64`);
  const out = await p.page.evaluate(async () => {
    const { compileModule } = await import("./viewer/renderer.js");
    const source = await (await fetch("shaders/direct.wgsl")).text();
    const needle = "return t * t;";
    const line = source.slice(0, source.indexOf(needle)).split("\n").length;
    try {
      await compileModule(window.ivg.device, "shaders/direct.wgsl", source.replace(needle, "return vec2<f32>(t);"));
      return { line, message: null };
    } catch (e) {
      return { line, message: String(e.message) };
    }
  });
  await p.page.close();
  if (!out.message || !out.message.includes(`shaders/direct.wgsl:${out.line}:`)) {
    throw new Error(`expected an error at shaders/direct.wgsl:${out.line}, got ${out.message}`);
  }
  return out;
});

for (const site of Object.keys(config.sites).filter((s) => !s.includes("-"))) {
  await check(`variants ${site}`, async () => {
    const p = await ready(site, `?ui=0&size=64x64`);
    const out = await p.page.evaluate(async () => {
      const d = window.ivg.device;
      d.pushErrorScope("validation");
      window.ivg.renderer.createAllVariants();
      const e = await d.popErrorScope();
      return { error: e ? e.message : null, variants: window.ivg.gpu.variants.length };
    });
    await p.page.close();
    if (out.error) throw new Error(out.error);
    return out;
  });
}

await check("compute twin", async () => {
  const p = await ready("room", `?ui=0&size=64x64`);
  const queries = b64(await readFile(join(config.root, config.sites.room, "test", "twin-queries.bin")));
  const out = await p.page.evaluate(async ({ queries, grid }) => {
    const { fromBase64, compileModule } = await import("./viewer/renderer.js");
    const d = window.ivg.device;
    const g = window.ivg.gpu.grids[grid];
    const source = await (await fetch("shaders/grid_eval.wgsl")).text();
    const { module } = await compileModule(d, "shaders/grid_eval.wgsl", source);
    const pipeline = d.createComputePipeline({ layout: "auto", compute: { module, entryPoint: "cs_grid_reconstruct", constants: g.constants } });
    const q = fromBase64(queries);
    const count = q.byteLength / 32;
    const texels = new Uint8Array(await (await fetch(g.texels)).arrayBuffer());
    const [w, h, depth] = g.extent;
    const t = d.createTexture({ size: [w, h, depth], dimension: "3d", format: "rgba32uint", usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST });
    d.queue.writeTexture({ texture: t }, texels, { bytesPerRow: 16 * w, rowsPerImage: h }, [w, h, depth]);
    const buffer = (data, usage) => {
      const b = d.createBuffer({ size: data.byteLength, usage, mappedAtCreation: true });
      new Uint8Array(b.getMappedRange()).set(data);
      b.unmap();
      return b;
    };
    const input = buffer(q, GPUBufferUsage.STORAGE);
    const output = d.createBuffer({ size: count * 16, usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC });
    const readback = d.createBuffer({ size: count * 16, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST });
    const group = d.createBindGroup({ layout: pipeline.getBindGroupLayout(3), entries: [
      { binding: 0, resource: { buffer: buffer(fromBase64(g.uniform), GPUBufferUsage.UNIFORM) } },
      { binding: 1, resource: t.createView() },
      { binding: 3, resource: { buffer: input } },
      { binding: 4, resource: { buffer: output } },
    ] });
    const e = d.createCommandEncoder();
    const pass = e.beginComputePass();
    pass.setPipeline(pipeline);
    pass.setBindGroup(3, group);
    pass.dispatchWorkgroups(Math.ceil(count / 64));
    pass.end();
    e.copyBufferToBuffer(output, 0, readback, 0, count * 16);
    d.queue.submit([e.finish()]);
    await readback.mapAsync(GPUMapMode.READ);
    const bytes = new Uint8Array(readback.getMappedRange().slice(0));
    let s = "";
    for (const x of bytes) s += String.fromCharCode(x);
    return { results: btoa(s), count };
  }, { queries, grid: config.twinGrid });
  await p.page.close();
  await writeFile(join(config.out, "twin-results.bin"), Buffer.from(out.results, "base64"));
  return { count: out.count };
});

/** Reads back `site`'s frame with `query` at W×H into OUT/NAME.rgba. */
async function frame(name, site, query) {
  const p = await ready(site, `?ui=0&size=${W}x${H}${query}`);
  const pixels = await p.page.evaluate(async ([w, h]) => {
    const px = await window.ivg.capture(w, h);
    let s = "";
    for (const x of px) s += String.fromCharCode(x);
    return btoa(s);
  }, [W, H]);
  await writeFile(join(config.out, `${name}.rgba`), Buffer.from(pixels, "base64"));
  await p.page.screenshot({ path: join(config.out, `${name}.png`) });
  await p.page.close();
  return { loadMs: p.loadMs };
}

await check("known-answer frame", () => frame("known-answer", "known", "&camera=0&light=indirect&exposure=1&detail=simplified"));
for (const site of ["room", "cornell", "surface"].filter((s) => config.sites[s])) {
  const light = config.lights?.[site] ?? "both";
  await check(`frame ${site}`, () => frame(`frame-${site}`, site, `&camera=0&light=${light}&exposure=${config.exposures[site]}&detail=simplified`));
}
// A surface-baked object in a frame without indirect light: drawn by the
// plain variants with the plain inputs group.
if (config.sites.surface) {
  await check("frame surface direct", () => frame("frame-surface-direct", "surface", `&camera=0&light=direct&exposure=${config.exposures.room}&detail=simplified`));
}

await check("meshes", async () => {
  const p = await ready("room", `?ui=0&size=64x64`);
  const out = await p.page.evaluate(async () => {
    const { decodeGlb } = await import("./viewer/glb.js");
    const result = {};
    for (const o of window.ivg.manifest.objects) {
      const m = await decodeGlb(await (await fetch(o.mesh)).arrayBuffer(), o.mesh);
      const pos = new Float32Array(m.indices.length * 3);
      m.indices.forEach((v, i) => pos.set(m.vertices.subarray(8 * v, 8 * v + 3), 3 * i));
      let s = "";
      for (const x of new Uint8Array(pos.buffer)) s += String.fromCharCode(x);
      result[o.name] = btoa(s);
    }
    return result;
  });
  await p.page.close();
  for (const [name, data] of Object.entries(out)) {
    await writeFile(join(config.out, `mesh-${name.replace(/[^a-z0-9]+/gi, "-")}.f32`), Buffer.from(data, "base64"));
  }
  return { objects: Object.keys(out) };
});

await check("manifest schema", async () => {
  const ajv = new Ajv({ allErrors: true });
  const out = {};
  for (const [site, dir] of Object.entries(config.sites)) {
    if (site.includes("-")) continue;
    const schema = JSON.parse(await readFile(join(config.root, dir, "manifest.schema.json"), "utf8"));
    const manifest = JSON.parse(await readFile(join(config.root, dir, "manifest.json"), "utf8"));
    const validate = ajv.compile(schema);
    if (!validate(manifest)) throw new Error(`${site}: ${ajv.errorsText(validate.errors)}`);
    out[site] = true;
    ajv.removeSchema(schema.$id);
  }
  return { valid: out };
});

for (const [name, expect] of [["room-missing", "grids/"], ["room-corrupt", "meshes/"]]) {
  await check(`error page ${name}`, async () => {
    const p = await open(name, "?size=128x128");
    await p.page.screenshot({ path: join(config.out, `${name}.png`) });
    const shown = await p.page.evaluate(() => document.getElementById("message").textContent);
    await p.page.close();
    if (p.state !== "error") throw new Error(`${name}: data-ivg is ${p.state}`);
    if (!p.error.includes(expect) || shown !== p.error) throw new Error(`${name}: the error does not name ${expect}: ${p.error}`);
    return { error: p.error };
  });
}

await check("no WebGPU: the still image and why", async () => {
  const page = await context.newPage();
  await page.addInitScript(() => Object.defineProperty(Navigator.prototype, "gpu", { get: () => undefined }));
  await page.goto(`${base}/${config.sites.room}/index.html?size=${W}x${H}`);
  await page.waitForFunction(() => document.documentElement.dataset.ivg !== "loading", null, { timeout: 60000 });
  await page.waitForFunction(() => { const i = document.getElementById("still"); return i.complete && i.naturalWidth > 0; }, null, { timeout: 10000 });
  const out = await page.evaluate(() => {
    const still = document.getElementById("still");
    return { state: document.documentElement.dataset.ivg, error: document.documentElement.dataset.ivgError,
      stillShown: !still.hidden && still.getBoundingClientRect().width > 0, canvasHidden: document.getElementById("canvas").hidden };
  });
  await page.screenshot({ path: join(config.out, "no-webgpu.png") });
  await page.close();
  if (out.state !== "error" || !/no WebGPU/.test(out.error ?? "") || !out.stillShown || !out.canvasHidden) throw new Error(JSON.stringify(out));
  return out;
});

await check("tour", async () => {
  const p = await ready("room", `?size=${W}x${H}`);
  const steps = await p.page.evaluate(() => window.ivg.manifest.steps.length);
  if (steps < 2) throw new Error(`the test site's tour has ${steps} steps`);
  const shots = [];
  let previous = null;
  const anchors = [];
  for (let i = 0; i < steps; i++) {
    const vp = await p.page.evaluate(async (i) => {
      window.ivg.goTo(i, true);
      await new Promise((ok) => setTimeout(ok, 1200));
      await window.ivg.draw();
      const rect = window.ivg.canvas.getBoundingClientRect();
      const labels = [...document.querySelectorAll(".label")].filter((l) => !l.hidden).map((l) => ({ id: l.dataset.id, x: +l.dataset.x, y: +l.dataset.y }));
      return { vp: Array.from(window.ivg.viewProj()), labels, w: rect.width, h: rect.height, shown: window.ivg.state.shown };
    }, i);
    const path = join(config.out, `tour-step-${i}.png`);
    await p.page.screenshot({ path });
    shots.push(path);
    if (previous && vp.vp.every((x, k) => Math.abs(x - previous[k]) < 1e-6)) throw new Error(`step ${i} did not change the camera`);
    previous = vp.vp;
    for (const id of vp.shown) {
      const l = vp.labels.find((l) => l.id === id);
      if (!l || !(l.x >= 0 && l.x <= vp.w && l.y >= 0 && l.y <= vp.h)) throw new Error(`step ${i}: annotation ${id} is not inside the canvas (${JSON.stringify(l)})`);
      anchors.push(id);
    }
  }
  await p.page.close();
  if (!anchors.length) throw new Error("no step shows an annotation");
  return { screenshots: shots, anchors };
});

await check("timing", async () => {
  const out = {};
  for (const [w, h] of [[256, 256], [800, 800]]) {
    const p = await ready("room", `?ui=0&size=${w}x${h}&exposure=1`);
    out[`${w}x${h}`] = await p.page.evaluate(async () => {
      const ms = [];
      for (let i = 0; i < 5; i++) {
        const t0 = performance.now();
        await window.ivg.draw();
        ms.push(performance.now() - t0);
      }
      ms.sort((a, b) => a - b);
      return { medianMs: ms[2], firstFrameMs: performance.getEntriesByType("navigation")[0] ? performance.now() : null };
    });
    out[`${w}x${h}`].loadMs = p.loadMs;
    await p.page.close();
  }
  if (config.sites.lucy) {
    const p = await ready("lucy", `?size=800x600`);
    out.lucy = { loadMs: p.loadMs };
    await p.page.screenshot({ path: join(config.out, "lucy.png") });
    await p.page.close();
  }
  return out;
});

await context.close();
server.close();
await writeFile(join(config.out, "results.json"), JSON.stringify(results, null, 2));
const passed = Object.values(results).filter((r) => r.ok).length;
console.log(`browser: ${passed} passed, ${failures.length} failed (${((Date.now() - started) / 1000).toFixed(1)} s)`);
process.exit(failures.length ? 1 : 0);
