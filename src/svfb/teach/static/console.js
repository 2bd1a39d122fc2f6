// @ts-check
// The teaching console's page: draws the server's view, sends the teacher's signals.
// The server (and its store) is the truth of the session; what the page remembers between
// views (its connection, its unacknowledged messages, what it has built) is in state.js.
// The session's signal mode draws its own input and panels: its page module, which the
// view names (svfb.teach.modes), is loaded once the first view says which it is.
import { connect, say, send } from "./connection.js";
import { all, element, elementOf, html, setMarkup, setTextFrame } from "./dom.js";
import { labelCentre, shortLabels } from "./labels.js";
import { GESTURE_KEYS, guide } from "./palette.js";
import { state } from "./state.js";

/** @typedef {import("./state.js").View} View */
/** @typedef {import("./state.js").ObjectInfo} ObjectInfo */
/** @typedef {import("./state.js").SortingWorld} SortingWorld */
/** @typedef {import("./state.js").PageModule} PageModule */

const COLOURS = /** @type {Record<string, string>} */ ({ Red: "#d33", Green: "#2a2", Blue: "#36d" });
const ZONE_X = /** @type {Record<string, number>} */ ({ z3: 100, z2: 300, z1: 500 });  // robot's left to right
const TABLE_WIDTH = 600;  // the table's viewBox width (participant.html, index.html)
const GUIDE_SEEN = "svfb-console-guide-seen";
/**
 * A study participant's page (participant.html): none of the researcher's panels is in it,
 * and the server sends it none of their data (svfb.teach.audience).
 */
const PARTICIPANT = document.body.dataset.audience === "participant";

/** How the guide says to give guidance, by signal mode; another mode gets the last line. */
const GUIDANCE_STEP = /** @type {Record<string, import("./dom.js").Markup>} */ ({
  palette: html`<strong>Guide</strong> (optional): press a gesture symbol (or its key) before the robot acts.`,
  strokes: html`<strong>Guide</strong> (optional): draw one stroke on the pad before the robot acts (or press a shape button, which draws its shape for you).`,
  camera: html`<strong>Guide</strong> (optional): hold a hand pose still in front of the camera before the robot acts.`,
});
const ANY_GUIDANCE = html`<strong>Guide</strong> (optional): give the robot a guidance signal before it acts.`;

/**
 * The element with this id if this page has it (the participant's page has fewer parts).
 * @param {string} id
 */
function optional(id) { return document.getElementById(id); }

// --- what the server sends ------------------------------------------------------------

/** @param {import("./state.js").ServerMessage} message */
function receive(message) {
  if (message.type === "welcome") {
    const reconnected = document.body.dataset.role === "disconnected";
    state.role = message.role;
    document.body.dataset.role = message.role;
    element("disconnected").hidden = true;
    if (message.message) say(message.message, message.role === "viewer" ? "warning" : "info");
    else say(reconnected ? "Reconnected." : "");
    if (state.view) draw(state.view);
  } else if (message.type === "view") {
    const first = state.view === null;
    const fresh = state.view === null || state.view.session !== message.session;
    state.view = message;
    if ((first || (PARTICIPANT && fresh)) && !message.ended) firstRun(message);
    draw(message);
    if (state.awaitingView && state.pending.size === 0) state.awaitingView = false;
    settled();
  } else if (message.type === "ack") {
    state.pending.delete(message.id);
    state.awaitingView = true;
    if (message.kind === "pace") state.paceDirty = false;
    element("saved").textContent = PARTICIPANT ? "saved ✓" : `saved ✓ (event ${message.seq})`;
    const undone = state.undoing.get(message.id);
    if (undone !== undefined) {
      state.undoing.delete(message.id);
      say(undone === "act" ? "Undone: your guidance and the action it caused were taken back."
        : "Undone: your last feedback was taken back; give it again.");
    }
  } else if (message.type === "error") {
    if (typeof message.id === "number") {
      state.pending.delete(message.id);
      state.undoing.delete(message.id);
    }
    if (state.pending.size === 0) settled();
    element("saved").textContent = "";
    say(message.message, "error");
    // The mode's page learns that its signal was refused (a drawn stroke leaves the pad).
    const page = state.page;
    if (page && page.module.refused && message.id !== undefined) page.module.refused(message.id, message.message);
  }
}

/** The connection dropped: every control is off (and says so) until the page reconnects. */
function disconnected() {
  element("disconnected").hidden = false;
  element("saved").textContent = "";
  if (state.view) draw(state.view);
}

/** The page is idle once every message is answered, its view drawn, its mode's page built. */
function settled() {
  const view = state.view;
  const pageBuilt = view !== null && state.page !== null && state.page.url === view.signals.page
    && state.page.builtFor === view.session;
  if (state.pending.size === 0 && !state.awaitingView && pageBuilt) document.body.dataset.busy = "false";
}

// --- the teacher's signals ----------------------------------------------------------

/** @param {number | "random"} choice */
function placeObject(choice) { say(""); send({ type: "place", object: choice }); }
function actWithoutGuidance() { say(""); send({ type: "act" }); }
/** @param {1 | -1 | null} value */
function feedback(value) { say(""); send({ type: "feedback", value }); }
function undo() {
  say("");
  const what = state.view ? state.view.undoable : null;
  const id = send({ type: "undo" });
  if (id !== null && what) state.undoing.set(id, what);
}

/** Whether the "r" key and its button draw a start: the researcher's, or a task with no named starts. */
function drawsStarts() { return !PARTICIPANT || (state.view !== null && state.view.starts.length === 0); }

/**
 * Keys go to the console unless the teacher is typing: a radio or a button keeps them.
 * @param {EventTarget | null} target
 */
function typing(target) {
  return (target instanceof HTMLInputElement && target.type !== "radio" && target.type !== "checkbox")
    || target instanceof HTMLSelectElement || target instanceof HTMLTextAreaElement;
}

/** @type {Record<string, () => void>} */
const KEYS = {
  "?": () => dialog("keys").showModal(),
  z: undo,
  y: () => feedback(1),
  n: () => feedback(-1),
  ".": () => feedback(null),
  " ": actWithoutGuidance,
  r: () => { if (drawsStarts()) placeObject("random"); },
};

document.addEventListener("keydown", (event) => {
  if (typing(event.target) || event.ctrlKey || event.metaKey || event.altKey) return;
  if (document.querySelector("dialog[open]")) return;
  const view = state.view;
  if (!view) return;
  const key = event.key.toLowerCase();
  const gesture = GESTURE_KEYS.indexOf(key);
  if (KEYS[key]) KEYS[key]();
  else if (gesture >= 0 && gesture < view.gestures && view.uses_guidance) guide(gesture);
  else return;
  event.preventDefault();
});

/** @param {string} id */
function dialog(id) { return elementOf(id, HTMLDialogElement); }
/** @param {string} id */
function input(id) { return elementOf(id, HTMLInputElement); }
/** @param {string} id */
function button(id) { return elementOf(id, HTMLButtonElement); }

function wireControls() {
  element("act-now").onclick = actWithoutGuidance;
  element("nod").onclick = () => feedback(1);
  element("shake").onclick = () => feedback(-1);
  element("no-feedback").onclick = () => feedback(null);
  element("undo").onclick = undo;
  element("open-guide").onclick = () => dialog("guide").showModal();
  element("close-guide").onclick = () => { dialog("guide").close(); };
  dialog("guide").addEventListener("close", () => {
    try { localStorage.setItem(GUIDE_SEEN, "1"); } catch (e) { /* private mode */ }
  });
  element("open-keys").onclick = () => dialog("keys").showModal();
  element("close-keys").onclick = () => dialog("keys").close();
  element("end-session").onclick = () => {
    if (state.view && state.view.ended && !PARTICIPANT) dialog("summary").showModal();
    else if (!(state.view && state.view.ended)) dialog("end-dialog").showModal();
  };
  element("cancel-end").onclick = () => dialog("end-dialog").close();
  element("confirm-end").onclick = () => { dialog("end-dialog").close(); send({ type: "end" }); };
  if (!PARTICIPANT) wireResearcherControls();
}

/** The pace form, the summary and the new session: the researcher's page only. */
function wireResearcherControls() {
  const pace = elementOf("pace-form", HTMLFormElement);
  pace.addEventListener("input", () => { state.paceDirty = true; });
  pace.addEventListener("change", (event) => {
    state.paceDirty = true;
    // The shortcuts keep working after a radio is chosen.
    if (event.target instanceof HTMLInputElement && event.target.type === "radio") event.target.blur();
  });
  pace.onsubmit = (event) => {
    event.preventDefault();
    const chosen = document.querySelector("input[name=pace]:checked");
    send({
      type: "pace",
      pace: chosen instanceof HTMLInputElement ? chosen.value : "teacher",
      guidance_window: parseFloat(input("guidance-window").value),
      feedback_window: parseFloat(input("feedback-window").value),
    });
  };
  element("close-summary").onclick = () => dialog("summary").close();
  elementOf("new-session-form", HTMLFormElement).onsubmit = (event) => {
    event.preventDefault();
    send({
      type: "new_session",
      learner: elementOf("new-learner", HTMLSelectElement).value,
      condition: elementOf("new-condition", HTMLSelectElement).value,
    });
  };
}

/**
 * The guide opens by itself: once per browser for the researcher, and for a participant
 * as each session (a study's condition) starts, since each has its own instructions.
 * @param {View} view
 */
function firstRun(view) {
  if (PARTICIPANT) {
    const key = `svfb-guide-shown-${view.session}`;
    let shown = null;
    try { shown = sessionStorage.getItem(key); sessionStorage.setItem(key, "1"); } catch (e) { shown = null; }
    if (!shown) state.guideDue = true;
    return;
  }
  let seen = null;
  try { seen = localStorage.getItem(GUIDE_SEEN); } catch (e) { seen = null; }
  if (!seen) state.guideDue = true;
}

// --- the signal mode's page module ----------------------------------------------------

/**
 * Draw the view with the session's mode page module: loaded (once per mode) and built
 * (once per session) before it draws.
 * @param {View} view
 */
function drawMode(view) {
  const page = state.page;
  const url = view.signals.page;
  if (page && page.url === url) {
    if (page.builtFor !== view.session) {
      page.module.build(view);
      page.builtFor = view.session;
      drawControls(view);  // the mode's controls are new: on or off as the phase says
    }
    page.module.draw(view);
    return;
  }
  loadPage(url).then((module) => {
    state.page = { url, module, builtFor: null };
    if (state.view) drawMode(state.view);
    settled();
  }).catch((error) => say(`The page could not load ${url}: ${error}`, "error"));
}

/**
 * A mode's page module, with its stylesheet (if it has one) applied.
 * @param {string} url
 * @returns {Promise<PageModule>}
 */
async function loadPage(url) {
  /** @type {PageModule} */
  const module = await import(url);
  if (typeof module.build !== "function" || typeof module.draw !== "function") {
    throw new Error(`${url} is not a signal mode's page module (build and draw)`);
  }
  if (module.stylesheet) {
    const link = document.createElement("link");
    link.rel = "stylesheet";
    link.href = module.stylesheet;
    const loaded = new Promise((resolve, reject) => {
      link.onload = resolve;
      link.onerror = () => reject(new Error(`no stylesheet ${module.stylesheet}`));
    });
    document.head.append(link);
    await loaded;
  }
  return module;
}

// --- drawing ------------------------------------------------------------------------

/** @param {View} view */
function isSorting(view) { return view.task.kind === "sorting"; }

/** @param {View} view */
function buildStarts(view) {
  const sorting = isSorting(view);
  const objects = element("objects");
  objects.replaceChildren();
  if (sorting) {
    view.objects.forEach((o) => {
      const choice = document.createElement("button");
      choice.className = "object";
      choice.dataset.object = String(o.index);
      choice.title = o.label;
      setMarkup(choice, html`<svg viewBox="0 0 40 40" width="28" height="28">${objectShape(o, 20, 20, 0.6)}</svg><span>${o.label}</span>`);
      choice.onclick = () => placeObject(o.index);
      objects.append(choice);
    });
  } else {
    // The task's named starts; a task with many starts offers only the draw.
    view.starts.forEach((start) => {
      const choice = document.createElement("button");
      choice.className = "start";
      choice.dataset.object = String(start.index);
      choice.textContent = start.name;
      choice.onclick = () => placeObject(start.index);
      objects.append(choice);
    });
  }
  // A participant places what the study names: a draw only where a task names no start.
  if (PARTICIPANT && view.starts.length > 0) return;
  const random = document.createElement("button");
  random.id = "random-object";
  setMarkup(random, PARTICIPANT ? html`start the next trial <kbd>r</kbd>`
    : sorting ? html`random <kbd>r</kbd>` : html`let the task draw a start <kbd>r</kbd>`);
  random.onclick = () => placeObject("random");
  objects.append(random);
}

/**
 * The guide's words for this session: the condition's instructions (a study's), the task
 * (the sorting rules only for the sorting task), and how this signal mode guides.
 * @param {View} view
 */
function buildGuide(view) {
  const sorting = isSorting(view);
  const instructions = view.audience ? view.audience.instructions : "";
  const box = optional("guide-instructions");
  if (box) {
    box.hidden = !instructions;
    box.textContent = instructions;
  }
  element("guide-sorting").hidden = !sorting;
  element("guide-other").hidden = sorting;
  setMarkup(element("guide-other"), html`<strong>The task.</strong> ${view.task.help}`);
  const guidance = element("guide-guidance");
  setMarkup(guidance, GUIDANCE_STEP[view.signals.mode] || ANY_GUIDANCE);
  guidance.hidden = !view.uses_guidance;
  const meaning = optional("guide-meaning");
  if (meaning) meaning.hidden = !view.uses_guidance;
  all("#keys .guidance-key").forEach((row) => { row.hidden = !view.uses_guidance || view.gestures === 0; });
  if (PARTICIPANT) {
    if (!sorting) {
      setMarkup(element("guide-start"), view.starts.length
        ? html`<strong>Start</strong> a trial from the start the study page names (its button).`
        : html`<strong>Start</strong> a trial: the button (or <kbd>r</kbd>) starts the next one.`);
    }
    return;
  }
  if (!sorting) {
    setMarkup(element("guide-start"), html`<strong>Start</strong> a trial: pick one of the task's starts, or <kbd>r</kbd> to let the task draw one.`);
    element("guide-end").textContent = "When the robot reaches the goal from every start on its own, end the session to see its Table I.";
    element("key-r").textContent = "start a trial the task draws";
  }
}

/**
 * The page's parts that stay for the whole session: its starts, its words, the table.
 * @param {View} view
 */
function build(view) {
  const sorting = isSorting(view);
  buildStarts(view);
  // The words of the page follow the task: the sorting task keeps its table's.
  element("start-title").textContent = sorting ? "Place an object on z2" : "Start a trial";
  if (!PARTICIPANT) element("progress-title").textContent = sorting ? "Progress per object" : "Progress per start";
  setMarkup(element("scene-title"), sorting ? html`The table <small>(seen from behind the robot)</small>`
    : html`The world <small>(${view.task.name})</small>`);
  element("table").style.display = sorting ? "" : "none";
  element("task-frame").hidden = sorting;
  element("p-task-fields").hidden = sorting;
  all(".sorting-field").forEach((e) => { e.hidden = !sorting; });
  buildGuide(view);
  const screen = optional("robot-screen");  // the participant's page: the study chooses it
  if (screen) screen.hidden = !(view.audience && view.audience.transparency === "robot-screen");
  if (PARTICIPANT) {
    element("guidance-part").hidden = !view.uses_guidance;
    element("no-guidance").hidden = view.uses_guidance;
  } else {
    element("new-condition-label").hidden = !sorting;
    element("learned").textContent = sorting
      ? "The robot has learned: it sorted all six objects on its own, every action right."
      : "The robot has learned: it reached the goal from every start on its own, every action right.";
  }

  setMarkup(element("zones"), html`${["z3", "z2", "z1"].map((z) => html`
    <rect x="${ZONE_X[z] - 90}" y="150" width="180" height="130" rx="10" class="zone"></rect>
    <text x="${ZONE_X[z]}" y="272" class="zone-label">${z}${z === "z3" ? " (robot's left)" : z === "z1" ? " (robot's right)" : ""}</text>`)}
    <text x="300" y="24" class="robot-label">robot</text>`);
  setMarkup(element("hands"), html`${handShape("L")}${handShape("R")}`);
  state.builtFor = view.session;
}

/**
 * An object of the sorting task as an SVG circle: its size, its colour, stripes if patterned.
 * @param {ObjectInfo} o
 * @param {number} x
 * @param {number} y
 * @param {number} [scale]
 */
function objectShape(o, x, y, scale = 1) {
  const r = (o.size === "Large" ? 30 : 18) * scale;
  const colour = COLOURS[o.colour] || "#888";
  const fill = o.type === "Pattern" ? "url(#stripes)" : colour;
  return html`<circle cx="${x}" cy="${y}" r="${r}" fill="${fill}" style="color:${colour}" stroke="${colour}" stroke-width="3"></circle>`;
}

/** @param {View} view */
function draw(view) {
  if (state.builtFor !== view.session) build(view);
  const role = state.role === "teacher" ? "you teach" : state.role === "viewer" ? "read-only view" : "not connected";
  if (PARTICIPANT) {
    element("session-info").textContent = role;
  } else {
    const task = view.task.spec ? view.task.name
      : `${view.condition} condition · ${view.picture ? "with" : "without"} TakePicture`;
    element("session-info").textContent =
      `session ${view.session} · ${view.learner.toUpperCase()} · ${task} · ${role}`;
  }
  if (isSorting(view)) drawTable(view);
  else drawFrame(view);
  drawMoments(view);
  drawTransparency(view);
  drawControls(view);
  drawProgress(view);
  if (!PARTICIPANT) {
    drawCounters(view);
    drawHeatmap(view);
    drawChart(view);
    drawEnd(view);
  }
  drawMode(view);
  if (state.guideDue && !view.ended) {
    state.guideDue = false;
    const guide = dialog("guide");
    if (!guide.open) guide.showModal();
  }
  document.body.dataset.signals = view.signals.mode;
  document.body.dataset.phase = view.phase;
  if (view.broken) say(view.broken, "error");
}

/**
 * Which moment the table and the perceived state show: while the robot waits for feedback
 * the table shows what its action did, the perceived state what it acted on.
 * @param {View} view
 */
function drawMoments(view) {
  const judging = view.phase === "feedback";
  element("table-moment").textContent = view.world === null ? ""
    : judging ? "Now: after the robot's action." : "Now.";
  element("perceived-moment").textContent = view.perceived === null ? ""
    : judging ? "When it chose its action (before it acted)." : "Now.";
}

/** @param {View} view */
function drawProgress(view) {
  const count = optional("trial-count");
  if (count) count.textContent = view.phase === "ended" ? "This part has ended."
    : view.counters.trial === 0 ? "No trial yet." : `Trial ${view.counters.trial}.`;
  const goal = isSorting(view) ? "sorted" : "reached the goal";
  // A row counts finished trials; before the first ends, it says so rather than "0 of 0".
  setMarkup(element("progress"), html`${view.progress.map((p) => html`<li data-object="${p.object}" data-alone="${p.alone}">${
    p.alone ? "✓" : "·"} ${p.label}: ${p.trials === 0 ? "no trial finished yet"
    : `${p.sorted} of ${p.trials} trial${p.trials === 1 ? "" : "s"} ${goal}`}${
    p.alone ? ", last one on its own" : ""}</li>`)}`);
  const learned = optional("learned");
  if (!learned) return;
  const was = !learned.hidden;
  learned.hidden = !view.learned;
  if (view.learned && !was) learned.classList.add("celebrate");
}

/** @param {View} view */
function drawEnd(view) {
  const summary = dialog("summary");
  if (!view.ended || !view.summary) {
    if (summary.open) summary.close();
    return;
  }
  const rows = view.summary.rows;
  const sorting = isSorting(view);
  element("summary-title").textContent = `Session ${view.session} summary: Table I (${view.learner}, ` +
    `${sorting && !view.task.spec ? `${view.condition} condition` : view.task.name})`;
  element("summary-trials").textContent = `${view.summary.trials_text}, ${view.counters.steps} steps.`;
  // The paper's column only where the paper has one (the sorting task, a learner it tested).
  const paper = rows.some((r) => r.paper !== null);
  setMarkup(element("summary-table"), html`<tr><th scope="col"></th><th scope="col">this session</th>${paper ? html`<th scope="col">paper (mean of 4)</th>` : ""}</tr>${
    rows.map((r) => html`<tr data-key="${r.key}"><th scope="row">${r.label}</th><td>${r.session}</td>${paper ? html`<td>${r.paper === null ? "—" : r.paper}</td>` : ""}</tr>`)}`);
  elementOf("new-learner", HTMLSelectElement).value = view.learner === "fb" ? "fb" : "svfb";
  elementOf("new-condition", HTMLSelectElement).value = view.condition;
  button("new-session").disabled = state.role !== "teacher";
  if (!summary.open && state.summaryShownFor !== view.session) summary.showModal();
  state.summaryShownFor = view.session;
}

/**
 * Any task but sorting: its own picture (an image, its text render) or the generic panel.
 * @param {View} view
 */
function drawFrame(view) {
  const box = element("task-frame");
  const f = view.frame;
  if (!f || !view.world || !("name" in view.world)) {
    setMarkup(box, html`<p class="state-name">No trial under way.</p><p>Start one: pick a start, or let the task draw one.</p>`);
    element("table-text").textContent = "No trial under way.";
    return;
  }
  const worldName = view.world.name;
  const last = view.phase === "feedback" ? view.last : null;
  if (f.kind === "image") {
    const image = document.createElement("img");
    image.alt = "";
    image.src = f.src;
    box.replaceChildren(image);
  } else if (f.kind === "text") {
    setTextFrame(box, f.html);
  } else if (f.kind === "generic") {
    const names = f.actions || view.action_names;
    const outcome = view.last ? view.last.outcome : null;
    setMarkup(box, html`<p class="state-name">state: ${f.state}</p><p>actions:</p><ul class="actions">${
      names.map((n, a) => html`<li data-last="${last !== null && last.action === a}">${n}</li>`)}</ul>${
      view.last ? html`<p>last outcome: <strong>${outcome}</strong>${view.last.task_reward === undefined ? ""
        : html` · the task's reward: <strong>${view.last.task_reward}</strong>`}</p>` : ""}${
      // A picture that failed mid-session: this panel stands in for it, and says so.
      f.note ? html`<p class="note" id="frame-note">${f.note}</p>` : ""}`);
  }
  const did = last ? ` The robot did ${last.action_name}.` : "";
  element("table-text").textContent = `The world is in state ${worldName}.${did}`;
}

/**
 * @param {string} label  "L" or "R"
 * @param {string} zone
 */
function handX(label, zone) { return ZONE_X[zone] + (label === "L" ? -22 : 22); }

/** @param {SortingWorld} w */
function objectPosition(w) {
  if (w.location === "lh") return { x: handX("L", w.left_hand), y: 110 };
  if (w.location === "rh") return { x: handX("R", w.right_hand), y: 110 };
  return { x: ZONE_X[w.location === "unknown" ? "z2" : w.location], y: 210 };
}

/** @param {View} view */
function drawTable(view) {
  const layer = element("object-layer");
  const w = view.world && "object" in view.world ? view.world : null;
  const left = w ? w.left_hand : "z2", right = w ? w.right_hand : "z1";
  // Hands move by a CSS transition: the teacher sees the action happen.
  element("hand-L").style.transform = `translate(${handX("L", left)}px, 0px)`;
  element("hand-R").style.transform = `translate(${handX("R", right)}px, 0px)`;
  if (!w) {
    element("table").dataset.object = "";
    layer.replaceChildren();
    element("label-layer").replaceChildren();
    element("table-text").textContent = `No object on the table; the left hand is over ${left}, the right hand over ${right}.`;
    return;
  }
  const o = w.object;
  // What the table shows, for tests and tools that read the page as a person sees it.
  const table = element("table");
  table.dataset.leftHand = w.left_hand;
  table.dataset.rightHand = w.right_hand;
  table.dataset.location = w.location;
  table.dataset.photographed = String(w.photographed);
  table.dataset.object = String(o.index);
  const { x, y } = objectPosition(w);
  let group = document.getElementById("object");
  if (!group || group.dataset.object !== String(o.index) || group.dataset.trial !== String(view.counters.trial)) {
    setMarkup(layer, html`<g id="object" data-object="${o.index}" data-trial="${view.counters.trial}">${objectShape(o, 0, 0)}</g>`);
    // The label is drawn above the hands (its own layer), so a held object keeps it in sight.
    setMarkup(element("label-layer"), html`<g id="object-label-group"><text x="0" y="0" class="object-label" id="object-label"></text></g>`);
    group = element("object");
  }
  group.style.transform = `translate(${x}px, ${y}px)`;
  const held = w.location === "lh" || w.location === "rh";
  const kind = o.type === "Plain" ? "Plain (unicolour)" : "Pattern (striped)";
  const label = elementOf("object-label", SVGTextElement);
  label.textContent = `${o.size} ${o.colour} ${kind}${w.photographed ? "" : " · not yet photographed"}`;
  // Centred on an object over z3 or z1 the label would run past the table's edge.
  const labelX = labelCentre(x, label.getComputedTextLength(), TABLE_WIDTH);
  element("object-label-group").style.transform = `translate(${labelX}px, ${y + (held ? 48 : -38)}px)`;
  const where = { lh: "in the left hand", rh: "in the right hand", unknown: "on z2" }[w.location] || `on ${w.location}`;
  element("table-text").textContent = `The ${o.size} ${o.colour} ${kind} object is ${where}` +
    `${w.photographed ? "" : " (not yet photographed)"}; the left hand is over ${w.left_hand}, the right hand over ${w.right_hand}.`;
}

/** @param {string} label  "L" or "R" */
function handShape(label) {
  return html`<g class="hand" id="hand-${label}" style="transform: translate(${handX(label, label === "L" ? "z2" : "z1")}px, 0px)">
    <line x1="0" y1="40" x2="0" y2="70"></line>
    <rect x="-18" y="60" width="36" height="26" rx="6"></rect>
    <text x="0" y="79">${label}</text></g>`;
}

const UNKNOWN = html`<span class="unknown">unknown</span>`;
const NOT_PERCEIVED = html`<span class="unknown">not perceived</span>`;

/**
 * A perceived value, "unknown" marked as such.
 * @param {string | null | undefined} value
 */
function known(value) {
  return value === "Unknown" || value === "unknown" || value === null || value === undefined
    ? UNKNOWN : html`${value}`;
}

/** @param {View} view */
function drawTransparency(view) {
  const p = view.perceived;
  setMarkup(element("p-task-fields"), html`${p && p.fields ? p.fields.map(([k, v]) => html`<dt>${k}</dt><dd>${v}</dd>`) : ""}`);
  if (isSorting(view)) {
    element("p-lh").textContent = p ? String(p.left_hand) : "–";
    element("p-rh").textContent = p ? String(p.right_hand) : "–";
    setMarkup(element("p-location"), p ? known(p.location) : html`–`);
    setMarkup(element("p-type"), p ? known(p.type) : html`–`);
    setMarkup(element("p-colour"), p ? (p.colour === null ? NOT_PERCEIVED : known(p.colour)) : html`–`);
    setMarkup(element("p-size"), p ? (p.size === null ? NOT_PERCEIVED : known(p.size)) : html`–`);
  }
  drawRobot(view);
}

/**
 * What the robot says it does now.
 * @param {View} view
 * @param {import("./state.js").LastStep} last
 */
function doing(view, last) {
  const shown = isSorting(view) ? "the table shows the result" : "the world shows the result";
  const did = last.changed
    ? `The robot did ${last.action_name}: ${shown}.`
    : `The robot did ${last.action_name}: nothing changed (it could not do that here).`;
  if (view.phase === "feedback") return `${did} Nod or shake?`;
  if (view.phase === "guidance") return "The robot is about to act: guide it, or let it act.";
  if (view.phase === "ended") return "This session has ended.";
  return isSorting(view) ? "Place an object on z2." : "Start a trial.";
}

/** @param {View} view */
function drawRobot(view) {
  const p = view.perceived;
  const perceived = optional("perceived");  // the state number: the researcher's page only
  if (perceived) {
    perceived.dataset.state = String(p ? p.index : -1);
    perceived.textContent = p ? `#${p.index}` : "–";
  }
  const recalled = element("recalled");
  const g = (view.phase === "guidance" ? view.recalled : view.last ? view.last.recalled : -1) ?? -1;
  recalled.dataset.gesture = String(g);
  // The mode's page module shows a recalled gesture its own way (a symbol, a thumbnail).
  if (g >= 0) recalled.textContent = `gesture ${g + 1}`;
  else setMarkup(recalled, html`<span class="unknown">none</span>`);
  const chosen = element("chosen");
  const action = element("robot-action");
  // The last step belongs to this trial (or to the one just ended, before the next starts).
  const last = view.last && view.last.trial === view.counters.trial - 1 ? view.last : null;
  if (last) {
    chosen.dataset.action = String(last.action);
    chosen.textContent = last.action_name;
    action.dataset.action = String(view.phase === "feedback" ? last.action : -1);
    action.textContent = doing(view, last);
    element("reward").textContent = view.phase === "feedback" ? "(waiting)" :
      last.reward === 1 ? "+1 (nod)" : last.reward === -1 ? "−1 (shake)" : "none";
  } else {
    chosen.dataset.action = "-1";
    chosen.textContent = "–";
    action.dataset.action = "-1";
    action.textContent = view.phase === "object"
      ? (isSorting(view) ? "Place an object on z2 to start a trial." : "Start a trial.")
      : view.phase === "ended" ? "This session has ended."
      : "The robot is about to act: guide it, or let it act.";
    element("reward").textContent = "–";
  }
  const acting = view.phase === "feedback" && last !== null;
  action.classList.toggle("acting", acting && last.changed);
  action.classList.toggle("noop", acting && !last.changed);
  element("outcome").textContent = view.last_outcome ? `Last trial: ${view.last_outcome}.` : "";
  element("outcome").dataset.outcome = view.last_outcome || "";
}

/** @param {View} view */
function drawCounters(view) {
  const c = view.counters;
  element("c-trial").textContent = String(c.trial);
  element("c-steps").textContent = String(c.steps);
  element("c-feedback").textContent = String(c.feedback);
  element("c-negative").textContent = String(c.negative_feedback);
  element("c-guidance").textContent = String(c.guidance);
  const phase = element("phase");
  phase.dataset.phase = view.phase;
  phase.textContent = { object: isSorting(view) ? "place an object" : "start a trial", guidance: "guidance", feedback: "feedback", ended: "ended" }[view.phase];
}

/** @param {View} view */
function drawControls(view) {
  const teacher = state.role === "teacher";  // not while disconnected (role null)
  all("#objects button").forEach((b) => { setDisabled(b, !teacher || view.phase !== "object"); });
  all("#palette button").forEach((b) => {
    setDisabled(b, !teacher || view.phase !== "guidance" || !view.uses_guidance);
  });
  button("act-now").disabled = !teacher || view.phase !== "guidance";
  ["nod", "shake", "no-feedback"].forEach((id) => { button(id).disabled = !teacher || view.phase !== "feedback"; });
  const undoButton = button("undo");
  undoButton.disabled = !teacher || !view.undoable;
  undoButton.title = view.undoable === "act" ? "take back the guidance and the act it caused" : view.undoable ? "take back the last feedback" : "nothing to undo";
  const end = button("end-session");
  if (PARTICIPANT) {
    end.disabled = !teacher || view.ended;
    end.textContent = view.ended ? "this part has ended" : "I have finished this part…";
  } else {
    drawResearcherControls(view, teacher);
  }
  drawCountdown(view);
}

/**
 * The learner's note, the end button's summary and the pace form: the researcher's page only.
 * @param {View} view
 * @param {boolean} teacher
 */
function drawResearcherControls(view, teacher) {
  const noGuidance = `The ${view.learner.toUpperCase()} learner learns from feedback only: it takes no guidance, so the gestures are off and it has no Teaching Model. Teach it with nod and shake.`;
  element("palette-note").hidden = view.uses_guidance;
  element("palette-note").textContent = view.uses_guidance ? "" : noGuidance;
  element("beliefs-note").hidden = view.uses_guidance;
  element("beliefs-note").textContent = view.uses_guidance ? "" : noGuidance;
  const end = button("end-session");
  end.disabled = !teacher && !view.ended;
  end.textContent = view.ended ? "show the summary" : "end the session…";
  all("input, button", elementOf("pace-form", HTMLFormElement)).forEach((e) => { setDisabled(e, !teacher || view.ended); });
  const pace = view.pace;
  if (!state.paceDirty) {
    all("input[name=pace]").forEach((r) => {
      if (r instanceof HTMLInputElement) r.checked = r.value === pace.pace;
    });
    input("guidance-window").value = String(pace.guidance_window);
    input("feedback-window").value = String(pace.feedback_window);
  }
}

/**
 * @param {HTMLElement} control  A button or an input.
 * @param {boolean} disabled
 */
function setDisabled(control, disabled) {
  if (control instanceof HTMLButtonElement || control instanceof HTMLInputElement) control.disabled = disabled;
}

/**
 * The timed pace's window, counted down.
 * @param {View} view
 */
function drawCountdown(view) {
  clearInterval(state.countdownTimer);
  const countdown = element("countdown");
  if (view.deadline_in !== null && view.deadline_in !== undefined) {
    const end = Date.now() + view.deadline_in * 1000;
    const tick = () => {
      const left = Math.max(0, (end - Date.now()) / 1000);
      countdown.textContent = `${view.phase === "guidance" ? "acting" : "no feedback counted"} in ${left.toFixed(1)} s`;
    };
    tick();
    state.countdownTimer = window.setInterval(tick, 100);
  } else {
    countdown.textContent = "";
  }
}

/**
 * One Teaching-Model cell: blue above the starting value (nodded), red below (shaken),
 * white at it.
 * @param {number} v
 * @param {number} initial
 * @param {string} name  The action's name.
 */
function heatCell(v, initial, name) {
  const d = Math.max(-1, Math.min(1, (v - initial) / (v >= initial ? 1 - initial : 1 + initial)));
  const colour = d >= 0 ? `rgba(40,90,220,${d.toFixed(3)})` : `rgba(220,50,40,${(-d).toFixed(3)})`;
  const mark = v > initial + 1e-9 ? "+" : v < initial - 1e-9 ? "−" : "";
  const words = mark === "+" ? "raised by nods" : mark === "−" ? "lowered by shakes" : "unchanged";
  return html`<td style="background:${colour}" class="${d > 0.55 || d < -0.55 ? "strong" : ""}" title="${name}: ${v.toFixed(2)}" aria-label="${name}: ${v.toFixed(2)}, ${words}">${mark}</td>`;
}

/**
 * The Teaching Model, a row per gesture; the mode's page module labels each row's gesture.
 * @param {View} view
 */
function drawHeatmap(view) {
  const { values, initial, meanings } = view.teaching;
  const names = view.action_names;
  // Short labels that still tell every action apart (a long name is clipped exactly where
  // actions differ); the full name is the header's tooltip and accessible name.
  const labels = shortLabels(names);
  const head = html`<tr><th scope="col">gesture</th>${names.map((n, a) => html`<th scope="col" class="action-name" title="${n}" aria-label="${n}">${labels[a]}</th>`)}<th scope="col">believed meaning</th></tr>`;
  const rows = values.map((row, g) => {
    const m = meanings[g];
    return html`<tr data-gesture="${g}"><th scope="row" aria-label="gesture ${g + 1}">${g + 1}</th>${
      row.map((v, a) => heatCell(v, initial, names[a]))}<td class="meaning" data-gesture="${g}" data-action="${m}">${
      m >= 0 ? names[m] : html`<span class="unknown">not yet known</span>`}</td></tr>`;
  });
  setMarkup(element("heatmap"), html`${head}${rows}`);
}

/** @param {View} view */
function drawChart(view) {
  const canvas = elementOf("chart", HTMLCanvasElement);
  const ctx = canvas.getContext("2d");
  if (!ctx) return;
  const { guidance, negative_feedback: negative } = view.history;
  const W = canvas.width, H = canvas.height, left = 40, bottom = 24, top = 10, right = 10;
  ctx.clearRect(0, 0, W, H);
  const n = Math.max(guidance.length, 1);
  const peak = Math.max(5, ...guidance, ...negative);
  ctx.strokeStyle = "#999";
  ctx.fillStyle = "#444";
  ctx.font = "11px sans-serif";
  ctx.beginPath();
  ctx.moveTo(left, top); ctx.lineTo(left, H - bottom); ctx.lineTo(W - right, H - bottom);
  ctx.stroke();
  ctx.fillText(String(peak), 4, top + 8);
  ctx.fillText("0", 28, H - bottom);
  ctx.fillText(`step ${n}`, W - right - 50, H - 6);
  /**
   * @param {number[]} series
   * @param {string} colour
   */
  const line = (series, colour) => {
    ctx.strokeStyle = colour;
    ctx.lineWidth = 2;
    ctx.beginPath();
    series.forEach((v, i) => {
      const x = left + ((i + 1) / n) * (W - left - right);
      const y = H - bottom - (v / peak) * (H - top - bottom);
      if (i === 0) ctx.moveTo(left, H - bottom);
      ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.lineWidth = 1;
  };
  line(guidance, "#285adc");
  line(negative, "#dc3228");
  element("chart-text").textContent = guidance.length
    ? `After ${guidance.length} steps: ${guidance[guidance.length - 1]} with guidance, ${negative[negative.length - 1]} with negative feedback.`
    : "No steps yet.";
}

wireControls();
connect(receive, disconnected);
