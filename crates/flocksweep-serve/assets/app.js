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
  // The observable each figure is drawn for, where the user chose another than its own.
  const chosen = {};
  let observables = JSON.parse(section.dataset.observables || "[]");

  const obsQuery = (n) => (chosen[n] ? `&obs=${encodeURIComponent(chosen[n])}` : "");
  const figureUrl = (n, v) => `/api/figure?id=${q}&n=${n}&v=${v}${obsQuery(n)}`;
  const downloadUrl = (n, format) =>
    `/api/figure?id=${q}&n=${n}${obsQuery(n)}&format=${format}&download=true`;

  // A figure's bar: the observable it draws, and its downloads (kept as the choice changes).
  function figureBar(n, own) {
    const select = el("select", { class: "obs", "data-n": n, title: "the observable drawn" });
    for (const o of observables.length ? observables : [own]) {
      const option = el("option", { value: o }, o);
      if (o === (chosen[n] || own)) option.selected = true;
      select.append(option);
    }
    select.addEventListener("change", () => {
      chosen[n] = select.value === own ? undefined : select.value;
      const img = section.querySelector(`img.diagram[data-n="${n}"]`);
      img.src = figureUrl(n, section.dataset.version);
      const fig = img.closest("figure");
      fig.querySelector(".hover").hidden = true;
      // The caption is the figure's file stem, which starts with the observable drawn.
      const caption = fig.querySelector("figcaption");
      caption.dataset.stem = caption.dataset.stem || caption.textContent;
      caption.textContent = select.value + caption.dataset.stem.slice(own.length);
      updateDownloads(n);
    });
    const png = el("a", { class: "download-png", href: downloadUrl(n, "png") }, "PNG");
    const svg = el("a", { class: "download-svg", href: downloadUrl(n, "svg") }, "SVG");
    return el("div", { class: "figbar" }, select, " ", png, " ", svg);
  }

  function updateDownloads(n) {
    const bar = section.querySelector(`select.obs[data-n="${n}"]`).parentElement;
    bar.querySelector(".download-png").href = downloadUrl(n, "png");
    bar.querySelector(".download-svg").href = downloadUrl(n, "svg");
  }

  // The server's figures get their bars; so does each figure drawn below.
  for (const fig of section.querySelectorAll("figure")) {
    const img = fig.querySelector("img.diagram");
    fig.prepend(figureBar(+img.dataset.n, img.dataset.obs));
    fig.append(el("div", { class: "hover", hidden: "" }));
  }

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
        figureBar(f.n, f.observable),
        el("img", { class: "diagram", "data-n": f.n, "data-obs": f.observable, alt: f.name, width: f.width, height: f.height, src: figureUrl(f.n, v) }),
        el("figcaption", {}, f.name),
        el("div", { class: "hover", hidden: "" })));
    }
    section.dataset.version = v;
  }

  async function tick() {
    try {
      const s = await getJSON(`/api/state?id=${q}`);
      document.getElementById("status").innerHTML = s.status_html;
      if (s.figures_version !== version) {
        version = s.figures_version;
        if (s.observables) observables = s.observables;
        renderFigures(s.figures, version);
      }
    } catch (e) {
      document.getElementById("status").textContent = `Cannot reach the server (${e.message}); trying again.`;
    }
    setTimeout(tick, SWEEP_POLL_MS);
  }
  setTimeout(tick, SWEEP_POLL_MS);

  // Pixels of the figure's own size under a mouse event.
  function pixel(img, ev) {
    const rect = img.getBoundingClientRect();
    return [
      (ev.clientX - rect.left) * img.naturalWidth / rect.width,
      (ev.clientY - rect.top) * img.naturalHeight / rect.height,
    ];
  }
  const pickUrl = (img, [px, py]) =>
    `/api/pick?id=${q}&n=${img.dataset.n}&px=${px.toFixed(1)}&py=${py.toFixed(1)}${obsQuery(img.dataset.n)}`;

  const hint = document.getElementById("point-hint");
  section.addEventListener("click", async (ev) => {
    const img = ev.target.closest("img.diagram");
    if (!img) return;
    try {
      const p = await getJSON(pickUrl(img, pixel(img, ev)));
      mark(img, p.at);
      await showPoint(p);
    } catch (e) {
      hint.textContent = e.message;
    }
  });

  // Hover: the value under the pointer, ± its standard error, and its realizations. One
  // request at a time; the latest position waits for it.
  let hovering = null;
  let waiting = null;
  async function hover(img, at, box) {
    if (hovering) { waiting = [img, at, box]; return; }
    hovering = true;
    try {
      const r = await fetch(pickUrl(img, at), { cache: "no-store" });
      if (r.ok) {
        const p = await r.json();
        box.replaceChildren(...hoverText(p));
        box.hidden = false;
        box.style.left = `${img.offsetLeft + p.at[0] * img.clientWidth / img.naturalWidth + 12}px`;
        box.style.top = `${img.offsetTop + p.at[1] * img.clientHeight / img.naturalHeight + 12}px`;
      } else {
        box.hidden = true;
      }
    } catch (e) {
      box.hidden = true;
    }
    hovering = null;
    if (waiting) { const w = waiting; waiting = null; hover(...w); }
  }
  section.addEventListener("mousemove", (ev) => {
    const img = ev.target.closest("img.diagram");
    if (!img) return;
    hover(img, pixel(img, ev), img.closest("figure").querySelector(".hover"));
  });
  section.addEventListener("mouseout", (ev) => {
    const img = ev.target.closest("img.diagram");
    if (img && !img.contains(ev.relatedTarget)) {
      waiting = null;
      img.closest("figure").querySelector(".hover").hidden = true;
    }
  });

  const num = (x) => (x === null || x === undefined ? "–" : String(+x.toPrecision(4)));
  function hoverText(p) {
    const o = p.observable;
    const where = p.values.map((v) => `${v.name} = ${num(v.value)}`).join(", ");
    if (o.realizations === 0) {
      return [el("b", { class: "hover-value" }, "not computed yet"), el("br"), where];
    }
    const value = o.value === null ? "no value" : num(o.value) + (o.sem === null || o.sem === undefined ? "" : ` ± ${num(o.sem)}`);
    const runs = o.realizations === null ? "" :
      ` (${o.realizations} realization${o.realizations === 1 ? "" : "s"}${o.failed ? `, ${o.failed} failed` : ""})`;
    return [el("b", { class: "hover-value" }, `${o.label} = ${value}`), runs, el("br"), where];
  }

  // A ring on the picked point, over the figure (kept where it is as the figure updates).
  function mark(img, at) {
    document.querySelectorAll(".picked").forEach((m) => m.remove());
    const fig = img.closest("figure");
    const ring = el("span", { class: "picked" });
    ring.style.left = `${img.offsetLeft + at[0] * img.clientWidth / img.naturalWidth}px`;
    ring.style.top = `${img.offsetTop + at[1] * img.clientHeight / img.naturalHeight}px`;
    fig.append(ring);
  }

  // The rows a point's panel shows first; the rest are folded.
  const KEY_ROWS = ["status", "theta_err", "clusters", "polarization", "spread", "lambda2_g0", "clusters_stable"];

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
    const drawn = Object.values(chosen).filter(Boolean);
    const key = [...new Set([...KEY_ROWS, ...drawn])].filter((c) => t.columns.includes(c));
    const rest = t.columns.filter((c, i) => i !== ri && !key.includes(c));
    const table = (columns, withButtons) => {
      const tbl = el("table", { class: "rows", "data-point": p.point });
      const head = el("tr", {}, el("th", {}, "realization"));
      for (const row of t.rows) head.append(el("th", {}, row[ri]));
      tbl.append(head);
      if (withButtons) {
        const buttons = el("tr", { class: "buttons" }, el("th", {}, "replay"));
        for (const row of t.rows) {
          const r = row[ri];
          buttons.append(el("td", {},
            el("button", { class: "replay-snapshot", onclick: () => replay(p.point, r, "snapshot") }, "snapshot"),
            el("button", { class: "replay-animation", onclick: () => replay(p.point, r, "animation") }, "animation")));
        }
        tbl.append(buttons);
      }
      for (const c of columns) {
        const i = t.columns.indexOf(c);
        const tr = el("tr", {}, el("th", {}, c));
        for (const row of t.rows) tr.append(cell(row[i]));
        tbl.append(tr);
      }
      return tbl;
    };
    box.replaceChildren(
      el("div", { class: "scroll" }, table(key, true)),
      el("details", { class: "all-columns" },
        el("summary", {}, `all ${rest.length} other columns`),
        el("div", { class: "scroll" }, table(rest, false))));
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
