// The drawing pad of a stroke session (svfb teach --signals strokes).
// One stroke is pointerdown..pointerup of one pointer (mouse, touch or pen), its points
// in pad units (0..300, y down) with their times in seconds since the stroke began.
// The page shows how the robot read it; the Teaching-Model panel shows the robot's
// gestures as thumbnails. Without a pointer, the palette's keys draw built-in shapes.
"use strict";

(() => {
  const PAD = 300;
  const MIN_STEP = 1.0;  // pad units between kept points: sub-pixel jitter adds nothing
  const MAX_POINTS = 10000;  // the server's limit
  const pad = { active: null, points: [], times: [], start: 0, builtFor: null };
  const $ = (id) => document.getElementById(id);

  function svgPath(points) {
    return points.map((p) => `${p[0].toFixed(1)},${p[1].toFixed(1)}`).join(" ");
  }

  // A thumbnail of a path, fitted into a size x size box; a dot marks where it starts,
  // since the direction of drawing is part of a gesture.
  function thumbnail(points, size, label, flipY) {
    const xs = points.map((p) => p[0]), ys = points.map((p) => (flipY ? -p[1] : p[1]));
    const minX = Math.min(...xs), minY = Math.min(...ys);
    const span = Math.max(Math.max(...xs) - minX, Math.max(...ys) - minY, 1e-9);
    const margin = size * 0.12, scale = (size - 2 * margin) / span;
    const fitted = xs.map((x, i) => [margin + (x - minX) * scale, margin + (ys[i] - minY) * scale]);
    const role = label ? `role="img" aria-label="${label}"` : `aria-hidden="true"`;
    return `<svg class="stroke-thumb" viewBox="0 0 ${size} ${size}" width="${size}" height="${size}" ${role}>` +
      `<polyline points="${svgPath(fitted)}"></polyline>` +
      `<circle cx="${fitted[0][0].toFixed(1)}" cy="${fitted[0][1].toFixed(1)}" r="${(size / 16).toFixed(1)}"></circle></svg>`;
  }

  // Gesture thumbnails come from the grounding's normalised paths (y as drawn, down).
  const gestureThumb = (g, size, label) => thumbnail(g.thumbnail, size, label, false);

  function build(view) {
    $("stroke-pad-panel").innerHTML =
      `<p id="pad-label">Draw one stroke for the robot before it acts: mouse, finger or pen.</p>` +
      `<svg id="stroke-pad" viewBox="0 0 ${PAD} ${PAD}" role="img" aria-labelledby="pad-label pad-keyboard">` +
      `<rect width="${PAD}" height="${PAD}"></rect><polyline id="pad-ink" points=""></polyline></svg>` +
      `<p id="pad-keyboard" class="note">Without a pointer, the shape buttons above (keys 1…0, q, w) draw a shape for you.</p>` +
      `<div id="stroke-reading" role="status" aria-live="polite" data-gesture="-1" data-new="" data-seq="-1">No stroke yet.</div>`;
    $("stroke-gestures-panel").innerHTML =
      `<h3>The robot's gestures</h3><p class="note">Each drawing it has grouped as one gesture, shown by its latest stroke (the dot is where it starts), and what the robot believes it means.</p>` +
      `<ul id="stroke-gestures"></ul>`;
    // The palette draws stamps: one shape per key.
    view.strokes.stamps.forEach((stamp) => {
      const button = document.querySelector(`#palette button[data-gesture='${stamp.index}']`);
      if (!button) return;
      const key = button.querySelector("kbd").textContent;
      button.querySelector(".symbol").innerHTML = thumbnail(stamp.points, 36, null, false);
      button.setAttribute("aria-label", `draw the shape ${stamp.name}, key ${key}`);
      button.title = `draw the shape ${stamp.name} (key ${key})`;
    });
    const svg = $("stroke-pad");
    svg.addEventListener("pointerdown", down);
    svg.addEventListener("pointermove", move);
    svg.addEventListener("pointerup", up);
    svg.addEventListener("pointercancel", cancel);
    pad.builtFor = view.session;
  }

  function at(event) {
    const box = $("stroke-pad").getBoundingClientRect();
    return [(event.clientX - box.left) * PAD / box.width, (event.clientY - box.top) * PAD / box.height];
  }

  function add(event) {
    const p = at(event);
    const last = pad.points[pad.points.length - 1];
    if (last && Math.hypot(p[0] - last[0], p[1] - last[1]) < MIN_STEP) return;
    if (pad.points.length >= MAX_POINTS) return;
    pad.points.push([Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10]);
    pad.times.push(Math.round(event.timeStamp - pad.start) / 1000);
  }

  function down(event) {
    if (pad.active !== null || (event.pointerType === "mouse" && event.button !== 0)) return;
    event.preventDefault();
    pad.active = event.pointerId;
    pad.pointer = ["mouse", "pen", "touch"].includes(event.pointerType) ? event.pointerType : "mouse";
    pad.points = [];
    pad.times = [];
    pad.start = event.timeStamp;
    event.currentTarget.setPointerCapture(event.pointerId);
    add(event);
    ink();
  }

  function move(event) {
    if (event.pointerId !== pad.active) return;
    const events = event.getCoalescedEvents ? event.getCoalescedEvents() : [event];
    (events.length ? events : [event]).forEach(add);
    ink();
  }

  function up(event) {
    if (event.pointerId !== pad.active) return;
    add(event);
    pad.active = null;
    ink();
    // The server checks the stroke (and whether the robot waits for guidance) and answers.
    say("");
    send({ type: "stroke", points: pad.points, times: pad.times, pointer: pad.pointer });
  }

  function cancel(event) {
    if (event.pointerId !== pad.active) return;
    pad.active = null;
    pad.points = [];
    ink();
  }

  function ink() { $("pad-ink").setAttribute("points", svgPath(pad.points)); }

  function drawReading(view) {
    const reading = view.strokes.last_reading;
    const box = $("stroke-reading");
    const shown = +box.dataset.seq;
    if (!reading || reading.seq < shown) {
      // An undo took the latest stroke back: the robot forgot how it read it.
      if (shown >= 0) {
        box.dataset.seq = reading ? reading.seq : -1;
        box.dataset.gesture = -1;
        box.dataset.new = "";
        box.textContent = "The last stroke was taken back: the robot forgot how it read it.";
        pad.points = [];
        ink();
      }
      return;
    }
    if (shown === reading.seq) return;
    const names = view.action_names;
    const gesture = view.strokes.gestures.find((g) => g.gesture === reading.gesture);
    const meaning = gesture && gesture.meaning >= 0 ? names[gesture.meaning] : null;
    box.dataset.seq = reading.seq;
    box.dataset.gesture = reading.gesture;
    box.dataset.new = reading.new;
    box.innerHTML = reading.new
      ? `${thumbnail(reading.thumbnail, 40, null, false)} <span>Read as <strong>a new gesture</strong> (gesture ${reading.gesture + 1}).</span>`
      : `${gesture ? gestureThumb(gesture, 40, null) : ""} <span>Read as <strong>gesture ${reading.gesture + 1}</strong>` +
        `${meaning ? `, which the robot believes means ${meaning}` : ", whose meaning the robot does not know yet"}.</span>`;
  }

  function drawGestures(view) {
    const names = view.action_names;
    $("stroke-gestures").innerHTML = view.strokes.gestures.map((g) => {
      const meaning = g.meaning >= 0 ? names[g.meaning] : "not yet known";
      const label = `gesture ${g.gesture + 1}, drawn ${g.strokes} time${g.strokes === 1 ? "" : "s"}, believed meaning: ${meaning}`;
      return `<li data-gesture="${g.gesture}" data-action="${g.meaning}">${gestureThumb(g, 48, label)}` +
        `<span aria-hidden="true">${g.gesture + 1}: ${g.meaning >= 0 ? meaning : "<span class=unknown>not yet known</span>"}</span></li>`;
    }).join("");
    // The Teaching-Model table's rows: the gesture's thumbnail instead of a palette symbol.
    const byId = new Map(view.strokes.gestures.map((g) => [g.gesture, g]));
    document.querySelectorAll("#heatmap tr[data-gesture]").forEach((row) => {
      const g = byId.get(+row.dataset.gesture);
      const head = row.querySelector("th");
      head.setAttribute("aria-label", `gesture ${+row.dataset.gesture + 1}`);
      head.innerHTML = g ? gestureThumb(g, 28, null) : `<span class="unknown">${+row.dataset.gesture + 1}</span>`;
      row.hidden = !g;  // merged into another gesture: its row means nothing now
    });
    const recalled = $("recalled");
    const r = +recalled.dataset.gesture;
    if (r >= 0) recalled.innerHTML = `${byId.has(r) ? gestureThumb(byId.get(r), 24, null) : ""} gesture ${r + 1}`;
  }

  window.strokePad = {
    draw(view) {
      const strokes = !!view.strokes;
      $("stroke-pad-panel").hidden = !strokes;
      $("stroke-gestures-panel").hidden = !strokes;
      document.body.dataset.signals = strokes ? "strokes" : "palette";
      if (!strokes) return;
      if (pad.builtFor !== view.session) build(view);
      $("stroke-pad").classList.toggle("waiting", view.phase === "guidance" && view.uses_guidance);
      drawReading(view);
      drawGestures(view);
    },
  };
})();
