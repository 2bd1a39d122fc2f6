"""Chromium's fake camera through the vendored FaceMesh and the head recogniser.

The clip is made here, at test time, from matplotlib's sample photograph of Grace Hopper:
her face is turned (a cylindrical warp of the face, the centre moving most, the edges
least, as a head turning) in nods and shakes, and each frame's index is burned into its
bottom rows as a barcode, so that what the page recognised is matched to the truth by
frame whatever frames it dropped. The page is served from 127.0.0.1 and must fetch
nothing from anywhere else. Frames per second are recorded, not asserted.
"""

from __future__ import annotations

import http.server
import json
import threading
import time
import urllib.parse
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from conftest import CHROMIUM, Server, have_chromium

PACKAGE_STATIC = Path(__file__).parents[2] / "src" / "svfb" / "teach" / "static"
PAGE = Path(__file__).parent / "camera_check"
FPS = 15
"""The clip's frames per second of head motion: its truth is in frames at this rate."""
PLAYBACK_FPS = 5
"""The rate the fake camera plays it at: slow motion, so that a machine loaded by other
work (FaceMesh ran at 4 fps on 2 busy cores) still sees most frames of every swing."""
BITS = 10
TIMEOUT_S = 200

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]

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


def timeline() -> tuple[np.ndarray, np.ndarray, list[tuple[int, int, int]]]:
    """Yaw and pitch (radians) per frame, and each gesture's (value, first, last frame)."""
    frames: list[tuple[float, float]] = []
    events = []
    for kind, seconds in SCRIPT:
        if kind != "still":
            first = len(frames)
            for k in range(FPS):
                swing = np.radians(DEGREES[kind]) * np.sin(2 * np.pi * 2 * k / FPS)
                frames.append((swing, 0.0) if kind == "shake" else (0.0, swing))
            events.append((1 if kind == "nod" else -1, first, len(frames) - 1))
        frames.extend([(0.0, 0.0)] * round(seconds * FPS))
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


def burn_barcode(frame: np.ndarray, index: int) -> None:
    h, w = frame.shape[:2]
    band = slice(h - h // 22, h)
    for b in range(BITS):
        bit = (index >> (BITS - 1 - b)) & 1
        frame[band, b * w // BITS : (b + 1) * w // BITS] = 255.0 if bit else 0.0


def write_y4m(path: Path, frames: list[np.ndarray]) -> None:
    """4:2:0 YUV (BT.601, full range, as JPEG) frames in a YUV4MPEG2 file."""
    h, w = frames[0].shape[:2]
    with path.open("wb") as out:
        out.write(f"YUV4MPEG2 W{w} H{h} F{PLAYBACK_FPS}:1 Ip A1:1 C420jpeg\n".encode())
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


def make_clip(path: Path) -> tuple[int, list[tuple[int, int, int]]]:
    import matplotlib.cbook
    import matplotlib.image

    photo = matplotlib.image.imread(
        matplotlib.cbook.get_sample_data("grace_hopper.jpg", asfileobj=False)
    )
    x0, y0, w, h = CROP
    face = photo[y0 : y0 + h, x0 : x0 + w].astype(np.float64)
    yaw, pitch, events = timeline()
    frames = []
    for i, (a, b) in enumerate(zip(yaw, pitch, strict=True)):
        frame = turned(face, a, b) if (a or b) else face.copy()
        burn_barcode(frame, i)
        frames.append(frame)
    write_y4m(path, frames)
    return len(frames), events


class _Handler(http.server.SimpleHTTPRequestHandler):
    """The test page at /, the camera modules at /camera/, the vendored files at /vendor/."""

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

    def log_message(self, *args) -> None:  # keep the test's output quiet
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
    """The test pages and the package's static files from 127.0.0.1, in a thread."""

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


def test_the_vendored_hands_load_offline_and_run_on_the_cpu():
    from playwright.sync_api import sync_playwright

    requests: list[str] = []
    with StaticServer() as origin, sync_playwright() as playwright:
        browser = launch(playwright)
        page = browser.new_page()
        page.on("request", lambda request: requests.append(request.url))
        page.goto(f"{origin}/hands.html")
        wait_for(page, "window.handsCheck && window.handsCheck.done", 90)
        seen = page.evaluate("window.handsCheck")
        browser.close()
    assert seen["error"] is None, seen["error"]
    assert seen["done"] and seen["hands"] == [0] * 8
    times = sorted(seen["frameSeconds"])
    print(
        f"hands check: initialised in {seen['initSeconds']:.2f} s, "
        f"{1000 * times[len(times) // 2]:.0f} ms per frame (median of 8, no hand in view)"
    )
    assert [url for url in requests if not url.startswith(origin + "/")] == []


def test_nods_and_shakes_on_a_fake_camera_are_recognised_offline(tmp_path):
    from playwright.sync_api import sync_playwright

    clip = tmp_path / "clip.y4m"
    n_frames, events = make_clip(clip)
    calibration = {
        "still": [0, int(SCRIPT[0][1] * FPS) - 1],
        "nods": [events[0][1] - 3, events[1][2] + 3],
        "shakes": [events[2][1] - 3, events[3][2] + 3],
    }
    start_from = events[3][2] + 8
    query = urllib.parse.urlencode(
        {
            "fps": FPS,
            "bits": BITS,
            "frames": n_frames,
            "calibration": json.dumps(calibration),
            "from": start_from,
            "lead": calibration["still"][1] // 2,
        }
    )
    requests: list[str] = []
    with StaticServer() as origin, sync_playwright() as playwright:
        browser = launch(playwright, f"--use-file-for-fake-video-capture={clip}")
        page = browser.new_page()
        page.on("request", lambda request: requests.append(request.url))
        page.goto(f"{origin}/index.html?{query}")
        wait_for(page, "window.cameraCheck && window.cameraCheck.done", TIMEOUT_S)
        seen = page.evaluate("window.cameraCheck")
        browser.close()

    if seen is not None:
        (tmp_path / "seen.json").write_text(json.dumps(seen))  # for a failure's post-mortem
    assert seen is not None and seen["error"] is None, seen and seen["error"]
    assert seen["done"], f"the page did not finish within {TIMEOUT_S} s: {seen['phase']}"
    fps = seen["processed"] / max(seen["seconds"], 1e-9)
    print(
        f"camera check: {seen['processed']} of {n_frames} frames processed, {fps:.1f} fps "
        f"(the clip played at {PLAYBACK_FPS} fps), FaceMesh initialised in "
        f"{seen['initSeconds']:.2f} s, face lost in {seen['lost']}"
    )
    assert seen["calibration"]["problems"] == []
    truth = [e for e in events if e[1] >= start_from]
    found = seen["events"]
    print("truth", truth, "found", [(e["value"], e["frame"]) for e in found])
    matched = []
    for value, first, last in truth:
        hits = [e for e in found if e["value"] == value and first <= e["frame"] <= last + 3]
        assert len(hits) == 1, (value, first, last, found)
        matched.append((hits[0]["frame"] - first) / FPS)
    assert len(found) == len(truth), f"false events: {found}"
    print(f"latency after each gesture began: {[round(x, 2) for x in matched]} s")
    off_origin = [url for url in requests if not url.startswith(origin + "/")]
    assert off_origin == []


def test_the_console_starts_the_camera_on_a_click_and_shows_it_is_on(tmp_path):
    """In ``svfb teach --signals camera``: nothing of the camera before the click; after it,
    the trackers load from the console's own origin, the indicator shows, and calibration
    begins on the fake camera; stopping turns the camera off and the keyboard still works."""
    from playwright.sync_api import sync_playwright

    flags = ("--db", str(tmp_path / "t.db"), "--signals", "camera", "--pace", "teacher")
    server = Server(*flags, "--condition", "small", "--resume", "no", "--seed", "2")
    problems: list[str] = []
    loaded: list[str] = []
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_page()
            page.on("pageerror", lambda error: problems.append(f"page error: {error}"))
            page.on(
                "console",
                lambda m: (
                    problems.append(f"console error: {m.text}") if m.type == "error" else None
                ),
            )
            page.on("requestfailed", lambda r: problems.append(f"failed: {r.url}"))
            page.on(
                "response",
                lambda r: problems.append(f"{r.status}: {r.url}") if r.status >= 400 else None,
            )
            page.on("request", lambda r: loaded.append(r.url))
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_S * 1000)
            page.keyboard.press("Escape")  # the first-run guide
            assert page.is_hidden("#camera-indicator")
            assert not any("/vendor/" in u for u in loaded)
            page.click("#camera-start")
            page.wait_for_selector("#camera-indicator:visible", timeout=TIMEOUT_S * 1000)
            page.wait_for_function(
                "document.getElementById('camera-calibration').textContent.includes('still')",
                timeout=TIMEOUT_S * 1000,
            )
            assert any("/static/vendor/mediapipe/face_mesh/" in u for u in loaded)
            assert any("/static/vendor/mediapipe/hands/" in u for u in loaded)
            page.click("#camera-stop")
            assert page.is_hidden("#camera-indicator") and page.is_visible("#camera-start")
            live = page.evaluate(
                "() => { const v = document.getElementById('camera-video');"
                " return v.srcObject ? v.srcObject.getTracks().filter(t => t.readyState === 'live').length : 0; }"
            )
            assert live == 0
            # The keyboard beside the camera: place an object, act unguided, nod by key.
            page.click("#objects button[data-object='0']")
            page.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_S * 1000)
            page.keyboard.press(" ")
            page.wait_for_function(
                "document.getElementById('phase').dataset.phase === 'feedback'",
                timeout=TIMEOUT_S * 1000,
            )
            page.keyboard.press("y")
            page.wait_for_function(
                "document.getElementById('c-steps').textContent === '1'", timeout=TIMEOUT_S * 1000
            )
            browser.close()
    finally:
        server.stop()
    assert problems == []
    origin = f"http://127.0.0.1:{server.port}/"
    assert all(u.startswith(origin) for u in loaded), [
        u for u in loaded if not u.startswith(origin)
    ]
