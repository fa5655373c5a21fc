// flocksweep serve: keeps the index and a sweep's page live, and handles clicks on diagrams.
// Plain script, no build step, nothing fetched but this server's own routes.
"use strict";

const INDEX_POLL_MS = 2000;
const SWEEP_POLL_MS = 1500;

async function fetchOk(url) {
  const r = await fetch(url, { cache: "no-store" });
  if (!r.ok) throw new Error((await r.text()).trim() || r.statusText);
  return r;
}

const getJSON = async (url) => (await fetchOk(url)).json();

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function indexPage() {
  const tbody = document.querySelector("#sweeps tbody");
  const note = document.getElementById("updated");
  async function tick() {
    try {
      tbody.innerHTML = await (await fetchOk("/api/index-rows")).text();
      note.textContent = `Updated ${new Date().toLocaleTimeString()}; updates by itself every 2 s.`;
    } catch (e) {
      note.textContent = `Cannot reach the server (${e.message}); trying again.`;
    }
    setTimeout(tick, INDEX_POLL_MS);
  }
  setTimeout(tick, INDEX_POLL_MS);
}

function sweepPage() {
  const id = document.body.dataset.id;
  const q = encodeURIComponent(id);
  const section = document.getElementById("diagrams");
  let version = document.body.dataset.version;
  section.dataset.version = version;

  const figureUrl = (n, v) => `/api/figure?id=${q}&n=${n}&v=${v}`;

  function renderFigures(figs, v) {
    const imgs = section.querySelectorAll("img.diagram");
    if (imgs.length === figs.length && figs.length > 0) {
      // Swap each image once its new version has loaded: no flicker.
      let left = figs.length;
      figs.forEach((f, i) => {
        const next = new Image();
        next.onload = next.onerror = () => {
          imgs[i].src = next.src;
          if (--left === 0) section.dataset.version = v;
        };
        next.src = figureUrl(f.n, v);
      });
      return;
    }
    section.replaceChildren();
    if (figs.length === 0) {
      section.append(el("p", { class: "empty" }, "No diagram yet."));
    }
    for (const f of figs) {
      section.append(el("figure", {},
        el("img", { class: "diagram", "data-n": f.n, alt: f.name, width: f.width, height: f.height, src: figureUrl(f.n, v) }),
        el("figcaption", {}, f.name)));
    }
    section.dataset.version = v;
  }

  async function tick() {
    try {
      const s = await getJSON(`/api/state?id=${q}`);
      document.getElementById("status").innerHTML = s.status_html;
      if (s.figures_version !== version) {
        version = s.figures_version;
        renderFigures(s.figures, version);
      }
    } catch (e) {
      document.getElementById("status").textContent = `Cannot reach the server (${e.message}); trying again.`;
    }
    setTimeout(tick, SWEEP_POLL_MS);
  }
  setTimeout(tick, SWEEP_POLL_MS);

  const hint = document.getElementById("point-hint");
  section.addEventListener("click", async (ev) => {
    const img = ev.target.closest("img.diagram");
    if (!img) return;
    const rect = img.getBoundingClientRect();
    const px = (ev.clientX - rect.left) * img.naturalWidth / rect.width;
    const py = (ev.clientY - rect.top) * img.naturalHeight / rect.height;
    try {
      const p = await getJSON(`/api/pick?id=${q}&n=${img.dataset.n}&px=${px.toFixed(1)}&py=${py.toFixed(1)}`);
      mark(img, p.at);
      await showPoint(p);
    } catch (e) {
      hint.textContent = e.message;
    }
  });

  // A ring on the picked point, over the figure (kept where it is as the figure updates).
  function mark(img, at) {
    document.querySelectorAll(".picked").forEach((m) => m.remove());
    const fig = img.closest("figure");
    const ring = el("span", { class: "picked" });
    ring.style.left = `${img.offsetLeft + at[0] * img.clientWidth / img.naturalWidth}px`;
    ring.style.top = `${img.offsetTop + at[1] * img.clientHeight / img.naturalHeight}px`;
    fig.append(ring);
  }

  async function showPoint(p) {
    const where = p.values.map((v) => `${v.name} = ${+v.value.toPrecision(6)}`).join(", ");
    hint.textContent = `Point ${p.point}: ${where}` +
      (p.snapped ? " (the nearest node the refinement computed)" : "");
    const t = await getJSON(`/api/point?id=${q}&point=${p.point}`);
    const box = document.getElementById("point-rows");
    if (t.rows.length === 0) {
      box.replaceChildren(el("p", {}, "No realization of this point has finished yet."));
      return;
    }
    const ri = t.columns.indexOf("realization");
    const table = el("table", { class: "rows", "data-point": p.point });
    const head = el("tr", {}, el("th", {}, "realization"));
    const buttons = el("tr", { class: "buttons" }, el("th", {}, "replay"));
    for (const row of t.rows) {
      const r = row[ri];
      head.append(el("th", {}, r));
      buttons.append(el("td", {},
        el("button", { class: "replay-snapshot", onclick: () => replay(p.point, r, "snapshot") }, "snapshot"),
        " ",
        el("button", { class: "replay-animation", onclick: () => replay(p.point, r, "animation") }, "animation")));
    }
    table.append(head, buttons);
    t.columns.forEach((c, i) => {
      if (i === ri) return;
      const tr = el("tr", {}, el("th", {}, c));
      for (const row of t.rows) tr.append(cell(row[i]));
      table.append(tr);
    });
    box.replaceChildren(table);
  }

  // A long number shown to 6 significant digits, a long text (a job key) cut short; either
  // in full on hover.
  function cell(text) {
    const x = Number(text);
    if (text !== "" && Number.isFinite(x) && text.length > 10) {
      return el("td", { title: text }, String(+x.toPrecision(6)));
    }
    if (text.length > 16) return el("td", { title: text }, text.slice(0, 10) + "…");
    return el("td", {}, text);
  }

  async function replay(point, r, what) {
    const box = document.getElementById("replay");
    box.replaceChildren(el("p", { class: "working" }, `Replaying realization ${r} of point ${point} (${what})…`));
    try {
      const res = await fetchOk(`/api/replay?id=${q}&point=${point}&realization=${r}&what=${what}`);
      const url = URL.createObjectURL(await res.blob());
      box.replaceChildren(
        el("p", {}, `Replay of point ${point}, realization ${r}: ${what}`),
        el("img", { id: "replay-image", "data-what": what, alt: `${what} of point ${point}, realization ${r}`, src: url }));
    } catch (e) {
      box.replaceChildren(el("p", { class: "error" }, e.message));
    }
  }
}

document.addEventListener("DOMContentLoaded", () => {
  if (document.body.dataset.page === "index") indexPage();
  if (document.body.dataset.page === "sweep") sweepPage();
});
