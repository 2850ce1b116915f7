// Magnasketch studio page: sends the user's choices, shows what the server answers and streams.
// No drawing, planning or flight logic lives here: every number comes from the server.
"use strict";

const TOKEN = document.querySelector('meta[name="studio-token"]').content;
const $ = (id) => document.getElementById(id);
const S = { drawing: null, preview: null, options: [], flying: false, flight: null,
            ink: [], tel: null, result: null, checksOk: false, inkImg: null };

function show(msg) {
  const m = $("message");
  m.textContent = msg || "";
  m.hidden = !msg;
}

async function api(path, body, raw) {
  const opts = { method: body === undefined && !raw ? "GET" : "POST", headers: { "X-Studio-Token": TOKEN } };
  if (raw) { opts.body = raw.data; opts.headers["X-Filename"] = raw.name; }
  else if (body !== undefined) { opts.body = JSON.stringify(body); opts.headers["Content-Type"] = "application/json"; }
  let r;
  try { r = await fetch(path, opts); } catch (e) { throw new Error(`the studio server does not answer (${e.message}): is it running?`); }
  let d = {};
  try { d = await r.json(); } catch (e) { d = { error: `the server answered ${r.status}` }; }
  if (!r.ok) throw new Error(d.error || `the server answered ${r.status}`);
  return d;
}

function fileUrl(name) { return `/api/drawing/${S.drawing}/${name}?token=${encodeURIComponent(TOKEN)}`; }

// ----- input -----
async function init() {
  const st = await api("/api/state");
  for (const s of st.shapes) $("shape").add(new Option(s, s));
  for (const e of st.examples) $("example").add(new Option(e, e));
  S.options = st.options;
  const tb = $("options").tBodies[0];
  for (const o of st.options) {
    const tr = tb.insertRow();
    const input = o.name === "fit"
      ? `<select id="opt-${o.name}"><option value="">default</option><option>auto</option><option>contain</option><option>shrink</option><option>none</option></select>`
      : `<input id="opt-${o.name}" type="text" size="8" placeholder="default">`;
    tr.innerHTML = `<td>${o.name}</td><td>${input}</td><td></td><td></td>`;
    tr.cells[2].textContent = o.default;
    tr.cells[3].textContent = `${o.meaning} (${o.key})`;
  }
  S.flying = st.flying;
  if (st.flight) S.flight = st.flight;
  if (st.drawing) {  // a reload: show the drawing again (and its rehearsal)
    S.drawing = st.drawing.preview.drawing; S.preview = st.drawing.preview;
    renderPreview();
    if (st.drawing.result) renderResult(st.drawing.result);
  }
  if (st.board_toml) $("board-toml").textContent = st.board_toml;
  drawCalib();
  renderFlightState();
  listen();
}

function options() {
  const o = {};
  for (const opt of S.options) { const v = $(`opt-${opt.name}`).value.trim(); if (v) o[opt.name] = v; }
  return o;
}

let lastSource = null;
async function choose(source) {
  lastSource = source;
  show("");
  $("preview-empty").textContent = "Making the strokes and the plan…";
  try {
    const d = await api("/api/preview", { source, options: options() });
    S.drawing = d.drawing; S.preview = d; S.result = null; S.ink = []; S.checksOk = false;
    renderPreview();
  } catch (e) {
    $("preview-empty").textContent = "No preview.";
    show(e.message);
  }
}

async function upload(file) {
  show("");
  try {
    const d = await api("/api/upload", undefined, { data: file, name: file.name });
    await choose({ kind: "upload", value: d.upload });
  } catch (e) { show(e.message); }
}

// ----- preview -----
function renderPreview() {
  const d = S.preview;
  $("preview-empty").hidden = true;
  $("preview").hidden = false;
  $("preview-img").src = fileUrl("preview.png") + `&v=${Date.now()}`;
  const p = d.plan, sm = d.summary;
  const rows = [
    ["strokes", `${sm.strokes} (${sm.lifts} pen lifts)`],
    ["drawing length", `${(sm.pen_down_m * 1000).toFixed(0)} mm`],
    ["pen-up travel", `${(sm.pen_up_m * 1000).toFixed(0)} mm`],
    ["drawing time", `${p.duration_s.toFixed(1)} s (pen down ${p.pen_down_s.toFixed(1)} s)`],
    ["estimated flight time", `${d.flight_s.toFixed(0)} s, take-off to landed`],
    ["batteries", `${d.batteries} (about ${(d.battery_s / 60).toFixed(0)} min each)`],
    ["max speed", `${p.max_speed_mps.toFixed(3)} m/s, tilt ~${p.max_tilt_deg.toFixed(1)} deg`],
  ];
  numbers($("preview-numbers"), rows);
  const ul = $("notes"); ul.replaceChildren();
  for (const n of d.notes) { const li = document.createElement("li"); li.textContent = n; ul.append(li); }
  $("command").textContent = d.command;
  $("rehearse").disabled = false;
  $("rehearse-result").hidden = true;
  $("stage").textContent = "not rehearsed yet";
  $("rehearse-log").textContent = "";
  $("checks").disabled = true; $("fly").disabled = true;
  drawBoard();
}

function numbers(dl, rows) {
  dl.replaceChildren();
  for (const [k, v] of rows) {
    const dt = document.createElement("dt"); dt.textContent = k;
    const dd = document.createElement("dd"); dd.textContent = v;
    dl.append(dt, dd);
  }
}

// ----- canvases (drawn from the server's numbers, never from the uploaded file) -----
function frame(canvas) {
  const [W, H] = S.preview ? S.preview.board_mm : [400, 300];
  const s = Math.min(canvas.width / (W + 20), canvas.height / (H + 20));
  const ox = canvas.width / 2, oy = canvas.height / 2;
  return { W, H, s, X: (x) => ox + x * s, Y: (y) => oy - y * s };
}

function strokes(ctx, f, color, width) {
  if (!S.preview) return;
  ctx.strokeStyle = color; ctx.lineWidth = width; ctx.lineCap = "round"; ctx.lineJoin = "round";
  for (const st of S.preview.strokes_mm) {
    ctx.beginPath();
    st.forEach(([x, y], i) => (i ? ctx.lineTo(f.X(x), f.Y(y)) : ctx.moveTo(f.X(x), f.Y(y))));
    if (st.length === 1) ctx.lineTo(f.X(st[0][0]) + 0.5, f.Y(st[0][1]));
    ctx.stroke();
  }
}

function boardRect(ctx, f) {
  ctx.fillStyle = "#f4f4ec"; ctx.fillRect(f.X(-f.W / 2), f.Y(f.H / 2), f.W * f.s, f.H * f.s);
  ctx.strokeStyle = "#888"; ctx.lineWidth = 1; ctx.strokeRect(f.X(-f.W / 2), f.Y(f.H / 2), f.W * f.s, f.H * f.s);
}

function drawInk() {
  const c = $("ink-canvas"), ctx = c.getContext("2d"), f = frame(c);
  ctx.clearRect(0, 0, c.width, c.height);
  boardRect(ctx, f);
  if (S.inkImg && S.inkImg.complete && S.inkImg.naturalWidth) {
    const e = (S.result && S.result.ink_extent_m) || [-f.W / 2000, f.W / 2000, -f.H / 2000, f.H / 2000];
    ctx.globalAlpha = 0.9;
    ctx.drawImage(S.inkImg, f.X(e[0] * 1000), f.Y(e[3] * 1000), (e[1] - e[0]) * 1000 * f.s, (e[3] - e[2]) * 1000 * f.s);
    ctx.globalAlpha = 1;
  }
  strokes(ctx, f, "rgba(40, 110, 230, 0.55)", 1.5);
}

function drawBoard() {
  const c = $("board-canvas"), ctx = c.getContext("2d"), f = frame(c);
  ctx.clearRect(0, 0, c.width, c.height);
  boardRect(ctx, f);
  strokes(ctx, f, "rgba(40, 110, 230, 0.35)", 1.5);
  ctx.strokeStyle = "#1f2a44"; ctx.lineWidth = 2.5; ctx.beginPath();
  let prev = null;
  for (const p of S.ink) {
    if (p === null) { prev = null; continue; }
    if (prev) ctx.lineTo(f.X(p[0]), f.Y(p[1])); else ctx.moveTo(f.X(p[0]), f.Y(p[1]));
    prev = p;
  }
  ctx.stroke();
  const t = S.tel;
  if (t && t.pos_m[0] !== null && t.pos_m[1] !== null) {
    const x = f.X(t.pos_m[0] * 1000), y = f.Y(t.pos_m[1] * 1000);
    ctx.strokeStyle = t.mode === "draw" ? "#d9534f" : "#f0ad4e"; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.arc(x, y, 8, 0, 2 * Math.PI); ctx.stroke();  // a ring: the ink shows through
  }
}

// ----- rehearse -----
function renderResult(r) {
  S.result = r;
  $("rehearse-result").hidden = false;
  $("verdict").textContent = r.verdict || "No verdict: the flight wrote no metrics.";
  const ul = $("warnings"); ul.replaceChildren();
  for (const w of r.warnings) { const li = document.createElement("li"); li.textContent = w; ul.append(li); }
  tables($("tables"), r.tables);
  $("report-link").href = fileUrl("report.html");
  $("replay-link").href = fileUrl("replay.html");
  S.inkImg = new Image();
  S.inkImg.onload = drawInk;
  S.inkImg.src = fileUrl("ink.png") + `&v=${Date.now()}`;
  drawInk();
  $("checks").disabled = false;
  $("score-ink").disabled = false;
}

function tables(box, groups) {
  box.replaceChildren();
  for (const [title, rows] of groups) {
    if (!rows.length) continue;
    const t = document.createElement("table"); t.className = "metrics";
    t.createCaption().textContent = title;
    for (const [k, v] of rows) { const tr = t.insertRow(); tr.insertCell().textContent = k; tr.insertCell().textContent = v; }
    box.append(t);
  }
}

// ----- score -----
async function scoreIt(upload) {
  show(""); $("score-verdict").textContent = "Scoring…";
  try {
    const d = await api("/api/score", { drawing: S.drawing, upload });
    $("score-source").textContent = d.source;
    const ul = $("score-notes"); ul.replaceChildren();
    for (const n of d.notes) { const li = document.createElement("li"); li.textContent = n; ul.append(li); }
    $("score-verdict").textContent = d.verdict || "No verdict.";
    tables($("score-tables"), d.tables);
  } catch (e) { $("score-verdict").textContent = ""; show(e.message); }
}

// ----- fly -----
function renderFlightState() {
  const pill = $("flight-state");
  pill.textContent = S.flying ? `flying (${S.tel ? S.tel.mode : "starting"})` : (S.flight ? `last flight: ${S.flight.status}` : "on the ground");
  pill.className = "pill" + (S.flying ? " flying" : "");
  $("fly").disabled = S.flying || !S.checksOk;
  $("refine").disabled = S.flying || !S.checksOk;
  $("checks").disabled = S.flying || !S.result;
}

function renderTelemetry(t) {
  if (t.run !== S.run) { S.ink = []; S.run = t.run; }  // refine: a new flight, a wiped board
  S.tel = t;
  const f = (v, k, d) => (v === null || v === undefined ? "–" : (v * k).toFixed(d));
  numbers($("telemetry"), [
    ["phase", t.mode],
    ["time", `${f(t.t_s, 1, 1)} s`],
    ["on the board", `x ${f(t.pos_m[0], 1000, 1)} mm, y ${f(t.pos_m[1], 1000, 1)} mm`],
    ["height", `z ${f(t.pos_m[2], 1000, 1)} mm (board frame: 0 = stylus on the board)`],
    ["battery", `${f(t.vbat_V, 1, 2)} V`],
    ["link", `${t.rows_per_s} log rows/s (100 expected)`],
  ]);
  S.ink.push(...t.ink_mm);  // null: the stylus lifted there
  drawBoard();
  renderFlightState();
}

async function land() {
  const t0 = performance.now();
  try {
    const d = await api("/api/land", {});
    S.landMs = Math.round(performance.now() - t0);
    show(`${d.message} (answered in ${S.landMs} ms)`);
  } catch (e) { show("LAND: " + e.message); }
}

// ----- board calibration -----
function drawCalib() {
  const c = $("calib-canvas"), ctx = c.getContext("2d"), f = frame(c), cal = S.calib;
  ctx.clearRect(0, 0, c.width, c.height);
  boardRect(ctx, f);
  if (!cal) return;
  cal.points.forEach((p, i) => {
    const x = f.X(p.mm[0]), y = f.Y(p.mm[1]), done = i < cal.done, now = i === cal.step - 1 && !cal.finished;
    ctx.beginPath(); ctx.arc(x, y, now ? 10 : 6, 0, 2 * Math.PI);
    ctx.fillStyle = done ? "#3c9d5d" : "#fff"; ctx.fill();
    ctx.strokeStyle = now ? "#d9534f" : "#667"; ctx.lineWidth = now ? 3 : 1.5; ctx.stroke();
    ctx.fillStyle = "#1f2a44"; ctx.font = "12px sans-serif"; ctx.fillText(String(i + 1), x + 9, y - 9);
  });
}

function onCalib(ev) {
  switch (ev.kind) {
    case "calib-start": S.calib = { points: ev.points, step: 0, done: 0, finished: false }; $("calib-log").textContent = ""; $("calib-prompt").textContent = "connecting…"; $("calib-cancel").disabled = false; $("calib-start").disabled = true; break;
    case "calib-prompt": S.calib.step = ev.step; S.calib.done = ev.step - 1; $("calib-prompt").textContent = `${ev.step}/${S.calib.points.length}: ${ev.text}`; $("calib-next").disabled = false; break;
    case "calib-line": line("calib-log", ev.text); break;
    case "calib-done":
      S.calib.finished = true; S.calib.done = ev.ok ? S.calib.points.length : S.calib.done;
      $("calib-prompt").textContent = ev.ok ? "Board measured: new previews use it." : `Calibration stopped: ${ev.message}`;
      $("board-toml").textContent = ev.board_toml || "";
      $("calib-next").disabled = true; $("calib-cancel").disabled = true; $("calib-start").disabled = false;
      break;
  }
  drawCalib();
}

// ----- events -----
function line(id, text) { const el = $(id); el.textContent += text + "\n"; el.scrollTop = el.scrollHeight; }

function onEvent(ev) {
  const mine = !ev.drawing || ev.drawing === S.drawing;
  if (ev.kind.startsWith("calib-")) { onCalib(ev); return; }
  switch (ev.kind) {
    case "rehearse-start": if (mine) { $("rehearse-log").textContent = ""; $("stage").textContent = "starting…"; $("rehearse-stop").disabled = false; $("rehearse").disabled = true; } break;
    case "rehearse-line": if (mine) line("rehearse-log", ev.text); break;
    case "rehearse-progress": if (mine) { $("stage").textContent = ev.stage; $("progress").max = ev.total || 1; $("progress").value = ev.done; } break;
    case "rehearse-done": if (mine) { $("stage").textContent = "rehearsed"; $("progress").value = $("progress").max; renderResult(ev.result); } $("rehearse-stop").disabled = true; $("rehearse").disabled = !S.drawing; break;
    case "rehearse-error": if (mine) { $("stage").textContent = "failed"; show(ev.message); } $("rehearse-stop").disabled = true; $("rehearse").disabled = !S.drawing; break;
    case "checks-done": if (mine) renderChecks(ev); break;
    case "flight-start": S.flying = true; S.flight = ev; S.ink = []; S.tel = null; $("flight-log").textContent = ""; renderFlightState(); break;
    case "flight-line": line("flight-log", ev.text); break;
    case "telemetry": renderTelemetry(ev); break;
    case "land-sent": line("flight-log", "LAND sent"); break;
    case "flight-done": S.flying = false; S.flight = ev; S.checksOk = false; line("flight-log", `flight ${ev.flight}: ${ev.status}${ev.reason ? " (" + ev.reason + ")" : ""}`); flightFiles(ev); renderFlightState(); break;
  }
}

function flightFiles(ev) {
  const p = $("flight-files"); p.replaceChildren();
  if (ev.refine) return;  // refine's files are in the drawing folder's refine/
  for (const name of ["log.csv", "flight.json", "metrics.json", "output.txt"]) {
    const a = document.createElement("a");
    a.href = `/api/flight/${ev.drawing}/${ev.flight}/${name}?token=${encodeURIComponent(TOKEN)}`;
    a.textContent = name; a.target = "_blank"; a.rel = "noopener";
    p.append(a, " ");
  }
}

function renderChecks(ev) {
  const ol = $("checks-list"); ol.replaceChildren();
  for (const l of ev.lines) {
    const li = document.createElement("li"); li.textContent = l;
    if (l.startsWith("error:")) li.className = "bad";
    ol.append(li);
  }
  S.checksOk = ev.ok;
  if (!ev.ok) show(ev.lines.filter((l) => l.startsWith("error:")).join(" ") || "the pre-flight checks failed");
  renderFlightState();
}

function listen() {
  const es = new EventSource(`/api/events?token=${encodeURIComponent(TOKEN)}&since=0`);
  es.onmessage = (m) => onEvent(JSON.parse(m.data));
}

// ----- wiring -----
$("drop").addEventListener("dragover", (e) => { e.preventDefault(); $("drop").classList.add("over"); });
$("drop").addEventListener("dragleave", () => $("drop").classList.remove("over"));
$("drop").addEventListener("drop", (e) => { e.preventDefault(); $("drop").classList.remove("over"); if (e.dataTransfer.files.length) upload(e.dataTransfer.files[0]); });
$("file").addEventListener("change", (e) => { if (e.target.files.length) upload(e.target.files[0]); });
$("use-text").addEventListener("click", () => choose({ kind: "text", value: $("text").value }));
$("use-shape").addEventListener("click", () => {
  const p = $("shape-params").value.trim();
  choose({ kind: "shape", value: $("shape").value + (p ? ":" + p : "") });
});
$("use-example").addEventListener("click", () => choose({ kind: "example", value: $("example").value }));
$("rehearse").addEventListener("click", async () => {
  show("");
  try { await api("/api/rehearse", { drawing: S.drawing }); } catch (e) { show(e.message); }
});
$("rehearse-stop").addEventListener("click", () => api("/api/rehearse/stop", {}).catch((e) => show(e.message)));
$("scan").addEventListener("click", async () => {
  show("Scanning…");
  try {
    const d = await api("/api/scan");
    const dl = $("uris"); dl.replaceChildren(...d.uris.map((u) => new Option(u, u)));
    if (d.uris.length) $("uri").value = d.uris[0];
    show(d.uris.length ? `found: ${d.uris.join(", ")}` : "no Crazyflie found");
  } catch (e) { show(e.message); }
});
$("checks").addEventListener("click", async () => {
  show(""); $("checks-list").replaceChildren(); $("checks").disabled = true;
  const li = document.createElement("li"); li.textContent = "checking…"; $("checks-list").append(li);
  try { await api("/api/checks", { drawing: S.drawing, uri: $("uri").value.trim() }); }
  catch (e) { show(e.message); $("checks-list").replaceChildren(); }
  renderFlightState();
});
$("fly").addEventListener("click", async () => {
  show("");
  try { await api("/api/fly", { drawing: S.drawing, uri: $("uri").value.trim() }); } catch (e) { show(e.message); }
});
$("refine").addEventListener("click", async () => {
  show("");
  try { await api("/api/fly", { drawing: S.drawing, uri: $("uri").value.trim(), refine: Number($("refine-n").value) }); }
  catch (e) { show(e.message); }
});
$("land").addEventListener("click", land);
$("score-ink").addEventListener("click", () => scoreIt(null));
$("photo").addEventListener("change", async (e) => {
  if (!e.target.files.length) return;
  const f = e.target.files[0];
  try { const d = await api("/api/upload", undefined, { data: f, name: f.name }); await scoreIt(d.upload); }
  catch (err) { show(err.message); }
});
$("calib-start").addEventListener("click", async () => {
  show("");
  try { await api("/api/calibrate", { uri: $("uri").value.trim(), grid: Number($("grid").value) }); } catch (e) { show(e.message); }
});
$("calib-next").addEventListener("click", async () => {
  $("calib-next").disabled = true;
  try { await api("/api/calibrate/next", {}); } catch (e) { show(e.message); }
});
$("calib-cancel").addEventListener("click", () => api("/api/calibrate/cancel", {}).catch((e) => show(e.message)));
document.addEventListener("keydown", (e) => {
  const typing = e.target instanceof HTMLInputElement || e.target instanceof HTMLTextAreaElement;
  if (e.code === "Space" && (S.flying || !typing)) {  // in flight, space lands even while typing
    e.preventDefault();
    land();
  }
});
init().catch((e) => show(e.message));
