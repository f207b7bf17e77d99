/* brdfdb report pages: sortable and filterable tables, image toggles, and the 3D lobe viewer.
   Plain script, no network. Once the page has been read, it loads the vtk.js runtime
   (vtk-viewer.js, ~1 MB) where the browser has WebGL; the runtime calls window.loadDataSet.
   Without WebGL the page keeps its static lobe image and says why. */
(function () {
  "use strict";
  const $ = (sel, root) => (root || document).querySelector(sel);
  const $$ = (sel, root) => Array.from((root || document).querySelectorAll(sel));

  function cellValue(row, i, type) {
    const cell = row.children[i];
    const raw = cell.hasAttribute("data-v") ? cell.getAttribute("data-v") : cell.textContent.trim();
    if (type !== "num") return raw.toLowerCase();
    const v = parseFloat(raw);
    return Number.isFinite(v) ? v : Infinity; // blanks sort last
  }

  function makeSortable(table) {
    $$("thead th", table).forEach((th, i) => {
      const type = th.dataset.type || "text";
      if (type === "none") return;
      th.classList.add("sort");
      th.tabIndex = 0;
      const sort = () => {
        const dir = th.dataset.dir === "asc" ? "desc" : "asc";
        $$("thead th", table).forEach((o) => delete o.dataset.dir);
        th.dataset.dir = dir;
        const body = table.tBodies[0];
        const rows = Array.from(body.rows);
        rows.sort((a, b) => {
          const x = cellValue(a, i, type), y = cellValue(b, i, type);
          return (x < y ? -1 : x > y ? 1 : 0) * (dir === "asc" ? 1 : -1);
        });
        rows.forEach((r) => body.appendChild(r));
      };
      th.addEventListener("click", sort);
      th.addEventListener("keydown", (e) => { if (e.key === "Enter") sort(); });
    });
  }

  function makeFilter(input, table) {
    const shown = $("#shown");
    const apply = () => {
      const words = input.value.toLowerCase().split(/\s+/).filter(Boolean);
      let n = 0;
      Array.from(table.tBodies[0].rows).forEach((row) => {
        const text = row.textContent.toLowerCase();
        const ok = words.every((w) => text.includes(w));
        row.hidden = !ok;
        n += ok ? 1 : 0;
      });
      if (shown) shown.textContent = words.length ? `${n} shown` : "";
    };
    input.addEventListener("input", apply);
  }

  function imageToggles() {
    $$(".toggle").forEach((box) => {
      const img = document.getElementById(box.dataset.target);
      $$("input", box).forEach((inp) => inp.addEventListener("change", () => { img.src = inp.value; }));
    });
  }

  /* -- 3D lobes ------------------------------------------------------------------------------ */
  const lobes = { info: null, rw: null, ready: false, started: false };
  window.brdfdbLobes = lobes;

  function fmt(v) { return v >= 100 || v < 0.01 ? v.toExponential(1) : v.toPrecision(3); }

  function state() {
    const form = $("#lobe-controls");
    return {
      inc: parseInt(form.elements.inc.value || "0", 10),
      radius: form.elements.radius.value,
      colour: form.elements.colour.value,
      models: new Set($$("input[name=model]:checked", form).map((i) => i.value)),
    };
  }

  function legend(st) {
    const info = lobes.info, box = $("#lobe-legend");
    const peak = info.peaks[st.radius][st.inc];
    const what = st.radius === "f" ? "f" : "f · cos θo";
    const ticks = $$(".ticks span", box);
    let grad, labels, caption;
    if (st.colour === "residual") {
      const r = info.residual[st.radius][st.inc];
      grad = info.gradients.residual;
      labels = [`−${r} (${2 ** -r}×)`, "0 (equal)", `+${r} (${2 ** r}×)`];
      caption = `log2(fit / measured) of ${what}; red: fit too bright, blue: too dark; measured grey lines`;
    } else if (st.colour === "model") {
      grad = "linear-gradient(to right, #c7c7c7, #c7c7c7)";
      labels = ["", "", ""];
      caption = `radius ${what} (sr⁻¹); measured: grey surface; fits: wireframes in their model colours (swatches above)`;
    } else {
      grad = info.gradients.value;
      labels = [fmt(peak * 10 ** -info.decades), fmt(peak * 10 ** (-info.decades / 2)), fmt(peak)];
      caption = `${what} (sr⁻¹), log colour scale`;
    }
    $(".bar", box).style.background = grad;
    ticks.forEach((t, i) => { t.textContent = labels[i]; });
    $(".caption", box).textContent = caption;
    // anisotropic pages name each view in full (theta_i and the light's azimuth from the tangent)
    const where = info.labels ? info.labels[st.inc] : `θi = ${info.incidence[st.inc]}°`;
    $("#lobe-peak").textContent = `Measured peak at ${where}: ${fmt(peak)} sr⁻¹ (radius 1).`;
  }

  /* The synchronised scene brings its own renderer besides the viewer's empty default one. */
  function sceneRenderer() {
    let best = null;
    (lobes.rw ? lobes.rw.getRenderers() : []).forEach((r) => {
      if (!best || r.getActors().length > best.getActors().length) best = r;
    });
    return best;
  }

  function sceneActors() {
    const r = sceneRenderer();
    return r ? r.getActors() : [];
  }

  function apply() {
    if (!lobes.ready) return;
    const st = state();
    const actors = sceneActors();
    lobes.info.manifest.forEach((m, i) => {
      let on = m.inc === st.inc;
      if (on && m.kind === "lobe") on = m.radius === st.radius && m.colour === st.colour && st.models.has(m.model);
      actors[i].setVisibility(on);
    });
    legend(st);
    const view = `${st.inc}/${st.radius}`;
    if (lobes.view !== view) { // a new lobe set: fit it in view, keeping the direction of view
      sceneRenderer().resetCamera();
      lobes.view = view;
    }
    lobes.rw.render();
    $("#lobe-viewer").dataset.state = `inc=${st.inc} radius=${st.radius} colour=${st.colour} models=${[...st.models].join(",")}`;
  }
  lobes.apply = apply;

  /* "#only-lobes" shows the 3D section alone (for screenshots and small screens); once the scene
     is loaded, "&inc=K", "&radius=f|fcos", "&colour=model|value|residual" pick those settings and
     "&toggle=ID" clicks that model's check box, as a user would. */
  function hashOptions() {
    const parts = location.hash.replace(/^#/, "").split("&");
    const opts = { only: parts.includes("only-lobes"), toggle: [], set: [] };
    parts.forEach((p) => {
      const [key, value] = p.split("=").map(decodeURIComponent);
      if (key === "toggle") opts.toggle.push(value);
      else if (["inc", "radius", "colour"].includes(key)) opts.set.push([key, value]);
    });
    return opts;
  }

  function hashToggles() {
    hashOptions().set.forEach(([key, value]) => {
      const radio = $$(`#lobe-controls input[name=${key}]`).find((i) => i.value === value);
      if (radio) radio.click();
    });
    hashOptions().toggle.forEach((id) => {
      const box = $$("#lobe-controls input[name=model]").find((i) => i.value === id);
      if (box) box.click();
    });
  }

  function waitForActors(tries) {
    const n = sceneActors().length;
    $("#lobe-viewer").dataset.actors = String(n);
    if (n >= lobes.info.manifest.length) {
      lobes.ready = true;
      document.body.dataset.viewer = "ready";
      apply();
      hashToggles();
      return;
    }
    if (tries > 0) setTimeout(() => waitForActors(tries - 1), 100);
    else console.warn(`3D lobes: ${n} of ${lobes.info.manifest.length} actors loaded`);
  }

  window.loadDataSet = function () {
    const el = $("#lobe-viewer"), infoEl = $("#lobe-info"), sceneEl = $("#lobe-scene");
    if (lobes.started || !el || !infoEl || !sceneEl || !window.OfflineLocalView) return;
    lobes.started = true;
    lobes.info = JSON.parse(infoEl.textContent);
    window.OfflineLocalView.load(el, { base64Str: sceneEl.textContent.trim() });
    lobes.rw = window.global.renderWindow;
    $$("#lobe-controls input").forEach((inp) => inp.addEventListener("change", apply));
    waitForActors(200);
  };

  /* Why the interactive view cannot run here ("" when it can). */
  function webglProblem() {
    try {
      const canvas = document.createElement("canvas");
      if (canvas.getContext("webgl2") || canvas.getContext("webgl")) return "";
    } catch (e) { /* a browser that throws has no WebGL either */ }
    return "this browser gives the page no WebGL (3D graphics are switched off or not supported)";
  }

  function startViewer() {
    const el = $("#lobe-viewer");
    if (!el) return;
    const why = webglProblem();
    if (why) {
      const status = $("#lobe-status");
      status.textContent = `The interactive 3D view is not shown: ${why}. The static view below shows ` +
        "the same lobes (measured surface and the best and kept fits).";
      status.hidden = false;
      $(".viewer-wrap").hidden = true;
      document.body.dataset.viewer = "static";
      return;
    }
    document.body.dataset.viewer = "loading";
    const script = document.createElement("script");
    script.src = el.dataset.runtime;
    script.async = true;
    document.body.appendChild(script);
  }

  document.addEventListener("DOMContentLoaded", () => {
    if (hashOptions().only) document.body.classList.add("only-lobes");
    $$("table.sortable").forEach(makeSortable);
    const filter = $("#filter"), table = $("#materials");
    if (filter && table) makeFilter(filter, table);
    imageToggles();
    startViewer();
  });
})();
