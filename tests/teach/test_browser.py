"""A real browser: a scripted teacher clicks and types through a whole session in Chromium."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest
import uvicorn
from conftest import CHROMIUM, have_chromium
from teacher_script import ScriptedTeacher, random_gesture_mapping

from svfb.teach.live import LiveSession
from svfb.teach.replay import SessionSettings
from svfb.teach.server import create_app
from svfb.teach.store import OPEN, SETTINGS

SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "images" / "console.png"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]

# What the scripted teacher reads off the page, in one round trip.
READ_PAGE = """() => ({
  busy: document.body.dataset.busy,
  phase: document.getElementById("phase").dataset.phase,
  state: +document.getElementById("perceived").dataset.state,
  recalled: +document.getElementById("recalled").dataset.gesture,
  action: +document.getElementById("chosen").dataset.action,
  outcome: document.getElementById("outcome").dataset.outcome,
})"""


@pytest.fixture
def served(store):
    live = LiveSession.start(
        store,
        SessionSettings(
            learner="svfb", condition="small", picture=True, gestures=12, seed=5, pace="teacher"
        ),
    )
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    server = uvicorn.Server(uvicorn.Config(create_app(live), log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [listener]}, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.02)
    yield live, f"http://127.0.0.1:{listener.getsockname()[1]}/"
    server.should_exit = True
    thread.join(timeout=10)
    listener.close()


def test_a_scripted_teacher_teaches_the_robot_through_the_page(served, store):
    from playwright.sync_api import sync_playwright

    live, address = served
    mapping = random_gesture_mapping(live.task.n_actions, 12, seed=21)
    teacher = ScriptedTeacher(live.task, mapping)
    keys = "1234567890qwetuiopasdfgh"
    started = time.time()
    sent = 0
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
        )
        page = browser.new_page(viewport={"width": 1440, "height": 900})
        page.goto(address)
        page.wait_for_selector("body[data-role=teacher][data-busy=false]")

        # A second tab on the same session only watches, and says so.
        other = browser.new_page()
        other.goto(address)
        other.wait_for_selector("body[data-role=viewer]")
        assert "read-only" in other.inner_text("#message")
        other.close()

        while True:
            seen = page.evaluate(READ_PAGE)
            view = {
                "phase": seen["phase"],
                "perceived": {"index": seen["state"]},
                "recalled": seen["recalled"],
                "last": {"action": seen["action"], "state": seen["state"]},
                "last_outcome": seen["outcome"] or None,
            }
            if teacher.done(view):
                break
            assert sent < 1500 and time.time() - started < 50, "the robot did not learn in time"
            message = teacher.next_message(view)
            if message["type"] == "place":
                page.click(f"#objects button[data-object='{message['object']}']")
            elif message["type"] == "guide":
                page.keyboard.press(keys[message["gesture"]])
            elif message["type"] == "act":
                page.click("#act-now")
            else:
                page.keyboard.press("y" if message["value"] == 1 else "n")
            sent += 1
            page.wait_for_selector("body[data-busy=false]")
            assert page.inner_text("#message") == "", page.inner_text("#message")

        meanings = {
            int(cell.get_attribute("data-gesture")): int(cell.get_attribute("data-action"))
            for cell in page.query_selector_all("#heatmap td.meaning")
        }
        shown_names = {
            int(cell.get_attribute("data-gesture")): cell.inner_text()
            for cell in page.query_selector_all("#heatmap td.meaning")
        }
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENSHOT), full_page=True)
        browser.close()

    events = store.events(live.session)
    used = {e.payload["guidance"] for e in events if e.kind == "act" and e.payload["guidance"] >= 0}
    assert used
    for action, gesture in mapping.items():
        if gesture in used:
            assert meanings[gesture] == action
            assert shown_names[gesture] == live.task.action_names[action]
        else:
            assert meanings[gesture] == -1
    # One stored event for every signal the teacher gave, and nothing else.
    assert len([e for e in events if e.kind not in (SETTINGS, OPEN)]) == sent
    assert time.time() - started < 60
