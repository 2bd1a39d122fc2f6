"""A fake camera's clip of nods and shakes, made at run time, and the page that watches it.

The clip is made from matplotlib's sample photograph of Grace Hopper: her face is turned
(a cylindrical warp of the face, the centre moving most, the edges least, as a head
turning) in nods and shakes, and each frame's index is burned into its bottom rows as a
barcode, so that what a page recognised is matched to the truth by frame whatever frames
it dropped. The check page (``camera_check/``) and the package's camera modules and
vendored MediaPipe are served from 127.0.0.1 by :class:`StaticServer`.

Shared by the Chromium tests (tests/teach/test_camera_browser.py) and the frame-rate
benchmark (benchmarks/bench_camera.py); it needs numpy and matplotlib, not pytest.
"""

from __future__ import annotations

import http.server
import threading
import time
import urllib.parse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

PACKAGE_STATIC = Path(__file__).parents[2] / "src" / "svfb" / "teach" / "static"
PAGE = Path(__file__).parent / "camera_check"
CHROMIUM = Path("/usr/bin/chromium")
BITS = 10

# The photograph's face: its centre (the nose) and half its width and height, in pixels
# of the 360 x 270 crop taken from (82, 95).
CROP = (82, 95, 360, 270)
FACE = (180.0, 145.0, 100.0, 115.0)

# still seconds, then (gesture, seconds of stillness after it); a gesture is two swings
# at 2 Hz (one second). The first two nods and two shakes are the calibration.
SCRIPT = [
    ("still", 3.0),
    ("nod", 0.8),
    ("nod", 0.8),
    ("shake", 0.8),
    ("shake", 1.5),
    ("nod", 1.5),
    ("shake", 2.0),
    ("shake", 1.2),
    ("nod", 2.5),
]
DEGREES = {"nod": 14.0, "shake": 18.0}


@dataclass(frozen=True)
class Clip:
    """A clip written to ``path``: its frames, and each gesture's (value, first, last frame)."""

    path: Path
    n_frames: int
    events: list[tuple[int, int, int]]
    fps: int  # frames per second of head motion: the truth is in frames at this rate
    playback_fps: int  # the rate the fake camera plays it at
    script: tuple[tuple[str, float], ...] = tuple(SCRIPT)

    def calibration(self) -> dict[str, list[int]]:
        """The frame windows of the calibration: still, then two nods, then two shakes."""
        events = self.events
        return {
            "still": [0, int(self.script[0][1] * self.fps) - 1],
            "nods": [events[0][1] - 3, events[1][2] + 3],
            "shakes": [events[2][1] - 3, events[3][2] + 3],
        }

    def start_from(self) -> int:
        """The first frame after the calibration's gestures: events are counted from here."""
        return self.events[3][2] + 8


def timeline(
    fps: int, script: Sequence[tuple[str, float]] = SCRIPT
) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int, int]]]:
    """Yaw and pitch (radians) per frame, and each gesture's (value, first, last frame)."""
    frames: list[tuple[float, float]] = []
    events = []
    for kind, seconds in script:
        if kind != "still":
            first = len(frames)
            for k in range(fps):
                swing = np.radians(DEGREES[kind]) * np.sin(2 * np.pi * 2 * k / fps)
                frames.append((swing, 0.0) if kind == "shake" else (0.0, swing))
            events.append((1 if kind == "nod" else -1, first, len(frames) - 1))
        frames.extend([(0.0, 0.0)] * round(seconds * fps))
    yaw, pitch = np.array(frames).T
    return yaw, pitch, events


def turned(image: np.ndarray, yaw: float, pitch: float) -> np.ndarray:
    """The face turned by ``yaw`` and ``pitch`` on a cylinder, blended out at its edges."""
    h, w = image.shape[:2]
    cx, cy, a, b = FACE
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    u, v = (x - cx) / a, (y - cy) / b
    weight = np.clip(1.0 - (u**2 + v**2), 0.0, 1.0) ** 0.5
    uc, vc = np.clip(u, -1, 1), np.clip(v, -1, 1)
    # An output point at u came from the point whose angle on the cylinder is asin(u) - yaw.
    su = np.sin(np.arcsin(uc) - yaw)
    sv = np.sin(np.arcsin(vc) - pitch)
    sx = cx + a * (u + weight * (su - uc))
    sy = cy + b * (v + weight * (sv - vc))
    return bilinear(image, sx, sy)


def bilinear(image: np.ndarray, sx: np.ndarray, sy: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    sx, sy = np.clip(sx, 0, w - 1.001), np.clip(sy, 0, h - 1.001)
    x0, y0 = sx.astype(int), sy.astype(int)
    fx, fy = (sx - x0)[..., None], (sy - y0)[..., None]
    top = image[y0, x0] * (1 - fx) + image[y0, x0 + 1] * fx
    bottom = image[y0 + 1, x0] * (1 - fx) + image[y0 + 1, x0 + 1] * fx
    return top * (1 - fy) + bottom * fy


def scaled(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """``image`` resampled to ``width`` x ``height`` (a webcam's frame size)."""
    h, w = image.shape[:2]
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    return bilinear(image, (x + 0.5) * w / width - 0.5, (y + 0.5) * h / height - 0.5)


def burn_barcode(frame: np.ndarray, index: int) -> None:
    h, w = frame.shape[:2]
    band = slice(h - h // 22, h)
    for b in range(BITS):
        bit = (index >> (BITS - 1 - b)) & 1
        frame[band, b * w // BITS : (b + 1) * w // BITS] = 255.0 if bit else 0.0


def write_y4m(path: Path, frames: list[np.ndarray], playback_fps: int) -> None:
    """4:2:0 YUV (BT.601, full range, as JPEG) frames in a YUV4MPEG2 file."""
    h, w = frames[0].shape[:2]
    with path.open("wb") as out:
        out.write(f"YUV4MPEG2 W{w} H{h} F{playback_fps}:1 Ip A1:1 C420jpeg\n".encode())
        for rgb in frames:
            r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
            luma = 0.299 * r + 0.587 * g + 0.114 * b
            cb = 128 - 0.168736 * r - 0.331264 * g + 0.5 * b
            cr = 128 + 0.5 * r - 0.418688 * g - 0.081312 * b

            def half(c: np.ndarray) -> np.ndarray:
                return c.reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))

            out.write(b"FRAME\n")
            for plane in (luma, half(cb), half(cr)):
                out.write(np.clip(np.rint(plane), 0, 255).astype(np.uint8).tobytes())


def make_clip(
    path: Path,
    fps: int,
    playback_fps: int,
    size: tuple[int, int] | None = None,
    script: Sequence[tuple[str, float]] = SCRIPT,
) -> Clip:
    """The clip of ``script`` (:data:`SCRIPT` unless given) at ``fps`` frames a second of
    motion, played at ``playback_fps`` (below ``fps``: slow motion), ``size`` (width,
    height) or the crop's."""
    import matplotlib.cbook
    import matplotlib.image

    photo = matplotlib.image.imread(
        matplotlib.cbook.get_sample_data("grace_hopper.jpg", asfileobj=False)
    )
    x0, y0, w, h = CROP
    face = photo[y0 : y0 + h, x0 : x0 + w].astype(np.float64)
    yaw, pitch, events = timeline(fps, script)
    frames = []
    for i, (a, b) in enumerate(zip(yaw, pitch, strict=True)):
        frame = turned(face, a, b) if (a or b) else face.copy()
        if size is not None:
            frame = scaled(frame, *size)
        burn_barcode(frame, i)
        frames.append(frame)
    write_y4m(path, frames, playback_fps)
    return Clip(path, len(frames), events, fps, playback_fps, tuple(script))


class _Handler(http.server.SimpleHTTPRequestHandler):
    """The check page at /, the camera modules at /camera/, the vendored files at /vendor/."""

    roots: ClassVar[dict[str, Path]] = {
        "/camera/": PACKAGE_STATIC / "camera",
        "/vendor/": PACKAGE_STATIC / "vendor",
    }

    def translate_path(self, path: str) -> str:
        clean = urllib.parse.urlsplit(path).path
        for prefix, root in self.roots.items():
            if clean.startswith(prefix):
                return str(root / urllib.parse.unquote(clean[len(prefix) :]))
        return str(PAGE / urllib.parse.unquote(clean.lstrip("/") or "index.html"))

    def log_message(self, *args) -> None:  # keep the output quiet
        pass


_Handler.extensions_map = {
    **_Handler.extensions_map,
    ".wasm": "application/wasm",
    ".js": "text/javascript",
}


def launch(playwright, *extra: str):
    return playwright.chromium.launch(
        executable_path=str(CHROMIUM),
        headless=True,
        args=[
            "--no-sandbox",
            "--use-fake-ui-for-media-stream",
            "--use-fake-device-for-media-stream",
            # WebGL on SwiftShader: the solutions crash without WebGL, even on the CPU.
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--no-first-run",
            *extra,
        ],
    )


class StaticServer:
    """The check pages and the package's static files from 127.0.0.1, in a thread."""

    def __enter__(self) -> str:
        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()


def wait_for(page, expression: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if page.evaluate(expression):
            return
        time.sleep(0.5)


def match_events(
    clip: Clip, found: list[dict], start_from: int
) -> tuple[list[float | None], list[dict]]:
    """For each true gesture from ``start_from`` on: seconds from its first frame to the
    one event of its value recognised within it (up to 3 frames after), None if there is
    none or more than one; and the events that match no gesture (false events)."""
    latencies: list[float | None] = []
    used: list[int] = []
    for value, first, last in (e for e in clip.events if e[1] >= start_from):
        hits = [
            i
            for i, e in enumerate(found)
            if e["value"] == value and first <= e["frame"] <= last + 3
        ]
        latencies.append((found[hits[0]]["frame"] - first) / clip.fps if len(hits) == 1 else None)
        used.extend(hits)
    return latencies, [e for i, e in enumerate(found) if i not in used]
