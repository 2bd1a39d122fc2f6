"""FaceMesh frames per second and head-gesture latency in headless Chromium, on a fake camera.

Run: ``.venv/bin/python benchmarks/bench_camera.py [--fps 15] [--size 640x480]``. Needs
Chromium at /usr/bin/chromium and playwright (the test extras).

A clip of nods and shakes is made here, in real time (``--fps`` frames of motion a second,
played at that rate), at a webcam's frame size, each frame's index burned in as a barcode
(tests/teach/camera_clip.py). The check page (tests/teach/camera_check/) reads each new
frame from the fake camera and, per variant, gives it to the vendored FaceMesh on the CPU
(``useCpuInference``, one face) and the head recogniser after calibrating on the clip's
first gestures. Printed per variant, beside the baseline measured in the same run (the
page's frame loop without the model: the frames the camera delivers to the page):

- fps: frames the page processed per second of the clip's playing;
- ms per frame: the mean time of ``faceMesh.send`` (what the frame rate could reach if
  frames came faster);
- gestures: the four after calibration recognised at their frames, false events, and the
  latency from each gesture's first frame to its recognition.

The variants try what should raise the rate: a smaller input image (the model's own
inputs are 192 px, the detector's 128 px), ``refineLandmarks`` off (its iris model)
against on; what the page does per frame besides the model (a copy of the whole frame for
the barcode against its band alone, polling for a new frame every 5 ms against waiting for
it with ``requestVideoFrameCallback``); FaceMesh on every other frame; ``selfieMode``;
the tracker's confidence threshold (below it the face detector runs again). "band +
rvfc" is what the console's page does: the video scaled straight into the model's input,
each new frame awaited. ``--only`` picks variants by a part of their name. The machine's
load is printed before and after and beside each row: other work shares its cores. A
camera plays ``--fps`` frames a second at most, so at 15 every variant that keeps up
reads about 15; ``--fps 30`` shows which can go further.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests" / "teach"))

from camera_clip import BITS, CHROMIUM, StaticServer, launch, make_clip, match_events, wait_for

TIMEOUT_S = 240


@dataclass(frozen=True)
class Variant:
    name: str
    model: str  # "face", or "none": the frame loop alone
    width: int  # the model's input width (0: the camera's frame as it is)
    refine: bool = False
    # The check page's other knobs (camera_check/check.js): read, wait, every, selfie,
    # detection, tracking. Left out: a full-frame copy for the barcode, polled every 5 ms.
    page: tuple[tuple[str, str], ...] = ()


# What the console's page does per frame: the video scaled straight into the model's
# input, the next frame awaited (the check page reads only the barcode's band besides).
LEAN = (("read", "band"), ("wait", "rvfc"))

VARIANTS = (
    Variant("frame loop, no model (baseline)", "none", 0),
    Variant("frame loop, no model, band + rvfc", "none", 0, page=LEAN),
    Variant("FaceMesh, camera frame as is", "face", 0),
    Variant("FaceMesh, input 320 px wide", "face", 320),
    Variant("FaceMesh, input 256 px wide", "face", 256),
    Variant("FaceMesh, input 192 px wide", "face", 192),
    Variant("FaceMesh, input 320 px, refineLandmarks on", "face", 320, True),
    Variant("FaceMesh 256 px, barcode band only", "face", 256, page=(("read", "band"),)),
    Variant("FaceMesh 256 px, rvfc", "face", 256, page=(("wait", "rvfc"),)),
    Variant("FaceMesh 256 px, band + rvfc (the console's)", "face", 256, page=LEAN),
    Variant("FaceMesh 192 px, band + rvfc", "face", 192, page=LEAN),
    Variant("FaceMesh video as is, band + rvfc", "face", 0, page=LEAN),
    Variant(
        "FaceMesh 256 px, band + rvfc, every 2nd frame", "face", 256, page=(*LEAN, ("every", "2"))
    ),
    Variant("FaceMesh 256 px, band + rvfc, selfieMode", "face", 256, page=(*LEAN, ("selfie", "1"))),
    Variant(
        "FaceMesh 256 px, band + rvfc, tracking 0.3", "face", 256, page=(*LEAN, ("tracking", "0.3"))
    ),
    Variant(
        "FaceMesh 256 px, band + rvfc, tracking 0.8", "face", 256, page=(*LEAN, ("tracking", "0.8"))
    ),
)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def measure(clip, variant: Variant) -> dict:
    from playwright.sync_api import sync_playwright

    calibration = clip.calibration()
    query = urllib.parse.urlencode(
        {
            "fps": clip.fps,
            "bits": BITS,
            "frames": clip.n_frames,
            "calibration": json.dumps(calibration),
            "from": clip.start_from(),
            "lead": calibration["still"][1] // 2,
            "model": variant.model,
            "width": variant.width,
            "refine": int(variant.refine),
            **dict(variant.page),
        }
    )
    off_origin: list[str] = []
    with StaticServer() as origin, sync_playwright() as playwright:
        browser = launch(playwright, f"--use-file-for-fake-video-capture={clip.path}")
        page = browser.new_page()
        page.on(
            "request",
            lambda r: off_origin.append(r.url) if not r.url.startswith(origin + "/") else None,
        )
        page.goto(f"{origin}/index.html?{query}")
        wait_for(page, "window.cameraCheck && window.cameraCheck.done", TIMEOUT_S)
        seen = page.evaluate("window.cameraCheck")
        browser.close()
    if seen is None or seen["error"] is not None or not seen["done"]:
        return {"error": "no result" if seen is None else seen["error"] or "timed out"}
    result = {
        "fps": seen["processed"] / max(seen["seconds"], 1e-9),
        "ms": 1000 * seen["sendSeconds"] / max(seen["processed"], 1),
        "processed": seen["processed"],
        "init": seen["initSeconds"],
        "input": seen["inputSize"],
        "off_origin": off_origin,
    }
    if variant.model != "none":
        latencies, false_events = match_events(clip, seen["events"], clip.start_from())
        result |= {
            "latencies": latencies,
            "false": len(false_events),
            "calibration_problems": (seen.get("calibration") or {}).get("problems"),
        }
    return result


def row(variant: Variant, r: dict) -> str:
    if "error" in r:
        return f"{variant.name:<50} failed: {r['error'].splitlines()[0][:80]}"
    text = (
        f"{variant.name:<50} {r['fps']:5.1f} fps  {r['ms']:6.1f} ms/frame  "
        f"input {r['input'][0]}x{r['input'][1]}"
    )
    if "latencies" in r:
        found = [x for x in r["latencies"] if x is not None]
        text += (
            f"  init {r['init']:.1f} s  gestures {len(found)}/{len(r['latencies'])}, "
            f"{r['false']} false"
        )
        if found:
            text += f", latency {min(found):.2f}-{max(found):.2f} s (median {statistics.median(found):.2f})"
        if r["calibration_problems"]:
            text += f"  calibration: {'; '.join(r['calibration_problems'])}"
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--fps", type=int, default=15, help="frames of motion a second, played in real time"
    )
    parser.add_argument("--size", default="640x480", help="the camera's frame size, WIDTHxHEIGHT")
    parser.add_argument("--repeat", type=int, default=1, help="times to measure each variant")
    parser.add_argument(
        "--only", action="append", default=[], help="measure only variants whose name has this"
    )
    args = parser.parse_args()
    if not CHROMIUM.exists():
        print(f"{CHROMIUM} is not installed: nothing measured")
        return 1
    width, height = (int(v) for v in args.size.split("x"))
    print(f"before: {load()}")
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        clip = make_clip(Path(folder) / "clip.y4m", args.fps, args.fps, (width, height))
        print(
            f"clip: {clip.n_frames} frames, {width}x{height}, {args.fps} fps in real time "
            f"({clip.n_frames / args.fps:.1f} s), made in {time.perf_counter() - started:.1f} s"
        )
        for _ in range(args.repeat):
            for variant in VARIANTS:
                if args.only and not any(o in variant.name for o in args.only):
                    continue
                r = measure(clip, variant)
                print(f"{row(variant, r)}  ({load()})", flush=True)
                if r.get("off_origin"):
                    print(f"  requests off the page's origin: {r['off_origin']}")
    print(f"after: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
