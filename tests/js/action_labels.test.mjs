// The Teaching-Model table's short action labels (src/svfb/teach/static/labels.js).
import assert from "node:assert/strict";
import { test } from "node:test";

import { shortLabel, shortLabels, words } from "../../src/svfb/teach/static/labels.js";

const SORTING = ["TakePicture", "LeftHandMoveLeft", "LeftHandMoveRight", "LeftHandPick", "LeftHandPlace",
  "RightHandMoveLeft", "RightHandMoveRight", "RightHandPick", "RightHandPlace"];

test("a name splits into its words at capitals and separators", () => {
  assert.deepEqual(words("LeftHandMoveLeft"), ["Left", "Hand", "Move", "Left"]);
  assert.deepEqual(words("move_left-now"), ["move", "left", "now"]);
  assert.deepEqual(words("Up"), ["Up"]);
});

test("the sorting task's actions get short labels that differ where the names differ", () => {
  const labels = shortLabels(SORTING);
  assert.deepEqual(labels, ["TakePicture", "LHMoveLeft", "LHMoveRight", "LHandPick", "LHandPlace",
    "RHMoveLeft", "RHMoveRight", "RHandPick", "RHandPlace"]);
  assert.equal(new Set(labels).size, SORTING.length);
  assert.ok(labels.every((l) => l.length <= 11));
});

test("short names stay whole; labels two actions would share give every name whole", () => {
  assert.deepEqual(shortLabels(["Left", "Down", "Right", "Up"]), ["Left", "Down", "Right", "Up"]);
  assert.equal(shortLabel("Supercalifragilistic", 10), "Supercalifragilistic");  // one word: nothing to shorten
  const clash = ["LongWordAlphaEnd", "LongWordAlsoEnd"];  // both would become "LWAEnd"-like
  assert.deepEqual(shortLabels(clash, 6), clash);
});
