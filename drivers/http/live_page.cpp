// The live view's page (see live_server.hpp): HTML, CSS, script and SVG in one raw string.
#include "drivers/http/live_server.hpp"

namespace sylva::http {

const char* live_page_html() {
  return R"SYLVA_PAGE(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>sylva live view</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
  body { margin: 0; font: 13px/1.35 system-ui, sans-serif; background: #f4f4ef; color: #222;
         display: flex; height: 100vh; }
  #map { flex: 1; min-width: 0; }
  #map svg { width: 100%; height: 100%; display: block; background: #fbfbf7; }
  #side { width: 330px; padding: 10px 14px; overflow-y: auto; background: #fff;
          border-left: 1px solid #ccc; }
  h1 { font-size: 16px; margin: 0 0 6px; }
  h2 { font-size: 13px; margin: 12px 0 4px; color: #555; text-transform: uppercase; }
  table { border-collapse: collapse; width: 100%; }
  td { padding: 1px 4px; } td.v { text-align: right; font-variant-numeric: tabular-nums; }
  .bar { height: 12px; background: #ddd; border-radius: 3px; position: relative; }
  .bar div { height: 100%; border-radius: 3px; background: #3a7; }
  .bar.over div { background: #c33; }
  #warnings li { color: #a30; } #warnings.none { color: #777; }
  .dot { display: inline-block; width: 10px; height: 10px; border-radius: 50%; margin-right: 4px; }
  #conn.live { color: #272; } #conn.lost { color: #a30; }
  svg text { font-size: 10px; fill: #222; paint-order: stroke; stroke: #fff; stroke-width: 2px; }
</style>
</head>
<body data-version="0">
<div id="map"><svg id="svg" xmlns="http://www.w3.org/2000/svg">
  <g id="terrain"></g><g id="trajectory"></g><g id="trees"></g><g id="labels"></g>
</svg></div>
<div id="side">
  <h1>sylva live view</h1>
  <div><span id="conn">connecting</span> &middot; snapshot <span id="version">-</span>
    &middot; <span id="mission">-</span></div>
  <h2>Payload</h2>
  <div id="payload">none yet</div>
  <h2>Trees</h2>
  <table>
    <tr><td><span class="dot" style="background:#999"></span>detected</td><td class="v" id="n_detected">0</td></tr>
    <tr><td><span class="dot" style="background:#e90"></span>waiting for coverage</td><td class="v" id="n_waiting">0</td></tr>
    <tr><td><span class="dot" style="background:#282"></span>reconstructed</td><td class="v" id="n_reconstructed">0</td></tr>
  </table>
  <h2>Scheduler and data</h2>
  <table id="health"></table>
  <h2>Warnings</h2>
  <ul id="warnings"></ul>
</div>
<script>
"use strict";
const NS = "http://www.w3.org/2000/svg";
const COLOURS = { detected: "#999", waiting: "#e90", reconstructed: "#282" };
let busy = false, again = false;

function el(name, attrs, parent) {
  const e = document.createElementNS(NS, name);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}
function text(id, value) { document.getElementById(id).textContent = value; }
function fmt(v, digits) { return v === null || v === undefined ? "-" : Number(v).toFixed(digits); }
async function json(path) {
  const r = await fetch(path, { cache: "no-store" });
  if (!r.ok) throw new Error(path + ": HTTP " + r.status);
  return r.json();
}

function draw(status, trees, trajectory, terrain) {
  const svg = document.getElementById("svg");
  const W = svg.clientWidth || 800, H = svg.clientHeight || 600;
  // The extent: trajectory, trees and terrain, with a margin; north up, one scale for x and y.
  const xs = [], ys = [];
  for (const p of trajectory.points) { xs.push(p[0]); ys.push(p[1]); }
  for (const t of trees.trees) { xs.push(t.x_m); ys.push(t.y_m); }
  if (terrain.nx > 0) {
    xs.push(terrain.origin_x_m, terrain.origin_x_m + (terrain.nx - 1) * terrain.cell_m);
    ys.push(terrain.origin_y_m, terrain.origin_y_m + (terrain.ny - 1) * terrain.cell_m);
  }
  if (xs.length === 0) { xs.push(-10, 10); ys.push(-10, 10); }
  const x0 = Math.min(...xs) - 2, x1 = Math.max(...xs) + 2;
  const y0 = Math.min(...ys) - 2, y1 = Math.max(...ys) + 2;
  const s = Math.min(W / (x1 - x0), H / (y1 - y0));
  const ox = (W - s * (x1 - x0)) / 2, oy = (H - s * (y1 - y0)) / 2;
  const X = x => ox + (x - x0) * s, Y = y => H - oy - (y - y0) * s;

  const gTerrain = document.getElementById("terrain");
  gTerrain.replaceChildren();
  if (terrain.nx > 0 && terrain.min_m !== null) {
    const span = Math.max(terrain.max_m - terrain.min_m, 0.01), c = terrain.cell_m;
    for (let iy = 0; iy < terrain.ny; ++iy) {
      for (let ix = 0; ix < terrain.nx; ++ix) {
        const h = terrain.height_m[iy * terrain.nx + ix];
        if (h === null) continue;
        const f = (h - terrain.min_m) / span;
        const x = terrain.origin_x_m + ix * c, y = terrain.origin_y_m + iy * c;
        el("rect", { x: X(x - c / 2), y: Y(y + c / 2), width: c * s + 0.5, height: c * s + 0.5,
                     fill: `rgb(${Math.round(205 - 70 * f)},${Math.round(215 - 40 * f)},${Math.round(185 - 80 * f)})`,
                     class: "terrain-cell" }, gTerrain);
      }
    }
  }
  const gPath = document.getElementById("trajectory");
  gPath.replaceChildren();
  if (trajectory.points.length > 0) {
    el("polyline", { points: trajectory.points.map(p => X(p[0]) + "," + Y(p[1])).join(" "),
                     fill: "none", stroke: "#2468c8", "stroke-width": 2, id: "path" }, gPath);
    const c = trajectory.current;
    el("circle", { cx: X(c[0]), cy: Y(c[1]), r: 6, fill: "#2468c8", stroke: "#fff",
                   "stroke-width": 2, id: "sensor" }, gPath);
  }
  // A scale bar: the largest of 1, 2, 5, 10, 20, 50 m shorter than a fifth of the width.
  let bar = 1;
  for (const m of [2, 5, 10, 20, 50, 100]) if (m * s < W / 5) bar = m;
  gPath.appendChild(el("line", { x1: 16, y1: H - 16, x2: 16 + bar * s, y2: H - 16, stroke: "#222",
                                 "stroke-width": 3 }));
  el("text", { x: 16, y: H - 22 }, gPath).textContent = bar + " m";
  const gTrees = document.getElementById("trees"), gLabels = document.getElementById("labels");
  gTrees.replaceChildren();
  gLabels.replaceChildren();
  for (const t of trees.trees) {
    const r = Math.max(3, (t.dbh_m !== null ? t.dbh_m : 0.2) / 2 * s);
    const c = el("circle", { cx: X(t.x_m), cy: Y(t.y_m), r: r, fill: COLOURS[t.state] || "#f0f",
                             stroke: "#fff", "stroke-width": 1, "data-tree-id": t.id,
                             "data-state": t.state, class: "tree" }, gTrees);
    let note = "";
    if (t.state === "reconstructed") note = t.dbh_m !== null ? fmt(t.dbh_m * 100, 0) + " cm" : "no DBH";
    else if (t.state === "waiting") note = t.missing_angle_deg > 0 ? fmt(t.missing_angle_deg, 0) + "\u00b0 missing"
                                                                  : fmt(t.missing_distance_m, 1) + " m closer";
    el("title", {}, c).textContent = "tree " + t.id + ": " + t.state + (note ? " (" + note + ")" : "") +
        ", coverage " + fmt(t.coverage_deg, 0) + "\u00b0";
    if (note) el("text", { x: X(t.x_m) + r + 2, y: Y(t.y_m) + 3 }, gLabels).textContent = note;
  }

  // The side panel.
  text("version", status.version);
  text("mission", status.mission);
  const p = status.payload, payload = document.getElementById("payload");
  if (p) {
    const frac = Math.min(p.deadline_fraction, 1);
    payload.innerHTML = `#${status.payloads}: ${fmt(p.latency_s, 3)} s of ${fmt(p.deadline_s, 1)} s deadline
      <div class="bar${p.over_deadline ? " over" : ""}" id="deadline-bar"><div style="width:${(100 * frac).toFixed(1)}%"></div></div>
      <table><tr><td>points / clusters</td><td class="v">${p.points} / ${p.clusters}</td></tr>
      <tr><td>segmentation</td><td class="v">${fmt(p.segmentation_ms, 1)} ms</td></tr>
      <tr><td>tree manager</td><td class="v">${fmt(p.tree_manager_ms, 1)} ms</td></tr>
      <tr><td>terrain</td><td class="v">${fmt(p.terrain_ms, 1)} ms</td></tr>
      <tr><td>reconstruction (${p.reconstructions})</td><td class="v">${fmt(p.reconstruction_ms, 1)} ms</td></tr></table>`;
  }
  text("n_detected", status.trees.detected);
  text("n_waiting", status.trees.waiting);
  text("n_reconstructed", status.trees.reconstructed);
  const d = status.dropped, g = status.degradation, k = status.disk;
  document.getElementById("health").innerHTML =
    `<tr><td>degradation step</td><td class="v">${g.level} (highest ${g.highest})</td></tr>
     <tr><td>deadline misses</td><td class="v">${g.deadline_misses}</td></tr>
     <tr><td>scans dropped (ingest / scheduler)</td><td class="v">${d.scans_ingest} / ${d.scans_by_scheduler}</td></tr>
     <tr><td>payloads dropped / without pose</td><td class="v">${d.payloads_by_scheduler} / ${d.payloads_without_pose}</td></tr>
     <tr><td>disk free</td><td class="v">${k.free_mb === null ? "?" : fmt(k.free_mb / 1024, 1) + " GB"}</td></tr>`;
  const w = document.getElementById("warnings");
  w.replaceChildren();
  w.className = status.warnings.length ? "" : "none";
  if (!status.warnings.length) w.textContent = "none";
  for (const m of status.warnings) { const li = document.createElement("li"); li.textContent = m; w.appendChild(li); }
  document.body.dataset.trees = trees.trees.length;
  document.body.dataset.mission = status.mission;
  document.body.dataset.version = status.version;  // last: the drawing above is complete
}

async function refresh() {
  if (busy) { again = true; return; }
  busy = true;
  try {
    do {
      again = false;
      const status = await json("/api/status");
      const v = "?version=" + status.version;
      const [trees, trajectory, terrain] = await Promise.all(
        [json("/api/trees" + v), json("/api/trajectory" + v), json("/api/terrain" + v)]);
      draw(status, trees, trajectory, terrain);
    } while (again);
  } catch (e) {
    text("conn", "error: " + e.message);
  } finally {
    busy = false;
  }
}

function connect() {
  const events = new EventSource("/events");
  events.addEventListener("snapshot", () => refresh());
  events.onopen = () => { const c = document.getElementById("conn"); c.textContent = "live"; c.className = "live"; };
  events.onerror = () => { const c = document.getElementById("conn"); c.textContent = "reconnecting"; c.className = "lost"; };
}
// `/?once`: draw the latest snapshot and do not subscribe (a headless browser with a virtual time
// budget waits for open connections, so a still image of the walk needs a page without one).
const once = new URLSearchParams(location.search).has("once");
window.addEventListener("resize", () => refresh());
refresh().then(() => { if (once) text("conn", "snapshot only (?once)"); else connect(); });
</script>
</body>
</html>
)SYLVA_PAGE";
}

}  // namespace sylva::http
