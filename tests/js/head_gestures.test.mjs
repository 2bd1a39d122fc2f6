// The head recogniser: hand-worked traces here; the posing teacher's traces when
// tests/signals/test_camera_js.py runs this file with SVFB_CAMERA_FIXTURES set.
import assert from "node:assert/strict";
import { readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import {
  DEFAULT_SETTINGS,
  FACE_LEFT,
  FACE_RIGHT,
  NOSE_TIP,
  calibrate,
  noseOffset,
  recognise,
} from "../../src/svfb/teach/static/camera/head_gestures.js";

const FPS = 20;

/** Samples at `fps` of (x, y) = f(t) for t in [0, seconds). */
function trace(seconds, f, fps = FPS) {
  const out = [];
  for (let i = 0; i < seconds * fps; i++) {
    const t = i / fps;
    const [x, y] = f(t);
    out.push({ t, x, y });
  }
  return out;
}

/** One swing of amplitude a at 2 Hz starting at t0, for `cycles` cycles. */
function swing(t, t0, a, cycles = 2) {
  const phase = Math.min(Math.max((t - t0) * 2, 0), cycles);
  return a * Math.sin(2 * Math.PI * phase);
}

// 1e-8: a few double-precision operations on numbers of order 1, each within 2**-53
// relative, so the result is within about 1e-15 of the exact value; a margin of millions,
// still far below what a wrong formula gives.
test("the nose offset is in face widths from the face's centre", () => {
  const landmarks = [];
  landmarks[FACE_LEFT] = { x: 0.4, y: 0.5 };
  landmarks[FACE_RIGHT] = { x: 0.6, y: 0.5 };
  landmarks[NOSE_TIP] = { x: 0.53, y: 0.55 };
  // Width 0.2 of a 4:3 frame's width is 0.2667 frame heights; the nose is 0.03 * 4/3
  // right and 0.05 down of the centre.
  const offset = noseOffset(landmarks, 4 / 3);
  assert.ok(Math.abs(offset.x - (0.03 * 4) / 3 / ((0.2 * 4) / 3)) < 1e-8);
  assert.ok(Math.abs(offset.y - 0.05 / ((0.2 * 4) / 3)) < 1e-8);
  landmarks[FACE_RIGHT] = { x: 0.4, y: 0.5 };
  assert.equal(noseOffset(landmarks, 1), null);
  assert.equal(noseOffset([], 1), null);
});

test("a nod is recognised once, a third of a swing after its lowest point", () => {
  // At 40 fps: down by 0.1 at t = 1.125 s; back up by nodSwing (0.04) at sin = 0.6,
  // 0.3976 of a cycle after 1 s: the first sample after 1.1988 s is 1.2 s.
  const samples = trace(4, (t) => [0, swing(t, 1.0, 0.1)], 40);
  const events = recognise(samples);
  assert.deepEqual(
    events.map((e) => e.value),
    [1],
  );
  assert.equal(events[0].time, 1.2);
  assert.equal(events[0].start, 1.0); // the rest the nose left from (its first turning point)
});

test("a shake is -1; an up-first nod is still a nod", () => {
  const shake = recognise(trace(4, (t) => [swing(t, 0.5, 0.12), 0]));
  assert.deepEqual(
    shake.map((e) => e.value),
    [-1],
  );
  const upFirst = recognise(trace(4, (t) => [0, -swing(t, 0.5, 0.1)]));
  assert.deepEqual(
    upFirst.map((e) => e.value),
    [1],
  );
});

test("two nods apart are two events; three bobs in one go are one", () => {
  const two = recognise(trace(6, (t) => [0, swing(t, 0.5, 0.1) + swing(t, 3.0, 0.1)]));
  assert.equal(two.length, 2);
  const bobs = recognise(trace(5, (t) => [0, swing(t, 0.5, 0.1, 3)]));
  assert.equal(bobs.length, 1);
});

test("stillness, slow drift, small swings and diagonal swings are not gestures", () => {
  assert.equal(recognise(trace(5, () => [0.01, -0.02])).length, 0);
  // 0.3 face widths over 3 s: each leg far longer than maxLeg.
  assert.equal(recognise(trace(6, (t) => [0, 0.15 * Math.sin((2 * Math.PI * t) / 6)])).length, 0);
  // Swings of 0.03 peak to peak: below nodSwing.
  assert.equal(recognise(trace(4, (t) => [0, swing(t, 1.0, 0.015)])).length, 0);
  // Equal swings on both axes: neither a nod nor a shake.
  const diagonal = recognise(trace(4, (t) => [swing(t, 1.0, 0.1), swing(t, 1.0, 0.1)]));
  assert.equal(diagonal.length, 0);
});

test("calibration takes a share of the person's own swing", () => {
  const still = trace(1, (t) => [0.0005 * Math.sin(40 * t), 0]);
  const nods = trace(2, (t) => [0, swing(t, 0.2, 0.025)]);
  const shakes = trace(2, (t) => [swing(t, 0.2, 0.06), 0]);
  const { settings, problems } = calibrate({ still, nods, shakes });
  assert.deepEqual(problems, []);
  const nodRange = Math.max(...nods.map((s) => s.y)) - Math.min(...nods.map((s) => s.y));
  assert.equal(settings.nodSwing, 0.2 * nodRange);
  assert.equal(settings.maxLeg, DEFAULT_SETTINGS.maxLeg);
  // Small nods that the defaults miss are found once calibrated to them.
  const small = trace(4, (t) => [0, swing(t, 1.0, 0.018)]);
  assert.equal(recognise(small).length, 0);
  assert.equal(recognise(small, settings).length, 1);
  // Nodding when asked to shake (and the reverse) is a calibration to repeat: each
  // moved the wrong way, and not at all on its own axis.
  const swapped = calibrate({ still, nods: shakes, shakes: nods });
  assert.deepEqual(swapped.problems, [
    "the nods moved more sideways than up and down",
    "the shakes moved more up and down than sideways",
    "the nods were too small to tell from stillness",
    "the shakes were too small to tell from stillness",
  ]);
});

const fixtures = process.env.SVFB_CAMERA_FIXTURES;

/** The detections matched to the truth: misses, false events and latencies. */
function score(trace) {
  const window = (name) => {
    const [start, end] = trace.calibration[name];
    return trace.samples.filter((s) => s.t >= start && s.t <= end);
  };
  const { settings, problems } = calibrate({
    still: window("still"),
    nods: window("nods"),
    shakes: window("shakes"),
  });
  const after = trace.samples.filter((s) => s.t >= trace.from);
  const found = recognise(after, settings);
  const truth = trace.events.filter((e) => e.start >= trace.from);
  const used = new Set();
  const latencies = [];
  let misses = 0;
  for (const event of truth) {
    const match = found.findIndex(
      (f, i) =>
        !used.has(i) && f.value === event.value && f.time >= event.start && f.time <= event.end,
    );
    if (match < 0) {
      misses += 1;
      continue;
    }
    used.add(match);
    latencies.push(found[match].time - event.start);
  }
  return { problems, truth: truth.length, misses, falseEvents: found.length - used.size, latencies };
}

test("the posing teacher's head traces: every nod and shake, no false events", { skip: !fixtures }, () => {
  const traces = JSON.parse(readFileSync(join(fixtures, "head_traces.json"), "utf8"));
  const scores = traces.map(score);
  writeFileSync(join(fixtures, "head_scores.json"), JSON.stringify(scores));
  for (const [i, s] of scores.entries()) {
    assert.deepEqual(s.problems, [], `trace ${i}`);
    assert.equal(s.misses, 0, `trace ${i} missed ${s.misses} of ${s.truth}`);
    assert.equal(s.falseEvents, 0, `trace ${i}: ${s.falseEvents} false events`);
    assert.ok(Math.max(...s.latencies) <= 0.7, `trace ${i}: latency ${Math.max(...s.latencies)}`);
  }
});
