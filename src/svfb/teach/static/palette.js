// @ts-check
// The palette signal mode's page module (svfb.teach.modes.palette): gesture symbols with
// their keys. The teacher sees only symbols; what each means is up to the teacher, and the
// robot learns it from the feedback. Every mode keeps the palette's buttons and keys for
// the keyboard; a mode may draw them differently (the strokes mode draws stamps).
import { send, say } from "./connection.js";
import { all, element, html, setMarkup } from "./dom.js";

/** @typedef {import("./state.js").View} View */

export const SYMBOLS = ["▲", "▼", "◀", "▶", "●", "■", "◆", "★", "✚", "✖", "♥", "☾",
                        "△", "▽", "◁", "▷", "○", "□", "◇", "☆", "♣", "♠", "♪", "☀"];
export const GESTURE_KEYS = "1234567890qwetuiopasdfgh";  // not y, n, r: nod, shake, random object

/**
 * Guidance: gesture `gesture` of the palette, then the robot acts.
 * @param {number} gesture
 */
export function guide(gesture) {
  say("");
  send({ type: "guide", gesture });
}

/**
 * The palette's buttons, one per gesture of the view, each with its key.
 * @param {View} view
 */
export function buildPalette(view) {
  const palette = element("palette");
  palette.replaceChildren();
  for (let g = 0; g < view.gestures; g++) {
    const button = document.createElement("button");
    button.className = "gesture";
    button.dataset.gesture = String(g);
    setMarkup(button, html`<span class="symbol" aria-hidden="true">${SYMBOLS[g]}</span><kbd aria-hidden="true">${GESTURE_KEYS[g]}</kbd>`);
    button.setAttribute("aria-label", `gesture ${g + 1} (${SYMBOLS[g]}), key ${GESTURE_KEYS[g]}`);
    button.title = `gesture ${g + 1}, key ${GESTURE_KEYS[g]}`;
    button.onclick = () => guide(g);
    palette.append(button);
  }
}

/**
 * A gesture's symbol, with its number for screen readers.
 * @param {number} g
 */
function symbolLabel(g) {
  return html`<span class="symbol" aria-hidden="true">${SYMBOLS[g]}</span><span class="visually-hidden">gesture ${g + 1}</span>`;
}

/** @param {View} view */
export function build(view) {
  buildPalette(view);
}

/**
 * The recalled gesture and the Teaching-Model rows, by their symbols.
 * @param {View} view
 */
export function draw(view) {
  const recalled = element("recalled");  // hidden on a participant's page without the robot's screen
  const r = Number(recalled.dataset.gesture);
  if (r >= 0) setMarkup(recalled, symbolLabel(r));
  all("#heatmap tr[data-gesture]").forEach((row) => {
    const g = Number(row.dataset.gesture);
    const head = row.querySelector("th");
    if (!head) return;
    head.setAttribute("aria-label", `gesture ${g + 1} (${SYMBOLS[g]})`);
    setMarkup(head, symbolLabel(g));
  });
}
