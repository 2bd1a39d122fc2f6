// @ts-check
/**
 * Hand poses held still, frame by frame: the page's half of svfb.signals.hand_poses.
 *
 * The rule is the Python `HoldSegmenter`'s, step for step (a test runs both on the
 * same frames): a frame extends the current hold when it shows the same hands as the
 * frame before and every hand moved less than `motionThreshold` palm radii (RMS over
 * its 21 landmarks); any other frame with hands starts a new hold with itself; a frame
 * without hands ends the hold. When a hold reaches `holdFrames` frames it gives one
 * pose, the mean of those frames; holding on gives nothing more.
 *
 * The pose goes to the server as `{hands: [{side, landmarks}]}`, where features are
 * computed (normalised for position, scale and handedness). Page-independent: no DOM.
 */

/** The wrist and the base of each finger: the rigid part of the hand. */
export const PALM = [0, 1, 5, 9, 13, 17];
export const N_LANDMARKS = 21;

/**
 * @typedef {[number, number, number]} Point
 * @typedef {{side: "left" | "right", landmarks: Point[]}} Hand
 * @typedef {{hands: Hand[]}} HandPose
 * @typedef {{motionThreshold: number, holdFrames: number}} HoldSettings
 */

/** @type {HoldSettings} */
export const DEFAULT_HOLD = Object.freeze({ motionThreshold: 0.15, holdFrames: 8 });

/**
 * Hands in a fixed order (side, then wrist x), as the Python side orders them.
 *
 * @param {Hand[]} hands
 * @returns {Hand[]}
 */
export function ordered(hands) {
  return [...hands].sort((a, b) => {
    if (a.side !== b.side) return a.side < b.side ? -1 : 1;
    return a.landmarks[0][0] - b.landmarks[0][0];
  });
}

/**
 * The root-mean-square radius of a hand's palm.
 *
 * @param {Point[]} landmarks
 */
export function palmRadius(landmarks) {
  const centre = [0, 0, 0];
  for (const i of PALM) for (let k = 0; k < 3; k++) centre[k] += landmarks[i][k];
  for (let k = 0; k < 3; k++) centre[k] /= PALM.length;
  let squares = 0;
  for (const i of PALM) {
    let s = 0;
    for (let k = 0; k < 3; k++) s += (landmarks[i][k] - centre[k]) ** 2;
    squares += s;
  }
  return Math.sqrt(squares / PALM.length);
}

/**
 * How far the hands moved between two frames: the largest RMS landmark displacement
 * of a hand, in its palm radii; Infinity when the frames do not show the same hands.
 *
 * @param {Hand[]} before frames' hands, already `ordered`
 * @param {Hand[]} after
 */
export function frameMotion(before, after) {
  if (!before.length || before.length !== after.length) return Infinity;
  let worst = 0;
  for (let h = 0; h < before.length; h++) {
    if (before[h].side !== after[h].side) return Infinity;
    const old = before[h].landmarks;
    const now = after[h].landmarks;
    let squares = 0;
    for (let i = 0; i < N_LANDMARKS; i++) {
      let s = 0;
      for (let k = 0; k < 3; k++) s += (now[i][k] - old[i][k]) ** 2;
      squares += s;
    }
    worst = Math.max(worst, Math.sqrt(squares / N_LANDMARKS) / palmRadius(now));
  }
  return worst;
}

/** Turns tracked frames into held poses. */
export class HoldSegmenter {
  /** @param {Partial<HoldSettings>} [settings] */
  constructor(settings = {}) {
    /** @type {HoldSettings} */
    this.settings = { ...DEFAULT_HOLD, ...settings };
    /** @type {Hand[][]} */
    this.hold = [];
  }

  /**
   * One frame's hands; the pose it completes, if any.
   *
   * @param {Hand[]} hands
   * @returns {HandPose | null}
   */
  push(hands) {
    if (hands.length > 2) throw new RangeError(`a frame shows at most two hands, got ${hands.length}`);
    const frame = ordered(hands);
    if (!frame.length) {
      this.hold = [];
      return null;
    }
    const last = this.hold[this.hold.length - 1];
    const still = last !== undefined && frameMotion(last, frame) < this.settings.motionThreshold;
    if (!still) this.hold = [];
    this.hold.push(frame);
    if (this.hold.length !== this.settings.holdFrames) return null;
    return this.heldPose();
  }

  /** @returns {HandPose} the mean of the hold's frames, hand by hand */
  heldPose() {
    const n = this.hold.length;
    const hands = this.hold[0].map((hand, h) => {
      /** @type {Point[]} */
      const landmarks = [];
      for (let i = 0; i < N_LANDMARKS; i++) {
        /** @type {Point} */
        const mean = [0, 0, 0];
        for (const frame of this.hold) {
          for (let k = 0; k < 3; k++) mean[k] += frame[h].landmarks[i][k];
        }
        for (let k = 0; k < 3; k++) mean[k] /= n;
        landmarks.push(mean);
      }
      return { side: hand.side, landmarks };
    });
    return { hands };
  }
}

/**
 * MediaPipe Hands' results as hands in isotropic units (x scaled by the aspect ratio,
 * MediaPipe's z on x's scale). The handedness label is MediaPipe's, which assumes a
 * mirrored (selfie) image; pass `mirrored` false when the frame is not mirrored.
 *
 * @param {{multiHandLandmarks?: {x: number, y: number, z: number}[][],
 *   multiHandedness?: {label: string}[]}} results
 * @param {number} aspect the frame's width over its height
 * @param {boolean} [mirrored]
 * @returns {Hand[]}
 */
export function handsFromMediaPipe(results, aspect, mirrored = true) {
  const all = results.multiHandLandmarks ?? [];
  const labels = results.multiHandedness ?? [];
  return all.slice(0, 2).map((points, i) => {
    const label = (labels[i]?.label ?? "Right").toLowerCase();
    const right = (label === "right") === mirrored;
    return {
      side: right ? "right" : "left",
      landmarks: points.map((p) => /** @type {Point} */ ([p.x * aspect, p.y, p.z * aspect])),
    };
  });
}
