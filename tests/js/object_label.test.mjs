// Where the console centres the table's object label (src/svfb/teach/static/labels.js).
import assert from "node:assert/strict";
import { test } from "node:test";

import { labelCentre } from "../../src/svfb/teach/static/labels.js";

test("a label over an outer zone is moved inside the table, one in the middle stays", () => {
  // The table is 600 wide; the left hand holds an object over z3 at x = 78.
  assert.equal(labelCentre(78, 300, 600), 154);  // its left end at 4, not at -72
  assert.equal(labelCentre(522, 300, 600), 446);
  assert.equal(labelCentre(300, 300, 600), 300);
  assert.equal(labelCentre(100, 0, 600), 100);  // no text yet: nothing to move
});

test("a label wider than the table is centred on it", () => {
  assert.equal(labelCentre(78, 700, 600), 300);
});
