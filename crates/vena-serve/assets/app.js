// vena console: plain JavaScript over the console's JSON API and Server-Sent Events.
"use strict";

const $ = (id) => document.getElementById(id);
const DPR = window.devicePixelRatio || 1;
const FRAME_MS = 33; // at most ~30 frames/s, and only when new data arrived
const MARK_COLORS = { contact: "#6b7280", peak: "#7c3aed", detection: "#c2410c", stop: "#b91c1c", rest: "#047857" };
const MARK_ORDER = ["contact", "peak", "detection", "stop", "rest"];

const live = {
  id: null, es: null, running: false, sseOk: true, seen: new Set(),
  t: [], fz: [], fx: [], fy: [], feed: [], fzFeed: [], feed_all: [],
  marks: {}, contactAxis: null, peak: null, detection: null, phase: null, lastT: null,
  reading: null, verdict: null, rejections: 0, confirmDirty: false,
  timeDirty: false, depthDirty: false, frames: 0, frameTimer: null, lastFrame: -Infinity, fpsTimer: null,
};
const conn = { ok: null, fails: 0 };
window.venaStats = { redraws: 0, samples: 0, ends: 0, filled: 0 };
// The display's sample period, in s (vena_serve::live::DISPLAY_PERIOD_S): samples filled in
// from the record are kept at the live stream's density.
const DISPLAY_PERIOD_S = 0.01;

const fmt = (v, d, unit) => (v == null || !isFinite(v) ? "–" : `${Number(v).toFixed(d)}${unit ? " " + unit : ""}`);
const fmtN = (u, v) => fmt(v, 3, "N");

// ---- plots --------------------------------------------------------------------------------

function drawMarks(u, key, marks) {
  const ctx = u.ctx;
  ctx.save();
  ctx.font = `${11 * DPR}px system-ui, sans-serif`;
  MARK_ORDER.forEach((name, row) => {
    const m = marks[name];
    if (!m || m[key] == null) return;
    const x = u.valToPos(m[key], "x", true);
    if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) return;
    ctx.strokeStyle = ctx.fillStyle = MARK_COLORS[name];
    ctx.lineWidth = 1.5 * DPR;
    ctx.setLineDash([5 * DPR, 4 * DPR]);
    ctx.beginPath();
    ctx.moveTo(x, u.bbox.top);
    ctx.lineTo(x, u.bbox.top + u.bbox.height);
    ctx.stroke();
    ctx.fillText(name, x + 3 * DPR, u.bbox.top + (12 + 13 * row) * DPR);
  });
  ctx.restore();
}

function makePlot(el, xLabel, series, key, height, marks) {
  const u = new uPlot({
    width: Math.max(el.clientWidth, 200), height,
    scales: { x: { time: false } },
    legend: { live: true },
    cursor: { drag: { x: true, y: false } },
    series: [{ label: xLabel, value: (u, v) => fmt(v, 3) }, ...series],
    axes: [{ label: xLabel, size: 40 }, { label: "force (N)", size: 56 }],
    hooks: { draw: [(u) => drawMarks(u, key, marks())] },
  }, [[], ...series.map(() => [])], el);
  new ResizeObserver(() => u.setSize({ width: Math.max(el.clientWidth, 200), height })).observe(el);
  return u;
}

const timePlot = makePlot($("plot-time"), "time (s)", [
  { label: "Fz axial (N)", stroke: "#c62828", width: 2, value: fmtN },
  { label: "Fx (N)", stroke: "#1565c0", width: 1, value: fmtN },
  { label: "Fy (N)", stroke: "#2e7d32", width: 1, value: fmtN },
], "t", 280, () => live.marks);
const depthPlot = makePlot($("plot-depth"), "feed past contact (mm)", [
  { label: "Fz axial (N)", stroke: "#c62828", width: 2, value: fmtN },
], "feed", 280, () => live.marks);
const detailPlot = { u: null, marks: {} };

// The page draws only when something new arrived: a sample or an event schedules one frame,
// at most one per FRAME_MS; an idle page runs no timer but the 1 s connection poll. A frame
// redraws only the plots whose data changed and writes only the status texts that changed
// (each write costs a layout and a paint).
function scheduleRedraw() {
  if (live.frameTimer != null) return;
  const wait = Math.max(0, live.lastFrame + FRAME_MS - performance.now());
  live.frameTimer = setTimeout(redraw, wait);
}

function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

function redraw() {
  live.frameTimer = null;
  live.lastFrame = performance.now();
  if (live.timeDirty) timePlot.setData([live.t, live.fz, live.fx, live.fy]);
  if (live.depthDirty) depthPlot.setData([live.feed, live.fzFeed]);
  live.timeDirty = live.depthDirty = false;
  if (live.confirmDirty) { updateConfirmation(); live.confirmDirty = false; }
  if (live.lastT != null) {
    setText($("phase"), live.phase);
    setText($("trial-t"), fmt(live.lastT, 1, "s"));
    updateDetector({ fz_n: live.lastFz });
  }
  live.frames++;
  window.venaStats.redraws++;
}

// The display's frame rate, once a second while a trial runs.
function countFrames() {
  setText($("fps"), live.running ? `${live.frames} frames/s` : "–");
  live.frames = 0;
  if (!live.running) { clearInterval(live.fpsTimer); live.fpsTimer = null; }
}

// ---- the live trial -----------------------------------------------------------------------

function resetLive(id) {
  Object.assign(live, {
    id, running: true, sseOk: true, seen: new Set(), t: [], fz: [], fx: [], fy: [], feed: [], fzFeed: [], feed_all: [],
    marks: {}, contactAxis: null, peak: null, detection: null, phase: null, lastT: null,
    timeDirty: true, depthDirty: true, frames: 0,
    reading: null, verdict: null, rejections: 0, confirmDirty: true,
  });
  if (live.fpsTimer == null) live.fpsTimer = setInterval(countFrames, 1000);
  scheduleRedraw();
  $("trial-id").textContent = id;
  $("idle").classList.add("hidden");
  $("phase").textContent = "–";
  $("trial-t").textContent = "–";
  $("detector-state").textContent = "not armed";
  delete $("outcome").dataset.outcome;
  delete $("outcome").dataset.stopReason;
  showOutcome("running", `Trial ${id} running`, "Space or STOP: operator stop through the supervisor");
  $("stop").disabled = false;
  $("start").disabled = true;
}

// The samples the page did not see, from the trial's record (its samples at the display's
// density): opened mid-trial, those before its first live one; at the end, the whole record
// replaces what was seen, so a finished trial's plot is never empty. A busy console (503) is
// asked again after its Retry-After, three times at most.
async function fillIn(id, whole) {
  for (let attempt = 0; attempt < 3; attempt++) {
    let s;
    try {
      const r = await fetch(`/api/trials/${id}/samples?period_s=${DISPLAY_PERIOD_S}`);
      if (r.status === 503) { await new Promise((ok) => setTimeout(ok, 1000 * (Number(r.headers.get("Retry-After")) || 1))); continue; }
      if (!r.ok) return;
      s = await r.json();
    } catch (e) { return; }
    if (live.id !== id) return;
    const upTo = whole || !live.t.length ? Infinity : live.t[0];
    const n = s.t_s.findIndex((t) => t >= upTo);
    const k = n < 0 ? s.t_s.length : n;
    if (k === 0) return;
    if (whole && k < live.t.length) return; // the record is not longer than what was seen
    const feed = (i) => (live.contactAxis == null || s.axis_mm[i] == null ? null : s.axis_mm[i] - live.contactAxis);
    const idx = [...Array(k).keys()];
    const old = whole ? { t: [], fz: [], fx: [], fy: [], feed_all: [] } : live;
    live.t = idx.map((i) => s.t_s[i]).concat(old.t);
    live.fz = idx.map((i) => s.fz_n[i]).concat(old.fz);
    live.fx = idx.map((i) => s.fx_n[i]).concat(old.fx);
    live.fy = idx.map((i) => s.fy_n[i]).concat(old.fy);
    live.feed_all = idx.map(feed).concat(old.feed_all);
    // The depth plot: force against the feed while inserting, the feed only increasing.
    live.feed = []; live.fzFeed = [];
    for (let i = 0; i < live.t.length; i++) {
      const f = live.feed_all[i], ph = i < k ? s.phase[i] : null;
      const last = live.feed.length ? live.feed[live.feed.length - 1] : -Infinity;
      if (f != null && !["withdraw", "done", "hold"].includes(ph) && f >= last) { live.feed.push(f); live.fzFeed.push(live.fz[i]); }
    }
    if (whole && live.t.length) { live.lastT = live.t[live.t.length - 1]; live.lastFz = live.fz[live.fz.length - 1]; }
    window.venaStats.filled += k;
    live.timeDirty = live.depthDirty = true;
    scheduleRedraw();
    return;
  }
}

function feedAt(t) {
  // The feed of the displayed sample nearest in time (events carry times, not feeds).
  let best = null, bd = Infinity;
  for (let i = live.t.length - 1; i >= 0; i--) {
    const d = Math.abs(live.t[i] - t);
    if (d < bd) { bd = d; best = i; } else if (live.t[i] < t) break;
  }
  return best == null ? null : live.feed_all[best];
}

function onSample(s) {
  live.t.push(s.t_s); live.fz.push(s.fz_n); live.fx.push(s.fx_n); live.fy.push(s.fy_n);
  live.feed_all.push(s.feed_mm);
  const inserting = s.feed_mm != null && !["withdraw", "done", "hold"].includes(s.phase);
  const last = live.feed.length ? live.feed[live.feed.length - 1] : -Infinity;
  if (inserting && s.feed_mm >= last) { live.feed.push(s.feed_mm); live.fzFeed.push(s.fz_n); live.depthDirty = true; }
  if (s.phase === "insertion" && !live.detection && (!live.peak || s.fz_n > live.peak.f)) live.peak = { f: s.fz_n, t: s.t_s };
  live.phase = s.phase;
  live.lastT = s.t_s;
  live.lastFz = s.fz_n;
  live.timeDirty = true;
  window.venaStats.samples++;
  scheduleRedraw();
}

// The drop as vena_detect::drop_pct defines it (the one definition): 100 (P - F) / P with the
// force taken as at least 0 N, so 0..100.
function dropPct(peak, force) {
  if (!(peak > 0) || Number.isNaN(force)) return 0;
  return 100 * (peak - Math.min(Math.max(force, 0), peak)) / peak;
}

function updateDetector(s) {
  const el = $("detector-state");
  if (live.detection) {
    const d = live.detection;
    setText(el, `fired at ${fmt(d.t_s, 3, "s")}: ${fmt(d.drop_pct, 0, "%")} below the peak of ${fmt(d.peak_force_n, 3, "N")} when it fired`);
  } else if (live.phase === "insertion" && live.peak && live.peak.f > 0) {
    setText(el, `armed: peak ${fmt(live.peak.f, 3, "N")}, now ${fmt(dropPct(live.peak.f, s.fz_n), 0, "%")} below it`);
  } else if (live.phase === "insertion") {
    setText(el, "armed");
  } else if (!live.detection) {
    setText(el, ["hold", "withdraw", "done", "stopping"].includes(live.phase) ? "did not fire" : "not armed");
  }
}

function mark(name, t, feed) {
  live.marks[name] = { t, feed };
  live.timeDirty = live.depthDirty = true;
  scheduleRedraw();
}

// The stages' pose and state (the `stages` event: positioning, positioned, watched, parked).
function stagesText(e) {
  const p = e.pose;
  const f = (v, d) => v.toFixed(d);
  const alarm = e.alarm_code == null ? "" : ` ${e.alarm_code}`;
  return `${e.step}, ${e.state}${alarm}: x ${f(p.x_mm, 3)} y ${f(p.y_mm, 3)} z ${f(p.z_mm, 3)} mm, ` +
    `yaw ${f(p.yaw_deg, 2)} pitch ${f(p.pitch_deg, 2)} deg`;
}

function onEvent(e) {
  // Two stage reports at one time (the positioning's start and end, both at 0) differ by step.
  const key = e.kind === "stages" ? `stages:${e.step}:${e.state}@${e.t_s}` : `${e.kind}@${e.t_s}`;
  if (live.seen.has(key)) return; // replayed after a reconnection
  live.seen.add(key);
  switch (e.kind) {
    case "phase": live.phase = e.phase; setText($("phase"), e.phase); break;
    case "contact": live.contactAxis = e.axis_mm; mark("contact", e.t_s, 0); break;
    case "detection":
      live.detection = e;
      mark("peak", e.peak_t_s, feedAt(e.peak_t_s));
      mark("detection", e.t_s, live.contactAxis == null ? null : e.axis_mm - live.contactAxis);
      updateDetector({ fz_n: e.force_n });
      break;
    case "stop": mark("stop", e.t_s, feedAt(e.t_s)); break;
    case "rest": mark("rest", e.t_s, live.contactAxis == null ? null : e.axis_mm - live.contactAxis); break;
    case "abort": live.abort = e.reason.kind; break;
    case "confirmation": live.verdict = e; live.confirmDirty = true; scheduleRedraw(); break;
    case "rejection": live.rejections++; live.confirmDirty = true; scheduleRedraw(); break;
    case "stages": setText($("stages"), stagesText(e)); break;
  }
}

// The second channel (the tip's impedance): its newest reading, at most 100 a second.
function onReading(r) {
  live.reading = r;
  live.confirmDirty = true;
  scheduleRedraw();
}

// Both channels side by side: the force detector's state is `detector`; the confirmation's
// newest reading and the verdict it changed to last, and the force events it rejected.
function updateConfirmation() {
  const r = live.reading, v = live.verdict;
  if (!r && !v) { setText($("impedance"), "no channel"); setText($("confirmation"), "–"); return; }
  setText($("impedance"), r ? (r.impedance_ohm == null ? `over range: ${r.verdict}` : `${fmt(r.impedance_ohm, 0, "Ω")}: ${r.verdict}`) : "–");
  const rejected = live.rejections ? ` · rejected ${live.rejections} force event${live.rejections > 1 ? "s" : ""}` : "";
  setText($("confirmation"), v ? `${v.verdict} since ${fmt(v.t_s, 3, "s")}${rejected}` : `–${rejected}`);
}

const OUTCOME_TEXT = {
  success: "Success: the needle is at rest in the lumen",
  false_stop: "False stop: stopped short of the lumen",
  back_wall: "Back wall punctured",
  miss: "Miss: the vein was not entered",
  overforce: "Aborted: force limit",
  fault: "Fault: the supervisor stopped the trial",
  unconfirmed: "Unconfirmed: the force saw the entry, the confirmation channel did not confirm it",
};

function onEnd(d) {
  live.running = false;
  window.venaStats.ends++;
  $("stop").disabled = true;
  $("start").disabled = false;
  const operator = d.stop_reason === "operator_stop" || d.abort === "operator_stop";
  // An operator stop after a success (during the hold, the needle at rest in the lumen) does
  // not undo it: the outcome stands, and the banner says so. Before it, the stop decided.
  const afterSuccess = operator && d.outcome === "success";
  const detail = [
    d.outcome ? `outcome: ${d.outcome}${operator ? (afterSuccess ? " (it stands: the operator stopped during the hold, after the rest)" : " (the operator's stop ended the trial first)") : ""}` : null,
    d.stop_reason ? `stop: ${d.stop_reason.replaceAll("_", " ")}` : null,
    d.abort ? `abort: ${d.abort.replaceAll("_", " ")}` : null,
    d.peak_force_n != null ? `peak ${fmt(d.peak_force_n, 3, "N")}` : null,
    d.drop_pct != null ? `drop ${fmt(d.drop_pct, 0, "%")} (peak to the lowest force before rest)` : null,
    d.recorded ? `recorded as trial ${d.id}` : `NOT recorded${d.record_error ? ": " + d.record_error : ""}`,
  ].filter(Boolean).join(" · ");
  if (d.error) showOutcome("failure", `Trial ${d.id} did not run: ${d.error}`, detail);
  else if (afterSuccess) showOutcome("success", `${OUTCOME_TEXT.success}; then stopped by the operator during the hold (trial ${d.id})`, detail);
  else if (operator) showOutcome("operator", `Stopped by the operator (trial ${d.id})`, detail);
  else showOutcome(d.outcome === "success" ? "success" : "failure", OUTCOME_TEXT[d.outcome] || d.outcome, detail);
  $("outcome").dataset.outcome = d.outcome || "error";
  $("outcome").dataset.stopReason = d.stop_reason || "";
  if (live.es) { live.es.close(); live.es = null; }
  updateConn();
  loadTrials();
  if (d.recorded) fillIn(d.id, true);
}

function showOutcome(kind, title, small) {
  const el = $("outcome");
  el.className = `outcome ${kind}`;
  el.replaceChildren(document.createTextNode(title));
  const s = document.createElement("small");
  s.textContent = small;
  el.appendChild(s);
}

function watch(id) {
  if (live.es) live.es.close();
  resetLive(id);
  const es = new EventSource(`/api/runs/${id}/events`);
  es.addEventListener("sample", (e) => onSample(JSON.parse(e.data)));
  es.addEventListener("reading", (e) => onReading(JSON.parse(e.data)));
  es.addEventListener("event", (e) => onEvent(JSON.parse(e.data)));
  es.addEventListener("end", (e) => onEnd(JSON.parse(e.data)));
  let filled = false;
  es.onopen = () => {
    if (live.es !== es) return;
    live.sseOk = true; updateConn();
    // Opened mid-trial: what came before is in the record (once; a reconnection's gap stays).
    if (!filled) { filled = true; fillIn(id, false); }
  };
  es.onerror = () => { if (live.es === es) { live.sseOk = false; updateConn(); } };
  live.es = es;
  showSite(id);
}

// The site a trial was planned on: its vein image's chosen site (README "Console"), or the
// profile's.
function siteText(ti) {
  if (!ti) return "the profile's";
  const s = ti.site || {};
  return `image site #${ti.site_rank} at (${fmt(s.x_mm, 1)}, ${fmt(s.y_mm, 1)}) mm in the image; ` +
    `stage (${fmt(ti.stage_x_mm, 1)}, ${fmt(ti.stage_y_mm, 1)}) mm, yaw ${fmt(ti.stage_yaw_deg, 1, "deg")}`;
}

async function showSite(id) {
  $("site").textContent = "–";
  try {
    const t = await (await fetch(`/api/trials/${id}`)).json();
    if (live.id === id) $("site").textContent = siteText((t.config || {}).target_image);
  } catch (e) { /* the poll shows the connection state */ }
}

// ---- controls -----------------------------------------------------------------------------

$("run-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const f = new FormData(ev.target);
  const body = { realtime: f.get("realtime") === "on" };
  for (const k of ["profile", "detector", "confirm"]) if (f.get(k)) body[k] = f.get(k);
  for (const k of ["pitch_deg", "speed_mm_s", "rate_hz"]) if (f.get(k) !== "") body[k] = Number(f.get(k));
  if (f.get("seed") !== "") body.seed = Number(f.get("seed"));
  if (f.get("target_image").trim() !== "") body.target_image = f.get("target_image").trim();
  if (f.get("mm_per_px") !== "") body.mm_per_px = Number(f.get("mm_per_px"));
  $("form-error").textContent = "";
  try {
    const r = await fetch("/api/runs", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    const j = await r.json();
    if (r.status === 201) watch(j.id);
    else $("form-error").textContent = j.error || `refused (${r.status})`;
  } catch (e) {
    $("form-error").textContent = "the console did not answer: " + e.message;
  }
});

async function stop() {
  if (!live.running || live.id == null) return;
  $("stop").disabled = true;
  try {
    const r = await fetch(`/api/runs/${live.id}/stop`, { method: "POST" });
    if (!r.ok && r.status !== 409) { $("form-error").textContent = (await r.json()).error; $("stop").disabled = false; }
  } catch (e) {
    $("form-error").textContent = "STOP NOT DELIVERED: the console did not answer";
    $("stop").disabled = false;
  }
}
$("stop").addEventListener("click", stop);
document.addEventListener("keydown", (e) => {
  if (e.code === "Space" && live.running) { e.preventDefault(); stop(); }
});

// ---- connection state ---------------------------------------------------------------------

function updateConn() {
  const el = $("conn");
  let cls, text;
  if (conn.ok === null) { cls = "connecting"; text = "connecting…"; }
  else if (!conn.ok) { cls = "lost"; text = "connection lost: retrying"; }
  else if (live.running && !live.sseOk) { cls = "lost"; text = "live stream lost: reconnecting"; }
  else { cls = "ok"; text = live.running ? "connected · live" : "connected"; }
  if (el.className !== `conn ${cls}`) el.className = `conn ${cls}`;
  setText(el, text);
  $("stale").classList.toggle("hidden", !(live.running && (!conn.ok || !live.sseOk)));
}

async function poll() {
  try {
    const ctl = new AbortController();
    const timer = setTimeout(() => ctl.abort(), 1500);
    const r = await fetch("/api/status", { signal: ctl.signal, cache: "no-store" });
    clearTimeout(timer);
    if (!r.ok) throw new Error(String(r.status));
    const s = await r.json();
    conn.ok = true; conn.fails = 0;
    // A trial started elsewhere (a script, another page) is shown too.
    if (s.running != null && s.running !== live.id) watch(s.running);
  } catch (e) {
    conn.fails++;
    if (conn.fails >= 2 || conn.ok === null) conn.ok = false;
  }
  updateConn();
}
setInterval(poll, 1000);

// ---- history ------------------------------------------------------------------------------

let trialRows = [];

async function loadTrials() {
  const f = new FormData($("filters"));
  const q = new URLSearchParams();
  for (const [k, v] of f.entries()) if (v) q.set(k, v);
  try {
    const r = await fetch(`/api/trials?${q}`);
    const j = await r.json();
    if (!r.ok) throw new Error(j.error);
    trialRows = j.trials;
    // The newest page (GET /api/trials pages: 100 by default); older ones by the API.
    setText($("trials-more"), j.next != null ? `the ${trialRows.length} newest shown; older ones: GET /api/trials?before=${j.next}` : "");
  } catch (e) {
    trialRows = [];
  }
  const tbody = $("trials").querySelector("tbody");
  tbody.replaceChildren(...trialRows.map((t) => {
    const tr = document.createElement("tr");
    tr.dataset.id = t.id;
    for (const [v, cls] of [[t.id], [t.started_at.replace("T", " ").replace("Z", "")], [t.status], [t.outcome || "–", t.outcome], [t.samples], [t.profile || "–"], [t.kind], [t.label || ""]]) {
      const td = document.createElement("td");
      td.textContent = v;
      if (cls) td.className = cls;
      tr.appendChild(td);
    }
    tr.addEventListener("click", () => showDetail(t.id));
    return tr;
  }));
  renderCohort();
}
$("filters").addEventListener("submit", (e) => { e.preventDefault(); loadTrials(); });

function renderCohort() {
  const outcomes = ["success", "false_stop", "back_wall", "miss", "overforce", "fault"];
  const groups = new Map();
  for (const t of trialRows) {
    const k = `${t.profile || "–"} / ${t.kind}`;
    if (!groups.has(k)) groups.set(k, { n: 0 });
    const g = groups.get(k);
    g.n++;
    g[t.outcome || "none"] = (g[t.outcome || "none"] || 0) + 1;
  }
  const head = document.createElement("tr");
  for (const h of ["profile / kind", "trials", ...outcomes, "success rate"]) {
    const th = document.createElement("th"); th.textContent = h; head.appendChild(th);
  }
  $("cohort").querySelector("thead").replaceChildren(head);
  $("cohort").querySelector("tbody").replaceChildren(...[...groups].map(([k, g]) => {
    const tr = document.createElement("tr");
    for (const v of [k, g.n, ...outcomes.map((o) => g[o] || 0), fmt(100 * (g.success || 0) / g.n, 1, "%")]) {
      const td = document.createElement("td"); td.textContent = v; tr.appendChild(td);
    }
    return tr;
  }));
}

document.querySelectorAll(".tab").forEach((b) => b.addEventListener("click", () => {
  document.querySelectorAll(".tab").forEach((x) => x.classList.toggle("active", x === b));
  for (const v of ["list", "cohort", "table2"]) $(`view-${v}`).classList.toggle("hidden", b.dataset.view !== v);
  if (b.dataset.view === "table2") loadTable2();
}));

async function loadTable2() {
  const tbody = $("table2").querySelector("tbody");
  const profile = $("t2-profile").value;
  const wait = document.createElement("tr");
  const td = document.createElement("td");
  td.colSpan = 8; td.textContent = "computing…";
  wait.appendChild(td);
  tbody.replaceChildren(wait);
  try {
    const r = await fetch(`/api/report/table2?profile=${encodeURIComponent(profile)}`);
    const j = await r.json();
    if (!r.ok) throw new Error(j.error);
    tbody.replaceChildren(...j.rows.map(({ paper, vena }) => {
      const tr = document.createElement("tr");
      const cells = [vena.factor, vena.value, fmt(paper.peak_force_n, 3), fmt(vena.peak_force_n, 3),
        fmt(paper.drop_pct, 1), fmt(vena.drop_pct, 1), fmt(paper.vessel_deformation_mm, 3), fmt(vena.vessel_deformation_mm, 3)];
      for (const c of cells) { const td = document.createElement("td"); td.textContent = c; tr.appendChild(td); }
      return tr;
    }));
  } catch (e) {
    td.textContent = "Table 2 could not be computed: " + e.message;
  }
}
$("t2-profile").addEventListener("change", loadTable2);

async function showDetail(id) {
  document.querySelectorAll("#trials tbody tr").forEach((tr) => tr.classList.toggle("sel", tr.dataset.id == id));
  const [t, s] = await Promise.all([
    fetch(`/api/trials/${id}`).then((r) => r.json()),
    fetch(`/api/trials/${id}/samples`).then((r) => r.json()),
  ]);
  $("detail").classList.remove("hidden");
  $("detail-title").textContent = `Trial ${id}: ${t.outcome || t.status} (${t.profile || "no profile"}, ${t.started_at})`;
  const m = t.metrics || {}, c = t.config || {};
  const rows = [
    ["outcome", t.outcome || "–"], ["stop", m.stop_reason || "–"], ["abort", m.abort || "–"],
    ["peak", fmt(m.peak_force_n, 3, "N")], ["drop from peak", fmt(m.drop_pct, 1, "%")],
    ["detection after the rupture", fmt(m.detection_delay_s != null ? m.detection_delay_s * 1e3 : null, 1, "ms")],
    ["response (to rest)", fmt(m.response_s != null ? m.response_s * 1e3 : null, 1, "ms")],
    ["pitch", fmt(c.pitch_deg, 1, "deg")], ["speed", fmt(c.speed_mm_s, 2, "mm/s")],
    ["detector", c.detector || "–"], ["rate", fmt(c.rate_hz, 0, "Hz")], ["seed", c.seed ?? "–"],
    ["samples", t.samples],
  ];
  // A trial on the devices: how the wire and the loop behaved.
  if (m.records_received != null) rows.push(
    ["sensor records", `${m.records_received} received, ${m.records_lost} lost, ${m.records_garbage} garbage, ${m.records_duplicated} duplicated, ${m.records_reordered} reordered`],
    ["loop", `${m.cycles} cycles, ${m.late_cycles} late; stream ${fmt(m.stream_rate_hz, 0, "Hz")}`],
    ["feed fault", (m.feed_fault || []).join(", ") || "none"]);
  if (c.target_image) rows.push(["vein image", `${c.target_image.image} (sha256 ${c.target_image.sha256.slice(0, 12)}…, ${c.target_image.mm_per_px} mm/px)`], ["site", siteText(c.target_image)]);
  $("metrics").querySelector("tbody").replaceChildren(...rows.map(([k, v]) => {
    const tr = document.createElement("tr");
    for (const x of [k, v]) { const td = document.createElement("td"); td.textContent = x; tr.appendChild(td); }
    return tr;
  }));
  // The report's figure of this trial (vena report draws the same).
  $("figure").src = `/api/trials/${id}/figure.svg`;
  $("overlay-fig").classList.toggle("hidden", !c.target_image);
  if (c.target_image) $("overlay").src = `/api/trials/${id}/overlay.png`;
  else $("overlay").removeAttribute("src");
  $("export-csv").href = `/api/trials/${id}/export.csv`;
  $("export-json").href = `/api/trials/${id}/export.json`;
  detailPlot.marks = {};
  for (const e of t.events || []) if (MARK_COLORS[e.kind]) detailPlot.marks[e.kind] = { t: e.t_s };
  if (m.peak_t_s != null) detailPlot.marks.peak = { t: m.peak_t_s };
  if (!detailPlot.u) {
    detailPlot.u = makePlot($("plot-detail"), "time (s)", [{ label: "Fz axial (N)", stroke: "#c62828", width: 2, value: fmtN }], "t", 260, () => detailPlot.marks);
  }
  detailPlot.u.setData([s.t_s, s.fz_n]);
}

// ---- start-up -----------------------------------------------------------------------------

async function init() {
  try {
    const o = await (await fetch("/api/options")).json();
    $("profile").replaceChildren(...o.profiles.map((p) => new Option(p, p, p === o.default_profile, p === o.default_profile)));
    $("detector").replaceChildren(...o.detectors.map((d) => new Option(d, d, d === o.default_detector, d === o.default_detector)));
  } catch (e) { /* the poll shows the connection state */ }
  poll();
  loadTrials();
}
init();
