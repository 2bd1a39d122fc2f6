"""Chromium's fake camera through the vendored FaceMesh and the head recogniser.

The clip is made at test time (``camera_clip``) from matplotlib's sample photograph of
Grace Hopper: her face is turned in nods and shakes, and each frame's index is burned
into its bottom rows as a barcode, so that what the page recognised is matched to the
truth by frame whatever frames it dropped. The page is served from 127.0.0.1 and must fetch
nothing from anywhere else. Frames per second are recorded, not asserted.
"""

from __future__ import annotations

import json
import urllib.parse

import numpy as np
import pytest
from camera_clip import BITS, StaticServer, launch, make_clip, match_events, wait_for
from conftest import CHROMIUM, Server, have_chromium

from svfb.teach.modes.camera import HEAD
from svfb.teach.store import FEEDBACK, EventStore

FPS = 15
"""The clip's frames per second of head motion: its truth is in frames at this rate."""
PLAYBACK_FPS = 5
"""The rate the fake camera plays it at: slow motion, so that a machine loaded by other
work (FaceMesh ran at 4 fps on 2 busy cores) still sees most frames of every swing."""
TIMEOUT_S = 200

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]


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

    clip = make_clip(tmp_path / "clip.y4m", FPS, PLAYBACK_FPS)
    n_frames, events = clip.n_frames, clip.events
    calibration = clip.calibration()
    start_from = clip.start_from()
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
        browser = launch(playwright, f"--use-file-for-fake-video-capture={clip.path}")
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
    found = seen["events"]
    truth = [e for e in events if e[1] >= start_from]
    print("truth", truth, "found", [(e["value"], e["frame"]) for e in found])
    latencies, false_events = match_events(clip, found, start_from)
    assert len(latencies) == len(truth) == 4 and None not in latencies, (truth, found)
    assert false_events == [], f"false events: {false_events}"
    print(f"latency after each gesture began: {[round(x or 0, 2) for x in latencies]} s")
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


def test_the_landmark_preview_draws_what_facemesh_found_and_nothing_leaves_the_page(tmp_path):
    """The preview is off until asked for; on, it draws FaceMesh's 468 landmarks over the
    frame (in the page only); the console's socket carries only small JSON messages."""
    from playwright.sync_api import sync_playwright

    clip = make_clip(tmp_path / "clip.y4m", FPS, PLAYBACK_FPS)
    flags = ("--db", str(tmp_path / "t.db"), "--signals", "camera", "--pace", "teacher")
    server = Server(*flags, "--condition", "small", "--resume", "no", "--seed", "2")
    sent: list[str] = []
    loaded: list[str] = []
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright, f"--use-file-for-fake-video-capture={clip.path}")
            page = browser.new_page()
            page.on("request", lambda r: loaded.append(r.url))
            page.on("websocket", lambda ws: ws.on("framesent", lambda text: sent.append(text)))
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_S * 1000)
            page.keyboard.press("Escape")  # the first-run guide
            assert page.is_hidden("#camera-preview-toggle") and page.is_hidden("#camera-preview")
            page.click("#camera-start")
            page.wait_for_selector("#camera-preview-toggle:visible", timeout=TIMEOUT_S * 1000)
            assert page.is_hidden("#camera-preview")
            page.click("#camera-preview-toggle")
            assert page.get_attribute("#camera-preview-toggle", "aria-pressed") == "true"
            page.wait_for_function(
                "Number(document.getElementById('camera-preview').dataset.points) >= 468",
                timeout=TIMEOUT_S * 1000,
            )
            page.click("#camera-preview-toggle")
            assert page.is_hidden("#camera-preview")
            page.click("#camera-stop")
            assert page.is_hidden("#camera-preview-toggle")
            browser.close()
    finally:
        server.stop()
    origin = f"http://127.0.0.1:{server.port}/"
    assert [u for u in loaded if not u.startswith(origin)] == []
    # Nothing but the console's own small messages went up the socket: no frame, no image.
    assert all(len(text) < 2000 and isinstance(json.loads(text), dict) for text in sent), [
        text[:80] for text in sent
    ]


CONSOLE_FPS = 15
"""The console's clip plays in real time: the page times its calibration's steps and the
recogniser's legs on its own clock, so slow motion would make every swing too slow."""
CONSOLE_SCRIPT = (
    # The page's calibration, from the clip's first frame: still for 2 s, nods for 4 s,
    # shakes for 4 s. Each of its windows holds its own gestures whenever it begins in the
    # clip's first 1.5 s, so a camera slow to start does not spoil it.
    ("still", 3.5),
    ("nod", 0.4),
    ("nod", 1.6),
    ("shake", 0.4),
    ("shake", 2.6),
    # Then the session's feedback, nod and shake 5 s apart: time for the test to place an
    # object and let the robot act between them.
    ("nod", 5.0),
    ("shake", 5.0),
)
READ_BARCODE = """(bits) => {
  // The frame index burned into the clip, read from the console's own video element.
  const video = document.getElementById('camera-video');
  if (!video.videoWidth) return -1;
  const canvas = document.createElement('canvas');
  canvas.width = video.videoWidth;
  canvas.height = video.videoHeight;
  const context = canvas.getContext('2d', { willReadFrequently: true });
  context.drawImage(video, 0, 0);
  const y = Math.round(canvas.height - canvas.height / 45);
  let value = 0;
  for (let b = 0; b < bits; b++) {
    const x = Math.round(((b + 0.5) * canvas.width) / bits);
    const [r, g, bl] = context.getImageData(x, y, 1, 1).data;
    value = value * 2 + (r + g + bl > 3 * 128 ? 1 : 0);
  }
  return value;
}"""
WATCH_CALIBRATION = """() => {
  // Every text the calibration shows, for the test to see it was never asked again.
  const shown = document.getElementById('camera-calibration');
  window.calibrationTexts = [shown.textContent];
  new MutationObserver(() => window.calibrationTexts.push(shown.textContent))
    .observe(shown, { childList: true, characterData: true, subtree: true });
}"""


def test_a_session_is_calibrated_and_given_feedback_by_nods_and_shakes_on_the_console(tmp_path):
    """The console of ``svfb teach --signals camera`` on the fake camera: the camera starts
    on a click, calibrates on the clip's nods and shakes, and then a nod and a shake the
    page recognised arrive at the server as the steps' feedback, +1 and -1, each stored as
    a ``head`` event right before its ``feedback``; nothing is requested off the origin."""
    from playwright.sync_api import sync_playwright

    clip = make_clip(tmp_path / "clip.y4m", CONSOLE_FPS, CONSOLE_FPS, script=CONSOLE_SCRIPT)
    db = tmp_path / "t.db"
    flags = ("--db", str(db), "--signals", "camera", "--pace", "teacher")
    server = Server(*flags, "--condition", "small", "--resume", "no", "--seed", "2")
    problems: list[str] = []
    loaded: list[str] = []
    wait_ms = TIMEOUT_S * 1000

    def text(selector: str) -> str:
        return page.text_content(selector) or ""

    def act_unguided() -> None:
        page.keyboard.press(" ")
        page.wait_for_function(
            "document.getElementById('phase').dataset.phase === 'feedback'", timeout=wait_ms
        )

    try:
        with sync_playwright() as playwright:
            browser = launch(playwright, f"--use-file-for-fake-video-capture={clip.path}")
            page = browser.new_page()
            page.on("pageerror", lambda error: problems.append(f"page error: {error}"))
            page.on(
                "console",
                lambda m: (
                    problems.append(f"console error: {m.text}") if m.type == "error" else None
                ),
            )
            page.on("requestfailed", lambda r: problems.append(f"failed: {r.url}"))
            page.on("request", lambda r: loaded.append(r.url))
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-busy=false]", timeout=wait_ms)
            page.keyboard.press("Escape")  # the first-run guide
            # The robot acts first, so that the nod after the calibration is its feedback.
            page.click("#objects button[data-object='0']")
            page.wait_for_selector("body[data-busy=false]", timeout=wait_ms)
            act_unguided()
            # The first start loads the trackers. Chromium's fake camera plays its file
            # from the first frame each time it is opened, so a second start, with the
            # trackers loaded, begins the calibration with the clip.
            page.click("#camera-start")
            page.wait_for_function(
                "document.getElementById('camera-calibration').textContent.includes('still')",
                timeout=wait_ms,
            )
            page.click("#camera-stop")
            page.evaluate(WATCH_CALIBRATION)
            page.click("#camera-start")
            page.wait_for_function(
                "document.getElementById('camera-calibration').textContent.includes('still')",
                timeout=wait_ms,
            )
            began_at = page.evaluate(READ_BARCODE, BITS)
            page.wait_for_function(
                "document.getElementById('camera-calibration').textContent.startsWith('Calibrated')"
                " || document.getElementById('camera-calibration').textContent.startsWith('Again')",
                timeout=wait_ms,
            )
            calibration = page.evaluate("window.calibrationTexts")
            assert not any(t.startswith("Again") for t in calibration), (began_at, calibration)
            page.wait_for_function(
                "document.getElementById('c-steps').textContent === '1'", timeout=wait_ms
            )
            nod_seen, nod_at = text("#camera-seen"), page.evaluate(READ_BARCODE, BITS)
            act_unguided()  # the robot acts again: the clip's shake is its feedback
            page.wait_for_function(
                "document.getElementById('c-steps').textContent === '2'", timeout=wait_ms
            )
            shake_seen, shake_at = text("#camera-seen"), page.evaluate(READ_BARCODE, BITS)
            rate = text("#camera-rate")
            page.click("#camera-stop")
            browser.close()
    finally:
        server.stop()

    # The frames were read once the step count had changed: each bounds its gesture's
    # recognition from above, the server's round trip included.
    (_, nod_first, _), (_, shake_first, _) = clip.events[4:]
    print(
        f"console camera: calibration began at clip frame {began_at}; the nod was recognised "
        f"by {(nod_at - nod_first) / CONSOLE_FPS:.2f} s after it began, the shake by "
        f"{(shake_at - shake_first) / CONSOLE_FPS:.2f} s; {rate}"
    )
    assert "nod" in nod_seen and "shake" in shake_seen, (nod_seen, shake_seen)
    store = EventStore(db)
    try:
        session = store.latest_session()
        assert session is not None
        events = store.events(session)
    finally:
        store.close()
    heads = [i for i, e in enumerate(events) if e.kind == HEAD]
    assert [events[i].payload["value"] for i in heads] == [1, -1]
    for i in heads:  # each recognised gesture stored, then given as that step's feedback
        head, feedback = events[i], events[i + 1]
        assert feedback.kind == FEEDBACK and feedback.payload["value"] == head.payload["value"]
        assert head.payload["start"] <= head.payload["time"]
        print(
            f"{head.payload['gesture']}: recognised {head.payload['time'] - head.payload['start']:.2f} s "
            "after the start the recogniser found"
        )
    assert [e.payload["value"] for e in events if e.kind == FEEDBACK] == [1, -1]
    assert problems == []
    origin = f"http://127.0.0.1:{server.port}/"
    assert [u for u in loaded if not u.startswith(origin)] == []


def test_the_console_draws_the_pose_it_read_and_the_robots_pose_gestures(tmp_path):
    """A held pose sent on the page's own connection (as the camera's hand tracker sends
    it): the page draws the pose as the robot read it, says which gesture it was read as,
    and lists the gesture with a picture of its latest pose."""
    from playwright.sync_api import sync_playwright

    from svfb.signals.posing_teacher import PosingTeacher

    pose, _ = PosingTeacher(4, np.random.default_rng(0)).draw_for(1)
    flags = ("--db", str(tmp_path / "t.db"), "--signals", "camera", "--pace", "teacher")
    server = Server(*flags, "--condition", "small", "--resume", "no", "--seed", "2")
    problems: list[str] = []
    wait_ms = TIMEOUT_S * 1000
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_page()
            page.on("pageerror", lambda error: problems.append(f"page error: {error}"))
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-busy=false]", timeout=wait_ms)
            page.keyboard.press("Escape")  # the first-run guide
            assert page.text_content("#camera-reading") == "No pose read yet."
            page.click("#objects button[data-object='0']")
            page.wait_for_function(
                "document.getElementById('phase').dataset.phase === 'guidance'", timeout=wait_ms
            )
            page.evaluate(
                "(hands) => import('/static/connection.js')"
                ".then((c) => c.send({ type: 'pose', hands }))",
                pose.to_json()["hands"],
            )
            page.wait_for_selector("#camera-reading[data-gesture='0']", timeout=wait_ms)
            reading = page.text_content("#camera-reading") or ""
            # Each hand: its five fingers from the wrist and its knuckles, six lines.
            drawn = page.locator("#camera-reading svg polyline").count()
            listed = page.locator("#camera-gestures li[data-gesture='0'] svg polyline").count()
            label = page.get_attribute("#camera-reading svg", "aria-label")
            browser.close()
    finally:
        server.stop()
    assert "Read as a new gesture (pose gesture 1)" in reading, reading
    assert drawn == listed == 6 * len(pose.hands) and label == "the pose last read"
    assert problems == []
