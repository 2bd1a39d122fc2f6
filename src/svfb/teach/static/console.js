// The teaching console's page: draws the server's view, sends the teacher's signals.
// It keeps no state of its own beyond the last view: the server (and its store) is the truth.
"use strict";

// Gesture symbols and their keys. The teacher sees only symbols; what each means is
// up to the teacher, and the robot learns it from the feedback.
const SYMBOLS = ["▲", "▼", "◀", "▶", "●", "■", "◆", "★", "✚", "✖", "♥", "☾",
                 "△", "▽", "◁", "▷", "○", "□", "◇", "☆", "♣", "♠", "♪", "☀"];
const GESTURE_KEYS = "1234567890qwetuiopasdfgh";  // not y, n, r: nod, shake, random object
const COLOURS = { Red: "#d33", Green: "#2a2", Blue: "#36d" };
const ZONE_X = { z3: 100, z2: 300, z1: 500 };  // robot's left to right

const consoleState = { view: null, role: null, nextId: 1, pending: new Set(), awaitingView: false };
window.svfbConsole = consoleState;

const $ = (id) => document.getElementById(id);

function say(text, kind = "info") {
  const box = $("message");
  box.textContent = text || "";
  box.className = text ? kind : "";
}

// --- the connection -----------------------------------------------------------------

let socket = null;
let retryDelay = 500;

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const was = consoleState.lastRole ? `?was=${consoleState.lastRole}` : "";
  socket = new WebSocket(`${scheme}://${location.host}/ws${was}`);
  socket.onopen = () => { retryDelay = 500; };
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    // The server may be restarting: try again by itself, a little slower each time. A
    // viewer waits a little longer, so that the teaching tab gets its role back.
    if (consoleState.role) consoleState.lastRole = consoleState.role;
    const wasTeacher = consoleState.lastRole === "teacher";
    consoleState.role = null;
    consoleState.pending.clear();
    document.body.dataset.role = "disconnected";
    say("Connection to the server lost; reconnecting… Every acknowledged event is saved.", "error");
    setTimeout(connect, retryDelay + (wasTeacher ? 0 : 300));
    retryDelay = Math.min(retryDelay * 2, 5000);
  };
}

function send(message) {
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    say("Not connected to the server.", "error");
    return;
  }
  if (consoleState.role !== "teacher") {
    say("This tab is a read-only view: the session is being taught in another tab.", "error");
    return;
  }
  const id = consoleState.nextId++;
  consoleState.pending.add(id);
  document.body.dataset.busy = "true";
  $("saved").textContent = "saving…";
  socket.send(JSON.stringify({ ...message, id }));
}

function receive(message) {
  if (message.type === "welcome") {
    const reconnected = document.body.dataset.role === "disconnected";
    consoleState.role = message.role;
    document.body.dataset.role = message.role;
    if (message.message) say(message.message, message.role === "viewer" ? "warning" : "info");
    else say(reconnected ? "Reconnected." : "");
    if (consoleState.view) draw(consoleState.view);
  } else if (message.type === "view") {
    const first = consoleState.view === null;
    consoleState.view = message;
    if (first && !message.ended) firstRun();
    draw(message);
    if (consoleState.awaitingView && consoleState.pending.size === 0) consoleState.awaitingView = false;
    if (consoleState.pending.size === 0 && !consoleState.awaitingView) document.body.dataset.busy = "false";
  } else if (message.type === "ack") {
    consoleState.pending.delete(message.id);
    consoleState.awaitingView = true;
    if (message.kind === "pace") paceDirty = false;
    $("saved").textContent = `saved ✓ (event ${message.seq})`;
  } else if (message.type === "error") {
    if (message.id !== undefined) consoleState.pending.delete(message.id);
    if (consoleState.pending.size === 0) document.body.dataset.busy = "false";
    $("saved").textContent = "";
    say(message.message, "error");
  }
}

// --- the teacher's signals ----------------------------------------------------------

function placeObject(choice) { say(""); send({ type: "place", object: choice }); }
function guide(gesture) { say(""); send({ type: "guide", gesture }); }
function actWithoutGuidance() { say(""); send({ type: "act" }); }
function feedback(value) { say(""); send({ type: "feedback", value }); }

function undo() { say(""); send({ type: "undo" }); }

function typing(target) {
  // Keys go to the console unless the teacher is typing: a radio or a button keeps them.
  return (target instanceof HTMLInputElement && target.type !== "radio" && target.type !== "checkbox")
    || target instanceof HTMLSelectElement || target instanceof HTMLTextAreaElement;
}

document.addEventListener("keydown", (event) => {
  if (typing(event.target) || event.ctrlKey || event.metaKey || event.altKey) return;
  if (document.querySelector("dialog[open]")) return;
  const view = consoleState.view;
  if (!view) return;
  const key = event.key.toLowerCase();
  if (key === "?") $("keys").showModal();
  else if (key === "z") undo();
  else if (key === "y") feedback(1);
  else if (key === "n") feedback(-1);
  else if (key === ".") feedback(null);
  else if (key === " ") actWithoutGuidance();
  else if (key === "r") placeObject("random");
  else {
    const gesture = GESTURE_KEYS.indexOf(key);
    if (gesture >= 0 && gesture < view.gestures) guide(gesture);
    else return;
  }
  event.preventDefault();
});

$("act-now").onclick = actWithoutGuidance;
$("nod").onclick = () => feedback(1);
$("shake").onclick = () => feedback(-1);
$("no-feedback").onclick = () => feedback(null);
$("undo").onclick = undo;
let paceDirty = false;  // an unapplied choice in the pace form survives the next view
$("pace-form").addEventListener("input", () => { paceDirty = true; });
$("pace-form").addEventListener("change", (event) => {
  paceDirty = true;
  if (event.target.type === "radio") event.target.blur();  // the shortcuts keep working
});
$("pace-form").onsubmit = (event) => {
  event.preventDefault();
  const chosen = document.querySelector("input[name=pace]:checked");
  send({
    type: "pace",
    pace: chosen ? chosen.value : "teacher",
    guidance_window: parseFloat($("guidance-window").value),
    feedback_window: parseFloat($("feedback-window").value),
  });
};

const GUIDE_SEEN = "svfb-console-guide-seen";
$("open-guide").onclick = () => $("guide").showModal();
$("close-guide").onclick = () => { $("guide").close(); };
$("guide").addEventListener("close", () => { try { localStorage.setItem(GUIDE_SEEN, "1"); } catch (e) { /* private mode */ } });
$("open-keys").onclick = () => $("keys").showModal();
$("close-keys").onclick = () => $("keys").close();
$("end-session").onclick = () => {
  if (consoleState.view && consoleState.view.ended) $("summary").showModal();
  else $("end-dialog").showModal();
};
$("close-summary").onclick = () => $("summary").close();
$("cancel-end").onclick = () => $("end-dialog").close();
$("confirm-end").onclick = () => { $("end-dialog").close(); send({ type: "end" }); };
$("new-session-form").onsubmit = (event) => {
  event.preventDefault();
  send({ type: "new_session", learner: $("new-learner").value, condition: $("new-condition").value });
};

function firstRun() {
  let seen = null;
  try { seen = localStorage.getItem(GUIDE_SEEN); } catch (e) { seen = null; }
  if (!seen) $("guide").showModal();
}

// --- drawing ------------------------------------------------------------------------

let builtFor = null;  // the session the static parts were built for

function isSorting(view) { return view.task.kind === "sorting"; }

function build(view) {
  const sorting = isSorting(view);
  const objects = $("objects");
  objects.replaceChildren();
  if (sorting) {
    view.objects.forEach((o) => {
      const button = document.createElement("button");
      button.className = "object";
      button.dataset.object = o.index;
      button.title = o.label;
      button.innerHTML = `<svg viewBox="0 0 40 40" width="28" height="28">${objectShape(o, 20, 20, 0.6)}</svg><span>${o.label}</span>`;
      button.onclick = () => placeObject(o.index);
      objects.append(button);
    });
  } else {
    // The task's named starts; a task with many starts offers only the draw.
    view.starts.forEach((start) => {
      const button = document.createElement("button");
      button.className = "start";
      button.dataset.object = start.index;
      button.textContent = start.name;
      button.onclick = () => placeObject(start.index);
      objects.append(button);
    });
  }
  const random = document.createElement("button");
  random.id = "random-object";
  random.innerHTML = sorting ? "random <kbd>r</kbd>" : "let the task draw a start <kbd>r</kbd>";
  random.onclick = () => placeObject("random");
  objects.append(random);

  // The words of the page follow the task: the sorting task keeps its table's.
  $("start-title").textContent = sorting ? "Place an object on z2" : "Start a trial";
  $("progress-title").textContent = sorting ? "Progress per object" : "Progress per start";
  $("scene-title").innerHTML = sorting ? "The table <small>(seen from behind the robot)</small>"
    : `The world <small>(${escapeText(view.task.name)})</small>`;
  $("table").style.display = sorting ? "" : "none";
  $("task-frame").hidden = sorting;
  $("p-task-fields").hidden = sorting;
  document.querySelectorAll(".sorting-field").forEach((e) => { e.hidden = !sorting; });
  $("guide-sorting").hidden = !sorting;
  $("guide-other").hidden = sorting;
  $("guide-other").innerHTML = `<strong>The task.</strong> ${escapeText(view.task.help)}`;
  if (!sorting) {
    $("guide-start").innerHTML = "<strong>Start</strong> a trial: pick one of the task's starts, or <kbd>r</kbd> to let the task draw one.";
    $("guide-end").textContent = "When the robot reaches the goal from every start on its own, end the session to see its Table I.";
    $("key-r").textContent = "start a trial the task draws";
  }
  $("new-condition-label").hidden = !sorting;
  $("learned").textContent = sorting
    ? "The robot has learned: it sorted all six objects on its own, every action right."
    : "The robot has learned: it reached the goal from every start on its own, every action right.";

  const palette = $("palette");
  palette.replaceChildren();
  for (let g = 0; g < view.gestures; g++) {
    const button = document.createElement("button");
    button.className = "gesture";
    button.dataset.gesture = g;
    button.innerHTML = `<span class="symbol" aria-hidden="true">${SYMBOLS[g]}</span><kbd aria-hidden="true">${GESTURE_KEYS[g]}</kbd>`;
    button.setAttribute("aria-label", `gesture ${g + 1} (${SYMBOLS[g]}), key ${GESTURE_KEYS[g]}`);
    button.title = `gesture ${g + 1}, key ${GESTURE_KEYS[g]}`;
    button.onclick = () => guide(g);
    palette.append(button);
  }

  const zones = $("zones");
  zones.innerHTML = ["z3", "z2", "z1"].map((z) =>
    `<rect x="${ZONE_X[z] - 90}" y="150" width="180" height="130" rx="10" class="zone"></rect>` +
    `<text x="${ZONE_X[z]}" y="272" class="zone-label">${z}${z === "z3" ? " (robot's left)" : z === "z1" ? " (robot's right)" : ""}</text>`
  ).join("") + `<text x="300" y="24" class="robot-label">robot</text>`;
  $("hands").innerHTML = handShape("L") + handShape("R");
  builtFor = view.session;
}

function escapeText(text) {
  const span = document.createElement("span");
  span.textContent = String(text);
  return span.innerHTML;
}

function objectShape(o, x, y, scale = 1) {
  const r = (o.size === "Large" ? 30 : 18) * scale;
  const colour = COLOURS[o.colour] || "#888";
  const fill = o.type === "Pattern" ? "url(#stripes)" : colour;
  return `<circle cx="${x}" cy="${y}" r="${r}" fill="${fill}" style="color:${colour}" stroke="${colour}" stroke-width="3"></circle>`;
}

function draw(view) {
  if (builtFor !== view.session) build(view);
  const task = view.task.spec ? view.task.name
    : `${view.condition} condition · ${view.picture ? "with" : "without"} TakePicture`;
  $("session-info").textContent =
    `session ${view.session} · ${view.learner.toUpperCase()} · ${task} · ` +
    `${consoleState.role === "teacher" ? "you teach" : "read-only view"}`;
  if (isSorting(view)) drawTable(view);
  else drawFrame(view);
  drawTransparency(view);
  drawCounters(view);
  drawControls(view);
  drawHeatmap(view);
  drawChart(view);
  drawProgress(view);
  drawEnd(view);
  if (window.strokePad) window.strokePad.draw(view);  // drawn guidance (issue 11): stroke_pad.js
  document.body.dataset.phase = view.phase;
  if (view.broken) say(view.broken, "error");
}

function drawProgress(view) {
  $("progress").innerHTML = view.progress.map((p) =>
    `<li data-object="${p.object}" data-alone="${p.alone}">${p.alone ? "✓" : "·"} ${p.label}: ` +
    `${p.sorted} of ${p.trials} trial${p.trials === 1 ? "" : "s"} ${isSorting(view) ? "sorted" : "reached the goal"}${p.alone ? ", last one on its own" : ""}</li>`
  ).join("");
  const learned = $("learned");
  const was = !learned.hidden;
  learned.hidden = !view.learned;
  if (view.learned && !was) learned.classList.add("celebrate");
}

function drawEnd(view) {
  const dialog = $("summary");
  if (!view.ended) {
    if (dialog.open) dialog.close();
    return;
  }
  const rows = view.summary.rows;
  const sorting = isSorting(view);
  $("summary-title").textContent = `Session ${view.session} summary: Table I (${view.learner}, ` +
    `${sorting && !view.task.spec ? `${view.condition} condition` : view.task.name})`;
  $("summary-trials").textContent = `${view.summary.trials_text}, ${view.counters.steps} steps.`;
  // The paper's column only where the paper has one (the sorting task, a learner it tested).
  const paper = rows.some((r) => r.paper !== null);
  $("summary-table").innerHTML =
    `<tr><th scope="col"></th><th scope="col">this session</th>${paper ? `<th scope="col">paper (mean of 4)</th>` : ""}</tr>` +
    rows.map((r) => `<tr data-key="${r.key}"><th scope="row">${r.label}</th><td>${r.session}</td>${paper ? `<td>${r.paper === null ? "—" : r.paper}</td>` : ""}</tr>`).join("");
  $("new-learner").value = view.learner === "fb" ? "fb" : "svfb";
  $("new-condition").value = view.condition;
  $("new-session").disabled = consoleState.role !== "teacher";
  if (!dialog.open && summaryShownFor !== view.session) dialog.showModal();
  summaryShownFor = view.session;
}

let summaryShownFor = null;  // the summary opens by itself once; the button reopens it

function drawFrame(view) {
  // Any task but sorting: its own picture (an image, its text render) or the generic panel.
  const box = $("task-frame");
  const f = view.frame;
  if (!f) {
    box.innerHTML = `<p class="state-name">No trial under way.</p><p>Start one: pick a start, or let the task draw one.</p>`;
    $("table-text").textContent = "No trial under way.";
    return;
  }
  const state = view.world.name;
  const last = view.phase === "feedback" ? view.last : null;
  if (f.kind === "image") {
    box.innerHTML = `<img alt="" src="${f.src}">`;
  } else if (f.kind === "text") {
    box.innerHTML = `<pre class="ansi">${f.html}</pre>`;  // escaped by the server
  } else {
    const names = f.actions || view.action_names;
    const outcome = view.last ? view.last.outcome : null;
    box.innerHTML = `<p class="state-name">state: ${escapeText(f.state)}</p>` +
      `<p>actions:</p><ul class="actions">` +
      names.map((n, a) => `<li data-last="${last !== null && last.action === a}">${escapeText(n)}</li>`).join("") + `</ul>` +
      (view.last ? `<p>last outcome: <strong>${escapeText(outcome)}</strong> · the task's reward: <strong>${view.last.task_reward}</strong></p>` : "") +
      // A picture that failed mid-session: this panel stands in for it, and says so.
      (f.note ? `<p class="note" id="frame-note">${escapeText(f.note)}</p>` : "");
  }
  const did = last ? ` The robot did ${last.action_name}.` : "";
  $("table-text").textContent = `The world is in state ${state}.${did}`;
}

function handX(label, zone) { return ZONE_X[zone] + (label === "L" ? -22 : 22); }

function drawTable(view) {
  const layer = $("object-layer");
  const w = view.world;
  const left = w ? w.left_hand : "z2", right = w ? w.right_hand : "z1";
  // Hands move by a CSS transition: the teacher sees the action happen.
  $("hand-L").style.transform = `translate(${handX("L", left)}px, 0px)`;
  $("hand-R").style.transform = `translate(${handX("R", right)}px, 0px)`;
  if (!w) {
    layer.innerHTML = "";
    $("table-text").textContent = `No object on the table; the left hand is over ${left}, the right hand over ${right}.`;
    return;
  }
  const o = w.object;
  let x, y;
  if (w.location === "lh") { x = handX("L", w.left_hand); y = 110; }
  else if (w.location === "rh") { x = handX("R", w.right_hand); y = 110; }
  else { x = ZONE_X[w.location === "unknown" ? "z2" : w.location]; y = 210; }
  let group = $("object");
  if (!group || group.dataset.object !== String(o.index) || group.dataset.trial !== String(view.counters.trial)) {
    layer.innerHTML = `<g id="object" data-object="${o.index}" data-trial="${view.counters.trial}">${objectShape(o, 0, 0)}` +
      `<text x="0" y="-38" class="object-label"></text></g>`;
    group = $("object");
  }
  group.style.transform = `translate(${x}px, ${y}px)`;
  const kind = o.type === "Plain" ? "Plain (unicolour)" : "Pattern (striped)";
  group.querySelector("text").textContent = `${o.size} ${o.colour} ${kind}${w.photographed ? "" : " · not yet photographed"}`;
  const where = { lh: "in the left hand", rh: "in the right hand", unknown: "on z2" }[w.location] || `on ${w.location}`;
  $("table-text").textContent = `The ${o.size} ${o.colour} ${kind} object is ${where}` +
    `${w.photographed ? "" : " (not yet photographed)"}; the left hand is over ${w.left_hand}, the right hand over ${w.right_hand}.`;
}

function handShape(label) {
  return `<g class="hand" id="hand-${label}" style="transform: translate(${handX(label, label === "L" ? "z2" : "z1")}px, 0px)">` +
    `<line x1="0" y1="40" x2="0" y2="70"></line>` +
    `<rect x="-18" y="60" width="36" height="26" rx="6"></rect>` +
    `<text x="0" y="79">${label}</text></g>`;
}

function known(value) {
  return value === "Unknown" || value === "unknown" || value === null
    ? `<span class="unknown">unknown</span>` : value;
}

function gestureLabel(g) {
  return g >= 0
    ? `<span class="symbol" aria-hidden="true">${SYMBOLS[g]}</span><span class="visually-hidden">gesture ${g + 1}</span>`
    : `<span class="unknown">none</span>`;
}

function drawTransparency(view) {
  const p = view.perceived;
  $("p-task-fields").innerHTML = p && p.fields
    ? p.fields.map(([k, v]) => `<dt>${escapeText(k)}</dt><dd>${escapeText(v)}</dd>`).join("") : "";
  if (!isSorting(view)) {
    drawRobot(view);
    return;
  }
  $("p-lh").textContent = p ? p.left_hand : "–";
  $("p-rh").textContent = p ? p.right_hand : "–";
  $("p-location").innerHTML = p ? known(p.location) : "–";
  $("p-type").innerHTML = p ? known(p.type) : "–";
  $("p-colour").innerHTML = p ? (p.colour === null ? "<span class=unknown>not perceived</span>" : known(p.colour)) : "–";
  $("p-size").innerHTML = p ? (p.size === null ? "<span class=unknown>not perceived</span>" : known(p.size)) : "–";
  drawRobot(view);
}

function drawRobot(view) {
  const p = view.perceived;
  const sorting = isSorting(view);
  const perceived = $("perceived");
  perceived.dataset.state = p ? p.index : -1;
  perceived.textContent = p ? `#${p.index}` : "–";
  const recalled = $("recalled");
  const g = view.phase === "guidance" ? view.recalled : view.last ? view.last.recalled : -1;
  recalled.dataset.gesture = g === null ? -1 : g;
  recalled.innerHTML = gestureLabel(g === null ? -1 : g);
  const chosen = $("chosen");
  const action = $("robot-action");
  // The last step belongs to this trial (or to the one just ended, before the next starts).
  const ofThisTrial = view.last && view.last.trial === view.counters.trial - 1;
  if (view.last && ofThisTrial) {
    chosen.dataset.action = view.last.action;
    chosen.textContent = view.last.action_name;
    action.dataset.action = view.phase === "feedback" ? view.last.action : -1;
    const shown = sorting ? "the table shows the result" : "the world shows the result";
    const did = view.last.changed
      ? `The robot did ${view.last.action_name}: ${shown}.`
      : `The robot did ${view.last.action_name}: nothing changed (it could not do that here).`;
    action.textContent = view.phase === "feedback" ? `${did} Nod or shake?`
      : view.phase === "guidance" ? "The robot is about to act: guide it, or let it act."
      : view.phase === "ended" ? "This session has ended."
      : sorting ? "Place an object on z2." : "Start a trial.";
    $("reward").textContent = view.phase === "feedback" ? "(waiting)" :
      view.last.reward === 1 ? "+1 (nod)" : view.last.reward === -1 ? "−1 (shake)" : "none";
  } else {
    chosen.dataset.action = -1;
    chosen.textContent = "–";
    action.dataset.action = -1;
    action.textContent = view.phase === "object"
      ? (sorting ? "Place an object on z2 to start a trial." : "Start a trial.")
      : view.phase === "ended" ? "This session has ended."
      : "The robot is about to act: guide it, or let it act.";
    $("reward").textContent = "–";
  }
  const acting = view.phase === "feedback";
  action.classList.toggle("acting", acting && view.last && view.last.changed);
  action.classList.toggle("noop", acting && view.last && !view.last.changed);
  $("outcome").textContent = view.last_outcome ? `Last trial: ${view.last_outcome}.` : "";
  $("outcome").dataset.outcome = view.last_outcome || "";
}

function drawCounters(view) {
  const c = view.counters;
  $("c-trial").textContent = c.trial;
  $("c-steps").textContent = c.steps;
  $("c-feedback").textContent = c.feedback;
  $("c-negative").textContent = c.negative_feedback;
  $("c-guidance").textContent = c.guidance;
  $("phase").dataset.phase = view.phase;
  $("phase").textContent = { object: isSorting(view) ? "place an object" : "start a trial", guidance: "guidance", feedback: "feedback", ended: "ended" }[view.phase];
}

let countdownTimer = null;

function drawControls(view) {
  const teacher = consoleState.role === "teacher";
  document.querySelectorAll("#objects button").forEach((b) => { b.disabled = !teacher || view.phase !== "object"; });
  document.querySelectorAll("#palette button").forEach((b) => {
    b.disabled = !teacher || view.phase !== "guidance" || !view.uses_guidance;
  });
  const noGuidance = `The ${view.learner.toUpperCase()} learner learns from feedback only: it takes no guidance, so the gestures are off and it has no Teaching Model. Teach it with nod and shake.`;
  $("palette-note").hidden = view.uses_guidance;
  $("palette-note").textContent = view.uses_guidance ? "" : noGuidance;
  $("beliefs-note").hidden = view.uses_guidance;
  $("beliefs-note").textContent = view.uses_guidance ? "" : noGuidance;
  $("act-now").disabled = !teacher || view.phase !== "guidance";
  ["nod", "shake", "no-feedback"].forEach((id) => { $(id).disabled = !teacher || view.phase !== "feedback"; });
  $("undo").disabled = !teacher || !view.undoable;
  $("undo").title = view.undoable === "act" ? "take back the gesture and the act it caused" : view.undoable ? "take back the last feedback" : "nothing to undo";
  $("end-session").disabled = !teacher && !view.ended;
  $("end-session").textContent = view.ended ? "show the summary" : "end the session…";
  $("pace-form").querySelectorAll("input, button").forEach((e) => { e.disabled = !teacher || view.ended; });
  const pace = view.pace;
  if (!paceDirty) {
    document.querySelectorAll("input[name=pace]").forEach((r) => { r.checked = r.value === pace.pace; });
    $("guidance-window").value = pace.guidance_window;
    $("feedback-window").value = pace.feedback_window;
  }
  clearInterval(countdownTimer);
  if (view.deadline_in !== null && view.deadline_in !== undefined) {
    const end = Date.now() + view.deadline_in * 1000;
    const tick = () => {
      const left = Math.max(0, (end - Date.now()) / 1000);
      $("countdown").textContent = `${view.phase === "guidance" ? "acting" : "no feedback counted"} in ${left.toFixed(1)} s`;
    };
    tick();
    countdownTimer = setInterval(tick, 100);
  } else {
    $("countdown").textContent = "";
  }
}

function drawHeatmap(view) {
  const { values, initial, meanings } = view.teaching;
  const names = view.action_names;
  let html = "<tr><th scope=\"col\">gesture</th>" + names.map((n) => `<th scope="col" class="action-name" title="${n}">${n}</th>`).join("") +
    "<th scope=\"col\">believed meaning</th></tr>";
  values.forEach((row, g) => {
    html += `<tr data-gesture="${g}"><th scope="row" aria-label="gesture ${g + 1} (${SYMBOLS[g]})">${gestureLabel(g)}</th>`;
    row.forEach((v, a) => {
      // Blue above the starting value (nodded), red below (shaken), white at it.
      const d = Math.max(-1, Math.min(1, (v - initial) / (v >= initial ? 1 - initial : 1 + initial)));
      const colour = d >= 0 ? `rgba(40,90,220,${d.toFixed(3)})` : `rgba(220,50,40,${(-d).toFixed(3)})`;
      const mark = v > initial + 1e-9 ? "+" : v < initial - 1e-9 ? "−" : "";
      const words = mark === "+" ? "raised by nods" : mark === "−" ? "lowered by shakes" : "unchanged";
      html += `<td style="background:${colour}" class="${d > 0.55 || d < -0.55 ? "strong" : ""}" title="${names[a]}: ${v.toFixed(2)}" aria-label="${names[a]}: ${v.toFixed(2)}, ${words}">${mark}</td>`;
    });
    const m = meanings[g];
    html += `<td class="meaning" data-gesture="${g}" data-action="${m}">${m >= 0 ? names[m] : "<span class=unknown>not yet known</span>"}</td></tr>`;
  });
  $("heatmap").innerHTML = html;
}

function drawChart(view) {
  const canvas = $("chart");
  const ctx = canvas.getContext("2d");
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
  $("chart-text").textContent = guidance.length
    ? `After ${guidance.length} steps: ${guidance[guidance.length - 1]} with guidance, ${negative[negative.length - 1]} with negative feedback.`
    : "No steps yet.";
}

connect();
