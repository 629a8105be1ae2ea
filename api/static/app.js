// dcl-gcs operator console: the WebSocket stream draws the map and charts each tick; REST
// polls (robots, health, session, replay) fill the table and panels. No build step.
"use strict";
const $ = (id) => document.getElementById(id);
const API = "/api/v1";
const MAX_POINTS = 1200;
const TOKEN_KEY = "dcl-gcs-token";

// -- state ----------------------------------------------------------------------------------
const S = {
  tick: null,            // latest TickMessage
  robots: new Map(),     // id -> RobotView (REST)
  robotsAt: 0,           // performance.now() of that poll
  selected: null,        // robot id
  sort: { key: "id", dir: 1 },
  trails: new Map(),     // id -> [[t_s, x, y], ...]
  view: null,            // {cx, cy, scale} when the user panned/zoomed; null: fit
  series: { ale: [], rmse: [], residual: [], tick: [], tickP99: [] },
  prev: { up: new Map(), method: null, recPath: undefined, problems: new Set() },
  replay: null,
  dirty: false,
  perf: { frames: [], renderMs: [], tickMs: [], tableMs: [] }, // ms: frame gaps, draws, messages, table updates
};
window.dclConsole = S; // for tests and the benchmark (frame times)

function token() {
  return sessionStorage.getItem(TOKEN_KEY) || new URLSearchParams(location.search).get("token");
}
function authHeaders() {
  const t = token();
  return t ? { Authorization: "Bearer " + t } : {};
}
async function api(path, opts = {}) {
  const r = await fetch(API + path, { ...opts, headers: { ...authHeaders(), ...(opts.headers || {}) } });
  let body = null;
  try { body = await r.json(); } catch (e) { body = null; }
  if (!r.ok) {
    const msg = body && (body.detail || body.error || body.message);
    const err = new Error(typeof msg === "string" ? msg : `HTTP ${r.status}`);
    err.status = r.status;
    throw err;
  }
  return body;
}
const fmt = (v, d) => (v === null || v === undefined || Number.isNaN(v) ? "–" : Number(v).toFixed(d));
function stateOf(id) {
  const r = S.robots.get(id), est = S.est.get(id);
  const up = est ? est.up : r ? r.up : true; // the stream's is the freshest
  if (!up && (r ? r.link : true)) return "down";
  return (est && est.status) || (r && r.status) || "unknown";
}
const COLOURS = new Map();
function colourOf(state) {
  let c = COLOURS.get(state);
  if (c === undefined) {
    c = getComputedStyle(document.documentElement).getPropertyValue("--" + state).trim() || "#1f77b4";
    COLOURS.set(state, c);
  }
  return c;
}
S.est = new Map(); // id -> the latest tick's RobotEstimate
S.uavs = new Set(); // ids of the latest tick's UAVs
S.edges = []; // the sensing graph, flat [a0, b0, a1, b1, ...] robot ids (from the stream)

// -- events log -----------------------------------------------------------------------------
function logEvent(text) {
  const li = document.createElement("li");
  const time = document.createElement("time");
  time.textContent = new Date().toLocaleTimeString();
  li.append(time, text);
  const ol = $("events");
  ol.prepend(li);
  while (ol.children.length > 60) ol.lastChild.remove();
}

// -- map ------------------------------------------------------------------------------------
const map = $("map"), mctx = map.getContext("2d");
// CSS sizes of the canvases, kept by a ResizeObserver: reading clientWidth in a frame would
// force a layout of whatever the tick's text changes dirtied.
const sizes = new Map(); // canvas -> [w, h]
const resized = new ResizeObserver((entries) => {
  for (const e of entries) sizes.set(e.target, [e.contentRect.width, e.contentRect.height]);
  chartsAt = -Infinity;
  schedule();
});
const MAX_DPR = 2; // a 4K screen's canvas at 3x costs 2.25x the pixels of 2x, for no visible gain
function sizeCanvas(c) {
  if (!sizes.has(c)) { sizes.set(c, [c.clientWidth, c.clientHeight]); resized.observe(c); }
  const dpr = Math.min(window.devicePixelRatio || 1, MAX_DPR), [w, h] = sizes.get(c);
  if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
  }
  const ctx = c.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return [w, h, ctx];
}
// id -> [x, y] of the tick (aligned to truth when shown), built once per tick and mode.
let posCache = { msg: null, truth: false, out: null };
function positions(msg) {
  const useTruth = $("show-truth").checked && msg.aligned && msg.aligned.length > 0;
  if (posCache.msg === msg && posCache.truth === useTruth) return posCache.out;
  const pos = new Map();
  for (const r of useTruth ? msg.aligned : msg.robots) pos.set(r.id, [r.x_m, r.y_m]);
  posCache = { msg, truth: useTruth, out: [pos, useTruth] };
  return posCache.out;
}
function fitView(pos, truth, w, h) {
  let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of pos.values()) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  for (const t of truth) { x0 = Math.min(x0, t.x_m); y0 = Math.min(y0, t.y_m); x1 = Math.max(x1, t.x_m); y1 = Math.max(y1, t.y_m); }
  if (!Number.isFinite(x0)) return { cx: 0, cy: 0, scale: 100 };
  const span = Math.max(x1 - x0, y1 - y0, 1e-6), pad = 30;
  return { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, scale: (Math.min(w, h) - 2 * pad) / span };
}
let lastView = { cx: 0, cy: 0, scale: 100 };
function niceStep(raw) {
  const p = Math.pow(10, Math.floor(Math.log10(raw))), f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}
const LABELS_UP_TO = 80; // robot ids are written on the map up to this many robots
const TRAIL_STEP_PX = 1;
function drawMap() {
  const msg = S.tick;
  const [w, h, ctx] = sizeCanvas(map);
  ctx.clearRect(0, 0, w, h);
  if (!msg) return;
  const [pos, useTruth] = positions(msg);
  const truth = useTruth && msg.truth ? msg.truth : [];
  const v = S.view || fitView(pos, truth, w, h);
  lastView = v;
  const X = (x) => w / 2 + (x - v.cx) * v.scale, Y = (y) => h / 2 - (y - v.cy) * v.scale;
  const info = S.est, uavIds = S.uavs;
  const outliers = S.outliers && S.outliers.size ? S.outliers : null;
  // edges: one path per style (outliers, from the graph view, dashed red)
  if ($("show-edges").checked) {
    const plain = new Path2D(), uav = new Path2D(), out = new Path2D();
    const edges = S.edges, scr = new Map(); // id -> [px, py], once per robot
    for (const [id, [x, y]] of pos) scr.set(id, [X(x), Y(y)]);
    for (let k = 0; k < edges.length; k += 2) {
      const a = edges[k], b = edges[k + 1], pa = scr.get(a), pb = scr.get(b);
      if (!pa || !pb) continue;
      const path = outliers && outliers.has(a + ":" + b) ? out : uavIds.has(a) || uavIds.has(b) ? uav : plain;
      path.moveTo(pa[0], pa[1]); path.lineTo(pb[0], pb[1]);
    }
    ctx.lineWidth = 1;
    ctx.strokeStyle = "#d0d0d0"; ctx.stroke(plain);
    ctx.strokeStyle = "rgba(214,39,40,0.10)"; ctx.stroke(uav);
    ctx.strokeStyle = "#e03131"; ctx.lineWidth = 2; ctx.setLineDash([4, 3]); ctx.stroke(out);
    ctx.setLineDash([]); ctx.lineWidth = 1;
  }
  // trails of the robots that move
  const trailS = Number($("trail-s").value);
  let trails = 0;
  if (trailS > 0 && S.trailFrame.pos === pos) { // (not when truth was toggled since the tick)
    const path = new Path2D();
    // trail points are in the swarm-following reference frame: back to this tick's frame
    const B = rigidInverse(S.toRef);
    const TX = (x, y) => X(B.c * x - B.s * y + B.tx), TY = (x, y) => Y(B.s * x + B.c * y + B.ty);
    for (const [id, tr] of S.trails) {
      if (!tr.moving || !pos.has(id)) continue;
      trails++;
      // a point closer than TRAIL_STEP_PX to the last one drawn is left out (the line stays
      // within that of the full one): a slow robot's 100 points are then a few segments
      let lx = TX(tr[0][1], tr[0][2]), ly = TY(tr[0][1], tr[0][2]);
      path.moveTo(lx, ly);
      for (let k = 1, last = tr.length - 1; k <= last; k++) {
        const x = TX(tr[k][1], tr[k][2]), y = TY(tr[k][1], tr[k][2]);
        if (k < last && Math.abs(x - lx) < TRAIL_STEP_PX && Math.abs(y - ly) < TRAIL_STEP_PX) continue;
        path.lineTo(x, y); lx = x; ly = y;
      }
    }
    ctx.strokeStyle = "rgba(31,119,180,0.45)"; ctx.stroke(path);
  }
  map.dataset.trails = String(trails);
  if (truth.length) {
    const path = new Path2D();
    for (const t of truth) { path.moveTo(X(t.x_m) + 6, Y(t.y_m)); path.arc(X(t.x_m), Y(t.y_m), 6, 0, 2 * Math.PI); }
    ctx.strokeStyle = "#555"; ctx.stroke(path);
  }
  // robots and their 2-sigma circles, one path per status (std_m is sqrt of the covariance
  // trace: std_m/sqrt(2) per axis)
  const showEll = $("show-ellipses").checked;
  const dots = new Map(), rings = new Map(), uavs = [];
  const pathOf = (m, key) => { let p = m.get(key); if (!p) { p = new Path2D(); m.set(key, p); } return p; };
  for (const [id, [x, y]] of pos) {
    const r = info.get(id) || { kind: "UGV" };
    const st = stateOf(id), px = X(x), py = Y(y);
    if (showEll && r.std_m) {
      const rad = (2 * r.std_m / Math.SQRT2) * v.scale;
      if (rad > 1 && rad < 4 * Math.max(w, h)) { const p = pathOf(rings, st); p.moveTo(px + rad, py); p.arc(px, py, rad, 0, 2 * Math.PI); }
    }
    if (r.kind === "UAV") { uavs.push([px, py, st]); continue; }
    const p = pathOf(dots, st); p.moveTo(px + 4.5, py); p.arc(px, py, 4.5, 0, 2 * Math.PI);
  }
  ctx.globalAlpha = 0.5;
  for (const [st, p] of rings) { ctx.strokeStyle = colourOf(st); ctx.stroke(p); }
  ctx.globalAlpha = 1;
  for (const [st, p] of dots) { ctx.fillStyle = colourOf(st); ctx.fill(p); }
  for (const [px, py, st] of uavs) {
    ctx.beginPath(); ctx.moveTo(px, py - 9); ctx.lineTo(px - 8, py + 6); ctx.lineTo(px + 8, py + 6); ctx.closePath();
    ctx.fillStyle = colourOf(st); ctx.fill(); ctx.strokeStyle = "#7a0c0c"; ctx.stroke();
  }
  ctx.fillStyle = "#555"; ctx.font = "10px sans-serif";
  if (pos.size <= LABELS_UP_TO) for (const [id, [x, y]] of pos) ctx.fillText(String(id), X(x) + 6, Y(y) - 6);
  if (S.selected !== null && pos.has(S.selected)) {
    const [x, y] = pos.get(S.selected);
    ctx.strokeStyle = "#1c7ed6"; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.arc(X(x), Y(y), 12, 0, 2 * Math.PI); ctx.stroke(); ctx.lineWidth = 1;
    ctx.fillStyle = "#1c7ed6"; ctx.font = "bold 11px sans-serif"; ctx.fillText(String(S.selected), X(x) + 13, Y(y) - 10);
  }
  // the frame's axes at its origin, and a metre scale bar
  const ox = X(0), oy = Y(0);
  ctx.strokeStyle = "#999"; ctx.fillStyle = "#999"; ctx.font = "10px sans-serif";
  ctx.beginPath(); ctx.moveTo(ox, oy); ctx.lineTo(ox + 30, oy); ctx.moveTo(ox, oy); ctx.lineTo(ox, oy - 30); ctx.stroke();
  ctx.fillText("x", ox + 32, oy + 3); ctx.fillText("y", ox - 3, oy - 33);
  const step = niceStep(100 / v.scale), px = step * v.scale;
  ctx.strokeStyle = "#222"; ctx.fillStyle = "#222"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(12, h - 14); ctx.lineTo(12 + px, h - 14); ctx.moveTo(12, h - 18); ctx.lineTo(12, h - 10);
  ctx.moveTo(12 + px, h - 18); ctx.lineTo(12 + px, h - 10); ctx.stroke(); ctx.lineWidth = 1;
  const label = step >= 1 ? `${step} m` : `${+(step * 100).toPrecision(3)} cm`;
  ctx.fillText(label, 16 + px, h - 10);
  map.dataset.robots = String(pos.size);
  map.dataset.tick = String(msg.tick);
  map.dataset.selected = S.selected === null ? "" : String(S.selected);
  map.dataset.scaleBarM = String(step);
  setText($("map-title"), useTruth ? "Estimates aligned to truth (rings: truth)" : "Estimated positions (swarm frame)");
}
function robotAt(px, py) {
  if (!S.tick) return null;
  const [pos] = positions(S.tick), v = lastView, w = map.clientWidth, h = map.clientHeight;
  let best = null, bestD = 12;
  for (const [id, [x, y]] of pos) {
    const d = Math.hypot(w / 2 + (x - v.cx) * v.scale - px, h / 2 - (y - v.cy) * v.scale - py);
    if (d < bestD) { best = id; bestD = d; }
  }
  return best;
}
// Where a robot is drawn (CSS px in the map canvas), or null: for tests and tools.
S.screenOf = (id) => {
  if (!S.tick) return null;
  const [pos] = positions(S.tick), p = pos.get(id), v = lastView;
  return p ? [map.clientWidth / 2 + (p[0] - v.cx) * v.scale, map.clientHeight / 2 - (p[1] - v.cy) * v.scale] : null;
};
let drag = null;
map.addEventListener("mousedown", (e) => { drag = { x: e.offsetX, y: e.offsetY, moved: false, v: currentView() }; });
window.addEventListener("mouseup", (e) => {
  if (drag && !drag.moved && e.target === map) select(robotAt(e.offsetX, e.offsetY), true);
  drag = null;
});
map.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
  if (drag.moved) { S.view = { ...drag.v, cx: drag.v.cx - dx / drag.v.scale, cy: drag.v.cy + dy / drag.v.scale }; schedule(); }
});
map.addEventListener("wheel", (e) => {
  e.preventDefault();
  zoomAt(e.offsetX, e.offsetY, Math.exp(-e.deltaY * 0.0015));
}, { passive: false });
// The view the user sees now: theirs, or the last fitted one (events may outpace frames, so
// lastView, set when drawn, may lag a zoom or pan not yet drawn).
const currentView = () => ({ ...(S.view || lastView) });
function zoomAt(px, py, f) {
  const v = currentView(), w = map.clientWidth, h = map.clientHeight;
  const wx = v.cx + (px - w / 2) / v.scale, wy = v.cy - (py - h / 2) / v.scale;
  const scale = v.scale * f;
  S.view = { scale, cx: wx - (px - w / 2) / scale, cy: wy + (py - h / 2) / scale };
  schedule();
}
map.addEventListener("dblclick", () => { S.view = null; schedule(); });
map.addEventListener("keydown", (e) => {
  const v = currentView(), k = 40 / v.scale, w = map.clientWidth, h = map.clientHeight;
  const moves = { ArrowLeft: [-k, 0], ArrowRight: [k, 0], ArrowUp: [0, k], ArrowDown: [0, -k] };
  if (moves[e.key]) { S.view = { ...v, cx: v.cx + moves[e.key][0], cy: v.cy + moves[e.key][1] }; }
  else if (e.key === "+" || e.key === "=") zoomAt(w / 2, h / 2, 1.25);
  else if (e.key === "-") zoomAt(w / 2, h / 2, 0.8);
  else if (e.key === "0") S.view = null;
  else return;
  e.preventDefault(); schedule();
});
$("map-fit").addEventListener("click", () => { S.view = null; schedule(); });
for (const id of ["show-edges", "show-ellipses", "show-truth", "trail-s"]) $(id).addEventListener("change", schedule);

function spanOf(pos) {
  let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of pos.values()) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  return Number.isFinite(x0) ? Math.max(x1 - x0, y1 - y0, 1e-6) : 1;
}
// A robot moves when the means of its trail's points over each MOVE_WINDOW_S span more than
// 3 of its std or MOVE_SPAN of the swarm's extent: the means average out the estimate's jitter
// from tick to tick, a motion stays in them. (At 200 robots in a 1 m square, ranges with 1 cm
// noise, a still swarm's estimate wanders 1.5 cm p50, 3 cm p99 in 10 s relative to the swarm,
// beside its frame's drift; its std is not always known.)
const MOVE_WINDOW_S = 1, MOVE_SPAN = 0.04;
function moving(tr, std, span) {
  if (tr.length < 2) return false;
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const t0 = tr[0][0];
  for (let k = 0; k < tr.length;) {
    const end = t0 + MOVE_WINDOW_S * (Math.floor((tr[k][0] - t0) / MOVE_WINDOW_S) + 1);
    let n = 0, sx = 0, sy = 0;
    for (; k < tr.length && tr[k][0] < end; k++) { n++; sx += tr[k][1]; sy += tr[k][2]; }
    const x = sx / n, y = sy / n;
    if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
  }
  return Math.hypot(x1 - x0, y1 - y0) > Math.max(3 * (std || 0), MOVE_SPAN * span);
}

// -- vehicle table --------------------------------------------------------------------------
function degrees() {
  const d = new Map();
  const e = S.edges;
  for (let k = 0; k < e.length; k++) d.set(e[k], (d.get(e[k]) || 0) + 1);
  return d;
}
function rows() {
  const est = S.est;
  const ids = new Set([...S.robots.keys(), ...est.keys()]);
  const deg = degrees();
  return [...ids].map((id) => {
    const r = S.robots.get(id) || {}, e = est.get(id) || {}, l = r.link || {};
    const signing = !r.link ? "–" : l.signing_rejected ? `rej ${l.signing_rejected}` : l.signing_accepted ? "yes" : "no";
    const state = stateOf(id);
    let seen = r.last_seen_s;  // s ago at the poll: a silent robot's grows until the next one
    if (seen !== undefined && seen !== null && state === "down") seen += (performance.now() - S.robotsAt) / 1e3;
    return {
      id, kind: r.kind || e.kind || "UGV", state, x: e.x_m, y: e.y_m,
      std: e.std_m ?? r.std_m, degree: deg.get(id) || 0, packets: l.packets, loss: l.loss_pct,
      rate: l.rate_hz, seen, signing,
    };
  });
}
// The table is updated in place: one kept row per robot, only the cells whose text changed
// are written, and rows move only when the order changed. What the stream and the polls bring
// shows at most every TABLE_EVERY_MS (a sort or a selection shows at once).
// Of a long table, only the rows in view and ROWS_AROUND on either side are written (at 200
// robots about a quarter); the others are written when scrolled into view.
const TABLE_EVERY_MS = 500;
const TABLE_WAITS_FOR_TICK_MS = 250; // more than DRAW_EVERY_MS
const ROWS_AROUND = 10;
const rowEls = new Map(); // id -> <tr>
const tableWrap = $("vehicles").parentElement;
const tableView = { top: 0, height: 600, rowH: 0, data: [] };
new ResizeObserver(([e]) => { tableView.height = e.contentRect.height; showRows(); }).observe(tableWrap);
tableWrap.addEventListener("scroll", () => { tableView.top = tableWrap.scrollTop; showRows(); }, { passive: true });
let tableAt = -Infinity, tableTimer = null;
function scheduleTable() {
  if (tableTimer !== null) return;
  if (document.visibilityState === "hidden") { S.stale = true; return; }
  const wait = Math.max(0, TABLE_EVERY_MS - (performance.now() - tableAt));
  // once due, the table is written in the next frame the map draws (one frame's rendering for
  // both), or in a frame of its own if no tick comes meanwhile
  tableTimer = setTimeout(() => {
    tableDue = true;
    tableTimer = setTimeout(askFrame, TABLE_WAITS_FOR_TICK_MS);
  }, wait);
}
function rowEl(id) {
  let tr = rowEls.get(id);
  if (tr === undefined) {
    tr = document.createElement("tr");
    tr.dataset.id = String(id);
    tr.tabIndex = 0;
    for (let k = 0; k < 12; k++) tr.appendChild(document.createElement("td"));
    rowEls.set(id, tr);
  }
  return tr;
}
function setText(el, text) { if (el.textContent !== text) el.textContent = text; }
function writeRow(tr) {
  const r = tr.dcl, c = tr.cells;
  tr.stale = false;
  setText(c[0], String(r.id)); setText(c[1], r.kind); setText(c[2], r.state);
  setText(c[3], fmt(r.x, 2)); setText(c[4], fmt(r.y, 2)); setText(c[5], fmt(r.std, 3));
  setText(c[6], String(r.degree)); setText(c[7], r.packets == null ? "–" : String(r.packets));
  setText(c[8], fmt(r.loss, 1)); setText(c[9], fmt(r.rate, 1)); setText(c[10], fmt(r.seen, 1));
  setText(c[11], r.signing);
  const st = "st " + r.state;
  if (c[2].className !== st) c[2].className = st;
}
// The rows [from, to] of a table of n rows that are in view, with ROWS_AROUND on either side.
function rowsInView(n) {
  const v = tableView;
  if (!v.rowH) {
    const first = $("vehicles").tBodies[0].rows[0];
    v.rowH = first ? first.offsetHeight : 0; // once: the rows keep their height
    if (!v.rowH) return [0, n - 1];
  }
  const from = Math.floor(v.top / v.rowH) - 1 - ROWS_AROUND;
  return [Math.max(from, 0), Math.min(Math.ceil((v.top + v.height) / v.rowH) + ROWS_AROUND, n - 1)];
}
// After a scroll or resize: write the rows that came into view since the last update.
function showRows() {
  const v = tableView, [from, to] = rowsInView(v.data.length);
  for (let k = from; k <= to; k++) { const tr = rowEls.get(v.data[k].id); if (tr && tr.stale) writeRow(tr); }
}
function markSelected(tr, on) {
  if (on === tr.classList.contains("selected")) return;
  if (on) { tr.className = "selected"; tr.setAttribute("aria-selected", "true"); }
  else { tr.removeAttribute("class"); tr.removeAttribute("aria-selected"); }
}
function renderTable() {
  tableAt = performance.now();
  tableDue = false;
  try { updateTable(); } finally { keepPerf(S.perf.tableMs, performance.now() - tableAt); }
}
function keepPerf(list, ms) {
  list.push(ms);
  if (list.length > 2000) list.splice(0, 1000);
}
function updateTable() {
  if (tableTimer !== null) { clearTimeout(tableTimer); tableTimer = null; }
  const { key, dir } = S.sort;
  const data = rows().sort((a, b) => {
    const va = a[key], vb = b[key];
    if (va === vb) return a.id - b.id;
    if (va === undefined || va === null) return 1;
    if (vb === undefined || vb === null) return -1;
    return (va < vb ? -1 : 1) * dir;
  });
  const tb = $("vehicles").tBodies[0];
  const keep = new Set();
  let down = 0;
  const [from, to] = rowsInView(data.length);
  data.forEach((r, k) => {
    const fresh = !rowEls.has(r.id), tr = rowEl(r.id);
    keep.add(r.id);
    if (r.state === "down") down++;
    tr.dcl = r; // what the row shows once written
    if (fresh || (k >= from && k <= to)) writeRow(tr);
    else tr.stale = true;
    markSelected(tr, r.id === S.selected);
  });
  tableView.data = data;
  for (const [id, tr] of rowEls) if (!keep.has(id)) { tr.remove(); rowEls.delete(id); }
  let same = tb.children.length === data.length;
  for (let k = 0; same && k < data.length; k++) same = tb.children[k] === rowEls.get(data[k].id);
  if (!same) {
    const focused = document.activeElement && document.activeElement.closest && document.activeElement.closest("#vehicles tbody tr");
    tb.replaceChildren(...data.map((r) => rowEls.get(r.id)));
    if (focused && document.activeElement !== focused && focused.isConnected) focused.focus({ preventScroll: true });
  }
  setText($("table-note"), `${data.length} robots, ${down} down`);
  for (const th of $("vehicles").tHead.rows[0].cells) {
    const sort = th.dataset.key === key ? (dir > 0 ? "ascending" : "descending") : "none";
    if (th.getAttribute("aria-sort") !== sort) th.setAttribute("aria-sort", sort);
  }
}
for (const th of $("vehicles").tHead.rows[0].cells) {
  th.querySelector("button").addEventListener("click", () => {
    const k = th.dataset.key;
    S.sort = { key: k, dir: S.sort.key === k ? -S.sort.dir : 1 };
    renderTable();
  });
}
function select(id, fromMap) {
  S.selected = id === S.selected && !fromMap ? null : id;
  renderTable();
  if (fromMap && id !== null) {
    const row = $("vehicles").querySelector(`tr[data-id="${id}"]`);
    if (row) row.scrollIntoView({ block: "nearest" });
  }
  schedule();
}
$("vehicles").tBodies[0].addEventListener("click", (e) => {
  const tr = e.target.closest("tr");
  if (tr) select(Number(tr.dataset.id), false);
});
$("vehicles").tBodies[0].addEventListener("keydown", (e) => {
  const tr = e.target.closest("tr");
  if (!tr) return;
  if (e.key === "Enter" || e.key === " ") { e.preventDefault(); select(Number(tr.dataset.id), false); }
  else if (e.key === "ArrowDown" && tr.nextElementSibling) { e.preventDefault(); tr.nextElementSibling.focus(); }
  else if (e.key === "ArrowUp" && tr.previousElementSibling) { e.preventDefault(); tr.previousElementSibling.focus(); }
});

// -- charts ---------------------------------------------------------------------------------
function push(series, t, v) {
  if (v === null || v === undefined || !Number.isFinite(v)) return;
  series.push([t, v]);
  if (series.length > MAX_POINTS + 100) series.splice(0, series.length - MAX_POINTS); // in batches
}
function clock(t_s) {
  const d = new Date(t_s * 1000);
  return d.toISOString().slice(11, 19);
}
function drawChart(id, lines, unit) {
  const c = $(id), [w, h, ctx] = sizeCanvas(c);
  ctx.clearRect(0, 0, w, h);
  const main = lines[0].data;
  c.dataset.points = String(main.length);
  ctx.font = "10px sans-serif"; ctx.fillStyle = "#666";
  if (main.length < 2) { ctx.fillText("no data yet", 10, h / 2); return; }
  const log = $("log-scale").checked && lines.every((l) => l.data.every(([, v]) => v > 0));
  const f = log ? Math.log10 : (v) => v;
  let lo = Infinity, hi = -Infinity, t0 = Infinity, t1 = -Infinity;
  for (const l of lines) for (const [t, v] of l.data) { const y = f(v); lo = Math.min(lo, y); hi = Math.max(hi, y); t0 = Math.min(t0, t); t1 = Math.max(t1, t); }
  if (!log) lo = Math.min(lo, 0);
  if (hi - lo < 1e-12) { hi += log ? 0.5 : Math.abs(hi) * 0.1 + 1e-9; lo -= log ? 0.5 : 0; }
  const L = 44, R = 8, T = 6, B = 18, pw = w - L - R, ph = h - T - B;
  const px = (t) => L + ((t - t0) / Math.max(t1 - t0, 1e-9)) * pw, py = (v) => T + ph - ((f(v) - lo) / (hi - lo)) * ph;
  ctx.strokeStyle = "#ccc"; ctx.strokeRect(L, T, pw, ph);
  // y ticks
  const ticks = [];
  if (log) { for (let e = Math.ceil(lo); e <= Math.floor(hi); e++) ticks.push(Math.pow(10, e)); if (ticks.length < 2) ticks.push(Math.pow(10, lo), Math.pow(10, hi)); }
  else { const st = niceStep((hi - lo) / 4); for (let v = Math.ceil(lo / st) * st; v <= hi + 1e-12; v += st) ticks.push(v); }
  ctx.textAlign = "right";
  for (const v of ticks) {
    const y = py(v);
    if (y < T - 1 || y > T + ph + 1) continue;
    ctx.strokeStyle = "#f0f0f0"; ctx.beginPath(); ctx.moveTo(L, y); ctx.lineTo(L + pw, y); ctx.stroke();
    ctx.fillText(Number(v.toPrecision(3)).toString(), L - 3, y + 3);
  }
  // time ticks: clock times (UTC) of the data
  ctx.textAlign = "center";
  const span = t1 - t0, tst = niceStep(Math.max(span / 4, 1));
  for (let t = Math.ceil(t0 / tst) * tst; t <= t1; t += tst) ctx.fillText(clock(t), px(t), h - 5);
  ctx.textAlign = "left";
  ctx.fillText(unit + (log ? " (log)" : ""), L + 3, T + 10);
  for (const { data, colour, dash } of lines) {
    if (data.length < 2) continue;
    ctx.strokeStyle = colour; ctx.lineWidth = 1.5; ctx.setLineDash(dash || []);
    ctx.beginPath();
    data.forEach(([t, v], k) => (k ? ctx.lineTo(px(t), py(v)) : ctx.moveTo(px(t), py(v))));
    ctx.stroke();
  }
  ctx.setLineDash([]); ctx.lineWidth = 1;
}
function drawCharts() {
  const s = S.series;
  drawChart("chart-ale", [{ data: s.ale, colour: "#2ca02c" }], "m");
  drawChart("chart-rmse", [{ data: s.rmse, colour: "#1f77b4" }], "m");
  drawChart("chart-residual", [{ data: s.residual, colour: "#9467bd" }], "m");
  drawChart("chart-tick", [{ data: s.tick, colour: "#ff7f0e" }, { data: s.tickP99, colour: "#d62728", dash: [4, 3] }], "ms");
}
$("log-scale").addEventListener("change", () => { chartsAt = -Infinity; schedule(); });

// -- drawing, coalesced to animation frames -------------------------------------------------
// At most one draw per animation frame, of the newest tick (older ones still feed the trails,
// charts and events); none while the tab is hidden (it draws again when shown).
let lastFrame = null, chartsAt = -Infinity, frameAsked = false, tableDue = false;
const CHARTS_EVERY_MS = 500; // the charts move on a scale of seconds: redraw them at 2 Hz
// What the stream and the polls bring is drawn at most every DRAW_EVERY_MS (5 Hz: ticks come
// at up to 10 Hz, and each frame that changes the page costs Chromium its style, layout,
// paint and compositing, whatever is drawn); what the user does (pan, zoom, select, an
// option) is drawn in the next animation frame.
const DRAW_EVERY_MS = 200;
S.drawEveryMs = DRAW_EVERY_MS;
let drawnAt = -Infinity, paceTimer = null;
function schedule() {
  if (document.visibilityState === "hidden") { S.stale = true; return; }
  S.dirty = true;
  askFrame();
}
function scheduleTick() {
  if (document.visibilityState === "hidden") { S.stale = true; return; }
  S.dirty = true;
  if (frameAsked || paceTimer !== null) return;
  const wait = S.drawEveryMs - (performance.now() - drawnAt) - 8; // a frame comes within ~16 ms
  if (wait <= 0) { askFrame(); return; }
  paceTimer = setTimeout(() => { paceTimer = null; askFrame(); }, wait);
}
function askFrame() {
  if (frameAsked) return;
  frameAsked = true;
  requestAnimationFrame(frame);
}
// One animation frame's work: the map (when a tick or the user changed it), the charts (at most
// every CHARTS_EVERY_MS) and the table (when due); its time is what S.perf.renderMs keeps.
function frame(ts) {
  frameAsked = false;
  if (!S.dirty && !tableDue) return;
  if (document.visibilityState === "hidden") { S.stale = true; return; }
  const t0 = performance.now();
  if (S.dirty) {
    S.dirty = false;
    drawnAt = ts;
    if (S.tick) writeHeader(S.tick);
    drawMap();
    if (ts - chartsAt > CHARTS_EVERY_MS) { drawCharts(); chartsAt = ts; }
  }
  if (tableDue) renderTable();
  keepPerf(S.perf.renderMs, performance.now() - t0);
  if (lastFrame !== null) keepPerf(S.perf.frames, ts - lastFrame);
  lastFrame = ts;
}
window.addEventListener("resize", () => { chartsAt = -Infinity; schedule(); });
document.addEventListener("visibilitychange", () => {
  if (document.visibilityState === "hidden" || !S.stale) return;
  S.stale = false;
  chartsAt = -Infinity;
  schedule();
  scheduleTable();
});

// -- stream ---------------------------------------------------------------------------------
const TRAILS_JUDGED_EVERY_S = 1;
S.trailsJudgedAt = -Infinity;
// Trail points are kept in a reference frame that follows the swarm: each tick, the common
// rigid motion since the previous tick (rigidFit of this tick's positions onto the previous
// tick's) is composed into S.toRef, which maps this tick's frame to that reference. A robot
// then moves when it moves relative to the swarm, not when the anchor-free frame drifts (or
// the alignment to truth, fitted anew each tick); its trail is drawn mapped back to this
// tick's frame. A swarm that moves as one rigid body draws no trail.
S.toRef = RIGID_IDENTITY;
S.trailFrame = { pos: null, truth: null };
function keepTrails(msg, t, trailS) {
  const [pos, useTruth] = positions(msg);
  const was = S.trailFrame;
  if (was.truth !== useTruth) { S.trails.clear(); S.toRef = RIGID_IDENTITY; } // another frame
  else if (was.pos) {
    const fit = rigidFit(pos, was.pos); // this tick's frame -> the previous tick's
    if (fit) S.toRef = rigidThen(fit, S.toRef);
  }
  S.trailFrame = { pos, truth: useTruth };
  const span = spanOf(pos), T = S.toRef;
  // whether each trail moves, judged once a second of tick time (it spans seconds)
  const judge = !(t >= S.trailsJudgedAt && t - S.trailsJudgedAt < TRAILS_JUDGED_EVERY_S);
  for (const [id, [x, y]] of pos) {
    let tr = S.trails.get(id) || [];
    const [rx, ry] = rigidApply(T, x, y), last = tr[tr.length - 1];
    if (last && Math.hypot(rx - last[1], ry - last[2]) > 0.05 * span) tr = []; // a jump, not a motion
    tr.push([t, rx, ry]);
    let old = 0;
    while (old < tr.length && tr[old][0] < t - trailS) old++;
    if (old) tr.splice(0, old);
    if (judge) tr.moving = moving(tr, (S.est.get(id) || {}).std_m, span);
    S.trails.set(id, tr);
  }
  for (const id of S.trails.keys()) if (!pos.has(id)) S.trails.delete(id);
  if (judge) S.trailsJudgedAt = t;
}
function onTick(msg) {
  if (S.prev.method !== null && S.prev.method !== msg.method) logEvent(`method changed: ${S.prev.method} → ${msg.method}`);
  S.prev.method = msg.method;
  if (S.tick && msg.tick < S.tick.tick) { S.trails.clear(); S.trailFrame = { pos: null, truth: null }; logEvent(`ticks restarted at ${msg.tick}`); }
  for (const r of msg.robots) {
    const was = S.prev.up.get(r.id);
    if (was !== undefined && was !== r.up) logEvent(`vehicle ${r.id} ${r.up ? "up" : "down"}`);
    S.prev.up.set(r.id, r.up);
  }
  S.tick = msg;
  S.est = new Map(msg.robots.map((r) => [r.id, r]));
  const uavs = msg.robots.filter((r) => r.kind === "UAV").map((r) => r.id);
  if (uavs.length !== S.uavs.size || !uavs.every((id) => S.uavs.has(id))) S.uavs = new Set(uavs); // kept while the same
  const t = msg.t_ns / 1e9;
  const last = S.series.residual.length ? S.series.residual[S.series.residual.length - 1][0] : -Infinity;
  if (t < last) for (const k of Object.keys(S.series)) S.series[k].length = 0; // a seek back
  push(S.series.ale, t, msg.ale);
  push(S.series.rmse, t, msg.rmse_m);
  push(S.series.residual, t, msg.residual_m);
  if (msg.ale !== null && msg.ale !== undefined) setText($("chart-note"), "ALE: sum over ordered pairs, m; RMSE after the best rigid alignment; both from the source's ground truth.");
  const trailS = Number($("trail-s").value);
  if (trailS > 0) keepTrails(msg, t, trailS);
  scheduleTable(); // positions, states and degrees: at most every TABLE_EVERY_MS
  scheduleTick();
}
// The header's figures of the tick drawn (in the frame that draws it).
function writeHeader(msg) {
  setText($("method"), msg.method);
  setText($("tick"), String(msg.tick));
  setText($("robot-count"), String(msg.robots.length));
  setText($("down-count"), String(msg.robots.filter((r) => !r.up).length));
  setText($("ale"), fmt(msg.ale, 2));
  setText($("rmse"), fmt(msg.rmse_m, 3));
  setText($("residual"), fmt(msg.residual_m, 4));
}
// The stream's lean form (`?format=columns`) as the page keeps a tick: robots and placed points
// as objects; the edges (flat [a0, b0, a1, b1, ...] ids) come when they change and once a
// second, and stay in S.edges meanwhile.
const PLACED = (p) => p && p.ids.map((id, k) => ({ id, x_m: p.x_m[k], y_m: p.y_m[k] }));
function fromColumns(m) {
  if (m.edges !== null) S.edges = m.edges;
  const uav = new Set(m.uav), std = m.std_m, st = m.status;
  m.robots = m.ids.map((id, k) => ({
    id, x_m: m.x_m[k], y_m: m.y_m[k], kind: uav.has(id) ? "UAV" : "UGV", up: m.up[k],
    status: st ? st[k] : null, std_m: std ? std[k] : null,
  }));
  m.aligned = PLACED(m.aligned);
  m.truth = PLACED(m.truth);
  return m;
}
let ws = null;
function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const t = token();
  ws = new WebSocket(`${proto}://${location.host}${API}/stream?format=columns${t ? "&token=" + encodeURIComponent(t) : ""}`);
  ws.onopen = () => { $("conn").textContent = "live"; $("conn").className = "ok"; };
  ws.onmessage = (ev) => {
    const t0 = performance.now();
    onTick(fromColumns(JSON.parse(ev.data)));
    keepPerf(S.perf.tickMs, performance.now() - t0);
  };
  ws.onclose = () => { $("conn").textContent = "reconnecting…"; $("conn").className = "bad"; setTimeout(connect, 1000); };
}

// -- polls: robots, health, session, graph, replay ------------------------------------------
let readError = null;
async function pollRobots() {
  const list = await api("/robots");
  const now = new Map(list.map((r) => [r.id, r]));
  for (const r of list) { // vehicles heard but not (yet) robots of the engine
    if (!r.link || S.est.has(r.id)) continue;
    const was = S.prev.up.get(r.id);
    if (was !== undefined && was !== r.up) logEvent(`vehicle ${r.id} ${r.up ? "up" : "down"}`);
    S.prev.up.set(r.id, r.up);
  }
  S.robots = now;
  S.robotsAt = performance.now();
  scheduleTable();
  scheduleTick();
}
// One row per link, from /links: its state, the vehicles heard on it, what it read, and
// what it refused (CRC errors and rejects by kind).
async function pollLinks() {
  const list = await api("/links");
  setHTML($("links").tBodies[0], list.map((l) => {
    const rej = Object.entries(l.rejected).filter(([, n]) => n > 0).map(([k, n]) => `${k} ${n}`).join(", ") || "none";
    return `<tr data-link="${l.name}"><td>${l.name}</td><td class="st ${l.up ? "localized" : "down"}">${l.up ? "up" : "down"}</td>` +
      `<td>${l.vehicles_up}/${l.vehicles}</td><td>${l.reads}</td><td>${l.packets}</td><td>${l.lost}</td><td>${l.loss_pct.toFixed(1)}</td>` +
      `<td>${l.rate_hz.toFixed(1)}</td><td class="crc">${l.crc_errors}</td><td class="rejects">${rej}</td></tr>`;
  }).join("") || '<tr><td colspan="10">no link has read anything yet</td></tr>');
}
// Write an element's HTML only when it changed (a write lays out and paints it again).
const htmlOf = new WeakMap();
function setHTML(el, html) { if (htmlOf.get(el) !== html) { el.innerHTML = html; htmlOf.set(el, html); } }
async function pollHealth() {
  const [h, m] = await Promise.all([api("/health"), api("/metrics")]);
  const tk = h.ticking;
  setText($("health-line"), `${h.status}; up ${h.uptime_s.toFixed(0)} s; ${h.ticks} ticks; ` +
    `tick p50 ${fmt(tk.p50_s && tk.p50_s * 1e3, 1)} ms, p99 ${fmt(tk.p99_s && tk.p99_s * 1e3, 1)} ms of ${fmt(tk.budget_s * 1e3, 0)} ms; ` +
    `${tk.late_ticks} late, ${tk.overrun_ticks} cut short, ${tk.skipped_ticks} skipped; ${m.edges} edges; WebSocket ${m.websocket.clients} clients, ${m.websocket.dropped} dropped`);
  const rej = Object.entries(m.rejected).filter(([, n]) => n > 0);
  setText($("rejects"), rej.length ? "rejected: " + rej.map(([k, n]) => `${k} ${n}`).join(", ") : "nothing rejected");
  const t = Date.now() / 1e3;
  if (tk.last_s !== null) push(S.series.tick, S.tick ? S.tick.t_ns / 1e9 : t, tk.last_s * 1e3);
  if (tk.p99_s !== null) push(S.series.tickP99, S.tick ? S.tick.t_ns / 1e9 : t, tk.p99_s * 1e3);
  const kind = (p) => p.split(":")[0].replace(/[\d.]+/g, "#"); // one event per kind of problem
  const kinds = new Set(h.problems.map(kind));
  for (const p of h.problems) if (!S.prev.problems.has(kind(p))) logEvent("problem: " + p);
  for (const k of S.prev.problems) if (!kinds.has(k)) logEvent("cleared: " + k.replace(/#/g, "N"));
  S.prev.problems = kinds;
  showBanner(h.problems);
  showRecording(h.recording);
}
function showBanner(problems) {
  const b = $("banner");
  const items = [...problems];
  if (readError) items.unshift(readError);
  if ($("conn").className !== "ok" && S.tick) items.unshift("stream disconnected: reconnecting");
  if (b.hidden !== (items.length === 0)) b.hidden = items.length === 0;
  const cls = "banner" + (readError ? " bad" : "");
  if (b.className !== cls) b.className = cls;
  setHTML(b, "<ul>" + items.map((p) => `<li>${p.replace(/</g, "&lt;")}</li>`).join("") + "</ul>");
}
function showRecording(rec) {
  const path = rec.active ? rec.path : null;
  if (S.prev.recPath !== undefined && S.prev.recPath !== path) {
    logEvent(path ? (S.prev.recPath ? `recording rotated: ${path}` : `recording started: ${path}`) : `recording stopped: ${S.prev.recPath}`);
  }
  S.prev.recPath = path;
  setText($("rec-file"), rec.path ? (rec.active ? rec.path : `${rec.path} (stopped)`) : "none");
  $("rec-file").dataset.active = String(rec.active);
  setText($("rec-size"), rec.path ? `${(rec.bytes / 1e6).toFixed(2)} MB, ${rec.messages} messages${rec.parts > 1 ? `, ${rec.parts} parts` : ""}` : "");
  setText($("rec-badge"), rec.active ? "● recording" : rec.ok ? "not recording" : "recording failed");
  $("rec-badge").className = rec.active ? "on" : "muted";
}
let methodsFilled = false;
async function pollSession() {
  const s = await api("/session");
  if (!methodsFilled) {
    await fillMethods(s.engine.method);
    $("cfg-alpha").value = s.engine.solver.alpha;
    $("cfg-beta").value = s.engine.solver.beta;
    $("cfg-ipt").value = s.iterations_per_tick;
    methodsFilled = true;
  }
  showRecording(s.recording);
}
async function fillMethods(current) {
  let names = [current];
  try {
    const doc = await (await fetch("/openapi.json", { headers: authHeaders() })).json();
    const m = doc.components.schemas.ConfigChange.properties.method;
    const e = (m.anyOf || [m]).find((x) => x.enum);
    if (e) names = e.enum;
  } catch (e) { /* keep the current method only */ }
  $("cfg-method").innerHTML = names.map((n) => `<option${n === current ? " selected" : ""}>${n}</option>`).join("");
}
async function pollGraph() {
  const g = await api("/graph");
  S.outliers = new Set(g.edges.filter((e) => e.outlier).map((e) => e.a + ":" + e.b));
}
async function guarded(fn) {
  try { await fn(); readError = null; }
  catch (e) { readError = e.status === 401 ? "reads need the API token: enter it under Control" : `API: ${e.message}`; showBanner([]); }
}
function every(ms, fn) { guarded(fn); setInterval(() => guarded(fn), ms); }

// -- control --------------------------------------------------------------------------------
function showToken() {
  const t = sessionStorage.getItem(TOKEN_KEY);
  $("controls").disabled = !t;
  $("control-reason").textContent = t ? "Token set for this tab: changes are sent with it." : "Enter the API token to change the engine: changes need it (kept for this browser tab only).";
  $("control-reason").className = "reason" + (t ? " ok" : "");
}
$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const v = $("token").value.trim();
  if (v) sessionStorage.setItem(TOKEN_KEY, v);
  $("token").value = "";
  showToken();
  if (ws) ws.close(); // reconnect with it (when reads are protected)
});
$("token-forget").addEventListener("click", () => { sessionStorage.removeItem(TOKEN_KEY); showToken(); });
async function write(path, body, what) {
  const out = $("control-result");
  try {
    const r = await api(path, { method: body ? "PUT" : "POST", headers: { "Content-Type": "application/json" }, body: body ? JSON.stringify(body) : undefined });
    out.textContent = `${what}: done`;
    out.className = "reason ok";
    return r;
  } catch (e) {
    out.textContent = `${what} refused: ${e.message}${e.status === 401 ? " (wrong token?)" : ""}`;
    out.className = "reason";
    return null;
  }
}
$("config-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const body = { method: $("cfg-method").value };
  for (const [id, key, conv] of [["cfg-alpha", "alpha", Number], ["cfg-beta", "beta", Number], ["cfg-ipt", "iterations_per_tick", (v) => Math.round(Number(v))]]) {
    if ($(id).value !== "") body[key] = conv($(id).value);
  }
  const r = await write("/engine/config", body, "change " + body.method);
  if (r) logEvent(`configured: ${r.engine.method}, α ${r.engine.solver.alpha}, β ${r.engine.solver.beta}, ${r.iterations_per_tick} it/tick`);
});
$("engine-reset").addEventListener("click", async () => { if (await write("/engine/reset", null, "reset")) logEvent("engine reset"); });
$("rec-start").addEventListener("click", async () => { const r = await write("/recording/start", null, "start recording"); if (r) showRecording(r); });
$("rec-stop").addEventListener("click", async () => { const r = await write("/recording/stop", null, "stop recording"); if (r) showRecording(r); });

// -- replay (only when served by `replay --serve`) ------------------------------------------
let seeking = false;
function showReplay(r) {
  S.replay = r;
  $("replay").hidden = false;
  $("replay-play").textContent = r.playing ? "Pause" : "Play";
  $("replay-play").setAttribute("aria-pressed", String(!r.playing));
  const len = r.length_s, at = r.position_s;
  $("replay-seek").max = String(len);
  if (!seeking) $("replay-seek").value = String(at);
  $("replay-time").textContent = at.toFixed(1);
  $("replay-length").textContent = len.toFixed(1);
  $("replay-run").textContent = r.method + (r.runs > 1 ? ` (${r.run} of ${r.runs})` : "");
  $("replay-state").textContent = r.finished ? "finished" : r.seeking ? "seeking…" : r.playing ? "playing" : "paused";
  if (document.activeElement !== $("replay-speed")) $("replay-speed").value = String(r.speed);
}
async function pollReplay() {
  try { showReplay(await api("/replay")); }
  catch (e) { if (e.status === 404) return "none"; throw e; }
  return "ok";
}
async function replayCmd(body) {
  try { showReplay(await api("/replay", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) })); }
  catch (e) { $("replay-state").textContent = "refused: " + e.message; }
}
$("replay-play").addEventListener("click", () => replayCmd({ action: S.replay && S.replay.playing ? "pause" : "play" }));
$("replay-speed").addEventListener("change", () => replayCmd({ action: "speed", speed: Number($("replay-speed").value) }));
$("replay-seek").addEventListener("input", () => { seeking = true; $("replay-time").textContent = Number($("replay-seek").value).toFixed(1); });
$("replay-seek").addEventListener("change", async () => { await replayCmd({ action: "seek", position_s: Number($("replay-seek").value) }); seeking = false; });

// -- start ----------------------------------------------------------------------------------
showToken();
fetch(API + "/metrics/history", { headers: authHeaders() })
  .then((r) => (r.ok ? r.json() : []))
  .then((points) => { if (S.series.ale.length === 0) for (const p of points.slice(-MAX_POINTS)) push(S.series.ale, p.t_ns / 1e9, p.ale); schedule(); })
  .catch(() => {})
  .finally(connect);
// Each poll costs the service work beside its ticks: as slow as the panels allow.
// Positions, statuses and up/down come with every tick; the polls bring link figures, health
// and outlier edges.
every(3000, pollRobots);
every(3000, pollLinks);
every(3000, pollHealth);
every(5000, pollSession);
every(10000, pollGraph);
pollReplay().then((r) => { if (r === "ok") setInterval(() => guarded(pollReplay), 500); }).catch(() => {});
