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

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/ws`);
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    document.body.dataset.role = "disconnected";
    say("Connection to the server lost. Every acknowledged event is saved; restart `svfb teach` and reload to resume.", "error");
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
    consoleState.role = message.role;
    document.body.dataset.role = message.role;
    if (message.message) say(message.message, "warning");
  } else if (message.type === "view") {
    consoleState.view = message;
    draw(message);
    if (consoleState.awaitingView && consoleState.pending.size === 0) consoleState.awaitingView = false;
    if (consoleState.pending.size === 0 && !consoleState.awaitingView) document.body.dataset.busy = "false";
  } else if (message.type === "ack") {
    consoleState.pending.delete(message.id);
    consoleState.awaitingView = true;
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

document.addEventListener("keydown", (event) => {
  if (event.target instanceof HTMLInputElement || event.ctrlKey || event.metaKey || event.altKey) return;
  const view = consoleState.view;
  if (!view) return;
  const key = event.key.toLowerCase();
  if (key === "y") feedback(1);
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

// --- drawing ------------------------------------------------------------------------

let builtFor = null;  // the session the static parts were built for

function build(view) {
  const objects = $("objects");
  objects.replaceChildren();
  view.objects.forEach((o) => {
    const button = document.createElement("button");
    button.className = "object";
    button.dataset.object = o.index;
    button.title = o.label;
    button.innerHTML = `<svg viewBox="0 0 40 40" width="28" height="28">${objectShape(o, 20, 20, 0.6)}</svg><span>${o.label}</span>`;
    button.onclick = () => placeObject(o.index);
    objects.append(button);
  });
  const random = document.createElement("button");
  random.id = "random-object";
  random.innerHTML = "random <kbd>r</kbd>";
  random.onclick = () => placeObject("random");
  objects.append(random);

  const palette = $("palette");
  palette.replaceChildren();
  for (let g = 0; g < view.gestures; g++) {
    const button = document.createElement("button");
    button.className = "gesture";
    button.dataset.gesture = g;
    button.innerHTML = `<span class="symbol">${SYMBOLS[g]}</span><kbd>${GESTURE_KEYS[g]}</kbd>`;
    button.onclick = () => guide(g);
    palette.append(button);
  }

  const zones = $("zones");
  zones.innerHTML = ["z3", "z2", "z1"].map((z) =>
    `<rect x="${ZONE_X[z] - 90}" y="150" width="180" height="130" rx="10" class="zone"></rect>` +
    `<text x="${ZONE_X[z]}" y="272" class="zone-label">${z}${z === "z3" ? " (robot's left)" : z === "z1" ? " (robot's right)" : ""}</text>`
  ).join("") + `<text x="300" y="24" class="robot-label">robot</text>`;
  builtFor = view.session;
}

function objectShape(o, x, y, scale = 1) {
  const r = (o.size === "Large" ? 30 : 18) * scale;
  const colour = COLOURS[o.colour] || "#888";
  const fill = o.type === "Pattern" ? "url(#stripes)" : colour;
  return `<circle cx="${x}" cy="${y}" r="${r}" fill="${fill}" style="color:${colour}" stroke="${colour}" stroke-width="3"></circle>`;
}

function draw(view) {
  if (builtFor !== view.session) build(view);
  $("session-info").textContent =
    `session ${view.session} · ${view.learner.toUpperCase()} · ${view.condition} condition · ` +
    `${view.picture ? "with" : "without"} TakePicture · ${consoleState.role === "teacher" ? "you teach" : "read-only view"}`;
  drawTable(view);
  drawTransparency(view);
  drawCounters(view);
  drawControls(view);
  drawHeatmap(view);
  drawChart(view);
  if (view.broken) say(view.broken, "error");
}

function drawTable(view) {
  const hands = $("hands");
  const layer = $("object-layer");
  const w = view.world;
  if (!w) {
    hands.innerHTML = handShape("L", "z3") + handShape("R", "z1");
    layer.innerHTML = "";
    return;
  }
  hands.innerHTML = handShape("L", w.left_hand) + handShape("R", w.right_hand);
  const o = w.object;
  let x, y;
  if (w.location === "lh") { x = ZONE_X[w.left_hand] - 22; y = 95; }
  else if (w.location === "rh") { x = ZONE_X[w.right_hand] + 22; y = 95; }
  else { x = ZONE_X[w.location === "unknown" ? "z2" : w.location]; y = 210; }
  layer.innerHTML = objectShape(o, x, y) +
    `<text x="${x}" y="${y - 38}" class="object-label">${o.size} ${o.colour} ${o.type === "Plain" ? "Plain (unicolour)" : "Pattern"}` +
    `${w.photographed ? "" : " · not yet photographed"}</text>`;
}

function handShape(label, zone) {
  const x = ZONE_X[zone] + (label === "L" ? -22 : 22);
  return `<g class="hand"><line x1="${x}" y1="40" x2="${x}" y2="70"></line>` +
    `<rect x="${x - 18}" y="60" width="36" height="26" rx="6"></rect>` +
    `<text x="${x}" y="79">${label}</text></g>`;
}

function known(value) {
  return value === "Unknown" || value === "unknown" || value === null
    ? `<span class="unknown">unknown</span>` : value;
}

function gestureLabel(g) {
  return g >= 0 ? `<span class="symbol">${SYMBOLS[g]}</span>` : `<span class="unknown">none</span>`;
}

function drawTransparency(view) {
  const p = view.perceived;
  $("p-lh").textContent = p ? p.left_hand : "–";
  $("p-rh").textContent = p ? p.right_hand : "–";
  $("p-location").innerHTML = p ? known(p.location) : "–";
  $("p-type").innerHTML = p ? known(p.type) : "–";
  $("p-colour").innerHTML = p ? (p.colour === null ? "<span class=unknown>not perceived</span>" : known(p.colour)) : "–";
  $("p-size").innerHTML = p ? (p.size === null ? "<span class=unknown>not perceived</span>" : known(p.size)) : "–";
  const perceived = $("perceived");
  perceived.dataset.state = p ? p.index : -1;
  perceived.textContent = p ? `#${p.index}` : "–";
  const recalled = $("recalled");
  const g = view.phase === "guidance" ? view.recalled : view.last ? view.last.recalled : -1;
  recalled.dataset.gesture = g === null ? -1 : g;
  recalled.innerHTML = gestureLabel(g === null ? -1 : g);
  const chosen = $("chosen");
  const action = $("robot-action");
  if (view.last) {
    chosen.dataset.action = view.last.action;
    chosen.textContent = view.last.action_name;
    action.dataset.action = view.phase === "feedback" ? view.last.action : -1;
    action.textContent = view.phase === "feedback"
      ? `The robot did: ${view.last.action_name}. Nod or shake?`
      : view.phase === "guidance" ? "The robot is about to act: guide it, or let it act."
      : "Place an object on z2.";
    $("reward").textContent = view.phase === "feedback" ? "(waiting)" :
      view.last.reward === 1 ? "+1 (nod)" : view.last.reward === -1 ? "−1 (shake)" : "none";
  } else {
    chosen.dataset.action = -1;
    chosen.textContent = "–";
    action.dataset.action = -1;
    action.textContent = view.phase === "object" ? "Place an object on z2 to start a trial." : "The robot is about to act.";
    $("reward").textContent = "–";
  }
  action.classList.toggle("acting", view.phase === "feedback");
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
  $("phase").textContent = { object: "place an object", guidance: "guidance", feedback: "feedback" }[view.phase];
}

let countdownTimer = null;

function drawControls(view) {
  const teacher = consoleState.role === "teacher";
  document.querySelectorAll("#objects button").forEach((b) => { b.disabled = !teacher || view.phase !== "object"; });
  document.querySelectorAll("#palette button").forEach((b) => {
    b.disabled = !teacher || view.phase !== "guidance" || !view.uses_guidance;
  });
  $("palette").title = view.uses_guidance ? "" : "the feedback-only learner takes no guidance";
  $("act-now").disabled = !teacher || view.phase !== "guidance";
  ["nod", "shake", "no-feedback"].forEach((id) => { $(id).disabled = !teacher || view.phase !== "feedback"; });
  const pace = view.pace;
  document.querySelectorAll("input[name=pace]").forEach((r) => { r.checked = r.value === pace.pace; });
  if (document.activeElement !== $("guidance-window")) $("guidance-window").value = pace.guidance_window;
  if (document.activeElement !== $("feedback-window")) $("feedback-window").value = pace.feedback_window;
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
  let html = "<tr><th>gesture</th>" + names.map((n) => `<th class="action-name" title="${n}">${n}</th>`).join("") +
    "<th>believed meaning</th></tr>";
  values.forEach((row, g) => {
    html += `<tr data-gesture="${g}"><th>${gestureLabel(g)}</th>`;
    row.forEach((v, a) => {
      // Blue above the starting value (nodded), red below (shaken), white at it.
      const d = Math.max(-1, Math.min(1, (v - initial) / (v >= initial ? 1 - initial : 1 + initial)));
      const colour = d >= 0 ? `rgba(40,90,220,${d.toFixed(3)})` : `rgba(220,50,40,${(-d).toFixed(3)})`;
      html += `<td style="background:${colour}" title="${names[a]}: ${v.toFixed(2)}"></td>`;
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
}

connect();
