// Reparto's viewer page: the tree, the blackboard, the map, the wrist camera
// and a timeline at one selected tick of a log or of a running mission.
// No libraries: the data is the log's tick model, served by framework/view.
"use strict";

const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
const NODE_W = 150, NODE_H = 34, GAP_X = 14, GAP_Y = 34;
const COLORS = { SUCCESS: "#2e9e4f", FAILURE: "#d13b3b", RUNNING: "#e0a800", INVALID: "#7b5cc4" };

const view = {
  meta: null, timeline: { bars: [], markers: [] }, ports: {}, state: null, tick: 0,
  playing: false, speed: 1, follow: false, live: false, collapsed: new Set(), selected: null,
  mapImage: null, cam: { scale: 40, x: 0, y: 0, user: false }, request: 0, generation: null,
  sizes: new Map(), staticMap: null, bbKeys: null, siteKey: undefined, treeScroll: { left: 0, top: 0 },
};

// ------------------------------------------------------------------ data
async function getJSON(url) {
  const r = await fetch(url, { cache: "no-store" });
  const body = await r.json().catch(() => ({ error: `${r.status} ${r.statusText}` }));
  if (!r.ok) throw new Error(body.error || `${r.status} ${r.statusText}`);
  return body;
}

function banner(text, isError) {
  const b = $("banner");
  b.hidden = !text;
  b.textContent = text || "";
  b.className = isError ? "error" : "";
}

async function load(keepTick, head) {
  // head: a live run's first head, drawn as it came (its state and
  // timeline), not asked for again
  const meta = await getJSON("/api/meta");
  view.meta = meta;
  view.live = meta.live;
  view.nodes = new Map(meta.nodes.map((n) => [n.id, n]));
  $("mission").textContent = `${meta.mission || "mission"}${meta.seed !== "" ? ` (seed ${meta.seed})` : ""}`;
  $("source").textContent = meta.live ? "live run" : meta.path;
  showOutcome(meta.outcome, meta.running);
  showNotes();
  $("follow").hidden = !meta.live;
  layoutTree();
  const siteKey = JSON.stringify(meta.site);
  if (siteKey !== view.siteKey) {  // the same site (a live run's, reloaded once its tree is known) keeps its map
    view.siteKey = siteKey;
    view.mapImage = null;
    view.staticMap = null;
    if (meta.site && meta.site.map) {
      const img = new Image();
      img.onload = () => { view.mapImage = img; drawMap(); };
      img.src = `/api/map.png?g=${Date.now()}`;
    }
  }
  const fromHash = parseHash();
  let tick = meta.first_tick;
  if (keepTick !== undefined) tick = keepTick;
  else if (fromHash !== null) tick = null;
  else if (meta.live) { view.follow = true; tick = meta.last_tick; }
  setRange();
  if (!meta.ticks) return;  // a live run that has not ticked yet: the feed will call again
  if (head && view.follow && keepTick === undefined && fromHash === null) {
    if (head.timeline) view.timeline = head.timeline;
    ++view.request;
    render(head.state);  // one redraw, no request of its own
    if (!head.timeline) refreshTimeline();
  } else {
    if (tick === null) await seekTime(fromHash); else await seek(tick);
    refreshTimeline();
  }
  getJSON("/api/ports").then((p) => { view.ports = p; if (view.selected !== null) showDetails(view.selected); }).catch(() => {});
}

function showNotes() {
  const meta = view.meta;
  const notes = [...meta.warnings];
  if (!meta.live && !meta.outcome) notes.push("this log was not finalized (the run was killed or is still being written): it shows what was written");
  banner(notes.join(" \u2014 "), false);
}

function showOutcome(outcome, running) {
  const el = $("outcome");
  const status = outcome ? outcome.status : running ? "RUNNING" : "INCOMPLETE";
  el.textContent = status + (outcome && outcome.reason ? `: ${outcome.reason}` : "");
  el.className = `badge ${status}`;
}

async function refreshTimeline() {
  try {
    view.timeline = await getJSON("/api/timeline");
    drawTimeline();
    drawTree();
  } catch (e) {
    banner(`timeline: ${e.message}`, true);
  }
}

function setRange() {
  const s = $("scrubber");
  s.min = view.meta.first_tick;
  s.max = view.meta.last_tick;
}

function parseHash() {
  const m = /t=([0-9.eE+-]+)/.exec(location.hash);
  return m ? parseFloat(m[1]) : null;
}

async function seekTime(t) {
  const id = ++view.request;
  const state = await getJSON(`/api/state?t=${t}`);
  if (id === view.request) render(state);
}

async function seek(tick) {
  const m = view.meta;
  tick = Math.max(m.first_tick, Math.min(m.last_tick, Math.round(tick)));
  const id = ++view.request;
  try {
    const state = await getJSON(`/api/state?tick=${tick}`);
    if (id === view.request) render(state);  // a later seek wins: older answers are dropped
  } catch (e) {
    banner(`tick ${tick}: ${e.message}`, true);
  }
}

function render(state) {
  view.state = state;
  if (state.warnings && state.warnings.length > view.meta.warnings.length) {
    view.meta.warnings = state.warnings;  // damage found by this read (a chunk's CRC failed)
    showNotes();
  }
  view.tick = state.tick;
  keepActiveInView();  // first: its scroll finds the layout clean (after the writes below it would force one)
  $("scrubber").value = state.tick;
  $("tick-label").textContent = `tick ${state.tick}`;
  $("clock").textContent = `t = ${state.t_s.toFixed(2)} s`;
  if (!(view.live && view.follow)) showTimeInUrl(false);
  drawTree();
  drawBlackboard();
  drawMap();
  drawCamera();
  drawTimeline();
  if (view.selected !== null) showDetails(view.selected);
  document.body.dataset.tick = state.tick;  // what has been drawn (tests, benchmarks)
  document.body.dataset.drawn = String(Number(document.body.dataset.drawn || 0) + 1);
}

function showTimeInUrl(now) {
  // The URL holds the selected time (#t=...), to share a moment. Replacing
  // it costs the browser's own process ~13 ms of CPU here (a history
  // entry), as much as the page's whole redraw: following a live run it is
  // not touched (the moment moves on; stopping to follow sets it), and
  // playing sets it at most once a second (pausing sets it).
  const t = performance.now();
  if (!view.state || (!now && view.playing && t - (view.hashAt || 0) < 1000)) return;
  view.hashAt = t;
  history.replaceState(null, "", `#t=${view.state.t_s.toFixed(2)}`);
}

// ------------------------------------------------------------------ tree
function visibleChildren(n) {
  return view.collapsed.has(n.id) ? [] : n.children.filter((c) => view.nodes.has(c));
}

function layoutTree() {
  const nodes = view.nodes;
  const roots = view.meta.nodes.filter((n) => n.parent === null);
  const pos = new Map();
  let slot = 0, depthMax = 0;
  const place = (n, depth) => {
    depthMax = Math.max(depthMax, depth);
    const kids = visibleChildren(n);
    if (!kids.length) { pos.set(n.id, { x: slot++, depth }); return; }
    kids.forEach((c) => place(nodes.get(c), depth + 1));
    const xs = kids.map((c) => pos.get(c).x);
    pos.set(n.id, { x: (Math.min(...xs) + Math.max(...xs)) / 2, depth });
  };
  roots.forEach((r) => place(r, 0));
  view.layout = pos;
  const svg = $("tree");
  svg.setAttribute("width", Math.max(1, slot) * (NODE_W + GAP_X) + GAP_X);
  svg.setAttribute("height", (depthMax + 1) * (NODE_H + GAP_Y) + 30);
  buildTreeSvg();
}

const px = (p) => GAP_X + p.x * (NODE_W + GAP_X);
const py = (p) => 8 + p.depth * (NODE_H + GAP_Y);

function svgEl(tag, attrs, parent) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  if (parent) parent.appendChild(el);
  return el;
}

function subtreeBox(id) {  // the drawn extent of a subtree's descendants
  let x0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const walk = (nid) => {
    const p = view.layout.get(nid);
    if (!p) return;
    x0 = Math.min(x0, px(p)); x1 = Math.max(x1, px(p) + NODE_W); y1 = Math.max(y1, py(p) + NODE_H);
    visibleChildren(view.nodes.get(nid)).forEach(walk);
  };
  walk(id);
  return { x0, x1, y1 };
}

function buildTreeSvg() {
  const svg = $("tree");
  svg.replaceChildren();
  const groups = svgEl("g", {}, svg), edges = svgEl("g", {}, svg), boxes = svgEl("g", {}, svg);
  view.svgNodes = new Map();
  view.svgEdges = new Map();
  for (const n of view.meta.nodes) {
    const p = view.layout.get(n.id);
    if (!p) continue;
    if (n.kind === "subtree") {
      const b = subtreeBox(n.id), top = py(p) - 4;
      svgEl("rect", { x: b.x0 - 6, y: top, width: b.x1 - b.x0 + 12, height: b.y1 - top + 6, rx: 6 }, svgEl("g", { class: "group" }, groups));
    }
    for (const c of visibleChildren(n)) {
      const q = view.layout.get(c);
      const x1 = px(p) + NODE_W / 2, y1 = py(p) + NODE_H, x2 = px(q) + NODE_W / 2, y2 = py(q);
      const e = svgEl("path", { class: "edge", d: `M${x1},${y1} C${x1},${y1 + GAP_Y / 2} ${x2},${y2 - GAP_Y / 2} ${x2},${y2}` }, edges);
      view.svgEdges.set(c, e);
    }
    const g = svgEl("g", { class: "node idle", transform: `translate(${px(p)},${py(p)})`, "data-id": n.id }, boxes);
    svgEl("rect", { width: NODE_W, height: NODE_H }, g);
    const title = svgEl("text", { x: 6, y: 13 }, g);
    title.textContent = clip((n.children.length && view.collapsed.has(n.id) ? "\u25B8 " : n.kind === "subtree" ? "\u25BE " : "") + n.name, 24);
    const kind = svgEl("text", { x: 6, y: 26, class: "kind" }, g);
    kind.textContent = clip(n.skill ? `skill ${n.skill}` : n.kind, 26);
    const fb = svgEl("text", { x: 2, y: NODE_H + 12, class: "feedback" }, g);
    const tip = svgEl("title", {}, g);
    g.addEventListener("click", (ev) => {
      if (n.kind === "subtree" && ev.offsetX !== undefined && ev.altKey) return;
      showDetails(n.id);
    });
    g.addEventListener("dblclick", () => {
      if (!n.children.length) return;
      if (view.collapsed.has(n.id)) view.collapsed.delete(n.id); else view.collapsed.add(n.id);
      layoutTree(); drawTree(); keepActiveInView();
    });
    view.svgNodes.set(n.id, { g, fb, tip, title, drawn: {} });
  }
}

function clip(s, n) { return s.length > n ? s.slice(0, n - 1) + "\u2026" : s; }

function attemptsSoFar(id, tick) {  // runs of a node started at or before this tick
  return view.timeline.bars.filter((b) => b[0] === id && b[1] <= tick).length;
}

function drawTree() {
  if (!view.state || !view.svgNodes) return;
  const visited = new Map(view.state.nodes.map((v) => [v.id, v]));
  for (const [id, el] of view.svgNodes) {
    const v = visited.get(id);
    let cls = "idle", fbText = "";
    if (v) {
      cls = v.status === "INVALID" ? "preempted" : v.status;
      if (v.status === "RUNNING" || v.status === "FAILURE") fbText = v.feedback || "";
    }
    const n = view.nodes.get(id);
    let extra = "";
    if (v && n.kind === "retry" && n.children.length) {
      const k = attemptsSoFar(n.children[0], view.tick) - attemptsSoFar(id, view.tick) + 1;
      if (k > 1) extra = `attempt ${k}`;
    }
    const d = el.drawn;  // what this node shows now: the DOM is touched only where it changes
    const klass = `node ${cls}${view.selected === id ? " selected" : ""}`;
    if (d.klass !== klass) { d.klass = klass; el.g.setAttribute("class", klass); el.g.dataset.status = cls; }
    const fb = clip([extra, fbText].filter(Boolean).join(" \u00B7 "), 30);
    if (d.fb !== fb) { d.fb = fb; el.fb.textContent = fb; }
    const tip = `${n.name} [${cls}]${fbText ? `\n${fbText}` : ""}`;
    if (d.tip !== tip) { d.tip = tip; el.tip.textContent = tip; }
    const e = view.svgEdges.get(id);
    const edge = `edge ${v && (v.status === "FAILURE" || v.status === "RUNNING") ? v.status : ""}`;
    if (e && d.edge !== edge) { d.edge = edge; e.setAttribute("class", edge); }
  }
}

function keepActiveInView() {  // the deepest running or failed node stays on screen, unless the user scrolled
  if (!view.layout || performance.now() - (view.userScrolled || -1e9) < 5000) return;
  const active = view.state.nodes.find((v) => v.status === "RUNNING" || v.status === "FAILURE");
  let id = active ? active.id : null;
  while (id !== null && !view.layout.has(id)) id = view.nodes.get(id).parent;  // inside a collapsed group
  if (id === null) return;
  // the scroll box's size and offsets as last seen (a ResizeObserver, its
  // scroll events): reading them from the box after this redraw's writes
  // would force a synchronous style and layout of the page every head
  const p = view.layout.get(id), box = $("tree-scroll"), size = elementSize(box), at = view.treeScroll;
  const x = px(p), y = py(p);
  if (x < at.left || x + NODE_W > at.left + size.width) box.scrollLeft = at.left = Math.max(0, x + NODE_W / 2 - size.width / 2);
  if (y < at.top || y + NODE_H + 14 > at.top + size.height) box.scrollTop = at.top = Math.max(0, y - size.height / 2);
}

// ----------------------------------------------------------- node details
function showDetails(id) {
  view.selected = id;
  const n = view.nodes.get(id);
  const panel = $("details");
  panel.hidden = false;
  const body = $("details-body");
  body.replaceChildren();
  const h = document.createElement("h3");
  h.textContent = n.name;
  body.appendChild(h);
  const bb = view.state ? view.state.blackboard : {};
  const rows = [["kind", n.kind], ["skill", n.skill || "\u2014"], ["source", n.source || "\u2014"]];
  for (const [k, v] of Object.entries(n.params)) rows.push([`param ${k}`, v]);
  const ports = n.skill && view.ports[n.skill];
  if (ports) {
    for (const k of ports.reads) rows.push([`reads ${k}`, k in bb ? bb[k] : "(unset)"]);
    for (const k of ports.writes) rows.push([`writes ${k}`, k in bb ? bb[k] : "(unset)"]);
  }
  body.appendChild(table(rows));
  const hist = view.timeline.bars.filter((b) => b[0] === id);
  const title = document.createElement("h4");
  title.textContent = `history (${hist.length} run${hist.length === 1 ? "" : "s"})`;
  body.appendChild(title);
  const ul = document.createElement("ul");
  ul.className = "history";
  for (const b of hist.slice(-50)) {
    const li = document.createElement("li");
    li.textContent = `${b[3].toFixed(2)}\u2013${b[4].toFixed(2)} s: ${b[5].toLowerCase()}`;
    li.addEventListener("click", () => { stopFollow(); seek(b[2]); });
    ul.appendChild(li);
  }
  body.appendChild(ul);
  drawTree();
}

function table(rows, written) {
  const t = document.createElement("table");
  for (const [k, v] of rows) {
    const tr = t.insertRow();
    if (written && written.has(k)) tr.className = "written";
    tr.insertCell().textContent = k;
    tr.insertCell().textContent = v;
  }
  return t;
}

// ------------------------------------------------------------ blackboard
function drawBlackboard() {  // the same keys as drawn: only the changed cells and highlights are touched
  const s = view.state, entries = Object.entries(s.blackboard), written = new Set(s.writes);
  const keys = entries.map((e) => e[0]).join("\n");
  const drawn = $("blackboard");
  if (view.bbKeys !== keys) {
    const t = table(entries, written);
    t.id = "blackboard";
    drawn.replaceWith(t);
    view.bbKeys = keys;
    return;
  }
  entries.forEach(([k, v], i) => {
    const row = drawn.rows[i], cls = written.has(k) ? "written" : "";
    if (row.className !== cls) row.className = cls;
    if (row.cells[1].textContent !== v) row.cells[1].textContent = v;
  });
}

// ------------------------------------------------------------------- map
function mapTransform(canvas) {
  const c = view.cam;
  return { sx: (x) => canvas.width / 2 + (x - c.x) * c.scale, sy: (y) => canvas.height / 2 - (y - c.y) * c.scale };
}

function fitMap(canvas) {  // the whole map, until the user pans or zooms
  const m = view.meta.site && view.meta.site.map;
  if (!m || view.cam.user || !canvas.width) return;
  const w = m.cols * m.resolution_m, h = m.rows * m.resolution_m;
  view.cam = { scale: Math.min(canvas.width / w, canvas.height / h) * 0.95,
    x: m.origin[0] + w / 2, y: m.origin[1] + h / 2, user: false };
}

function elementSize(el) {  // CSS size, kept by a ResizeObserver: drawing reads no layout
  let size = view.sizes.get(el);
  if (!size) {
    const r = el.getBoundingClientRect();
    size = { width: Math.round(r.width), height: Math.round(r.height) };
    view.sizes.set(el, size);
  }
  return size;
}

function context2d(canvas) {
  // opaque (the panels are white): the compositor copies the canvas
  // without blending it over what lies beneath, every frame it changes
  return canvas.getContext("2d", { alpha: false });
}

function clearCanvas(ctx, canvas) {
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
}

function drawMap() {
  const canvas = $("map");
  const size = elementSize(canvas);
  if (canvas.width !== size.width || canvas.height !== size.height) {
    canvas.width = size.width; canvas.height = size.height;
  }
  const ctx = context2d(canvas);
  clearCanvas(ctx, canvas);
  if (!view.meta || !canvas.width || !canvas.height) return;
  fitMap(canvas);
  const { sx, sy } = mapTransform(canvas), k = view.cam.scale;
  ctx.drawImage(staticMap(canvas), 0, 0);
  ctx.font = "11px system-ui";
  const w = view.state && view.state.world;
  if (!w) return;
  const dots = (points, size, style) => {  // one path, one fill
    ctx.fillStyle = style;
    ctx.beginPath();
    for (const p of points) ctx.rect(sx(p[0]) - size / 2, sy(p[1]) - size / 2, size, size);
    ctx.fill();
  };
  if (w.obstacles) dots(w.obstacles, 4, "#e8590c");
  if (w.route && w.route.length) {
    ctx.strokeStyle = "#2563eb"; ctx.lineWidth = 2; ctx.setLineDash([]);
    ctx.beginPath(); w.route.forEach((p, i) => (i ? ctx.lineTo(sx(p[0]), sy(p[1])) : ctx.moveTo(sx(p[0]), sy(p[1])))); ctx.stroke();
  }
  if (w.particles) dots(w.particles, 2, "rgba(124, 58, 237, .55)");
  for (const [name, p] of Object.entries(w.objects || {})) {
    ctx.fillStyle = "#c2410c"; ctx.fillRect(sx(p[0]) - 4, sy(p[1]) - 4, 8, 8);
    ctx.fillText(name, sx(p[0]) + 6, sy(p[1]) - 4);
  }
  if (w.scan && w.est) {
    const s = w.scan, b = w.est, L = s.T_base_laser;
    const lx = b[0] + Math.cos(b[2]) * L[0] - Math.sin(b[2]) * L[1], ly = b[1] + Math.sin(b[2]) * L[0] + Math.cos(b[2]) * L[1];
    const hits = [];
    s.ranges.forEach((r, i) => {
      if (r === null || r < 0) return;  // no return
      const a = b[2] + L[2] + s.angle_min + i * s.angle_inc;
      hits.push([lx + r * Math.cos(a), ly + r * Math.sin(a)]);
    });
    dots(hits, 2, "rgba(220, 38, 38, .8)");
  }
  if (w.truth) footprint(ctx, sx, sy, k, w.truth, "#111", true);
  if (w.est) footprint(ctx, sx, sy, k, w.est, "#16a34a", false);
  canvas.dataset.robot = w.est ? `${sx(w.est[0]).toFixed(1)},${sy(w.est[1]).toFixed(1)}` : "";
}

function staticMap(canvas) {
  // the occupancy map, tables and places, drawn once for this size, pan and
  // zoom into an offscreen canvas; a state's redraw copies it
  const c = view.cam, key = [canvas.width, canvas.height, c.scale, c.x, c.y, view.mapImage !== null].join();
  if (view.staticMap && view.staticMap.key === key) return view.staticMap.canvas;
  const off = document.createElement("canvas");
  off.width = canvas.width; off.height = canvas.height;
  const ctx = off.getContext("2d");
  const { sx, sy } = mapTransform(canvas), k = c.scale;
  const site = view.meta.site;
  if (site && site.map && view.mapImage) {
    const m = site.map;
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(view.mapImage, sx(m.origin[0]), sy(m.origin[1] + m.rows * m.resolution_m), m.cols * m.resolution_m * k, m.rows * m.resolution_m * k);
  }
  ctx.font = "11px system-ui";
  if (site) {
    for (const [name, t] of Object.entries(site.tables)) {
      ctx.strokeStyle = "#8b5e34"; ctx.lineWidth = 1.5;
      ctx.strokeRect(sx(t.center[0] - t.size[0] / 2), sy(t.center[1] + t.size[1] / 2), t.size[0] * k, t.size[1] * k);
      ctx.fillStyle = "#8b5e34"; ctx.fillText(name, sx(t.center[0] - t.size[0] / 2), sy(t.center[1] + t.size[1] / 2) - 3);
    }
    for (const [name, p] of Object.entries(site.locations)) {
      ctx.fillStyle = "#2563eb";
      ctx.beginPath(); ctx.arc(sx(p[0]), sy(p[1]), 3, 0, 2 * Math.PI); ctx.fill();
      ctx.fillText(name, sx(p[0]) + 5, sy(p[1]) + 12);
    }
  }
  view.staticMap = { key, canvas: off };
  return off;
}

function footprint(ctx, sx, sy, k, p, color, dashed) {
  // the robot model's footprint (base frame, metres) at pose p; a log
  // without a robot model: a 0.1 m circle. A line shows the heading.
  ctx.save();
  ctx.translate(sx(p[0]), sy(p[1]));
  ctx.rotate(-p[2]);
  ctx.strokeStyle = color; ctx.lineWidth = 2; ctx.setLineDash(dashed ? [5, 4] : []);
  const poly = view.meta.footprint;
  ctx.beginPath();
  if (poly) poly.forEach(([x, y], i) => (i ? ctx.lineTo(x * k, -y * k) : ctx.moveTo(x * k, -y * k)));
  else ctx.arc(0, 0, 0.1 * k, 0, 2 * Math.PI);
  ctx.closePath(); ctx.stroke();
  const front = poly ? Math.max(...poly.map((c) => c[0])) : 0.1;
  ctx.beginPath(); ctx.moveTo(0, 0); ctx.lineTo(front * k, 0); ctx.stroke();
  ctx.restore();
}

function initMapInput() {
  const canvas = $("map");
  let drag = null;
  canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY }; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    view.cam.user = true;
    view.cam.x -= (e.clientX - drag.x) / view.cam.scale;
    view.cam.y += (e.clientY - drag.y) / view.cam.scale;
    drag = { x: e.clientX, y: e.clientY };
    drawMap();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const r = canvas.getBoundingClientRect(), c = view.cam;
    const wx = c.x + (e.clientX - r.left - canvas.width / 2) / c.scale, wy = c.y - (e.clientY - r.top - canvas.height / 2) / c.scale;
    const f = Math.exp(-e.deltaY * 0.0015);
    c.user = true;
    c.scale *= f;
    c.x = wx - (wx - c.x) / f; c.y = wy - (wy - c.y) / f;
    drawMap();
  }, { passive: false });
}

// ---------------------------------------------------------------- camera
function drawCamera() {
  const t = view.state.camera_t;
  const panel = $("camera-panel");
  panel.hidden = !view.meta.has_camera && t === null;
  const img = $("camera");
  img.hidden = t === null;
  if (t === null) { $("camera-t").textContent = "(no frame near this time)"; return; }
  const src = `/api/camera?t=${t}`;
  if (img.getAttribute("src") !== src) img.setAttribute("src", src);
  $("camera-t").textContent = `frame at ${t.toFixed(2)} s`;
}

// -------------------------------------------------------------- timeline
function timelineRows() {
  const leaves = new Set(view.timeline.bars.map((b) => b[0]).filter((id) => {
    const n = view.nodes.get(id);
    return n && !n.children.length;
  }));
  return view.meta.nodes.filter((n) => leaves.has(n.id)).map((n) => n.id);
}

function drawTimeline() {
  const canvas = $("timeline");
  const width = elementSize(canvas).width;
  if (canvas.width !== width || canvas.height !== 150) { canvas.width = width; canvas.height = 150; }
  const ctx = context2d(canvas);
  clearCanvas(ctx, canvas);
  if (!view.meta) return;
  const m = view.meta, t0 = m.t0, t1 = Math.max(m.t1, t0 + 1e-3);
  const left = 120, right = canvas.width - 8, top = 14, bottom = canvas.height - 16;
  const tx = (t) => left + (t - t0) / (t1 - t0) * (right - left);
  view.tl = { left, right, t0, t1 };
  canvas.dataset.bars = view.timeline.bars.length;
  const rows = timelineRows();
  const h = Math.max(3, Math.min(14, (bottom - top) / Math.max(1, rows.length)));
  const rowOf = new Map(rows.map((id, i) => [id, i]));
  ctx.font = "10px system-ui";
  rows.forEach((id, i) => {
    ctx.fillStyle = "#6b7280";
    if (h >= 9) ctx.fillText(clip(view.nodes.get(id).name, 20), 2, top + i * h + h - 2);
  });
  for (const b of view.timeline.bars) {
    const i = rowOf.get(b[0]);
    if (i === undefined) continue;
    ctx.fillStyle = COLORS[b[5]] || "#999";
    ctx.fillRect(tx(b[3]), top + i * h + 1, Math.max(1.5, tx(b[4]) - tx(b[3])), h - 2);
  }
  const glyph = { failure: "\u2715", replan: "\u21BB", lost: "?", error: "!", event: "\u25C6" };
  const stroke = { failure: "#d13b3b", error: "#d13b3b", lost: "#7b5cc4", event: "#ea580c" };
  canvas.dataset.events = view.timeline.markers.filter((mk) => mk.kind === "event").map((mk) => `${mk.event}@${mk.tick}`).join(" ");
  for (const mk of view.timeline.markers) {
    const x = tx(mk.t_s);
    ctx.strokeStyle = stroke[mk.kind] || "#2563eb";
    ctx.beginPath(); ctx.moveTo(x, top - 2); ctx.lineTo(x, bottom); ctx.stroke();
    ctx.fillStyle = ctx.strokeStyle; ctx.fillText(glyph[mk.kind] || "\u2022", x - 3, top - 3);
  }
  ctx.fillStyle = "#6b7280";
  for (let i = 0; i <= 6; i++) {
    const t = t0 + (t1 - t0) * i / 6;
    ctx.fillText(`${t.toFixed(t1 - t0 < 60 ? 1 : 0)} s`, tx(t) - 10, canvas.height - 3);
  }
  if (view.state) {
    const x = tx(view.state.t_s);
    ctx.strokeStyle = "#111"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, bottom); ctx.stroke();
    ctx.lineWidth = 1;
  }
}

function initTimelineInput() {
  const canvas = $("timeline");
  let down = false;
  const go = (e) => {
    const tl = view.tl;
    if (!tl) return;
    const x = e.clientX - canvas.getBoundingClientRect().left;
    const t = tl.t0 + (x - tl.left) / (tl.right - tl.left) * (tl.t1 - tl.t0);
    stopFollow();
    seek(view.meta.first_tick + (t - view.meta.t0) / view.meta.dt_s);
  };
  canvas.addEventListener("mousedown", (e) => { down = true; go(e); });
  canvas.addEventListener("mousemove", (e) => {
    if (down) { go(e); return; }
    const tl = view.tl;  // a marker under the pointer: its text as the tooltip
    if (!tl) return;
    const x = e.clientX - canvas.getBoundingClientRect().left;
    const near = view.timeline.markers.filter((mk) => Math.abs(tl.left + (mk.t_s - tl.t0) / (tl.t1 - tl.t0) * (tl.right - tl.left) - x) <= 4);
    canvas.title = near.map((mk) => `${mk.t_s.toFixed(2)} s: ${mk.text}`).join("\n");
  });
  window.addEventListener("mouseup", () => { down = false; });
}

// -------------------------------------------------------------- controls
function failureTicks() {
  return view.timeline.markers.filter((m) => m.kind === "failure").map((m) => m.tick);
}

function jumpFailure(dir) {
  const ticks = failureTicks();
  const next = dir > 0 ? ticks.find((t) => t > view.tick) : [...ticks].reverse().find((t) => t < view.tick);
  if (next !== undefined) { stopFollow(); seek(next); }
}

function step(n) { stopFollow(); pause(); seek(view.tick + n); }

function stopFollow() {
  if (view.follow) showTimeInUrl(true);
  view.follow = false;
  $("follow").classList.remove("on");
}

function play() {
  if (view.playing) return;
  view.playing = true;
  $("play").textContent = "||";
  let last = performance.now(), pos = view.tick;
  const frame = async () => {
    if (!view.playing) return;
    const now = performance.now();
    pos += (now - last) / 1000 * view.speed / view.meta.dt_s;
    last = now;
    if (pos >= view.meta.last_tick) { pos = view.meta.last_tick; pause(); }
    if (Math.floor(pos) !== view.tick) await seek(Math.floor(pos));  // waits for the draw: frames drop, never queue
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
}

function pause() { view.playing = false; $("play").textContent = "\u25B6"; showTimeInUrl(true); }

function initControls() {
  for (const ev of ["wheel", "mousedown", "touchstart", "keydown"]) {
    $("tree-scroll").addEventListener(ev, () => { view.userScrolled = performance.now(); }, { passive: true });
  }
  $("play").addEventListener("click", () => { stopFollow(); view.playing ? pause() : play(); });
  $("step-back").addEventListener("click", () => step(-1));
  $("step-forward").addEventListener("click", () => step(1));
  $("prev-failure").addEventListener("click", () => jumpFailure(-1));
  $("next-failure").addEventListener("click", () => jumpFailure(1));
  $("speed").addEventListener("change", (e) => { view.speed = parseFloat(e.target.value); });
  $("scrubber").addEventListener("input", (e) => { stopFollow(); seek(Number(e.target.value)); });
  $("follow").addEventListener("click", () => { view.follow = true; $("follow").classList.add("on"); seek(view.meta.last_tick); });
  $("details-close").addEventListener("click", () => { $("details").hidden = true; view.selected = null; drawTree(); });
  window.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" || e.target.tagName === "SELECT") return;
    if (e.key === " ") { e.preventDefault(); stopFollow(); view.playing ? pause() : play(); }
    else if (e.key === "ArrowLeft") step(e.shiftKey ? -Math.round(1 / view.meta.dt_s) : -1);
    else if (e.key === "ArrowRight") step(e.shiftKey ? Math.round(1 / view.meta.dt_s) : 1);
    else if (e.key === "[") jumpFailure(-1);
    else if (e.key === "]") jumpFailure(1);
    else if (e.key === "Home") { stopFollow(); seek(view.meta.first_tick); }
    else if (e.key === "End") { if (view.live) $("follow").click(); else seek(view.meta.last_tick); }
  });
  window.addEventListener("hashchange", () => {
    const t = parseHash();
    if (t !== null && view.state && Math.abs(t - view.state.t_s) > 1e-3) { stopFollow(); seekTime(t); }
  });
  const treeBox = $("tree-scroll");
  treeBox.addEventListener("scroll", () => { view.treeScroll = { left: treeBox.scrollLeft, top: treeBox.scrollTop }; }, { passive: true });
  const resized = new ResizeObserver((entries) => {
    for (const e of entries) {
      const r = e.target === treeBox ? { width: treeBox.clientWidth, height: treeBox.clientHeight } : e.target.getBoundingClientRect();
      view.sizes.set(e.target, { width: Math.round(r.width), height: Math.round(r.height) });
    }
    if (entries.some((e) => e.target !== treeBox)) { drawMap(); drawTimeline(); }
  });
  resized.observe($("map"));
  resized.observe($("timeline"));
  resized.observe(treeBox);
}

// ------------------------------------------------------------------ live
function connect() {
  // A head is drawn in the next animation frame and answered once that
  // frame is painted, with how long that took: the server sends the next
  // head only then (the newest state; those in between are dropped). A
  // hidden page draws nothing and does not answer until it is shown.
  const ws = new WebSocket(`ws://${location.host}/ws`);
  let pending = null, drawing = false;
  const frame = () => new Promise((resolve) => requestAnimationFrame(() => resolve()));
  const painted = () => new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));
  async function pump() {
    if (drawing || pending === null || document.hidden) return;
    drawing = true;
    const msg = pending, t0 = performance.now();
    pending = null;
    try {
      await frame();
      if (view.meta && view.meta.live) await follow(msg);
      await painted();
    } finally {  // drawn (or not wanted): the server sends the next head only now
      drawing = false;
      if (ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify({ type: "drawn", ms: performance.now() - t0 }));
      pump();
    }
  }
  document.addEventListener("visibilitychange", pump);
  ws.onmessage = async (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.type === "hello") {
      if (view.generation !== null && msg.generation !== view.generation) await load(view.tick);
      view.generation = msg.generation;
    } else if (msg.type === "source") {
      view.generation = msg.generation;
      await load(view.tick);  // the written log took over from the live feed
    } else if (msg.type === "head") {
      pending = msg;  // a newer head replaces one not drawn yet
      pump();
    }
  };
  ws.onclose = () => { setTimeout(connect, 1000); };

  async function follow(msg) {  // the head drawn
    const m = view.meta;
    m.last_tick = msg.tick; m.t1 = msg.state.t_s;
    if (!m.ticks) { await load(undefined, msg); return; }
    setRange();
    showOutcome(msg.outcome, msg.running);
    if (msg.timeline) view.timeline = msg.timeline;  // (at most once a second, and with the last head)
    if (view.follow) { ++view.request; render(msg.state); }
    else if (msg.timeline) { drawTimeline(); drawTree(); }
  }
}

async function main() {
  initMapInput();
  initTimelineInput();
  initControls();
  try {
    await load();
  } catch (e) {
    banner(`cannot show this log: ${e.message}`, true);
  }
  connect();
}

main();
