"""Draw docs/images/stroke-session.png: a drawn-gesture session (``svfb teach --signals strokes``).

Run from the repository root: ``.venv/bin/python docs/make_stroke_screenshot.py``. A
simulated drawing teacher (one library shape per action, with the default noise) teaches
a stroke session on a temporary database for a while; then, in Debian's Chromium, one
more stroke is drawn on the pad with the mouse and the page is photographed showing how
the robot read it and the gestures it has found.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from make_screenshots import console_page  # this folder's script, beside this one

from svfb.session import Phase
from svfb.signals.drawing_teacher import DrawingTeacher
from svfb.teach import modes
from svfb.teach.modes.strokes import StrokeSession
from svfb.teach.settings import MAX_GESTURES, SessionSettings
from svfb.teach.store import EventStore
from svfb.teacher import plan_intended_actions

OUT = Path(__file__).resolve().parent / "images" / "stroke-session.png"
CHROMIUM = "/usr/bin/chromium"


def teach(live: StrokeSession, hand: DrawingTeacher, steps: int) -> int:
    """Teach as a consistent drawer would; stop where the robot waits for a new drawing.

    Returns the action the next drawing should mean.
    """
    intended = plan_intended_actions(live.task)
    drawn_for: dict[int, int] = {}
    placed = 0
    while True:
        if live.phase is Phase.OBJECT:
            live.place_object(placed % len(live.task.config.objects))
            placed += 1
        elif live.phase is Phase.GUIDANCE:
            state = live.run.state
            wanted = int(intended[state])
            if drawn_for.get(state) == wanted:
                live.act(None)
            elif len(live.steps) >= steps:
                return wanted
            else:
                drawn_for[state] = wanted
                stroke, _ = hand.draw_for(wanted)
                live.guide_stroke(stroke.points.tolist(), stroke.times.tolist(), "pen")
        else:
            last = live.view()["last"]
            right = last["action"] == intended[last["state"]]
            if not right:
                drawn_for.pop(last["state"], None)
            live.give_feedback(1 if right else -1)


def main() -> int:
    with tempfile.TemporaryDirectory() as folder:
        store = EventStore(Path(folder) / "teaching.db")
        settings = SessionSettings(
            condition="small", signals="strokes", gestures=MAX_GESTURES, seed=5, pace="teacher"
        )
        live = modes.start(store, settings)
        assert isinstance(live, StrokeSession)
        hand = DrawingTeacher(live.task.n_actions, np.random.default_rng(3))
        wanted = teach(live, hand, 45)
        with console_page(live, height=1000) as page:
            box = page.locator("#stroke-pad").bounding_box()
            scale = box["width"] / 300
            stroke, _ = hand.draw_for(wanted)
            points = [(box["x"] + x * scale, box["y"] + y * scale) for x, y in stroke.points]
            page.mouse.move(*points[0])
            page.mouse.down()
            for point in points[1:]:
                page.mouse.move(*point)
            page.mouse.up()
            page.wait_for_selector("body[data-busy=false][data-phase=feedback]", timeout=15000)
            page.wait_for_timeout(700)  # the hands' short animation
            OUT.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(OUT), full_page=True)
        store.close()
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
