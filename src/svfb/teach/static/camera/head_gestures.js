// @ts-check
/**
 * Head nods (+1) and shakes (-1) from a face tracker's landmarks, frame by frame.
 *
 * Page-independent: it knows nothing of the DOM, the camera or the server. The page
 * feeds it the nose tip's offset from the face's centre (`noseOffset`, from MediaPipe
 * FaceMesh's landmarks) with each frame's time, and gets back the events it recognised.
 *
 * The rule: a nod is the nose swinging down and back up (or up and back down) by at
 * least `nodSwing` face widths, each leg within `maxLeg` seconds, while it moves
 * sideways by less than `crossShare` of that; a shake is the same on the horizontal
 * axis. Swings are found as turning points of a zigzag: a turning point is confirmed
 * once the nose has come back from it by the threshold, so an event is emitted at the
 * first confirmed reversal, about a third of a swing after the extreme. After an event
 * nothing is recognised until the head has been still for `settle` seconds, so a nod
 * of three bobs is one nod.
 *
 * Calibration (`calibrate`): the person holds still, nods twice and shakes twice; each
 * threshold becomes a share of that person's own swing, never below a multiple of the
 * tracking noise seen while still.
 */

/** FaceMesh's landmark numbers: the nose tip, and the face's edge at the cheekbones. */
export const NOSE_TIP = 1;
export const FACE_LEFT = 234;
export const FACE_RIGHT = 454;

/**
 * @typedef {{t: number, x: number, y: number}} NoseSample
 *   A frame's time (seconds) and the nose tip's offset from the face's centre, in face
 *   widths, x to the image's right and y down.
 * @typedef {{value: 1 | -1, time: number, start: number}} HeadEvent
 *   A nod (+1) or shake (-1), recognised at `time`, which began at `start`.
 * @typedef {{nodSwing: number, shakeSwing: number, maxLeg: number,
 *   crossShare: number, settle: number}} HeadSettings
 * @typedef {{x: number, y: number, z?: number}} Landmark
 */

/** The longest gap between frames (seconds) across which the head may be called still. */
export const MAX_GAP = 0.15;

/** @type {HeadSettings} */
export const DEFAULT_SETTINGS = Object.freeze({
  nodSwing: 0.04,
  shakeSwing: 0.05,
  maxLeg: 0.6,
  crossShare: 0.6,
  settle: 0.3,
});

/**
 * The nose tip's offset from the midpoint of the face's edges, in face widths.
 *
 * @param {ArrayLike<Landmark>} landmarks FaceMesh's landmarks of one face (x, y in
 *   shares of the frame's width and height).
 * @param {number} aspect the frame's width over its height.
 * @returns {{x: number, y: number} | null} null when the face has no width.
 */
export function noseOffset(landmarks, aspect = 1) {
  const left = landmarks[FACE_LEFT];
  const right = landmarks[FACE_RIGHT];
  const nose = landmarks[NOSE_TIP];
  if (!left || !right || !nose) return null;
  const width = Math.hypot((right.x - left.x) * aspect, right.y - left.y);
  if (!(width > 0)) return null;
  return {
    x: ((nose.x - (left.x + right.x) / 2) * aspect) / width,
    y: (nose.y - (left.y + right.y) / 2) / width,
  };
}

/** @param {number[]} values */
function range(values) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const v of values) {
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  return values.length ? hi - lo : 0;
}

/**
 * The tracking noise of one coordinate: the deviation of its frame-to-frame steps over
 * the square root of two, which a slow drift of the head barely touches.
 *
 * @param {number[]} values
 */
function jitter(values) {
  if (values.length < 3) return 0;
  let squares = 0;
  for (let i = 1; i < values.length; i++) squares += (values[i] - values[i - 1]) ** 2;
  return Math.sqrt(squares / (values.length - 1) / 2);
}

/**
 * Thresholds fitted to one person: a fifth of their own nods' and shakes' range, at
 * least six times the tracking noise seen while still.
 *
 * @param {{still: NoseSample[], nods: NoseSample[], shakes: NoseSample[]}} samples
 *   the frames while the person held still, nodded twice, and shook twice.
 * @param {Partial<HeadSettings>} [base] settings kept as they are (all but the swings).
 * @returns {{settings: HeadSettings, problems: string[]}} problems: why the calibration
 *   should be repeated (empty when it went well).
 */
export function calibrate(samples, base = {}) {
  const problems = [];
  const noise = Math.max(
    jitter(samples.still.map((s) => s.x)),
    jitter(samples.still.map((s) => s.y)),
  );
  const floor = Math.max(6 * noise, 0.005);
  const nodRange = range(samples.nods.map((s) => s.y));
  const nodCross = range(samples.nods.map((s) => s.x));
  const shakeRange = range(samples.shakes.map((s) => s.x));
  const shakeCross = range(samples.shakes.map((s) => s.y));
  if (!(nodRange > nodCross)) problems.push("the nods moved more sideways than up and down");
  if (!(shakeRange > shakeCross)) problems.push("the shakes moved more up and down than sideways");
  // A swing of 2A peak to peak has a first leg of A: a fifth of the range is 0.4 A, so
  // a nod half as large as the calibration's largest still counts.
  // Below the floor a threshold is raised to it; far below, the gestures cannot be told
  // from stillness at all.
  const nodSwing = 0.2 * nodRange;
  const shakeSwing = 0.2 * shakeRange;
  if (nodSwing < floor / 2) problems.push("the nods were too small to tell from stillness");
  if (shakeSwing < floor / 2) problems.push("the shakes were too small to tell from stillness");
  return {
    settings: {
      ...DEFAULT_SETTINGS,
      ...base,
      nodSwing: Math.max(nodSwing, floor),
      shakeSwing: Math.max(shakeSwing, floor),
    },
    problems,
  };
}

/**
 * Turning points of one axis, each confirmed once the value comes back from it by a
 * threshold. Before the first turning point the extremes are those of the last
 * `memory` seconds, so a swing's start is when the nose left its rest, not some
 * earlier jitter; on ties the latest time is kept, for the same reason.
 */
class Zigzag {
  /** @param {number} memory */
  constructor(memory) {
    this.memory = memory;
    /** @type {{t: number, v: number}[]} */
    this.pivots = [];
    /** @type {{t: number, v: number}[]} */
    this.recent = [];
    this.trend = 0;
    this.hi = { t: 0, v: -Infinity };
    this.lo = { t: 0, v: Infinity };
  }

  /**
   * @param {number} t
   * @param {number} v
   */
  track(t, v) {
    if (this.trend !== 0) {
      if (v >= this.hi.v) this.hi = { t, v };
      if (v <= this.lo.v) this.lo = { t, v };
      return;
    }
    this.recent.push({ t, v });
    while (this.recent[0].t < t - this.memory) this.recent.shift();
    this.hi = this.recent[0];
    this.lo = this.recent[0];
    for (const r of this.recent) {
      if (r.v >= this.hi.v) this.hi = r;
      if (r.v <= this.lo.v) this.lo = r;
    }
  }

  /**
   * @param {number} t
   * @param {number} v
   * @param {number} threshold
   * @returns {boolean} whether a turning point was confirmed by this value
   */
  push(t, v, threshold) {
    this.track(t, v);
    if (this.trend >= 0 && this.hi.v - v >= threshold) {
      this.pivots.push(this.hi);
      this.trend = -1;
      this.lo = { t, v };
      return true;
    }
    if (this.trend <= 0 && v - this.lo.v >= threshold) {
      this.pivots.push(this.lo);
      this.trend = 1;
      this.hi = { t, v };
      return true;
    }
    return false;
  }
}

/** Recognises nods and shakes in a stream of nose samples. */
export class HeadGestures {
  /** @param {Partial<HeadSettings>} [settings] */
  constructor(settings = {}) {
    /** @type {HeadSettings} */
    this.settings = { ...DEFAULT_SETTINGS, ...settings };
    /** @type {NoseSample[]} the last two seconds of samples */
    this.recent = [];
    this.settling = false;
    this.vertical = new Zigzag(this.settings.maxLeg);
    this.horizontal = new Zigzag(this.settings.maxLeg);
  }

  /** Forget the swings seen so far (after an event, or when the face was lost). */
  reset() {
    this.vertical = new Zigzag(this.settings.maxLeg);
    this.horizontal = new Zigzag(this.settings.maxLeg);
  }

  /**
   * One frame's sample; the event it completes, if any.
   *
   * @param {NoseSample} sample
   * @returns {HeadEvent | null}
   */
  push(sample) {
    const { t } = sample;
    this.recent.push(sample);
    while (this.recent.length && this.recent[0].t < t - 2) this.recent.shift();
    if (this.settling) {
      if (!this.stillFor(this.settings.settle, t)) return null;
      this.settling = false;
      this.reset();
    }
    const s = this.settings;
    // Both axes see every sample, whichever of them completes a swing.
    const nodTurn = this.vertical.push(t, sample.y, s.nodSwing);
    const shakeTurn = this.horizontal.push(t, sample.x, s.shakeSwing);
    const nodStart = nodTurn ? this.swing(this.vertical, t, "x") : null;
    const shakeStart = shakeTurn ? this.swing(this.horizontal, t, "y") : null;
    if (nodStart === null && shakeStart === null) return null;
    this.settling = true;
    if (nodStart !== null) return { value: 1, time: t, start: nodStart };
    return { value: -1, time: t, start: /** @type {number} */ (shakeStart) };
  }

  /**
   * Whether the turning point just confirmed on `axis` ends a quick swing that the
   * other axis barely shared: returns the swing's start time, or null.
   *
   * @param {Zigzag} axis
   * @param {number} t
   * @param {"x" | "y"} other
   * @returns {number | null}
   */
  swing(axis, t, other) {
    const n = axis.pivots.length;
    if (n < 2) return null;
    const first = axis.pivots[n - 2];
    const turn = axis.pivots[n - 1];
    const maxLeg = this.settings.maxLeg;
    if (turn.t - first.t > maxLeg || t - turn.t > maxLeg) return null;
    const amplitude = Math.abs(turn.v - first.v);
    const cross = range(this.recent.filter((r) => r.t >= first.t).map((r) => r[other]));
    return cross < this.settings.crossShare * amplitude ? first.t : null;
  }

  /**
   * Whether the nose stayed within half the thresholds for the last `seconds`, seen in
   * frames no more than `MAX_GAP` apart: dropped frames cannot vouch for stillness.
   *
   * @param {number} seconds
   * @param {number} now
   */
  stillFor(seconds, now) {
    if (!this.recent.length || now - this.recent[0].t < seconds) return false;
    const since = this.recent.filter((r) => r.t >= now - seconds);
    let previous = now - seconds;
    for (const r of since) {
      if (r.t - previous > MAX_GAP) return false;
      previous = r.t;
    }
    const s = this.settings;
    return (
      range(since.map((r) => r.y)) < 0.5 * s.nodSwing &&
      range(since.map((r) => r.x)) < 0.5 * s.shakeSwing
    );
  }
}

/**
 * Every event in a recorded trace (for tests and replays).
 *
 * @param {NoseSample[]} samples
 * @param {Partial<HeadSettings>} [settings]
 * @returns {HeadEvent[]}
 */
export function recognise(samples, settings = {}) {
  const gestures = new HeadGestures(settings);
  const events = [];
  for (const sample of samples) {
    const event = gestures.push(sample);
    if (event) events.push(event);
  }
  return events;
}
