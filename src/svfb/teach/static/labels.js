// @ts-check
// Short labels for action names where space is narrow (the Teaching-Model table's headers):
// each label stays distinct from the others, and a name short enough stays whole.

/**
 * A name's words: "LeftHandMoveLeft" -> Left, Hand, Move, Left ("move_left" and
 * "move-left" split at their separators).
 * @param {string} name
 * @returns {string[]}
 */
export function words(name) {
  return name.split(/[\s_-]+|(?<=[a-z0-9])(?=[A-Z])/).filter((w) => w.length > 0);
}

/**
 * A label of at most `max` characters where it can be: the leading words shortened to
 * their initials, one by one, until it fits ("LeftHandMoveLeft" -> "LHMoveLeft"); the
 * last word stays whole, since actions differ mostly there.
 * @param {string} name
 * @param {number} max
 */
export function shortLabel(name, max) {
  if (name.length <= max) return name;
  const parts = words(name);
  for (let initials = 1; initials < parts.length; initials++) {
    const label = parts.slice(0, initials).map((w) => w[0]).join("") + parts.slice(initials).join("");
    if (label.length <= max) return label;
  }
  return name;
}

/**
 * Labels for `names`, in order: each one's short label where every short label is distinct,
 * else every name whole (a label that two actions share would tell them apart no better).
 * @param {string[]} names
 * @param {number} [max]
 * @returns {string[]}
 */
export function shortLabels(names, max = 11) {
  const labels = names.map((n) => shortLabel(n, max));
  return new Set(labels).size === labels.length ? labels : names.slice();
}

/**
 * Where to centre a label of `length` units that belongs at `x`, so that it stays within
 * 0..`width` with `margin` to spare: a label centred on an object over an outer zone would
 * otherwise run past the table's edge and be clipped. A label wider than the room is centred.
 * @param {number} x
 * @param {number} length
 * @param {number} width
 * @param {number} margin
 * @returns {number}
 */
export function labelCentre(x, length, width, margin = 4) {
  const half = length / 2 + margin;
  if (2 * half >= width) return width / 2;
  return Math.min(Math.max(x, half), width - half);
}
