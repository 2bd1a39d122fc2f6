// The page's held-still segmenter: hand-worked frames here; with SVFB_CAMERA_FIXTURES
// set (tests/signals/test_camera_js.py), the same frames the Python segmenter cut.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import {
  HoldSegmenter,
  PALM,
  frameMotion,
  handsFromMediaPipe,
  ordered,
} from "../../src/svfb/teach/static/camera/hand_poses.js";

/** A hand whose palm is six points at distance r from c along the axes. */
function axisHand(side, c = [1, 2, 0.5], r = 2) {
  const landmarks = Array.from({ length: 21 }, (_, i) => [c[0] + i * 0.1, c[1] - i * 0.05, c[2]]);
  const units = [
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [-1, 0, 0],
    [0, -1, 0],
    [0, 0, -1],
  ];
  PALM.forEach((p, k) => {
    landmarks[p] = c.map((v, j) => v + r * units[k][j]);
  });
  return { side, landmarks };
}

function shifted(hand, d) {
  return { side: hand.side, landmarks: hand.landmarks.map((p) => p.map((v, j) => v + d[j])) };
}

// 1e-8: a few double-precision operations on numbers of order 1, each within 2**-53
// relative, so the result is within about 1e-15 of the exact value; a margin of millions,
// still far below what a wrong formula gives.
test("frame motion by hand: every landmark 0.5 away over a palm radius of 2", () => {
  const hand = axisHand("right");
  assert.ok(Math.abs(frameMotion([hand], [shifted(hand, [0.3, 0, 0.4])]) - 0.25) < 1e-8);
  assert.equal(frameMotion([hand], [axisHand("left")]), Infinity);
  assert.equal(frameMotion([], []), Infinity);
});

test("the hold rule frame by frame", () => {
  const right = axisHand("right");
  const nudged = shifted(right, [0.2, 0, 0]);
  const jumped = shifted(right, [1, 0, 0]);
  const left = axisHand("left", [-3, 2, 0.5]);
  const segmenter = new HoldSegmenter({ motionThreshold: 0.15, holdFrames: 3 });
  const script = [
    [[right], false],
    [[nudged], false],
    [[jumped], false],
    [[jumped], false],
    [[jumped], true],
    [[jumped], false],
    [[], false],
    [[jumped], false],
    [[jumped], false],
    [[jumped, left], false],
    [[left, jumped], false],
    [[jumped, left], true],
  ];
  let pose = null;
  script.forEach(([frame, signal], k) => {
    pose = segmenter.push(frame);
    assert.equal(pose !== null, signal, `frame ${k}`);
  });
  assert.deepEqual(
    pose.hands.map((h) => h.side),
    ["left", "right"],
  );
  assert.throws(() => segmenter.push([right, right, left]), RangeError);
});

test("hands are ordered by side then wrist; MediaPipe's labels assume a mirrored image", () => {
  const a = axisHand("right", [5, 0, 0]);
  const b = axisHand("right", [1, 0, 0]);
  assert.deepEqual(
    ordered([a, b, axisHand("left")]).map((h) => [h.side, h.landmarks[0][0]]),
    [
      ["left", 3],
      ["right", 3],
      ["right", 7],
    ],
  );
  const results = {
    multiHandLandmarks: [Array.from({ length: 21 }, () => ({ x: 0.5, y: 0.25, z: -0.1 }))],
    multiHandedness: [{ label: "Left" }],
  };
  const [mirrored] = handsFromMediaPipe(results, 4 / 3);
  assert.equal(mirrored.side, "left");
  assert.deepEqual(mirrored.landmarks[0], [0.5 * (4 / 3), 0.25, -0.1 * (4 / 3)]);
  assert.equal(handsFromMediaPipe(results, 1, false)[0].side, "right");
  assert.deepEqual(handsFromMediaPipe({}, 1), []);
});

const fixtures = process.env.SVFB_CAMERA_FIXTURES;

test("the same frames cut the same as in Python", { skip: !fixtures }, () => {
  const cases = JSON.parse(readFileSync(join(fixtures, "hand_frames.json"), "utf8"));
  assert.ok(cases.length > 0);
  for (const [c, { settings, frames, expected }] of cases.entries()) {
    const segmenter = new HoldSegmenter(settings);
    const found = [];
    frames.forEach((frame, i) => {
      const pose = segmenter.push(frame);
      if (pose) found.push([i, pose]);
    });
    assert.deepEqual(
      found.map(([i]) => i),
      expected.map(([i]) => i),
      `case ${c}`,
    );
    found.forEach(([, pose], k) => {
      const want = expected[k][1];
      assert.deepEqual(
        pose.hands.map((h) => h.side),
        want.hands.map((h) => h.side),
      );
      pose.hands.forEach((hand, h) => {
        hand.landmarks.forEach((p, i) =>
          p.forEach((v, j) => {
            const w = want.hands[h].landmarks[i][j];
            assert.ok(Math.abs(v - w) <= 1e-8 * (1 + Math.abs(w)), `case ${c} pose ${k}`);
          }),
        );
      });
    });
  }
});
