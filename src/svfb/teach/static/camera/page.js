// @ts-check
// The camera signal mode's page module (svfb.teach.modes.camera). The camera starts only
// when the teacher clicks, and an indicator shows while it is on. Everything it sees is
// read here, in the browser, by the vendored MediaPipe FaceMesh and Hands (served from
// the console's own origin, run on the CPU): a nod or shake (head_gestures.js, after a
// short calibration) is sent as a `head` message, and a hand pose held still
// (hand_poses.js) as a `pose` message of landmarks. Video never leaves the page. The
// keyboard keeps working beside it (y, n, space, z); there is no palette. An optional
// preview draws the landmarks over a small copy of the frame, in this page only.
import { send, say } from "../connection.js";
import { element, html, setMarkup } from "../dom.js";
import { state } from "../state.js";
import { HeadGestures, calibrate, noseOffset } from "./head_gestures.js";
import { HoldSegmenter, handsFromMediaPipe } from "./hand_poses.js";

/** @typedef {import("../state.js").View} View */
/** @typedef {import("../state.js").PosePicture} PosePicture */
/** @typedef {import("./head_gestures.js").NoseSample} NoseSample */

const VENDOR = "/static/vendor/mediapipe";
/** Width in pixels of the frame given to the trackers: a webcam's frame scaled down to it
 * (never up). The models take 128-192 px inputs; a smaller frame costs less to convert
 * (benchmarks/bench_camera.py: 49 ms a frame at 192 px against 80 ms at 640 px). */
const INPUT_WIDTH = 256;
/** Width in pixels of the landmark preview. */
const PREVIEW_WIDTH = 192;
/** Seconds of each calibration step: hold still, nod twice, shake twice. */
const STEPS = /** @type {const} */ ([
  ["still", 2, "Hold your head still…"],
  ["nods", 4, "Now nod twice…"],
  ["shakes", 4, "Now shake your head twice…"],
]);

/**
 * The camera's state in this page, between frames.
 * @type {{stream: MediaStream | null, running: boolean, face: any, hands: any,
 *   samples: Record<string, NoseSample[]>, step: number, stepSince: number,
 *   head: HeadGestures | null, poses: HoldSegmenter, aspect: number,
 *   input: HTMLCanvasElement, preview: boolean}}
 */
const camera = {
  stream: null, running: false, face: null, hands: null,
  samples: { still: [], nods: [], shakes: [] }, step: 0, stepSince: 0,
  head: null, poses: new HoldSegmenter(), aspect: 1,
  input: document.createElement("canvas"), preview: false,
};

/** @typedef {{x: number, y: number}} Point */

/**
 * Draw the frame the trackers saw and its landmarks (image coordinates in [0, 1]) into
 * the preview; the number of points drawn goes into the DOM as text, for a reader's check.
 * @param {Point[][]} groups  one list of landmarks per face or hand
 */
function preview(groups) {
  if (!camera.preview) return;
  const canvas = /** @type {HTMLCanvasElement} */ (element("camera-preview"));
  const context = canvas.getContext("2d");
  if (!context) return;
  context.drawImage(camera.input, 0, 0, canvas.width, canvas.height);
  context.fillStyle = "#0f0";
  let drawn = 0;
  for (const points of groups) {
    for (const p of points) {
      context.fillRect(p.x * canvas.width - 1, p.y * canvas.height - 1, 2, 2);
      drawn += 1;
    }
  }
  canvas.dataset.points = String(drawn);
}

function togglePreview() {
  camera.preview = !camera.preview;
  const button = element("camera-preview-toggle");
  button.setAttribute("aria-pressed", String(camera.preview));
  button.textContent = camera.preview ? "Hide the landmarks" : "Show the landmarks";
  element("camera-preview").hidden = !camera.preview;
}

/** @param {string} text */
function seen(text) {
  element("camera-seen").textContent = text;
}

/**
 * A vendored MediaPipe solution: its classic script, loaded once, from this origin.
 * @param {string} name  "face_mesh" or "hands"
 * @returns {Promise<void>}
 */
function loadScript(name) {
  if (document.querySelector(`script[data-solution="${name}"]`)) return Promise.resolve();
  return new Promise((resolve, reject) => {
    const script = document.createElement("script");
    script.src = `${VENDOR}/${name}/${name}.js`;
    script.dataset.solution = name;
    script.onload = () => resolve();
    script.onerror = () => reject(new Error(`${script.src} did not load`));
    document.head.append(script);
  });
}

/**
 * A MediaPipe solution on the CPU (wasm SIMD: several times faster than WebGL here).
 * @param {string} name
 * @param {string} global  its constructor on window
 * @param {object} options
 */
async function solution(name, global, options) {
  await loadScript(name);
  const Solution = /** @type {any} */ (window)[global];
  const made = new Solution({ locateFile: (/** @type {string} */ file) => `${VENDOR}/${name}/${file}` });
  made.setOptions({ selfieMode: false, useCpuInference: true, minDetectionConfidence: 0.5,
    minTrackingConfidence: 0.5, ...options });
  await made.initialize();
  return made;
}

/** @param {{multiFaceLandmarks?: Array<Array<{x: number, y: number}>>}} results */
function onFace(results) {
  const face = results.multiFaceLandmarks?.[0];
  preview(face ? [face] : []);
  const offset = face ? noseOffset(face, camera.aspect) : null;
  if (!offset) return;
  const sample = { t: performance.now() / 1000, ...offset };
  if (!camera.head) {
    calibrating(sample);
    return;
  }
  const event = camera.head.push(sample);
  if (!event) return;
  const word = event.value === 1 ? "nod" : "shake";
  seen(`Seen: a ${word} (${event.value === 1 ? "+1" : "−1"}).`);
  send({ type: "head", value: event.value, start: event.start, time: event.time });
}

/** @param {NoseSample} sample */
function calibrating(sample) {
  const [name, seconds] = STEPS[camera.step];
  camera.samples[name].push(sample);
  if (sample.t - camera.stepSince < seconds) return;
  camera.step += 1;
  camera.stepSince = sample.t;
  if (camera.step < STEPS.length) {
    element("camera-calibration").textContent = STEPS[camera.step][2];
    return;
  }
  const s = camera.samples;
  const fitted = calibrate({ still: s.still, nods: s.nods, shakes: s.shakes });
  if (fitted.problems.length) {
    element("camera-calibration").textContent = `Again, please: ${fitted.problems.join("; ")}. ${STEPS[0][2]}`;
    camera.samples = { still: [], nods: [], shakes: [] };
    camera.step = 0;
    return;
  }
  camera.head = new HeadGestures(fitted.settings);
  element("camera-calibration").textContent = "Calibrated: nod or shake for feedback, hold a hand pose still to guide.";
}

/** @param {any} results */
function onHands(results) {
  preview(results.multiHandLandmarks ?? []);
  const pose = camera.poses.push(handsFromMediaPipe(results, camera.aspect, false));
  if (!pose) return;
  seen(`Seen: a pose of ${pose.hands.map((h) => `the ${h.side} hand`).join(" and ")}, held still.`);
  send({ type: "pose", hands: pose.hands });
}

/** Longest wait (ms) for the camera's next frame before the loop looks again: a camera
 * that stalls, or a browser without frame callbacks, never stops the loop for long. */
const FRAME_WAIT_MS = 250;

/**
 * The camera's frames as they come (requestVideoFrameCallback): how many have come, how
 * many the loop has taken, and the loop's wake-up while it waits for one.
 * @type {{came: number, taken: number, wake: (() => void) | null, handle: number | null}}
 */
const frames = { came: 0, taken: 0, wake: null, handle: null };

/** @param {HTMLVideoElement} video */
function watchFrames(video) {
  if (!("requestVideoFrameCallback" in video)) return;
  if (frames.handle !== null) video.cancelVideoFrameCallback(frames.handle);
  const came = () => {
    frames.came += 1;
    frames.wake?.();
    frames.handle = camera.running ? video.requestVideoFrameCallback(came) : null;
  };
  frames.handle = video.requestVideoFrameCallback(came);
}

/**
 * Resolves once a frame has come that the loop has not taken (at once if one came while
 * a tracker ran), so each frame is given to a tracker once: looking again before a new
 * frame would run the model on the same picture, taking a core from the rest of the page.
 * @returns {Promise<void>}
 */
function nextFrame() {
  return new Promise((resolve) => {
    const take = () => {
      clearTimeout(timer);
      frames.wake = null;
      frames.taken = frames.came;
      resolve();
    };
    const timer = setTimeout(take, FRAME_WAIT_MS);
    if (frames.came > frames.taken) take();
    else frames.wake = take;
  });
}

/** Frames given to the face tracker, counted to show its rate. */
const rate = { since: 0, frames: 0 };

/** Count a frame given to the face tracker, and each second show the rate as text. */
function countFaceFrame() {
  const now = performance.now();
  if (rate.frames === 0) rate.since = now;
  rate.frames += 1;
  if (now - rate.since < 1000) return;
  const fps = ((rate.frames - 1) * 1000) / (now - rate.since);
  const shown = element("camera-rate");
  shown.textContent = `Face tracked at ${fps.toFixed(1)} frames a second.`;
  shown.hidden = false;
  rate.frames = 0;
}

/** Frame by frame: the face while feedback is wanted (or calibrating), hands while guidance is. */
async function track() {
  const video = /** @type {HTMLVideoElement} */ (element("camera-video"));
  const input = camera.input;
  const context = input.getContext("2d");
  watchFrames(video);
  while (camera.running) {
    await nextFrame();
    if (!camera.running) break;
    const phase = state.view?.phase;
    const tracking = !camera.head || phase === "feedback" || phase === "guidance";
    if (tracking && context) context.drawImage(video, 0, 0, input.width, input.height);
    if (!camera.head || phase === "feedback") {
      countFaceFrame();
      await camera.face.send({ image: input });
    } else if (phase === "guidance") await camera.hands.send({ image: input });
    else camera.poses.push([]);  // no pose is held across a step
  }
}

async function start() {
  const button = /** @type {HTMLButtonElement} */ (element("camera-start"));
  button.disabled = true;
  element("camera-calibration").textContent = "Starting the camera…";
  try {
    camera.stream = await navigator.mediaDevices.getUserMedia({ video: true, audio: false });
    const video = /** @type {HTMLVideoElement} */ (element("camera-video"));
    video.srcObject = camera.stream;
    await video.play();
    camera.aspect = video.videoWidth / Math.max(video.videoHeight, 1);
    camera.input.width = Math.min(INPUT_WIDTH, video.videoWidth);
    camera.input.height = Math.max(1, Math.round(camera.input.width / camera.aspect));
    const shown = /** @type {HTMLCanvasElement} */ (element("camera-preview"));
    shown.width = PREVIEW_WIDTH;
    shown.height = Math.round(PREVIEW_WIDTH / camera.aspect);
    element("camera-preview-toggle").hidden = false;
    element("camera-indicator").hidden = false;
    element("camera-stop").hidden = false;
    button.hidden = true;
    element("camera-calibration").textContent = "Loading the face and hand trackers…";
    camera.face ??= await solution("face_mesh", "FaceMesh", { maxNumFaces: 1, refineLandmarks: false });
    camera.face.onResults(onFace);
    camera.hands ??= await solution("hands", "Hands", { maxNumHands: 2, modelComplexity: 0 });
    camera.hands.onResults(onHands);
    camera.samples = { still: [], nods: [], shakes: [] };
    camera.step = 0;
    camera.stepSince = performance.now() / 1000;
    camera.head = null;
    rate.frames = 0;
    element("camera-calibration").textContent = STEPS[0][2];
    camera.running = true;
    await track();
  } catch (error) {
    stop();
    say(`The camera could not start: ${error}`, "error");
  }
}

function stop() {
  camera.running = false;
  camera.stream?.getTracks().forEach((t) => t.stop());
  camera.stream = null;
  element("camera-indicator").hidden = true;
  element("camera-stop").hidden = true;
  element("camera-preview-toggle").hidden = true;
  element("camera-preview").hidden = true;
  camera.preview = false;
  element("camera-rate").textContent = "";
  element("camera-rate").hidden = true;
  const button = /** @type {HTMLButtonElement} */ (element("camera-start"));
  button.hidden = false;
  button.disabled = false;
  element("camera-calibration").textContent = "The camera is off.";
}

/** MediaPipe's hand landmarks joined as the hand's bones: the fingers from the wrist, the palm. */
const BONES = [[0, 1, 2, 3, 4], [0, 5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16],
  [0, 17, 18, 19, 20], [5, 9, 13, 17]];

/**
 * A picture of a pose (its hands side by side, y down as seen), fitted into a box
 * `size` high; each hand's bones are one polyline, for a reader's check as well.
 * @param {PosePicture} hands
 * @param {number} size
 * @param {string} label  its accessible name
 */
function posePicture(hands, size, label) {
  // Each hand moved right of the one before, half a palm radius apart.
  /** @type {Array<Array<[number, number]>>} */
  const placed = [];
  let right = -Infinity;
  for (const hand of hands) {
    const xs = hand.map((p) => p[0]);
    const shift = right === -Infinity ? 0 : right + 0.5 - Math.min(...xs);
    placed.push(hand.map(([x, y]) => [x + shift, y]));
    right = Math.max(...xs) + shift;
  }
  const points = placed.flat();
  const xs = points.map((p) => p[0]), ys = points.map((p) => p[1]);
  const minX = Math.min(...xs), minY = Math.min(...ys);
  const span = Math.max(Math.max(...ys) - minY, 1e-9);
  const margin = size * 0.1, scale = (size - 2 * margin) / span;
  const width = Math.ceil((Math.max(...xs) - minX) * scale + 2 * margin);
  const lines = placed.flatMap((hand) => BONES.map((bone) => bone.map((i) =>
    `${(margin + (hand[i][0] - minX) * scale).toFixed(1)},${(margin + (hand[i][1] - minY) * scale).toFixed(1)}`,
  ).join(" ")));
  return html`<svg class="pose-picture" viewBox="0 0 ${width} ${size}" width="${width}" height="${size}" role="img" aria-label="${label}" fill="none" stroke="currentColor" stroke-width="1.5">${
    lines.map((points) => html`<polyline points="${points}"></polyline>`)}</svg>`;
}

/**
 * The camera's controls, what it saw, and the robot's pose gestures.
 * @param {View} view
 */
export function build(view) {
  if (!view.camera) throw new Error("a camera session's view has its camera part");
  element("palette").replaceChildren();
  setMarkup(element("signal-input"), html`<div id="camera-panel">
    <p>Nod or shake at the camera for feedback; hold a hand pose still for a moment to guide the robot. The keys (y, n, space, z) work as ever. Video stays in this browser: only what was recognised is sent.</p>
    <button id="camera-start" type="button">Start the camera</button>
    <button id="camera-stop" type="button" hidden>Stop the camera</button>
    <span id="camera-indicator" class="camera-on" role="status" hidden>● Camera on</span>
    <p id="camera-calibration" class="note" aria-live="polite">The camera is off.</p>
    <div id="camera-seen" role="status" aria-live="polite">Nothing seen yet.</div>
    <div id="camera-reading" role="status" aria-live="polite" data-seq="-1" data-gesture="-1" data-new="">No pose read yet.</div>
    <p id="camera-rate" class="note" hidden></p>
    <button id="camera-preview-toggle" type="button" aria-pressed="false" hidden>Show the landmarks</button>
    <canvas id="camera-preview" width="${PREVIEW_WIDTH}" height="144" data-points="0" hidden
      aria-label="What the trackers see: the camera's frame with the landmarks found, drawn in this page only"></canvas>
    <video id="camera-video" muted playsinline hidden></video></div>`);
  setMarkup(element("signal-beliefs"), html`<div id="camera-gestures-panel">
    <h3>The robot's pose gestures</h3>
    <p class="note">Each group of poses the robot has found, and what it believes the group means.</p>
    <ul id="camera-gestures"></ul></div>`);
  element("camera-start").onclick = () => { start(); };
  element("camera-stop").onclick = stop;
  element("camera-preview-toggle").onclick = togglePreview;
}

/** @param {View} view */
export function draw(view) {
  const part = view.camera;
  if (!part) return;
  const names = view.action_names;
  const list = element("camera-gestures");
  list.replaceChildren(...part.gestures.map((g) => {
    const item = document.createElement("li");
    item.dataset.gesture = String(g.gesture);
    setMarkup(item, html`${posePicture(g.picture, 40, `pose gesture ${g.gesture + 1}, its latest pose`)} <span>${
      `pose gesture ${g.gesture + 1}: ${g.poses} pose(s), means ${names[g.meaning] ?? "nothing yet"}`}</span>`);
    return item;
  }));
  const reading = part.last_reading;
  const box = element("camera-reading");
  if (!reading) {
    box.dataset.seq = "-1";
    box.dataset.gesture = "-1";
    box.textContent = "No pose read yet.";
    return;
  }
  if (box.dataset.seq === String(reading.seq)) return;
  box.dataset.seq = String(reading.seq);
  box.dataset.gesture = String(reading.gesture);
  box.dataset.new = String(reading.new);
  setMarkup(box, html`${posePicture(reading.picture, 48, "the pose last read")} <span>Read as ${
    reading.new ? `a new gesture (pose gesture ${reading.gesture + 1})` : `pose gesture ${reading.gesture + 1}`}.</span>`);
}
