// dcl-gcs live page: draws each tick from the WebSocket stream. No build step.
"use strict";
const $ = (id) => document.getElementById(id);
const map = $("map"), mctx = map.getContext("2d");
const chart = $("chart"), cctx = chart.getContext("2d");
const history = [];
const MAX_POINTS = 600;

function fmt(v, d) { return v === null || v === undefined ? "–" : Number(v).toFixed(d); }

function drawMap(msg) {
  const useTruth = msg.aligned && msg.aligned.length > 0;
  const pos = new Map();
  for (const r of (useTruth ? msg.aligned : msg.robots)) pos.set(r.id, [r.x_m, r.y_m]);
  const info = new Map(msg.robots.map((r) => [r.id, r]));
  const pts = [...pos.values()].concat(useTruth ? msg.truth.map((t) => [t.x_m, t.y_m]) : []);
  mctx.clearRect(0, 0, map.width, map.height);
  if (pts.length === 0) return;
  let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of pts) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  const span = Math.max(x1 - x0, y1 - y0, 1e-6), pad = 30;
  const s = (map.width - 2 * pad) / span;
  const X = (x) => pad + (x - x0) * s, Y = (y) => map.height - pad - (y - y0) * s;
  mctx.lineWidth = 1;
  const isUav = (id) => (info.get(id) || {}).kind === "UAV";
  for (const [a, b] of msg.edges) {
    const pa = pos.get(a), pb = pos.get(b);
    if (!pa || !pb) continue;
    mctx.strokeStyle = isUav(a) || isUav(b) ? "rgba(214,39,40,0.12)" : "#c8c8c8";
    mctx.beginPath(); mctx.moveTo(X(pa[0]), Y(pa[1])); mctx.lineTo(X(pb[0]), Y(pb[1])); mctx.stroke();
  }
  if (useTruth) {
    mctx.strokeStyle = "#555";
    for (const t of msg.truth) { mctx.beginPath(); mctx.arc(X(t.x_m), Y(t.y_m), 6, 0, 2 * Math.PI); mctx.stroke(); }
  }
  for (const [id, [x, y]] of pos) {
    const r = info.get(id) || { kind: "UGV", up: true };
    mctx.fillStyle = !r.up ? "#bbb" : r.kind === "UAV" ? "#d62728" : "#1f77b4";
    mctx.beginPath();
    if (r.kind === "UAV") { mctx.moveTo(X(x), Y(y) - 9); mctx.lineTo(X(x) - 8, Y(y) + 6); mctx.lineTo(X(x) + 8, Y(y) + 6); mctx.closePath(); }
    else mctx.arc(X(x), Y(y), 4.5, 0, 2 * Math.PI);
    mctx.fill();
    mctx.fillStyle = "#666"; mctx.font = "10px sans-serif"; mctx.fillText(String(id), X(x) + 6, Y(y) - 6);
  }
  map.dataset.robots = String(pos.size);
  $("map-title").textContent = useTruth ? "Estimates aligned to truth (rings)" : "Estimated positions (swarm frame)";
}

function drawChart() {
  cctx.clearRect(0, 0, chart.width, chart.height);
  chart.dataset.points = String(history.length);
  if (history.length < 2) return;
  const pad = 36, w = chart.width - pad - 10, h = chart.height - 2 * 20;
  const ymax = Math.max(...history.map((p) => p[1]), 1e-9);
  const t0 = history[0][0], t1 = history[history.length - 1][0];
  cctx.strokeStyle = "#999"; cctx.strokeRect(pad, 20, w, h);
  cctx.fillStyle = "#555"; cctx.font = "10px sans-serif";
  cctx.fillText(ymax.toFixed(1), 2, 26); cctx.fillText("0", 20, 20 + h);
  cctx.fillText(((t1 - t0) / 1e9).toFixed(0) + " s", pad + w - 30, 20 + h + 14);
  cctx.strokeStyle = "#2ca02c"; cctx.lineWidth = 2; cctx.beginPath();
  history.forEach(([t, v], k) => {
    const px = pad + ((t - t0) / Math.max(t1 - t0, 1)) * w, py = 20 + h - (v / ymax) * h;
    if (k === 0) cctx.moveTo(px, py); else cctx.lineTo(px, py);
  });
  cctx.stroke();
}

function onTick(msg) {
  $("method").textContent = msg.method;
  $("tick").textContent = msg.tick;
  $("robot-count").textContent = msg.robots.length;
  $("down-count").textContent = msg.robots.filter((r) => !r.up).length;
  $("ale").textContent = fmt(msg.ale, 2);
  $("rmse").textContent = fmt(msg.rmse_m, 3);
  if (msg.ale !== null && msg.ale !== undefined) {
    history.push([msg.t_ns, msg.ale]);
    if (history.length > MAX_POINTS) history.shift();
    $("chart-note").textContent = "ALE (sum over ordered pairs, m) from the source's ground truth.";
  }
  drawMap(msg);
  drawChart();
}

function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const q = new URLSearchParams(location.search).get("token");
  const ws = new WebSocket(`${proto}://${location.host}/api/v1/stream${q ? "?token=" + encodeURIComponent(q) : ""}`);
  ws.onopen = () => { $("conn").textContent = "live"; $("conn").className = "ok"; };
  ws.onmessage = (ev) => onTick(JSON.parse(ev.data));
  ws.onclose = () => { $("conn").textContent = "reconnecting…"; $("conn").className = "bad"; setTimeout(connect, 1000); };
}
// Start the chart from the service's recent history, then follow the stream.
fetch("/api/v1/metrics/history" + location.search)
  .then((r) => (r.ok ? r.json() : []))
  .then((points) => {
    if (history.length === 0) for (const p of points.slice(-MAX_POINTS)) history.push([p.t_ns, p.ale]);
    drawChart();
  })
  .catch(() => {})
  .finally(connect);
