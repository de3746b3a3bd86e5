// l2d2 teach: the page. No framework and no build step: it is embedded in the l2d2 binary and
// talks to the engine through the JSON API under /api/ (listed in docs/teaching.md, "The HTTP API").
"use strict";

const $ = (id) => document.getElementById(id);

async function api(method, path, body) {
  const opts = { method, headers: {} };
  // The server refuses a change without a JSON content type (another site's form cannot send one).
  if (method !== "GET") opts.headers["Content-Type"] = "application/json";
  if (body !== undefined) opts.body = typeof body === "string" ? body : JSON.stringify(body);
  let res;
  try {
    res = await fetch(path, opts);
  } catch (_) {
    // The server is gone (stopped, or the machine asleep): say so instead of "Failed to fetch".
    offline(true);
    const err = new Error("cannot reach the l2d2 server: is `l2d2 teach` still running? Nothing was sent; what is on this page stays here");
    err.status = 0;
    throw err;
  }
  offline(false);
  let data = null;
  try { data = await res.json(); } catch (_) { data = null; }
  if (!res.ok) {
    const msg = data && data.error ? data.error : `${res.status} ${res.statusText}`;
    const err = new Error(msg);
    err.status = res.status;
    throw err;
  }
  return data;
}

function offline(down) {
  const b = $("offline");
  if (down && b.hidden) {
    b.textContent = "The l2d2 server stopped answering. Start it again (l2d2 teach ...) and this page carries on; nothing on it is lost.";
  }
  b.hidden = !down;
}

// Every 5 s: does the server still answer? (A stopped server otherwise shows only when a button fails.)
setInterval(() => {
  if (document.hidden) return;
  fetch("/api/session").then((r) => offline(!r.ok), () => offline(true));
}, 5000);

function say(el, text, kind) {
  el.textContent = text;
  el.className = kind || "";
}

// ---------------------------------------------------------------- pages

let session = null;

function showPage(name) {
  for (const tab of document.querySelectorAll(".tab")) tab.classList.toggle("active", tab.dataset.page === name);
  for (const page of document.querySelectorAll(".page")) page.hidden = page.id !== `page-${name}`;
  if (name === "teleop") teleop.refreshFrame();
}
for (const tab of document.querySelectorAll(".tab")) tab.addEventListener("click", () => showPage(tab.dataset.page));

// ---------------------------------------------------------------- drawing

const draw = {
  canvas: $("draw-canvas"),
  images: [],
  index: 0,
  img: null,
  stroke: [],      // [[u, v], ...] image pixels
  rotations: [],   // [{index, rpy_rad}]
  gripper: [],     // [{index, action}]
  undoStack: [],
  redoStack: [],
  preview: null,   // the engine's resampling: {points, rotations, closed}
  shownAt: performance.now(),
  drawing: false,
  previewTimer: null,
  mode: "draw",      // what a tap does: draw, point, close, open
  zoom: 1,
  fitWidth: 0,       // the canvas's CSS width at zoom 1
  pointers: new Map(), // active touch pointers, for pinch and pan
  gesture: null,
  tap: null,         // a tap in a marking mode, acted on when the finger lifts
  savedRedo: null,   // the redo history a stroke cleared, restored if a pinch drops it
  clamped: false,    // the pen left the image while drawing
  joins: [],         // [gap in pixels] where a new stroke was joined to the path
  sliderEdit: false, // a rotation slider drag in progress (one undo step)
  warnedFor: null,   // the drawing the last warnings were about
};

function snapshot() {
  return JSON.stringify({ stroke: draw.stroke, rotations: draw.rotations, gripper: draw.gripper, joins: draw.joins, clamped: draw.clamped });
}

function restore(s) {
  const o = JSON.parse(s);
  draw.stroke = o.stroke; draw.rotations = o.rotations; draw.gripper = o.gripper;
  draw.joins = o.joins || []; draw.clamped = !!o.clamped;
}

function change(fn) {
  draw.undoStack.push(snapshot());
  draw.redoStack = [];
  fn();
  afterChange();
}

function afterChange() {
  draw.warnedFor = null;
  $("save").textContent = "Save drawing";
  // Warnings were about the drawing before this change.
  if ($("message").className === "warning") say($("message"), "", "");
  const n = draw.stroke.length;
  const point = $("point");
  point.max = Math.max(0, n - 1);
  if (Number(point.value) > n - 1) point.value = Math.max(0, n - 1);
  $("undo").disabled = draw.undoStack.length === 0;
  $("redo").disabled = draw.redoStack.length === 0;
  updatePointLabel();
  // The sliders show the selected point's rotation as the drawing now has it (after an undo
  // too), so the next nudge starts from there.
  if (session && !draw.sliderEdit) setSliders(rotationAt(Number(point.value)));
  listMarks();
  render();
  schedulePreview();
}

function currentImage() { return draw.images[draw.index]; }

function toImagePixel(e) {
  const r = draw.canvas.getBoundingClientRect();
  const u = (e.clientX - r.left) * draw.canvas.width / r.width;
  const v = (e.clientY - r.top) * draw.canvas.height / r.height;
  const inside = u >= 0 && v >= 0 && u <= draw.canvas.width && v <= draw.canvas.height;
  if (!inside && draw.drawing) draw.clamped = true;
  return [Math.min(Math.max(u, 0), draw.canvas.width), Math.min(Math.max(v, 0), draw.canvas.height)];
}

// Image pixels per CSS pixel of the canvas as shown.
function imageScale() { return draw.canvas.width / draw.canvas.getBoundingClientRect().width; }

// The stroke point nearest image pixel p, within a finger's width (28 CSS pixels).
function nearestPoint(p) {
  let best = -1, bestD = 28 * imageScale();
  draw.stroke.forEach((q, i) => { const d = Math.hypot(q[0] - p[0], q[1] - p[1]); if (d <= bestD) { best = i; bestD = d; } });
  return best;
}

for (const r of document.querySelectorAll("input[name=tap-mode]")) {
  r.addEventListener("change", () => { if (r.checked) draw.mode = r.value; });
}

function tapStroke(p) {
  if (!draw.stroke.length) return say($("message"), "draw a stroke first, then tap it to pick a point or mark the gripper", "error");
  const i = nearestPoint(p);
  if (i < 0) return say($("message"), "tap on the stroke (the line you drew) to pick its point", "error");
  $("point").value = i;
  updatePointLabel();
  setSliders(rotationAt(i));
  if (draw.mode === "close" || draw.mode === "open") mark(draw.mode);
  else render();
}

function setZoom(z) {
  const c = draw.canvas, wrap = $("draw-wrap");
  if (draw.zoom === 1) draw.fitWidth = c.getBoundingClientRect().width;
  draw.zoom = Math.min(4, Math.max(1, z));
  $("zoom").value = draw.zoom;
  if (draw.zoom === 1) {
    c.style.width = ""; c.style.maxWidth = ""; c.style.maxHeight = "";
  } else {
    c.style.maxWidth = "none"; c.style.maxHeight = "none";
    c.style.width = `${draw.fitWidth * draw.zoom}px`;
  }
  wrap.classList.toggle("zoomed", draw.zoom > 1);
}
$("zoom").addEventListener("input", () => setZoom(Number($("zoom").value)));

function gestureState() {
  const [a, b] = [...draw.pointers.values()];
  return { dist: Math.hypot(a.x - b.x, a.y - b.y), x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 };
}

draw.canvas.addEventListener("pointerdown", (e) => {
  if (e.button !== 0 || !currentImage()) return;
  e.preventDefault();
  if (e.pointerType === "touch") draw.pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
  if (draw.pointers.size === 2) {
    // A second finger: pinch and pan; the stroke (or tap) the first finger began is dropped.
    draw.tap = null;
    if (draw.drawing) {
      draw.drawing = false;
      restore(draw.undoStack.pop());
      draw.redoStack = draw.savedRedo || [];
      afterChange();
    }
    const wrap = $("draw-wrap");
    draw.gesture = { ...gestureState(), zoom: draw.zoom, left: wrap.scrollLeft, top: wrap.scrollTop };
    return;
  }
  if (draw.pointers.size > 2) return;
  draw.canvas.setPointerCapture(e.pointerId);
  if (draw.mode !== "draw") {
    // Acted on when the finger lifts, so the start of a pinch places no mark.
    draw.tap = { id: e.pointerId, x: e.clientX, y: e.clientY, p: toImagePixel(e) };
    return;
  }
  draw.undoStack.push(snapshot());
  draw.savedRedo = draw.redoStack;
  draw.redoStack = [];
  draw.drawing = true;
  const p = toImagePixel(e);
  // The path starts where the gripper is; a later stroke continues the path (joined by a line).
  if (draw.stroke.length === 0) draw.stroke.push([...session.gripper_pixel]);
  const last = draw.stroke[draw.stroke.length - 1];
  const gap = Math.hypot(p[0] - last[0], p[1] - last[1]);
  if (gap > 40) draw.joins.push({ gap: Math.round(gap), first: draw.stroke.length === 1 });
  addPoint(p);
});

draw.canvas.addEventListener("pointermove", (e) => {
  if (draw.pointers.has(e.pointerId)) draw.pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
  if (draw.gesture && draw.pointers.size === 2) {
    e.preventDefault();
    const g = gestureState(), wrap = $("draw-wrap");
    setZoom(draw.gesture.zoom * g.dist / Math.max(1, draw.gesture.dist));
    wrap.scrollLeft = draw.gesture.left - (g.x - draw.gesture.x);
    wrap.scrollTop = draw.gesture.top - (g.y - draw.gesture.y);
    return;
  }
  if (!draw.drawing) return;
  e.preventDefault();
  const events = e.getCoalescedEvents ? e.getCoalescedEvents() : [e];
  for (const ce of events.length ? events : [e]) addPoint(toImagePixel(ce));
});

function endStroke(e) {
  draw.pointers.delete(e.pointerId);
  if (draw.pointers.size < 2) draw.gesture = null;
  const tap = draw.tap;
  draw.tap = null;
  if (tap && tap.id === e.pointerId && e.type === "pointerup" && Math.hypot(e.clientX - tap.x, e.clientY - tap.y) < 12) {
    tapStroke(tap.p);
  }
  if (!draw.drawing) return;
  draw.drawing = false;
  if (e && draw.canvas.hasPointerCapture(e.pointerId)) draw.canvas.releasePointerCapture(e.pointerId);
  afterChange();
}
draw.canvas.addEventListener("pointerup", endStroke);
draw.canvas.addEventListener("pointercancel", endStroke);

function addPoint(p) {
  const last = draw.stroke[draw.stroke.length - 1];
  if (last && Math.hypot(p[0] - last[0], p[1] - last[1]) < 2) return;
  draw.stroke.push(p);
  render();
}

$("undo").addEventListener("click", undo);
$("redo").addEventListener("click", redo);
$("clear").addEventListener("click", () => change(() => { draw.stroke = []; draw.rotations = []; draw.gripper = []; draw.joins = []; draw.clamped = false; }));

function undo() {
  if (!draw.undoStack.length) return;
  draw.redoStack.push(snapshot());
  restore(draw.undoStack.pop());
  afterChange();
}

function redo() {
  if (!draw.redoStack.length) return;
  draw.undoStack.push(snapshot());
  restore(draw.redoStack.pop());
  afterChange();
}

document.addEventListener("keydown", (e) => {
  if ($("page-draw").hidden || !(e.ctrlKey || e.metaKey)) return;
  if (e.key === "z" && !e.shiftKey) { e.preventDefault(); undo(); }
  if (e.key === "y" || (e.key === "z" && e.shiftKey)) { e.preventDefault(); redo(); }
});

// Rotation sliders, keyframes and the 3D preview.
const sliders = ["rot-x", "rot-y", "rot-z"].map((id) => $(id));
function sliderValues() { return sliders.map((s) => Number(s.value)); }
function setSliders(rpy) {
  sliders.forEach((s, k) => { s.value = rpy[k]; });
  showSliderValues();
}
function showSliderValues() {
  // Shown to 0.01 rad, without "-0.00" for a value a hair below zero.
  sliders.forEach((s) => { const v = Number(s.value); $(`${s.id}-val`).value = (Math.abs(v) < 0.005 ? 0 : v).toFixed(2); });
  preview3d(sliderValues());
}
// A slider turns the gripper at the selected point as it moves (one undo step a drag): a
// rotation is never left in the sliders only, to be lost on Save.
function setRotationHere() {
  const index = Number($("point").value);
  draw.rotations = draw.rotations.filter((r) => r.index !== index);
  draw.rotations.push({ index, rpy_rad: sliderValues() });
  draw.rotations.sort((a, b) => a.index - b.index);
}
for (const sl of sliders) {
  sl.addEventListener("input", () => {
    showSliderValues();
    if (!draw.stroke.length) {
      return say($("message"), "draw a stroke first: the sliders then turn the gripper at the selected point", "warning");
    }
    if (!draw.sliderEdit) { draw.undoStack.push(snapshot()); draw.redoStack = []; draw.sliderEdit = true; }
    setRotationHere();
    draw.warnedFor = null;
    $("save").textContent = "Save drawing";
    if ($("message").className === "warning") say($("message"), "", "");
    $("undo").disabled = false;
    $("redo").disabled = true;
    listMarks();
    render();
    schedulePreview();
  });
  sl.addEventListener("change", () => { draw.sliderEdit = false; });
}

$("point").addEventListener("input", () => {
  updatePointLabel();
  const rpy = rotationAt(Number($("point").value));
  setSliders(rpy);
  render();
});

function updatePointLabel() {
  const n = draw.stroke.length;
  $("point-label").textContent = n ? `point ${$("point").value} of ${n - 1}` : "no stroke yet";
}

// The rotation the engine gives point i: keyframes interpolated linearly, held at the ends.
function rotationAt(i) {
  const ks = [...draw.rotations].sort((a, b) => a.index - b.index);
  if (!ks.length) return session.home_rpy_rad;
  if (i <= ks[0].index) return ks[0].rpy_rad;
  for (let k = 1; k < ks.length; k++) {
    if (i <= ks[k].index) {
      const a = ks[k - 1], b = ks[k];
      const t = (i - a.index) / Math.max(1, b.index - a.index);
      return a.rpy_rad.map((v, j) => v + (b.rpy_rad[j] - v) * t);
    }
  }
  return ks[ks.length - 1].rpy_rad;
}

$("set-rotation").addEventListener("click", () => {
  if (!draw.stroke.length) return say($("message"), "draw a stroke first, then set rotations on its points", "error");
  change(setRotationHere);
});

function mark(action) {
  if (!draw.stroke.length) return say($("message"), "draw a stroke first, then mark where the gripper closes", "error");
  const index = Number($("point").value);
  change(() => {
    draw.gripper = draw.gripper.filter((g) => g.index !== index);
    draw.gripper.push({ index, action });
    draw.gripper.sort((a, b) => a.index - b.index);
  });
}
$("mark-close").addEventListener("click", () => mark("close"));
$("mark-open").addEventListener("click", () => mark("open"));

function listMarks() {
  const rl = $("rotation-list");
  rl.replaceChildren(...draw.rotations.map((r, k) => markItem(
    `point ${r.index}: ${r.rpy_rad.map((v) => v.toFixed(2)).join(", ")}`,
    () => change(() => draw.rotations.splice(k, 1)))));
  const gl = $("gripper-list");
  gl.replaceChildren(...draw.gripper.map((g, k) => markItem(
    `point ${g.index}: ${g.action}`, () => change(() => draw.gripper.splice(k, 1)))));
}

function markItem(text, remove) {
  const li = document.createElement("li");
  li.textContent = text;
  const b = document.createElement("button");
  b.textContent = "remove";
  b.addEventListener("click", remove);
  li.appendChild(b);
  return li;
}

// The gripper drawn in the base frame (x right, y into the page, z up), turned by the
// sliders: R = Rz(rot_z) Ry(rot_y) Rx(rot_x) applied to the gripper pointing down.
function preview3d(rpy) {
  const c = $("preview3d"), g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  const [rx, ry, rz] = rpy;
  const R = matMul(matMul(rotZ(rz), rotY(ry)), rotX(rx));
  const view = (p) => { // oblique view of the base frame
    const x = p[0] - 0.45 * p[1], y = -p[2] + 0.3 * p[1];
    return [c.width / 2 + x * 60, c.height / 2 + y * 60];
  };
  const line = (a, b, color, width) => {
    const [p, q] = [view(a), view(b)];
    g.strokeStyle = color; g.lineWidth = width;
    g.beginPath(); g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); g.stroke();
  };
  const o = [0, 0, 0];
  line(o, [1.1, 0, 0], "#c0392b", 1); line(o, [0, 1.1, 0], "#27ae60", 1); line(o, [0, 0, 1.1], "#2e6bd1", 1);
  g.fillStyle = "#5b6673"; g.font = "11px system-ui";
  for (const [p, t] of [[[1.2, 0, 0], "x"], [[0, 1.25, 0], "y"], [[0, 0, 1.2], "z"]]) { const q = view(p); g.fillText(t, q[0], q[1]); }
  // Palm (a box) and two fingers along the gripper's axis, in the gripper frame (down = -z).
  const box = (cx, cy, cz, hx, hy, hz) => {
    const corners = [];
    for (const sx of [-1, 1]) for (const sy of [-1, 1]) for (const sz of [-1, 1]) corners.push(apply(R, [cx + sx * hx, cy + sy * hy, cz + sz * hz]));
    const edges = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];
    for (const [a, b] of edges) line(corners[a], corners[b], "#30323a", 2);
  };
  box(0, 0, 0.35, 0.45, 0.18, 0.12);
  box(0.32, 0, -0.1, 0.06, 0.12, 0.35);
  box(-0.32, 0, -0.1, 0.06, 0.12, 0.35);
  line(apply(R, [0, 0, 0.2]), apply(R, [0, 0, -0.9]), "#e67e22", 1.5); // approach axis
}
const rotX = (a) => [[1, 0, 0], [0, Math.cos(a), -Math.sin(a)], [0, Math.sin(a), Math.cos(a)]];
const rotY = (a) => [[Math.cos(a), 0, Math.sin(a)], [0, 1, 0], [-Math.sin(a), 0, Math.cos(a)]];
const rotZ = (a) => [[Math.cos(a), -Math.sin(a), 0], [Math.sin(a), Math.cos(a), 0], [0, 0, 1]];
const matMul = (A, B) => A.map((r) => B[0].map((_, j) => r.reduce((s, v, k) => s + v * B[k][j], 0)));
const apply = (M, p) => M.map((r) => r[0] * p[0] + r[1] * p[1] + r[2] * p[2]);

// The engine's resampling of the stroke, for the bold preview line.
function schedulePreview() {
  clearTimeout(draw.previewTimer);
  draw.preview = null;
  if (draw.stroke.length < 2) return render();
  draw.previewTimer = setTimeout(async () => {
    try {
      draw.preview = await api("POST", "/api/drawings/preview", drawingJson());
    } catch (e) {
      draw.preview = null;
    }
    render();
  }, 120);
}

function render() {
  const c = draw.canvas, g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  if (draw.img) g.drawImage(draw.img, 0, 0, c.width, c.height);
  if (session) {
    const [u, v] = session.gripper_pixel;
    g.strokeStyle = "#1f6feb"; g.lineWidth = 3;
    g.beginPath(); g.arc(u, v, 12, 0, 2 * Math.PI); g.stroke();
  }
  const s = draw.stroke;
  if (s.length) {
    g.strokeStyle = "rgba(31, 111, 235, 0.45)"; g.lineWidth = 2;
    g.beginPath(); g.moveTo(s[0][0], s[0][1]);
    for (const p of s) g.lineTo(p[0], p[1]);
    g.stroke();
  }
  const pv = draw.preview;
  if (pv && pv.points.length) {
    // Coloured by the gripper state the engine reads: blue open, red closed.
    g.lineWidth = 5; g.lineCap = "round";
    for (let i = 1; i < pv.points.length; i++) {
      g.strokeStyle = pv.closed[i] ? "#d03030" : "#1f6feb";
      g.beginPath(); g.moveTo(...pv.points[i - 1]); g.lineTo(...pv.points[i]); g.stroke();
    }
    // The interpolated yaw along the stroke: a tick every few points.
    g.lineWidth = 2; g.strokeStyle = "#e67e22";
    for (let i = 0; i < pv.points.length; i += 8) {
      const [u, v] = pv.points[i], yaw = pv.rotations[i][2];
      g.beginPath(); g.moveTo(u - 10 * Math.cos(yaw), v + 10 * Math.sin(yaw)); g.lineTo(u + 10 * Math.cos(yaw), v - 10 * Math.sin(yaw)); g.stroke();
    }
  }
  for (const r of draw.rotations) dot(g, s[r.index], "#e67e22", "R");
  for (const e of draw.gripper) dot(g, s[e.index], e.action === "close" ? "#d03030" : "#159a48", e.action === "close" ? "C" : "O");
  if (s.length) {
    const p = s[Math.min(Number($("point").value), s.length - 1)];
    g.strokeStyle = "#111"; g.lineWidth = 2;
    g.beginPath(); g.arc(p[0], p[1], 9, 0, 2 * Math.PI); g.stroke();
  }
}

// A small translucent marker, so what lies under it (the cube) still shows.
function dot(g, p, color, label) {
  if (!p) return;
  g.save();
  g.globalAlpha = 0.6;
  g.fillStyle = color;
  g.beginPath(); g.arc(p[0], p[1], 7, 0, 2 * Math.PI); g.fill();
  g.globalAlpha = 0.9;
  g.fillStyle = "#fff"; g.font = "bold 9px system-ui"; g.textAlign = "center"; g.textBaseline = "middle";
  g.fillText(label, p[0], p[1] + 0.5);
  g.restore();
}

// What may be wrong with the drawing, said before it is saved (the engine would take it).
function drawingWarnings() {
  const s = draw.stroke, w = [];
  if (s.length < 3) w.push("the stroke has a single point: draw the gripper's path from the ring");
  for (const j of draw.joins) {
    w.push(j.first
      ? `the stroke starts ${j.gap} px from the gripper (the ring): the path is joined to the gripper by a straight line`
      : `a stroke starts ${j.gap} px from where the path ended: the two are joined by a straight line`);
  }
  const im = currentImage();
  const out = s.findIndex((p) => p[0] < 0 || p[1] < 0 || p[0] > im.width || p[1] > im.height);
  if (draw.clamped) w.push("the stroke left the image: its points there were kept at the image's edge");
  else if (out >= 0) w.push(`point ${out} of the stroke is outside the image`);
  if (session.needs_grasp && !draw.gripper.some((g) => g.action === "close")) {
    w.push("no Close mark: this task's objects are grasped, so mark where the gripper closes (Tap to: mark Close)");
  }
  return w;
}

function drawingJson() {
  const im = currentImage();
  return {
    format: "l2d2-drawing",
    version: 1,
    image: { id: im.id, width: im.width, height: im.height },
    stroke: draw.stroke,
    rotations: draw.rotations,
    gripper: draw.gripper,
    time_s: Math.round((performance.now() - draw.shownAt) / 100) / 10,
  };
}

$("save").addEventListener("click", async () => {
  if (!currentImage()) return;
  const warnings = drawingWarnings();
  if (warnings.length && draw.warnedFor !== snapshot()) {
    draw.warnedFor = snapshot();
    $("save").textContent = "Save anyway";
    return say($("message"), `Before saving: ${warnings.join("; ")}. Fix it, or press Save anyway.`, "warning");
  }
  try {
    const out = await api("POST", "/api/drawings", drawingJson());
    currentImage().drawn = true;
    say($("message"), `saved ${out.name}`, "ok");
    refreshCounts();
    const next = draw.images.findIndex((im) => !im.drawn);
    if (next >= 0) await showImage(next);
    else { updateProgress(); say($("message"), `saved ${out.name}: every image has a drawing`, "ok"); }
  } catch (e) {
    say($("message"), e.message, "error");
  }
});

$("prev-image").addEventListener("click", () => draw.index > 0 && showImage(draw.index - 1));
$("next-image").addEventListener("click", () => draw.index + 1 < draw.images.length && showImage(draw.index + 1));

async function showImage(i) {
  draw.index = i;
  const im = currentImage();
  draw.stroke = []; draw.rotations = []; draw.gripper = []; draw.undoStack = []; draw.redoStack = [];
  draw.joins = []; draw.clamped = false;
  draw.preview = null;
  const img = new Image();
  await new Promise((ok, fail) => { img.onload = ok; img.onerror = fail; img.src = `/api/images/${encodeURIComponent(im.id)}`; });
  draw.img = img;
  draw.canvas.width = im.width; draw.canvas.height = im.height;
  draw.shownAt = performance.now();
  setSliders(session.home_rpy_rad);
  updateProgress();
  afterChange();
}

function updateProgress() {
  const done = draw.images.filter((im) => im.drawn).length;
  const im = currentImage();
  $("progress").textContent = im
    ? `image ${draw.index + 1} of ${draw.images.length} (${im.id}${im.drawn ? ", drawn" : ""}) - ${done} drawn`
    : "no images";
}

setInterval(() => { $("timer").textContent = `${Math.round((performance.now() - draw.shownAt) / 1000)} s`; }, 500);

// ---------------------------------------------------------------- tele-operation

const teleop = {
  recording: false,
  keys: new Set(),
  closed: false,
  busy: false,
  frameNo: 0,
  padButton: false,
  async refreshFrame() {
    if (!this.recording) return;
    this.frameNo += 1;
    $("teleop-frame").src = `/api/teleop/frame?n=${this.frameNo}`;
  },
};

// Before the first frame, a placeholder instead of a broken image.
$("teleop-frame").addEventListener("load", () => {
  $("teleop-frame").hidden = false;
  $("teleop-placeholder").hidden = true;
});

// The base-frame (x, y) velocity direction that moves the gripper along image direction d
// (pixels: right, down), from the camera's view of the axes at the home pose.
function screenToBase(d) {
  const [X, Y] = [session.screen.x_axis, session.screen.y_axis];
  const det = X[0] * Y[1] - Y[0] * X[1];
  if (Math.abs(det) < 1e-9 || (d[0] === 0 && d[1] === 0)) return [0, 0];
  const a = (d[0] * Y[1] - Y[0] * d[1]) / det, b = (X[0] * d[1] - d[0] * X[1]) / det;
  const n = Math.hypot(a, b) || 1;
  const m = Math.min(1, Math.hypot(d[0], d[1]));
  return [a / n * m, b / n * m];
}

document.addEventListener("keydown", (e) => {
  if ($("page-teleop").hidden || e.target.tagName === "INPUT" || e.target.tagName === "SELECT") return;
  if (e.code === "Space") { e.preventDefault(); if (!e.repeat) teleop.closed = !teleop.closed; return; }
  teleop.keys.add(e.code);
});
document.addEventListener("keyup", (e) => teleop.keys.delete(e.code));
window.addEventListener("blur", () => teleop.keys.clear());

function teleopCommand() {
  const lim = session.teleop;
  const k = (a, b) => (teleop.keys.has(a) ? 1 : 0) - (teleop.keys.has(b) ? 1 : 0);
  // W/A/S/D move the gripper up, left, down and right in the image, as the person sees it.
  let screen = [k("KeyD", "KeyA"), k("KeyS", "KeyW")];
  let up = k("KeyR", "KeyF");
  let ang = [k("KeyJ", "KeyL"), k("KeyI", "KeyK"), k("KeyQ", "KeyE")];
  const pad = navigator.getGamepads ? [...navigator.getGamepads()].find((p) => p) : null;
  if (pad) {
    const dz = (v) => (Math.abs(v) < 0.15 ? 0 : v);
    screen = [screen[0] + dz(pad.axes[0] || 0), screen[1] + dz(pad.axes[1] || 0)];
    up -= dz(pad.axes[3] || 0);
    ang = [ang[0], ang[1], ang[2] - dz(pad.axes[2] || 0)];
    const a = pad.buttons[0] && pad.buttons[0].pressed;
    if (a && !teleop.padButton) teleop.closed = !teleop.closed;
    teleop.padButton = a;
  }
  const [bx, by] = screenToBase(screen);
  const lin = [bx, by, Math.max(-1, Math.min(1, up))];
  const scale = teleop.keys.has("ShiftLeft") || teleop.keys.has("ShiftRight") ? 0.25 : 1;
  return {
    linear: lin.map((v) => v * lim.max_linear_m_s * 0.4 * scale),
    angular: ang.map((v) => v * lim.max_angular_rad_s * 0.5 * scale),
    gripper: teleop.closed ? "close" : "open",
    steps: 10,
  };
}

async function teleopLoop() {
  while (teleop.recording) {
    const t0 = performance.now();
    try {
      const st = await api("POST", "/api/teleop/step", teleopCommand());
      showTeleopState(st);
      await new Promise((ok) => { const img = $("teleop-frame"); img.onload = ok; img.onerror = ok; teleop.refreshFrame(); });
    } catch (e) {
      say($("teleop-message"), e.message, "error");
      if (e.status === 409) setRecording(false);
      await new Promise((ok) => setTimeout(ok, 500));
    }
    // Ten commands a second: each one moves the arm for 0.1 s of robot time.
    const wait = 100 - (performance.now() - t0);
    if (wait > 0) await new Promise((ok) => setTimeout(ok, wait));
  }
}

function showTeleopState(st) {
  $("teleop-status").textContent = `recording scene ${st.seed}: ${st.time_s.toFixed(1)} s, gripper ${st.closed ? "closed" : "open"}${st.table_contact ? ", touching the table" : ""}`;
  $("teleop-pose").textContent = `TCP ${st.tcp.map((v) => v.toFixed(3)).join(", ")} m; rpy ${st.rpy_rad.map((v) => v.toFixed(2)).join(", ")}`;
  // Height is what the overhead view hides: a bar from the table to the top of W.
  const sc = session.screen, h = st.tcp[2] - sc.table_top_z, top = sc.z_range[1] - sc.table_top_z;
  $("height-fill").style.height = `${Math.max(0, Math.min(1, h / top)) * 100}%`;
  $("height-label").textContent = `${Math.round(h * 100)} cm`;
}

function setRecording(on) {
  teleop.recording = on;
  $("teleop-start").disabled = on;
  $("teleop-finish").disabled = !on;
  $("teleop-discard").disabled = !on;
  if (!on) $("teleop-status").textContent = "not recording";
}

$("teleop-start").addEventListener("click", async () => {
  const seedText = $("teleop-seed").value.trim();
  try {
    const st = await api("POST", "/api/teleop/start", seedText ? { seed: Number(seedText) } : {});
    teleop.closed = false;
    // Keys drive the arm now: a focused button would take Space as a click.
    if (document.activeElement) document.activeElement.blur();
    say($("teleop-message"), `recording on scene ${st.seed}: drive the arm with the keys`, "ok");
    setRecording(true);
    showTeleopState(st);
    teleopLoop();
  } catch (e) {
    if (e.status === 409) {
      // A recording started before this page was (re)loaded is still open on the server.
      say($("teleop-message"), "a recording is still open: drive on, finish or discard it", "error");
      setRecording(true);
      teleopLoop();
      return;
    }
    say($("teleop-message"), e.message, "error");
  }
});

$("teleop-finish").addEventListener("click", async () => {
  setRecording(false);
  try {
    const out = await api("POST", "/api/teleop/finish");
    say($("teleop-message"), `saved ${out.name}: ${out.frames} frames, task success ${out.success.toFixed(2)}`, out.success > 0.5 ? "ok" : "");
    refreshCounts();
  } catch (e) {
    say($("teleop-message"), e.message, "error");
  }
});

$("teleop-discard").addEventListener("click", async () => {
  setRecording(false);
  await api("POST", "/api/teleop/discard").catch(() => {});
  say($("teleop-message"), "discarded", "");
});

// ---------------------------------------------------------------- training

$("train").addEventListener("click", async () => {
  try {
    await api("POST", "/api/train", { method: $("method").value });
    say($("train-message"), "training...", "");
    pollTraining();
  } catch (e) {
    say($("train-message"), e.message, "error");
  }
});

async function pollTraining() {
  for (;;) {
    let st;
    try {
      st = await api("GET", "/api/train");
    } catch (e) {
      say($("train-message"), e.message, "error");
      if (e.status !== 0) { $("train-status").textContent = "status unavailable"; return; }
      // The server stopped mid-training: say so, and pick up again once it answers.
      $("train-status").textContent = "lost the server";
      await new Promise((ok) => setTimeout(ok, 2000));
      continue;
    }
    showTraining(st);
    if (st.state !== "running") return refreshModels();
    await new Promise((ok) => setTimeout(ok, 1000));
  }
}

// The folder's models and their last results (kept across restarts).
async function refreshModels() {
  let list;
  try { list = await api("GET", "/api/models"); } catch (_) { return; }
  const body = $("models-table").tBodies[0];
  if (!list.length) {
    const tr = document.createElement("tr"), td = document.createElement("td");
    td.colSpan = 4; td.textContent = "none yet"; tr.appendChild(td);
    return body.replaceChildren(tr);
  }
  body.replaceChildren(...list.map((m) => {
    const r = m.results;
    const cells = r
      ? [m.method, r.drawings, r.physical, `${r.success_mean.toFixed(2)} +- ${r.success_sem.toFixed(2)} over ${r.rollouts.length}`]
      : [m.method, "-", "-", m.results_error || "trained elsewhere (no results from this page)"];
    const tr = document.createElement("tr");
    for (const text of cells) { const td = document.createElement("td"); td.textContent = text; tr.appendChild(td); }
    return tr;
  }));
  if ($("train-status").textContent === "idle") {
    $("train-status").textContent = `idle: ${list.length} model(s) in this folder, below`;
  }
}

function showTraining(st) {
  const bar = $("train-progress");
  $("train").disabled = st.state === "running";
  if (st.state === "idle") { $("train-status").textContent = "idle"; return; }
  if (st.state === "running") {
    const stages = { mapping: "training f_phi", policy: "training the policy", rollout: `rolling out (${st.rolled_out} of ${st.rollouts})` };
    $("train-status").textContent = `${st.method}: ${stages[st.stage] || st.stage}`;
    bar.value = st.stage === "mapping" ? 0.1 : st.stage === "policy" ? 0.4 : 0.5 + 0.5 * st.rolled_out / Math.max(1, st.rollouts);
    return;
  }
  if (st.state === "failed") {
    bar.value = 0;
    $("train-status").textContent = `${st.method}: failed`;
    say($("train-message"), st.error, "error");
    return;
  }
  bar.value = 1;
  $("train-status").textContent = `${st.method}: success ${st.success_mean.toFixed(2)} +- ${st.success_sem.toFixed(2)} over ${st.rollouts.length} new scenes`;
  say($("train-message"), `trained on ${st.drawings} drawing(s) and ${st.physical} physical demonstration(s); model in ${st.model}`, "ok");
  $("train-advice").textContent = [st.failing, st.advice].filter(Boolean).join(" ");
  const table = $("train-table");
  table.hidden = false;
  table.tBodies[0].replaceChildren(...st.rollouts.map((r) => {
    const tr = document.createElement("tr");
    for (const text of [r.seed, r.success.toFixed(2), r.segments.map((s) => `${s.name} ${s.score.toFixed(2)}`).join(", ")]) {
      const td = document.createElement("td"); td.textContent = text; tr.appendChild(td);
    }
    return tr;
  }));
  const stamp = Date.now();
  $("rollouts").replaceChildren(...st.rollouts.map((r) => {
    const fig = document.createElement("figure");
    const img = document.createElement("img");
    img.src = `/api/train/rollouts/${r.seed}?t=${stamp}`;
    img.alt = `rollout on scene ${r.seed}`;
    const cap = document.createElement("figcaption");
    cap.textContent = `scene ${r.seed}: success ${r.success.toFixed(2)}`;
    fig.append(img, cap);
    return fig;
  }));
}

// ---------------------------------------------------------------- start

async function refreshCounts() {
  const s = await api("GET", "/api/session");
  $("physical-count").textContent = `${s.physical} physical demonstration(s) saved`;
  $("session-label").textContent = `${s.task} - ${s.drawings} drawing(s), ${s.physical} physical demonstration(s) in ${s.data}`;
}

async function start() {
  session = await api("GET", "/api/session");
  $("method").replaceChildren(...session.methods.map((m) => { const o = document.createElement("option"); o.value = m; o.textContent = m; return o; }));
  draw.images = await api("GET", "/api/images");
  await refreshCounts();
  const next = draw.images.findIndex((im) => !im.drawn);
  if (draw.images.length) await showImage(next >= 0 ? next : 0);
  const st = await api("GET", "/api/train");
  showTraining(st);
  // A job still running (the page was reloaded) is followed again.
  if (st.state === "running") pollTraining(); else await refreshModels();
  document.body.dataset.ready = "true";
}

start().catch((e) => say($("message"), `cannot reach the engine: ${e.message}`, "error"));
