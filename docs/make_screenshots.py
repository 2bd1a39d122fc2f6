"""Draw the teaching console's screenshots in Debian's Chromium: docs/images/console.png
(the sorting task mid-session) and docs/images/console-frozenlake.png (FrozenLake taught).

Run from the repository root: ``.venv/bin/python docs/make_screenshots.py``. A scripted
teacher (one gesture per action, always consistent) teaches a session on a temporary
database, then the page is photographed while the robot waits for feedback on an action
it has just done.
"""

from __future__ import annotations

import contextlib
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import uvicorn

from svfb.session import Phase
from svfb.teach.live import LiveSession
from svfb.teach.server import create_app
from svfb.teach.settings import SessionSettings
from svfb.teach.store import EventStore
from svfb.teacher import plan_intended_actions

IMAGES = Path(__file__).resolve().parent / "images"
CHROMIUM = "/usr/bin/chromium"
GESTURE_OF_ACTION = {0: 4, 1: 2, 2: 3, 3: 0, 4: 1, 5: 6, 6: 7, 7: 5, 8: 8}


def teach(live: LiveSession, steps: int) -> None:
    """Teach ``steps`` steps as a consistent person would, stopping just after an act."""
    intended = plan_intended_actions(live.task)
    placed = 0
    while True:
        if live.phase is Phase.OBJECT:
            live.start_trial(placed % len(live.task_view.named_starts))
            placed += 1
        elif live.phase is Phase.GUIDANCE:
            wanted = GESTURE_OF_ACTION[int(intended[live.run.state])]
            live.act(None if live.run.recalled_signal() == wanted else wanted)
            if len(live.steps) >= steps and live.view()["last"]["changed"]:
                return
        else:
            last = live.view()["last"]
            live.give_feedback(1 if last["action"] == intended[last["state"]] else -1)


def main() -> int:
    sorting = SessionSettings(learner="svfb", condition="small", gestures=12, seed=5)
    photograph(sorting, 60, IMAGES / "console.png")
    lake = SessionSettings(
        task="gymnasium:FrozenLake-v1", task_kwargs={"is_slippery": False}, gestures=12, seed=5
    )
    photograph(lake, 9, IMAGES / "console-frozenlake.png")
    return 0


@contextlib.contextmanager
def console_page(live, height: int = 900) -> Iterator:
    """The console of ``live`` served on loopback and open in Debian's Chromium, guide closed."""
    from playwright.sync_api import sync_playwright

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    server = uvicorn.Server(uvicorn.Config(create_app(live), log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [listener]}, daemon=True)
    thread.start()
    deadline = time.time() + 30
    while not server.started and time.time() < deadline:
        time.sleep(0.05)
    address = f"http://127.0.0.1:{listener.getsockname()[1]}/"
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"]
            )
            page = browser.new_page(viewport={"width": 1440, "height": height})
            page.goto(address)
            page.wait_for_selector("body[data-role=teacher][data-busy=false]", timeout=15000)
            page.click("#close-guide")
            yield page
            browser.close()
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def photograph(settings: SessionSettings, steps: int, out: Path) -> None:
    with tempfile.TemporaryDirectory() as folder:
        store = EventStore(Path(folder) / "teaching.db")
        live = LiveSession.start(store, settings)
        teach(live, steps)
        with console_page(live) as page:
            page.wait_for_timeout(700)  # the hands' short animation
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out), full_page=True)
        store.close()
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
