// The page around the canvas: loading progress, messages, the tour panel,
// the light and detail switches, annotation labels, and the state the page
// reports on <html> (data-ivg = loading | ready | error, data-ivg-error).

/** @param {string} id */
export function element(id) {
  const e = document.getElementById(id);
  if (!e) throw new Error(`index.html has no #${id}`);
  return e;
}

/** @param {number} loaded @param {number} total */
export function progress(loaded, total) {
  const bar = /** @type {HTMLProgressElement} */ (element("progress"));
  bar.max = Math.max(total, 1);
  bar.value = loaded;
  element("progress-text").textContent = `${(loaded / 1e6).toFixed(1)} of ${(total / 1e6).toFixed(1)} MB`;
}

/** Shows `message` in the page and reports the failure on <html>.
 * @param {string} message */
export function fail(message) {
  const root = document.documentElement;
  root.dataset.ivg = "error";
  root.dataset.ivgError = message;
  element("loading").hidden = true;
  const box = element("message");
  box.hidden = false;
  box.textContent = message;
}

/** Where WebGPU is missing: the still image rendered at publish time and why.
 * @param {string} why @param {any} manifest */
export function fallback(why, manifest) {
  const img = /** @type {HTMLImageElement} */ (element("still"));
  if (manifest?.still) {
    img.src = manifest.still.file;
    img.hidden = false;
    element("canvas").hidden = true;
  }
  fail(`${why} This page needs WebGPU (a recent Chrome, Edge or Safari, or Firefox with WebGPU on); ${manifest?.still ? "shown instead is a still image rendered when the site was published." : "the site has no still image."}`);
}

/** Places the labels of `shown` annotations at their projected anchors.
 * @param {any[]} annotations @param {string[]} shown
 * @param {(p: [number, number, number]) => {x: number, y: number} | null} toPixel */
export function placeLabels(annotations, shown, toPixel) {
  const layer = element("labels");
  for (const a of annotations) {
    let label = /** @type {HTMLElement | null} */ (layer.querySelector(`[data-id="${CSS.escape(a.id)}"]`));
    if (!label) {
      label = document.createElement("div");
      label.className = "label";
      label.dataset.id = a.id;
      label.textContent = a.text;
      layer.appendChild(label);
    }
    const p = shown.includes(a.id) ? toPixel(a.anchor) : null;
    label.hidden = !p;
    if (p) {
      label.style.left = `${p.x}px`;
      label.style.top = `${p.y}px`;
      label.dataset.x = String(p.x);
      label.dataset.y = String(p.y);
    }
  }
}

/** Fills the tour panel for step `i` of `steps`.
 * @param {any[]} steps @param {number} i */
export function showStep(steps, i) {
  const s = steps[i];
  element("step-title").textContent = s ? s.title : "";
  element("step-text").textContent = s ? s.text : "";
  element("step-count").textContent = steps.length ? `${i + 1} / ${steps.length}` : "";
}

/** Fills the credits line from the manifest's objects.
 * @param {any} manifest */
export function credits(manifest) {
  const lines = manifest.objects
    .filter((/** @type {any} */ o) => o.credit?.source || o.credit?.terms)
    .map((/** @type {any} */ o) => `${o.name}: ${[o.credit.source, o.credit.terms].filter(Boolean).join("; ")}`);
  element("credits").textContent = lines.join(" · ");
}
