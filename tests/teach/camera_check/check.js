// @ts-nocheck -- a test page; the modules it drives are the checked ones.
import { HeadGestures, calibrate, noseOffset } from "/camera/head_gestures.js";

const params = new URLSearchParams(location.search);
const fps = Number(params.get("fps"));
const bits = Number(params.get("bits"));
const total = Number(params.get("frames"));
const windows = JSON.parse(params.get("calibration")); // frame ranges
const from = Number(params.get("from"));
const lead = Number(params.get("lead")); // a start this early in the clip needs no wait
// For the frame-rate benchmark (defaults: what the test runs): "none" runs the frame loop
// without the model (the baseline); `width` is the width of the image the model is given
// (0: the camera's own); `refine` asks FaceMesh for its refined (iris) landmarks.
const model = params.get("model") || "face";
const inputWidth = Number(params.get("width") || 0);
const refine = params.get("refine") === "1";
// What the page does per frame besides the model, for the benchmark to compare:
// `read` "full" copies the whole frame into a readable canvas for the barcode and the
// model's input is scaled from that copy; "band" copies only the barcode's band into a
// small canvas and scales the model's input straight from the video, as the console
// does. `wait` "poll" looks for a new frame every 5 ms (a copy and a barcode read each
// time); "rvfc" waits for the video's next frame (requestVideoFrameCallback). `every`
// gives the model one new frame in that many; `selfie`, `detection` and `tracking` are
// FaceMesh's options of those names.
const read = params.get("read") || "full";
const wait = params.get("wait") || "poll";
const every = Number(params.get("every") || 1);
const selfie = params.get("selfie") === "1";
const detection = Number(params.get("detection") || 0.5);
const tracking = Number(params.get("tracking") || 0.5);

const state = {
  phase: "starting",
  samples: [],
  events: [],
  lost: 0,
  processed: 0,
  seconds: 0,
  sendSeconds: 0,
  inputSize: null,
  initSeconds: 0,
  error: null,
  done: false,
};
window.cameraCheck = state;

const video = document.getElementById("video");
const canvas = document.getElementById("canvas");
const context = canvas.getContext("2d", { willReadFrequently: true });
const input = document.createElement("canvas");
const inputContext = input.getContext("2d");

// The barcode's band alone, `BAND` pixels a block across and one row high: a block's
// centre pixel lies a full half block from its edges, so no blend of two blocks reaches it.
const BAND = 8;
const band = document.createElement("canvas");
const bandContext = band.getContext("2d", { willReadFrequently: true });

function readBarcode() {
  // The bottom band: `bits` blocks across, white for 1, most significant first.
  if (read === "band") {
    const y = Math.round(video.videoHeight - video.videoHeight / 45);
    bandContext.drawImage(video, 0, y, video.videoWidth, 1, 0, 0, band.width, 1);
    const data = bandContext.getImageData(0, 0, band.width, 1).data;
    let value = 0;
    for (let b = 0; b < bits; b++) {
      const i = 4 * (b * BAND + BAND / 2);
      value = value * 2 + (data[i] + data[i + 1] + data[i + 2] > 3 * 128 ? 1 : 0);
    }
    return value;
  }
  context.drawImage(video, 0, 0, canvas.width, canvas.height);
  const w = canvas.width;
  const h = canvas.height;
  const y = Math.round(h - h / 45);
  let value = 0;
  for (let b = 0; b < bits; b++) {
    const x = Math.round(((b + 0.5) * w) / bits);
    const [r, g, bl] = context.getImageData(x, y, 1, 1).data;
    value = value * 2 + (r + g + bl > 3 * 128 ? 1 : 0);
  }
  return value;
}

/** The video's next frame (`rvfc`), or a short pause (`poll`). */
function nextFrame() {
  if (wait === "rvfc") return new Promise((r) => video.requestVideoFrameCallback(() => r()));
  return new Promise((r) => setTimeout(r, 5));
}

function within(frame, [a, b]) {
  return frame >= a && frame <= b;
}

let gestures = null;
let current = -1;
let lastResult = null;

function record(frame, offset) {
  if (offset === null) {
    state.lost += 1;
    return;
  }
  const sample = { t: frame / fps, x: offset.x, y: offset.y };
  state.samples.push({ frame, ...sample });
  if (gestures === null && frame >= from) {
    const pick = (name) => state.samples.filter((s) => within(s.frame, windows[name]));
    const fitted = calibrate({ still: pick("still"), nods: pick("nods"), shakes: pick("shakes") });
    state.calibration = fitted;
    gestures = new HeadGestures(fitted.settings);
  }
  if (gestures !== null) {
    const event = gestures.push(sample);
    if (event) state.events.push({ frame, value: event.value, start: event.start * fps });
  }
}

async function main() {
  const faceMesh = new window.FaceMesh({
    locateFile: (file) => `/vendor/mediapipe/face_mesh/${file}`,
  });
  faceMesh.setOptions({
    maxNumFaces: 1,
    refineLandmarks: refine,
    selfieMode: selfie,
    useCpuInference: true,
    minDetectionConfidence: detection,
    minTrackingConfidence: tracking,
  });
  faceMesh.onResults((results) => {
    const face = results.multiFaceLandmarks && results.multiFaceLandmarks[0];
    lastResult = face ? noseOffset(face, canvas.width / canvas.height) : null;
  });
  const started = performance.now();
  if (model !== "none") await faceMesh.initialize();
  state.initSeconds = (performance.now() - started) / 1000;
  const stream = await navigator.mediaDevices.getUserMedia({ video: true });
  video.srcObject = stream;
  await video.play();
  canvas.width = video.videoWidth;
  canvas.height = video.videoHeight;
  band.width = bits * BAND;
  band.height = 1;
  input.width = inputWidth || canvas.width;
  input.height = Math.round((input.width * canvas.height) / canvas.width);
  state.inputSize = [input.width, input.height];
  state.phase = "waiting";
  let previous = -1;
  let recordingSince = 0;
  let fresh = 0; // new frames seen while recording, for `every`
  while (!state.done) {
    const frame = readBarcode();
    if (frame === previous) {
      await nextFrame();
      continue;
    }
    const wrapped = frame < previous;
    previous = frame;
    if (state.phase === "waiting") {
      if (!wrapped && !(state.processed === 0 && frame < lead)) continue;
      state.phase = "recording";
      recordingSince = performance.now();
    } else if (wrapped || frame >= total - 1) {
      state.done = true;
      break;
    }
    fresh += 1;
    if ((fresh - 1) % every !== 0) continue;
    current = frame;
    lastResult = null;
    const sending = performance.now();
    if (model !== "none") {
      const source = read === "band" ? video : canvas;
      let image = source;
      if (inputWidth) {
        inputContext.drawImage(source, 0, 0, input.width, input.height);
        image = input;
      }
      await faceMesh.send({ image });
    }
    state.sendSeconds += (performance.now() - sending) / 1000;
    state.processed += 1;
    record(current, lastResult);
    state.seconds = (performance.now() - recordingSince) / 1000;
  }
  stream.getTracks().forEach((t) => t.stop());
}

main().catch((error) => {
  state.error = String(error && error.stack ? error.stack : error);
  state.done = true;
});
