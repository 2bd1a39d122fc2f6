// @ts-check
// The strokes signal mode's page module (svfb.teach.modes.strokes): the drawing pad.
// One stroke is pointerdown..pointerup of one pointer (mouse, touch or pen), its points
// in pad units (0..300, y down) with their times in seconds since the stroke began.
// The page shows how the robot read it; the Teaching-Model panel shows the robot's
// gestures as thumbnails. Without a pointer, the palette's keys draw built-in shapes.
import { send, say } from "./connection.js";
import { all, element, html, setMarkup } from "./dom.js";
import { buildPalette } from "./palette.js";
import { state } from "./state.js";

/** The mode's stylesheet: the console links it before the module builds. */
export const stylesheet = "/static/stroke_pad.css";

/** @typedef {import("./state.js").View} View */
/** @typedef {import("./state.js").StrokeGesture} StrokeGesture */
/** @typedef {Array<[number, number]>} Path */

const PAD = 300;
const MIN_STEP = 1.0;  // pad units between kept points: sub-pixel jitter adds nothing
const MAX_POINTS = 10000;  // the server's limit

/**
 * The stroke being drawn: this module's own state, between pointer events; `sent` is the
 * id of the last stroke sent, so that its refusal clears it from the pad.
 * @type {{active: number | null, pointer: string, points: Path, times: number[], start: number, sent: number | null}}
 */
const pad = { active: null, pointer: "mouse", points: [], times: [], start: 0, sent: null };

/** @param {Path} points */
function svgPath(points) {
  return points.map((p) => `${p[0].toFixed(1)},${p[1].toFixed(1)}`).join(" ");
}

/**
 * A thumbnail of a path, fitted into a size x size box; a dot marks where it starts,
 * since the direction of drawing is part of a gesture.
 * @param {Path} points
 * @param {number} size
 * @param {string | null} label  Its accessible name; null hides it from screen readers.
 */
function thumbnail(points, size, label) {
  const xs = points.map((p) => p[0]), ys = points.map((p) => p[1]);
  const minX = Math.min(...xs), minY = Math.min(...ys);
  const span = Math.max(Math.max(...xs) - minX, Math.max(...ys) - minY, 1e-9);
  const margin = size * 0.12, scale = (size - 2 * margin) / span;
  /** @type {Path} */
  const fitted = xs.map((x, i) => [margin + (x - minX) * scale, margin + (ys[i] - minY) * scale]);
  const role = label ? html`role="img" aria-label="${label}"` : html`aria-hidden="true"`;
  const [x0, y0] = fitted[0];
  return html`<svg class="stroke-thumb" viewBox="0 0 ${size} ${size}" width="${size}" height="${size}" ${role}>
    <polyline points="${svgPath(fitted)}"></polyline>
    <circle cx="${x0.toFixed(1)}" cy="${y0.toFixed(1)}" r="${(size / 16).toFixed(1)}"></circle></svg>`;
}

/**
 * Gesture thumbnails come from the grounding's normalised paths (y as drawn, down).
 * @param {StrokeGesture} g
 * @param {number} size
 * @param {string | null} label
 */
const gestureThumb = (g, size, label) => thumbnail(g.thumbnail, size, label);

/**
 * The pad, the reading and the gestures panel; the palette's buttons draw stamps.
 * @param {View} view
 */
export function build(view) {
  const strokes = view.strokes;
  if (!strokes) throw new Error("a strokes session's view has its strokes");
  buildPalette(view);
  setMarkup(element("signal-input"), html`<div id="stroke-pad-panel">
    <p id="pad-label">Draw one stroke for the robot before it acts: mouse, finger or pen.</p>
    <svg id="stroke-pad" viewBox="0 0 ${PAD} ${PAD}" role="img" aria-labelledby="pad-label pad-keyboard">
      <rect width="${PAD}" height="${PAD}"></rect><polyline id="pad-ink" points=""></polyline></svg>
    <p id="pad-keyboard" class="note">Without a pointer, the shape buttons above (keys 1…0, q, w) draw a shape for you.</p>
    <div id="stroke-reading" role="status" aria-live="polite" data-gesture="-1" data-new="" data-seq="-1">No stroke yet.</div></div>`);
  if (!(view.audience && view.audience.participant)) buildGesturesPanel();
  // The palette draws stamps: one shape per key.
  drawStamps(strokes);
  const svg = element("stroke-pad");
  svg.addEventListener("pointerdown", down);
  svg.addEventListener("pointermove", move);
  svg.addEventListener("pointerup", up);
  svg.addEventListener("pointercancel", cancel);
}

/** The robot's gestures panel (the researcher's page): each gesture and its meaning. */
function buildGesturesPanel() {
  setMarkup(element("signal-beliefs"), html`<div id="stroke-gestures-panel">
    <h3>The robot's gestures</h3>
    <p class="note">Each drawing it has grouped as one gesture, shown by its latest stroke (the dot is where it starts), and what the robot believes it means.</p>
    <ul id="stroke-gestures"></ul></div>`);
}

/**
 * The palette's buttons draw the stamps' shapes.
 * @param {import("./state.js").Strokes} strokes
 */
function drawStamps(strokes) {
  strokes.stamps.forEach((stamp) => {
    const button = all(`#palette button[data-gesture='${stamp.index}']`)[0];
    if (!button) return;
    const key = button.querySelector("kbd")?.textContent ?? "";
    const symbol = button.querySelector(".symbol");
    if (symbol) setMarkup(symbol, thumbnail(stamp.points, 36, null));
    button.setAttribute("aria-label", `draw the shape ${stamp.name}, key ${key}`);
    button.title = `draw the shape ${stamp.name} (key ${key})`;
  });
}

/**
 * Where a pointer event is, in pad units.
 * @param {PointerEvent} event
 * @returns {[number, number]}
 */
function at(event) {
  const box = element("stroke-pad").getBoundingClientRect();
  return [(event.clientX - box.left) * PAD / box.width, (event.clientY - box.top) * PAD / box.height];
}

/** @param {PointerEvent} event */
function add(event) {
  const p = at(event);
  const last = pad.points[pad.points.length - 1];
  if (last && Math.hypot(p[0] - last[0], p[1] - last[1]) < MIN_STEP) return;
  if (pad.points.length >= MAX_POINTS) return;
  pad.points.push([Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10]);
  pad.times.push(Math.round(event.timeStamp - pad.start) / 1000);
}

/**
 * Why the pad takes no stroke now, or null when it does: connected, teaching, and the
 * robot about to act.
 */
function closed() {
  const view = state.view;
  if (state.role === null) return "Not connected: the pad takes a stroke once the page has reconnected.";
  if (state.role !== "teacher") return "This tab is a read-only view: the session is being taught in another tab.";
  if (!view || view.phase !== "guidance") return "The robot takes a stroke only when it is about to act.";
  return null;
}

/** @param {PointerEvent} event */
function down(event) {
  if (pad.active !== null || (event.pointerType === "mouse" && event.button !== 0)) return;
  event.preventDefault();
  const why = closed();
  if (why !== null) {
    say(why, "error");
    return;
  }
  pad.active = event.pointerId;
  pad.pointer = ["mouse", "pen", "touch"].includes(event.pointerType) ? event.pointerType : "mouse";
  pad.points = [];
  pad.times = [];
  pad.start = event.timeStamp;
  if (event.currentTarget instanceof Element) event.currentTarget.setPointerCapture(event.pointerId);
  add(event);
  ink();
}

/** @param {PointerEvent} event */
function move(event) {
  if (event.pointerId !== pad.active) return;
  const events = event.getCoalescedEvents ? event.getCoalescedEvents() : [event];
  (events.length ? events : [event]).forEach(add);
  ink();
}

/** @param {PointerEvent} event */
function up(event) {
  if (event.pointerId !== pad.active) return;
  add(event);
  pad.active = null;
  ink();
  // The server checks the stroke (and whether the robot waits for guidance) and answers.
  say("");
  pad.sent = send({ type: "stroke", points: pad.points, times: pad.times, pointer: pad.pointer });
  if (pad.sent === null) clearPad();  // not sent (the page said why): it does not stay drawn
}

function clearPad() {
  pad.points = [];
  ink();
}

/**
 * The server refused a message: a refused stroke leaves the pad, and the reading says why.
 * @param {number | string} id
 * @param {string} message
 */
export function refused(id, message) {
  if (id !== pad.sent) return;
  pad.sent = null;
  clearPad();
  element("stroke-reading").textContent = `That stroke was not taken: ${message}`;
}

/** @param {PointerEvent} event */
function cancel(event) {
  if (event.pointerId !== pad.active) return;
  pad.active = null;
  pad.points = [];
  ink();
}

function ink() { element("pad-ink").setAttribute("points", svgPath(pad.points)); }

/**
 * How the robot read the latest stroke (or that an undo took it back).
 * @param {View} view
 * @param {import("./state.js").Strokes} strokes
 */
function drawReading(view, strokes) {
  const reading = strokes.last_reading;
  const box = element("stroke-reading");
  const shown = Number(box.dataset.seq);
  if (!reading || reading.seq < shown) {
    // An undo took the latest stroke back: the robot forgot how it read it.
    if (shown >= 0) {
      box.dataset.seq = String(reading ? reading.seq : -1);
      box.dataset.gesture = "-1";
      box.dataset.new = "";
      box.textContent = "The last stroke was taken back: the robot forgot how it read it.";
      pad.points = [];
      ink();
    }
    return;
  }
  if (shown === reading.seq) return;
  if (reading.gesture === undefined) {  // a participant's page without the robot's screen
    box.dataset.seq = String(reading.seq);
    setMarkup(box, html`${thumbnail(reading.thumbnail, 40, null)} <span>Your stroke was taken.</span>`);
    return;
  }
  const names = view.action_names;
  const gesture = strokes.gestures.find((g) => g.gesture === reading.gesture);
  // What the robot believes a gesture means is the researcher's to see (a participant's
  // view has no meanings).
  const meaning = gesture && gesture.meaning !== undefined && gesture.meaning >= 0 ? names[gesture.meaning] : null;
  box.dataset.seq = String(reading.seq);
  box.dataset.gesture = String(reading.gesture);
  box.dataset.new = String(reading.new);
  setMarkup(box, reading.new
    ? html`${thumbnail(reading.thumbnail, 40, null)} <span>Read as <strong>a new gesture</strong> (gesture ${reading.gesture + 1}).</span>`
    : html`${gesture ? gestureThumb(gesture, 40, null) : ""} <span>Read as <strong>gesture ${reading.gesture + 1}</strong>${
      state.view && state.view.audience && state.view.audience.participant ? ""
      : meaning ? `, which the robot believes means ${meaning}` : ", whose meaning the robot does not know yet"}.</span>`);
}

/**
 * The robot's gestures, the Teaching-Model rows and the recalled gesture as thumbnails.
 * @param {View} view
 * @param {import("./state.js").Strokes} strokes
 */
function drawGestures(view, strokes) {
  const names = view.action_names;
  setMarkup(element("stroke-gestures"), html`${strokes.gestures.map((g) => {
    const meaning = g.meaning >= 0 ? names[g.meaning] : "not yet known";
    const label = `gesture ${g.gesture + 1}, drawn ${g.strokes} time${g.strokes === 1 ? "" : "s"}, believed meaning: ${meaning}`;
    const shown = g.meaning >= 0 ? html`${meaning}` : html`<span class="unknown">not yet known</span>`;
    return html`<li data-gesture="${g.gesture}" data-action="${g.meaning}">${gestureThumb(g, 48, label)}<span aria-hidden="true">${g.gesture + 1}: ${shown}</span></li>`;
  })}`);
  // The Teaching-Model table's rows: the gesture's thumbnail instead of a palette symbol.
  const byId = new Map(strokes.gestures.map((g) => [g.gesture, g]));
  all("#heatmap tr[data-gesture]").forEach((row) => {
    const id = Number(row.dataset.gesture);
    const g = byId.get(id);
    const head = row.querySelector("th");
    if (!head) return;
    head.setAttribute("aria-label", `gesture ${id + 1}`);
    setMarkup(head, g ? gestureThumb(g, 28, null) : html`<span class="unknown">${id + 1}</span>`);
    row.hidden = !g;  // merged into another gesture: its row means nothing now
  });
  const recalled = element("recalled");
  const r = Number(recalled.dataset.gesture);
  const known = byId.get(r);
  if (r >= 0) setMarkup(recalled, html`${known ? gestureThumb(known, 24, null) : ""} gesture ${r + 1}`);
}

/**
 * The pad's state, the latest reading and the robot's gestures.
 * @param {View} view
 */
export function draw(view) {
  const strokes = view.strokes;
  if (!strokes) return;
  const surface = element("stroke-pad");
  surface.classList.toggle("waiting", view.phase === "guidance" && view.uses_guidance && state.role === "teacher");
  surface.classList.toggle("off", closed() !== null);
  drawReading(view, strokes);
  // The robot's gestures and their meanings: the researcher's panel (a participant's
  // view holds them only for the robot's screen, without meanings).
  if (!(view.audience && view.audience.participant)) drawGestures(view, strokes);
  else drawRecalled(strokes);
}

/**
 * The robot's screen's recalled gesture, as the gesture's thumbnail.
 * @param {import("./state.js").Strokes} strokes
 */
function drawRecalled(strokes) {
  const recalled = element("recalled");
  const r = Number(recalled.dataset.gesture);
  const known = strokes.gestures.find((g) => g.gesture === r);
  if (r >= 0) setMarkup(recalled, html`${known ? gestureThumb(known, 24, null) : ""} gesture ${r + 1}`);
}
