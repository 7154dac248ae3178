// replay.html's code (atlantis.missions.replay inlines it): the page of a run's replay.
"use strict";
const D = JSON.parse(document.getElementById("replay-data").textContent);
const NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}
function pts(rows, i, j) { return rows.map((r) => r[i] + "," + r[j]).join(" "); }

// ---- the world, in metres, y up (the group flips y)
const W = D.world || {};
const world = $("world");
world.setAttribute("transform", "scale(1,-1)");
function extent() {
  const b = (W.world || {}).bounds;
  if (b) return b.map(Number);
  const xs = [], ys = [];
  for (const p of D.poses) { xs.push(p[1]); ys.push(p[2]); }
  if (!xs.length) { xs.push(0, 10); ys.push(0, 10); }
  return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
}
const BOUNDS = extent();
const SPAN = Math.max(BOUNDS[2] - BOUNDS[0], BOUNDS[3] - BOUNDS[1], 1);
const PAD = 0.03 * SPAN;
function drawWorld() {
  for (const q of W.compass_anomaly || [])
    el("circle", {cx: q.center[0], cy: q.center[1], r: q.radius, fill: "none", stroke: "#94c", "stroke-dasharray": "0.2", "stroke-width": SPAN / 800}, world);
  if (W.home_base) {
    const h = W.home_base;
    el("circle", {cx: h.center[0], cy: h.center[1], r: h.radius, fill: "rgba(31,119,180,0.15)", stroke: "#1f77b4", "stroke-width": SPAN / 500, class: "home"}, world);
  }
  for (const q of W.quarry || []) {
    const cs = (q.colours && q.colours.length) ? q.colours : ["grey"];
    cs.forEach((c, k) => {
      const a0 = Math.PI / 2 + 2 * Math.PI * k / cs.length, a1 = Math.PI / 2 + 2 * Math.PI * (k + 1) / cs.length;
      const [x, y, r] = [q.center[0], q.center[1], q.radius];
      const d = cs.length === 1 ? null : `M${x},${y} L${x + r * Math.cos(a0)},${y + r * Math.sin(a0)} A${r},${r} 0 0 1 ${x + r * Math.cos(a1)},${y + r * Math.sin(a1)} Z`;
      if (d) el("path", {d: d, fill: c === "white" ? "whitesmoke" : c, stroke: "#444", "stroke-width": SPAN / 1000, class: "quarry"}, world);
      else el("circle", {cx: x, cy: y, r: r, fill: c === "white" ? "whitesmoke" : c, stroke: "#444", "stroke-width": SPAN / 1000, class: "quarry"}, world);
    });
  }
  for (const r of W.rock || [])
    el("circle", {cx: r.center[0], cy: r.center[1], r: r.radius, fill: "#c8a878"}, world);
  for (const p of W.polygon || [])
    el("polygon", {points: p.points.map((q) => q[0] + "," + q[1]).join(" "), fill: "#8c8c8c", class: "obstacle"}, world);
  for (const c of W.circle || [])
    el("circle", {cx: c.center[0], cy: c.center[1], r: c.radius, fill: "#8c8c8c", class: "obstacle"}, world);
  for (const w of W.wall || [])
    el("line", {x1: w.from[0], y1: w.from[1], x2: w.to[0], y2: w.to[1], stroke: "#333", "stroke-width": w.thickness || 0.1, class: "wall"}, world);
  for (const d of W.door || []) {
    const open = d.open === undefined ? true : d.open;
    el("line", {x1: d.from[0], y1: d.from[1], x2: d.to[0], y2: d.to[1], stroke: open ? "#2ca02c" : "#8b4513", "stroke-width": open ? SPAN / 400 : SPAN / 200, "stroke-dasharray": open ? SPAN / 200 : "none", class: "door"}, world);
  }
  for (const m of W.landmark || [])
    el("circle", {cx: m.position[0], cy: m.position[1], r: SPAN / 150, fill: "#d62728"}, world);
  if (W.beacon)
    el("circle", {cx: W.beacon.position[0], cy: W.beacon.position[1], r: SPAN / 120, fill: "#fff", stroke: "#555", "stroke-width": SPAN / 600}, world);
  for (const t of W.toy || [])
    el("circle", {cx: t.position[0], cy: t.position[1], r: t.radius || 0.025, fill: "#555"}, world);
  if ((W.world || {}).bounds) {
    // The walled bounds in pure black, drawn inside the world so its outer edge is the bounds.
    const s = SPAN / 250;
    el("rect", {id: "bounds", x: BOUNDS[0] + s / 2, y: BOUNDS[1] + s / 2, width: BOUNDS[2] - BOUNDS[0] - s, height: BOUNDS[3] - BOUNDS[1] - s, fill: "none", stroke: "#000", "stroke-width": s}, world);
  }
}
drawWorld();
// The scanned views and boulders believed at the slider's time are drawn into these groups.
const scannedLayer = el("g", {id: "scanned"}, world);
const beliefLayer = el("g", {id: "beliefs"}, world);
for (const g of D.goals) {
  el("circle", {cx: g[1], cy: g[2], r: SPAN / 120, fill: "gold", stroke: "#555", "stroke-width": SPAN / 1000, class: "goal"}, world);
}
if (D.poses.length) el("polyline", {id: "true-path", points: pts(D.poses, 1, 2), fill: "none", stroke: "#ff7f0e", "stroke-width": SPAN / 400}, world);
if (D.believed.length) el("polyline", {id: "believed-path", points: pts(D.believed, 1, 2), fill: "none", stroke: "#1f77b4", "stroke-dasharray": SPAN / 150, "stroke-width": SPAN / 500}, world);
for (const c of D.collisions)
  el("circle", {cx: c.x, cy: c.y, r: SPAN / 100, fill: "none", stroke: c.detected ? "#f0a" : "#f00", "stroke-width": SPAN / 400, class: "collision"}, world);
const martians = D.martians.map((track) => {
  el("polyline", {points: pts(track, 1, 2), fill: "none", stroke: "#8b0000", "stroke-dasharray": SPAN / 400, "stroke-width": SPAN / 800}, world);
  return {track: track, mark: el("circle", {r: SPAN / 90, fill: "#8b0000", class: "martian"}, world)};
});
const robot = el("g", {id: "robot"}, world);
const robotDisc = el("circle", {cx: 0, cy: 0, r: SPAN / 80, fill: "#ff7f0e", stroke: "#222", "stroke-width": SPAN / 1000}, robot);
el("line", {x1: 0, y1: 0, x2: SPAN / 40, y2: 0, stroke: "#222", "stroke-width": SPAN / 600}, robot);
if (!D.poses.length) {
  // A scripted run has no world face: no robot to draw, say so where the map would be (in the
  // view box's own frame, outside the flipped world group, so the text reads upright).
  robot.setAttribute("visibility", "hidden");
  const note = el("text", {x: BOUNDS[0] + PAD, y: -(BOUNDS[1] + BOUNDS[3]) / 2, "font-size": SPAN / 30, fill: "#666", id: "no-world"});
  note.textContent = "no world to draw: this run had no simulator (scripted back end)";
  world.parentNode.appendChild(note);
}
const ghost = el("circle", {id: "believed-robot", r: SPAN / 110, fill: "none", stroke: "#1f77b4", "stroke-width": SPAN / 600}, world);
if (!D.believed.length) ghost.setAttribute("visibility", "hidden");

// ---- pan and zoom: the view box, in metres with y flipped
const map = $("map");
let view = [BOUNDS[0] - PAD, -BOUNDS[3] - PAD, BOUNDS[2] - BOUNDS[0] + 2 * PAD, BOUNDS[3] - BOUNDS[1] + 2 * PAD];
function setView() { map.setAttribute("viewBox", view.join(" ")); }
setView();
map.addEventListener("wheel", (ev) => {
  ev.preventDefault();
  const r = map.getBoundingClientRect();
  const k = ev.deltaY > 0 ? 1.15 : 1 / 1.15;
  const scale = Math.max(view[2] / r.width, view[3] / r.height);
  const cx = view[0] + view[2] / 2 + (ev.clientX - r.left - r.width / 2) * scale;
  const cy = view[1] + view[3] / 2 + (ev.clientY - r.top - r.height / 2) * scale;
  view = [cx - (cx - view[0]) * k, cy - (cy - view[1]) * k, view[2] * k, view[3] * k];
  setView();
}, {passive: false});
let drag = null;
map.addEventListener("mousedown", (ev) => { drag = [ev.clientX, ev.clientY]; });
window.addEventListener("mouseup", () => { drag = null; });
window.addEventListener("mousemove", (ev) => {
  if (!drag) return;
  const r = map.getBoundingClientRect();
  const scale = Math.max(view[2] / r.width, view[3] / r.height);
  view[0] -= (ev.clientX - drag[0]) * scale;
  view[1] -= (ev.clientY - drag[1]) * scale;
  drag = [ev.clientX, ev.clientY];
  setView();
});

// ---- the transcript: the lines of every cycle, each knowing its cycle index
const cycles = D.cycles;
const times = cycles.map((c) => c[1]);
const lines = [];  // [cycle index, text, failed]
let ev = 0;
const events = D.events;
function eventLines(k) {
  while (ev < events.length && (k + 1 >= cycles.length || events[ev].cycle < cycles[k + 1][0])) {
    const e = events[ev++];
    const failed = e.outcome === "failed" || e.event === "top-level-failure";
    for (const t of e._lines) lines.push([Math.max(k, 0), t, failed]);
  }
}
eventLines(-1);
cycles.forEach((c, k) => {
  lines.push([k, `Beginning cycle ${c[0]}. Robot status is :${D.statuses[c[2]]}.`, false]);
  lines.push([k, `Time is ${c[1].toFixed(2)}`, false]);
  eventLines(k);
  if (c[3] >= 0) lines.push([k, `Cycle complete. Robot status is: :${D.statuses[c[3]]}.`, false]);
});
if (D.end_line) lines.push([Math.max(cycles.length - 1, 0), D.end_line, D.end.stopped_by === "crashed"]);
const firstLine = new Array(cycles.length).fill(0);
for (let i = lines.length - 1; i >= 0; i--) firstLine[lines[i][0]] = i;
const WINDOW = 400;  // lines rendered at once around the slider: a long run's DOM stays small
const box = $("transcript");
let shown = [-1, -1];
function showTranscript(k) {
  const at = cycles.length ? firstLine[k] : 0;
  const lo = Math.max(0, at - WINDOW / 2), hi = Math.min(lines.length, lo + WINDOW);
  if (lo !== shown[0] || hi !== shown[1]) {
    box.textContent = "";
    for (let i = lo; i < hi; i++) {
      const d = document.createElement("div");
      d.textContent = lines[i][1];
      d.dataset.line = i;
      d.dataset.cycle = lines[i][0];
      if (lines[i][2]) d.className = "fail";
      box.appendChild(d);
    }
    shown = [lo, hi];
  }
  for (const d of box.querySelectorAll("div.now")) d.classList.remove("now");
  let first = null;
  for (const d of box.children) {
    if (Number(d.dataset.cycle) === k) { d.classList.add("now"); if (!first) first = d; }
  }
  if (first) box.scrollTop = first.offsetTop - box.offsetTop - 20;
}
box.addEventListener("click", (e) => {
  const d = e.target.closest("div[data-cycle]");
  if (d) setCycle(Number(d.dataset.cycle));
});

// ---- the task bin at a cycle, from the events up to its end
function taskBin(k) {
  const limit = k + 1 < cycles.length ? cycles[k + 1][0] : Infinity;
  const open = new Map();
  for (const e of events) {
    if (e.cycle >= limit) break;
    const kind = e.event;
    if (kind === "task-start") open.set("t" + e.id, {order: e.id, depth: e.depth, text: `task ${e.task}(${(e.args || []).join(" ")})`});
    else if (kind === "method") { const t = open.get("t" + e.id); if (t) t.method = e.method; }
    else if (kind === "task-end") open.delete("t" + e.id);
    else if (kind === "primitive-start") open.set("p" + e.id, {order: e.id, depth: e.depth, text: `step ${e.primitive}(${(e.args || []).join(" ")})`, resources: e.resources || []});
    else if (kind === "primitive-end") open.delete("p" + e.id);
    else if (kind === "process-start") open.set("q" + e.id, {order: e.id, depth: e.depth, text: `process ${e.process}`});
    else if (kind === "process-end") open.delete("q" + e.id);
  }
  const rows = [...open.values()].sort((a, b) => a.order - b.order);
  const held = new Set();
  const out = rows.map((r) => {
    (r.resources || []).forEach((x) => held.add(x));
    return "  ".repeat(r.depth) + r.text + (r.method ? `  [method ${r.method}]` : "") + (r.resources && r.resources.length ? `  holds ${r.resources.join(", ")}` : "");
  });
  out.push("resources held: " + ([...held].join(", ") || "none"));
  return out.join("\n");
}

// ---- beliefs over time: the boulder and scanned facts the events assert and retract
const WATCHED = new Set(["boulder", "scanned"]);
function tokens(fact) { return String(fact).replace(/[()]/g, " ").trim().split(/\s+/); }
const beliefSteps = [];  // [cycle, facts asserted, patterns retracted], in event order
for (const e of events) {
  const asserts = (e.asserts || []).concat(e.event === "assert" ? [e.fact] : []);
  const retracts = (e.retracts || []).concat(e.event === "retract" ? [e.pattern] : []);
  const a = asserts.map(tokens).filter((t) => WATCHED.has(t[0]));
  const r = retracts.map(tokens).filter((t) => WATCHED.has(t[0]));
  if (a.length || r.length) beliefSteps.push([e.cycle, a, r]);
}
function matches(pattern, fact) {
  return pattern.length === fact.length && pattern.every((p, i) => p[0] === "?" || p === fact[i]);
}
function beliefsAt(k) {
  const limit = k + 1 < cycles.length ? cycles[k + 1][0] : Infinity;
  let facts = [];
  const views = [];
  for (const [cycle, asserted, retracted] of beliefSteps) {
    if (cycle >= limit) break;
    for (const p of retracted) facts = facts.filter((f) => !matches(p, f));
    for (const f of asserted) {
      if (!facts.some((g) => g.join(" ") === f.join(" "))) facts.push(f);
      if (f[0] === "scanned") views.push(f.slice(1, 4).map(Number));
    }
  }
  return {boulders: facts.filter((f) => f[0] === "boulder").map((f) => f.slice(2, 5).map(Number)), views: views};
}
function drawBeliefs(k) {
  // Without boulder facts in the events (a run whose beliefs came another way), the end's.
  const now = beliefSteps.length ? beliefsAt(k) : {boulders: D.boulders, views: []};
  beliefLayer.textContent = "";
  for (const b of now.boulders)
    el("circle", {cx: b[0], cy: b[1], r: b[2], fill: "none", stroke: "#d62728", "stroke-dasharray": SPAN / 300, "stroke-width": SPAN / 600, class: "boulder-believed"}, beliefLayer);
  scannedLayer.textContent = "";
  const fov = D.scan.fov, reach = D.scan.range;
  now.views.forEach(([x, y, h], i) => {
    const a0 = h - fov / 2, a1 = h + fov / 2, last = i === now.views.length - 1;
    el("path", {d: `M${x},${y} L${x + reach * Math.cos(a0)},${y + reach * Math.sin(a0)} A${reach},${reach} 0 0 1 ${x + reach * Math.cos(a1)},${y + reach * Math.sin(a1)} Z`,
      fill: last ? "rgba(44,160,44,0.18)" : "rgba(44,160,44,0.05)", stroke: "none", class: "scanned-view"}, scannedLayer);
  });
  return now;
}

// ---- where things were at a time
function search(rows, t) {
  let lo = 0, hi = rows.length - 1;
  if (hi < 0) return -1;
  while (lo < hi) { const m = (lo + hi + 1) >> 1; if (rows[m][0] <= t) lo = m; else hi = m - 1; }
  return lo;
}

// ---- plots of channels over time, each with a cursor
const channels = [];
if (D.poses.length > 1) {
  // Speed over at least a second of poses: the millimetre rounding of nearer samples is noise.
  const speed = [], heading = [];
  let back = 0;
  for (let i = 1; i < D.poses.length; i++) {
    const b = D.poses[i];
    while (back + 1 < i && b[0] - D.poses[back + 1][0] >= 1.0) back++;
    const a = D.poses[back], dt = b[0] - a[0];
    if (dt > 0) speed.push([b[0], Math.hypot(b[1] - a[1], b[2] - a[2]) / dt]);
    heading.push([b[0], Math.atan2(Math.sin(b[3]), Math.cos(b[3])) * 180 / Math.PI]);
  }
  channels.push({name: "speed (m/s, true)", rows: speed});
  channels.push({name: "heading (deg, true)", rows: heading});
}
if (D.believed.length && D.poses.length) {
  channels.push({name: "odometry error (m)", rows: D.believed.map((b) => {
    const p = D.poses[Math.max(search(D.poses, b[0]), 0)];
    return [b[0], Math.hypot(b[1] - p[1], b[2] - p[2])];
  })});
}
const T0 = times.length ? times[0] : 0, T1 = times.length ? times[times.length - 1] : 1;
// The robot's sensors as sampled: one plot, its channel chosen in a list above it.
const sensorNames = Object.keys(D.sensors || {});
let sensorPlot = null;
if (sensorNames.length) {
  const pick = document.createElement("select");
  pick.id = "sensor";
  for (const name of sensorNames) {
    const o = document.createElement("option");
    o.value = name; o.textContent = "sensor " + name;
    pick.appendChild(o);
  }
  const first = sensorNames.find((n) => !n.startsWith("_odo")) || sensorNames[0];
  pick.value = first;
  $("plots").appendChild(pick);
  sensorPlot = {name: "sensor " + first, rows: D.sensors[first]};
  channels.push(sensorPlot);
  pick.addEventListener("change", () => {
    sensorPlot.name = "sensor " + pick.value;
    sensorPlot.rows = D.sensors[pick.value];
    setCycle(current);
  });
}
const plots = channels.map((c) => {
  const canvas = document.createElement("canvas");
  canvas.title = c.name;
  $("plots").appendChild(canvas);
  return {channel: c, canvas: canvas};
});
function drawPlot(p, t) {
  const cv = p.canvas, w = cv.clientWidth || 600, h = cv.clientHeight || 60;
  cv.title = p.channel.name;
  if (cv.width !== w) { cv.width = w; cv.height = h; }
  const g = cv.getContext("2d");
  g.clearRect(0, 0, w, h);
  const rows = p.channel.rows;
  let lo = Infinity, hi = -Infinity;
  for (const r of rows) { lo = Math.min(lo, r[1]); hi = Math.max(hi, r[1]); }
  if (!(hi > lo)) { hi = lo + 1; }
  const X = (s) => (s - T0) / Math.max(T1 - T0, 1e-9) * (w - 2) + 1;
  const Y = (v) => h - 4 - (v - lo) / (hi - lo) * (h - 16);
  g.strokeStyle = "#1f77b4"; g.beginPath();
  rows.forEach((r, i) => (i ? g.lineTo(X(r[0]), Y(r[1])) : g.moveTo(X(r[0]), Y(r[1]))));
  g.stroke();
  g.fillStyle = "#444"; g.font = "10px sans-serif";
  g.fillText(`${p.channel.name}  ${lo.toPrecision(3)} .. ${hi.toPrecision(3)}`, 4, 10);
  const i = search(rows, t);
  if (i >= 0) g.fillText(`now ${rows[i][1].toPrecision(3)}`, w - 80, 10);
  g.strokeStyle = "#d62728"; g.beginPath(); g.moveTo(X(t), 0); g.lineTo(X(t), h); g.stroke();
}

// ---- the timeline: failures and collisions
// How far outside the nearest boulder vision had reported a collision began (world frame, and
// in the robot's own frame where the odometry has a heading).
function gapText(c) {
  if (c.outside_seen === null || c.outside_seen === undefined) return "";
  const own = c.outside_believed === null ? "" : `, ${c.outside_believed.toFixed(2)} m in the robot's frame`;
  return `; ${c.outside_seen.toFixed(2)} m outside a boulder vision had reported${own}`;
}
const timeline = $("timeline");
function drawTimeline() {
  timeline.textContent = "";
  const w = timeline.clientWidth || 600;
  const X = (s) => (s - T0) / Math.max(T1 - T0, 1e-9) * (w - 2) + 1;
  for (const f of D.failures) { const m = el("rect", {x: X(f.time) - 1, y: 0, width: 3, height: 14, fill: "#d62728", class: "failure-mark"}, timeline); el("title", {}, m).textContent = `${f.time}: ${f.what} failed (${f.reason}, ${f.layer})`; }
  for (const c of D.collisions) { const m = el("rect", {x: X(c.time) - 1, y: 0, width: 3, height: 14, fill: "#000", class: "collision-mark"}, timeline); el("title", {}, m).textContent = `${c.time}: collision${c.touches > 1 ? `, ${c.touches} touches` : ""}${c.detected ? "" : " (undetected)"}${gapText(c)}`; }
}

// ---- the slider
const slider = $("slider");
slider.max = Math.max(cycles.length - 1, 0);
let current = 0;
function setCycle(k) {
  k = Math.max(0, Math.min(cycles.length - 1, k));
  current = k;
  slider.value = String(k);
  const t = cycles.length ? times[k] : 0;
  const i = search(D.poses, t);
  if (i >= 0) {
    const p = D.poses[i];
    robot.setAttribute("transform", `translate(${p[1]},${p[2]}) rotate(${p[3] * 180 / Math.PI})`);
    robot.dataset.x = p[1]; robot.dataset.y = p[2];
  }
  const j = search(D.believed, t);
  if (j >= 0) { ghost.setAttribute("cx", D.believed[j][1]); ghost.setAttribute("cy", D.believed[j][2]); }
  for (const m of martians) {
    const q = search(m.track, t);
    if (q >= 0) { m.mark.setAttribute("cx", m.track[q][1]); m.mark.setAttribute("cy", m.track[q][2]); }
  }
  $("clock").textContent = cycles.length ? `cycle ${cycles[k][0]}  t = ${t.toFixed(2)} s` : "no cycles";
  $("bin").textContent = taskBin(k);
  drawBeliefs(k);
  showTranscript(k);
  for (const p of plots) drawPlot(p, t);
}
slider.addEventListener("input", () => setCycle(Number(slider.value)));

// ---- play and pause
// The simulated clock while playing: it runs at the chosen speed from the slider's cycle.
let playing = null, last = 0, clock = 0;
function tick(now) {
  if (!playing) return;
  clock += (now - last) / 1000 * Number($("speed").value);
  last = now;
  let k = current;
  while (k + 1 < times.length && times[k + 1] <= clock) k++;
  if (k !== current) setCycle(k);
  if (k >= times.length - 1) { stop(); return; }
  playing = requestAnimationFrame(tick);
}
function stop() { if (playing) cancelAnimationFrame(playing); playing = null; $("play").textContent = "play"; }
$("play").addEventListener("click", () => {
  if (playing) { stop(); return; }
  if (current >= times.length - 1) setCycle(0);
  $("play").textContent = "pause";
  last = performance.now();
  clock = times[current];
  playing = requestAnimationFrame(tick);
});

$("outcome").textContent = `${D.end.stopped_by}${D.end.succeeded ? ", succeeded" : ""}; ${cycles.length} cycles, t = ${T0} .. ${T1} s; ${D.failures.length} failures, ${D.collisions.length} collisions`;
window.addEventListener("resize", () => { drawTimeline(); setCycle(current); });
drawTimeline();
setCycle(0);
window.replay = {setCycle: setCycle, lines: lines, view: () => view.slice(), bounds: BOUNDS};
