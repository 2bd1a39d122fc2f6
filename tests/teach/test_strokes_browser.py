"""A real browser, drawn guidance: a scripted teacher draws its own noisy shapes with the mouse.

The server is ``svfb teach --signals strokes`` in a subprocess. The teacher's shapes are
its own (not the library the grounding was tuned on), each stroke drawn with jitter,
a random size, tilt and position, and a varying number of points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CHROMIUM, Server, have_chromium
from test_browser import CHROMIUM_ARGS, TIMEOUT_MS, api_view, audit, settle

from svfb.tasks.sorting import make_sorting_task
from svfb.teach.modes.strokes import STROKE
from svfb.teach.store import EventStore
from svfb.teacher import plan_intended_actions

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]


def _arc(start: float, stop: float, n: int = 40) -> list[tuple[float, float]]:
    return [(0.5 + 0.5 * math.cos(t), 0.5 + 0.5 * math.sin(t)) for t in np.linspace(start, stop, n)]


# The teacher's own gestures, in the unit square with y down, drawn first point to last.
TEACHER_SHAPES: dict[str, list[tuple[float, float]]] = {
    "dash-right": [(0, 0.5), (1, 0.5)],
    "drop-down": [(0.5, 0), (0.5, 1)],
    "ring": _arc(0, 2 * math.pi),
    "zigzag": [(0, 0), (0.33, 1), (0.66, 0), (1, 1)],
    "tick": [(0, 0.6), (0.35, 1), (1, 0)],
    "box": [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)],
    "tent": [(0, 1), (0.5, 0), (1, 1)],
    "cup": _arc(math.pi, 0)[::-1],
    "gamma": [(0, 0), (1, 0), (1, 1)],
    "hook-left": [(1, 0), (0, 0), (0, 1), (0.6, 1)],
}

READ_PAGE = """() => ({
  phase: document.getElementById("phase").dataset.phase,
  state: +document.getElementById("perceived").dataset.state,
  action: +document.getElementById("chosen").dataset.action,
  learned: !document.getElementById("learned").hidden,
  reading: document.getElementById("stroke-reading").dataset.seq,
})"""


class DrawingHand:
    """Turns the teacher's shape for an action into a noisy stroke on the page's pad."""

    def __init__(self, n_actions: int, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        names = list(TEACHER_SHAPES)
        order = self.rng.permutation(len(names))[:n_actions]
        self.shape_of = {a: names[int(i)] for a, i in enumerate(order)}

    def stroke(self, action: int) -> np.ndarray:
        corners = np.array(TEACHER_SHAPES[self.shape_of[action]], float)
        steps = np.sqrt(np.sum(np.diff(corners, axis=0) ** 2, axis=1))
        along = np.concatenate(([0], np.cumsum(steps)))
        # Few points: each mouse move waits for a frame of the page (about 17 ms).
        n = int(self.rng.integers(12, 20))
        at = np.linspace(0, along[-1], n)
        path = np.column_stack(
            (np.interp(at, along, corners[:, 0]), np.interp(at, along, corners[:, 1]))
        )
        tilt = math.radians(self.rng.normal(0, 6))
        rotation = np.array([[math.cos(tilt), math.sin(tilt)], [-math.sin(tilt), math.cos(tilt)]])
        size = 170 * math.exp(self.rng.normal(0, 0.15))
        centre = 150 + self.rng.normal(0, 12, 2)
        points = centre + size * (path - 0.5) @ rotation
        points = points + self.rng.normal(0, 0.02 * size, points.shape)
        return np.clip(points, 4, 296)  # a stroke starts on the pad


def draw_on_pad(page, points: np.ndarray) -> None:
    box = page.locator("#stroke-pad").bounding_box()
    scale = box["width"] / 300
    xy = [(box["x"] + x * scale, box["y"] + y * scale) for x, y in points]
    page.mouse.move(*xy[0])
    page.mouse.down()
    for x, y in xy[1:]:
        page.mouse.move(x, y)
    page.mouse.up()


def test_a_teacher_draws_its_own_gestures_and_the_robot_learns_to_sort_all_six(tmp_path):
    from playwright.sync_api import sync_playwright

    db = tmp_path / "teaching.db"
    task = make_sorting_task(condition="small", take_picture=True)
    intended = plan_intended_actions(task)
    hand = DrawingHand(task.n_actions, seed=13)
    flags = ("--db", str(db), "--signals", "strokes", "--condition", "small")
    server = Server(*flags, "--pace", "teacher", "--seed", "6", "--resume", "no")
    drawn_for: dict[int, int] = {}
    readings = {"new": 0, "known": 0}
    undone = False
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page(viewport={"width": 1440, "height": 1000})
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")
            page.keyboard.press("Escape")  # the first-run guide
            assert page.is_visible("#stroke-pad") and page.is_visible("#stroke-gestures-panel")
            label = page.get_attribute("#palette button[data-gesture='0']", "aria-label")
            assert label and label.startswith("draw the shape") and label.endswith("key 1")
            placed = 0
            for _ in range(1200):
                seen = page.evaluate(READ_PAGE)
                if seen["learned"] and seen["phase"] == "object":
                    break
                if seen["phase"] == "object":
                    page.click(f"#objects button[data-object='{placed % 6}']")
                    placed += 1
                elif seen["phase"] == "guidance":
                    wanted = int(intended[seen["state"]])
                    if drawn_for.get(seen["state"]) == wanted:
                        page.keyboard.press(" ")
                    else:
                        drawn_for[seen["state"]] = wanted
                        draw_on_pad(page, hand.stroke(wanted))
                        page.wait_for_function(
                            f"document.getElementById('stroke-reading').dataset.seq !== '{seen['reading']}'",
                            timeout=TIMEOUT_MS,
                        )
                        reading = page.locator("#stroke-reading")
                        assert "Read as" in reading.inner_text()
                        assert reading.locator("svg").count() == 1
                        new = reading.get_attribute("data-new") == "true"
                        readings["new" if new else "known"] += 1
                        if not undone:
                            # A slip of the pen, taken back: the reading goes; draw again.
                            settle(page)
                            page.keyboard.press("z")
                            page.wait_for_function(
                                "document.getElementById('stroke-reading')"
                                ".textContent.includes('taken back')",
                                timeout=TIMEOUT_MS,
                            )
                            undone = True
                            drawn_for.pop(seen["state"])
                            settle(page)
                            # The page says what the undo took back (then clears it).
                            said = page.inner_text("#message")
                            assert said.startswith("Undone: your guidance"), said
                            continue
                else:
                    right = seen["action"] == intended[seen["state"]]
                    if not right:
                        drawn_for.pop(seen["state"], None)  # draw it again next time
                    page.keyboard.press("y" if right else "n")
                settle(page)
                assert page.inner_text("#message") == "", page.inner_text("#message")
            else:
                raise AssertionError("the robot did not learn from the drawn gestures")
            assert readings["new"] >= 1 and readings["known"] >= 1 and undone, readings
            assert len(page.query_selector_all("#progress li[data-alone=true]")) == 6
            # The Teaching-Model panel: a thumbnail per gesture, with its believed meaning.
            gestures = page.locator("#stroke-gestures li")
            assert gestures.count() >= 1
            assert (
                gestures.first.locator("svg[role=img]")
                .get_attribute("aria-label")
                .startswith("gesture ")
            )
            known = page.locator("#stroke-gestures li:not([data-action='-1'])")
            assert known.count() >= 3
            assert page.locator("#heatmap tr[data-gesture] th svg").count() >= 1
            assert audit(page) == []
            digest = api_view(server.port)["digest"]
            browser.close()
    finally:
        server.stop()
    store = EventStore(db)
    events = store.events(1)
    strokes = [e for e in events if e.kind == STROKE]
    store.close()
    assert strokes and all(e.payload["pointer"] == "mouse" for e in strokes)
    assert all(len(e.payload["points"]) == len(e.payload["times"]) >= 2 for e in strokes)
    from svfb.teach.modes.strokes import StrokeSession

    store = EventStore(db)
    assert StrokeSession(store, 1, store.events(1)).digest() == digest
    store.close()
