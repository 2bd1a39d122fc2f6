"""A real browser: a scripted teacher clicks and types through whole sessions in Chromium.

The server is ``svfb teach`` itself, in a subprocess, so that it can be killed with
SIGKILL between an undo and the next step and started again while the page waits.
"""

from __future__ import annotations

import json
import signal
import time
import urllib.request

import pytest
from conftest import CHROMIUM, Server, have_chromium
from teacher_script import ScriptedTeacher, random_gesture_mapping

from svfb.tasks.sorting import make_sorting_task
from svfb.teach.store import UNDO, EventStore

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
GESTURE_KEYS = "1234567890qwetuiopasdfgh"
TIMEOUT_MS = 15_000

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]

# What the scripted teacher reads off the page, in one round trip.
READ_PAGE = """() => ({
  phase: document.getElementById("phase").dataset.phase,
  state: +document.getElementById("perceived").dataset.state,
  recalled: +document.getElementById("recalled").dataset.gesture,
  action: +document.getElementById("chosen").dataset.action,
  outcome: document.getElementById("outcome").dataset.outcome,
  learned: !document.getElementById("learned").hidden,
  table: document.getElementById("table-text").textContent,
  said: document.getElementById("robot-action").textContent,
})"""


def api_view(port: int) -> dict:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/view", timeout=10) as response:
        return json.loads(response.read())


def settle(page) -> None:
    page.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_MS)


def audit(page) -> list[str]:
    """axe-core's serious and critical violations on the page as it is now."""
    from axe_playwright_python.sync_playwright import Axe

    results = Axe().run(page)
    return [
        f"{v['id']}: {v['help']} ({len(v['nodes'])} nodes: {v['nodes'][0]['target']})"
        for v in results.response["violations"]
        if v["impact"] in ("serious", "critical")
    ]


def as_view(seen: dict) -> dict:
    return {
        "phase": seen["phase"],
        "perceived": {"index": seen["state"]},
        "recalled": seen["recalled"],
        "last": {"action": seen["action"], "state": seen["state"]},
        "last_outcome": seen["outcome"] or None,
    }


def send(page, message: dict) -> None:
    if message["type"] == "place":
        page.click(f"#objects button[data-object='{message['object']}']")
    elif message["type"] == "guide":
        page.keyboard.press(GESTURE_KEYS[message["gesture"]])
    elif message["type"] == "act":
        page.click("#act-now")
    else:
        page.keyboard.press("y" if message["value"] == 1 else "n")
    settle(page)
    assert page.inner_text("#message") in ("", "Reconnected."), page.inner_text("#message")


def test_a_page_loaded_while_feedback_is_wanted_offers_no_gesture(tmp_path):
    """The mode's buttons are made once its module has loaded, after the first view is
    drawn; they must follow the phase all the same."""
    from playwright.sync_api import sync_playwright

    flags = ("--db", str(tmp_path / "teaching.db"), "--condition", "small", "--pace", "teacher")
    server = Server(*flags, "--resume", "no")
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page(viewport={"width": 1440, "height": 900})
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")
            page.keyboard.press("Escape")  # the first-run guide
            send(page, {"type": "place", "object": 0})
            send(page, {"type": "act"})
            assert page.evaluate(READ_PAGE)["phase"] == "feedback"
            page.reload()
            # The reloaded tab teaches once the server has seen its old connection go.
            ready = (
                "document.body.dataset.role === 'teacher'"
                " && document.body.dataset.busy === 'false'"
                " && document.querySelectorAll('#palette button').length > 0"
            )
            deadline = time.monotonic() + TIMEOUT_MS / 1000
            while not page.evaluate(ready):
                assert time.monotonic() < deadline, page.evaluate(
                    "JSON.stringify(document.body.dataset)"
                )
                page.wait_for_timeout(100)
            assert page.evaluate(
                "[...document.querySelectorAll('#palette button')].every(b => b.disabled)"
            )
            assert page.is_enabled("#nod")
            browser.close()
    finally:
        server.stop()


def test_a_whole_session_through_the_page_with_undo_a_kill_and_the_summary(tmp_path):
    from playwright.sync_api import sync_playwright

    db = tmp_path / "teaching.db"
    task = make_sorting_task(condition="small", take_picture=True)
    mapping = random_gesture_mapping(task.n_actions, 12, seed=21)
    teacher = ScriptedTeacher(task, mapping)
    flags = ("--db", str(db), "--condition", "small", "--pace", "teacher", "--seed", "5")
    server = Server(*flags, "--resume", "no")
    port = server.port
    address = f"http://127.0.0.1:{port}/"
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page(viewport={"width": 1440, "height": 900})
            page.goto(address)
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")

            # First run: the guide says the task and how to teach; it closes and reopens.
            assert page.is_visible("#guide")
            guide = page.inner_text("#guide")
            assert "Plain" in guide and "z1" in guide and "one signal per action" in guide
            assert "press a gesture symbol" in guide
            # The sorting task's own fields, not the panel other tasks get.
            assert page.is_visible("#p-type") and not page.is_visible("#p-task-fields")
            assert not page.is_visible("#task-frame")
            assert audit(page) == []
            page.click("#close-guide")
            assert not page.is_visible("#guide")
            page.click("#open-guide")
            assert page.is_visible("#guide")
            page.keyboard.press("Escape")
            assert not page.is_visible("#guide")

            # The pace form: a click on a radio keeps the shortcuts working, whole numbers
            # are valid, and an unapplied choice survives the next view.
            page.click("input[name=pace][value=timed]")
            page.keyboard.press("?")
            assert page.is_visible("#keys") and "undo" in page.inner_text("#keys")
            page.keyboard.press("Escape")
            page.fill("#guidance-window", "3")
            assert page.evaluate("document.getElementById('pace-form').checkValidity()")
            send(page, {"type": "place", "object": 0})
            assert page.is_checked("input[name=pace][value=timed]")
            page.click("input[name=pace][value=teacher]")
            page.click("#pace-apply")
            settle(page)
            assert page.is_checked("input[name=pace][value=teacher]")
            teacher.objects_placed, teacher.trial_clean = 1, [True]

            # A viewer tab watches and cannot teach; its apply button is off.
            viewer = browser.new_page(viewport={"width": 900, "height": 900})
            viewer.goto(address)
            viewer.wait_for_selector("body[data-role=viewer]")
            viewer.keyboard.press("Escape")  # its first-run guide
            assert "read-only" in viewer.inner_text("#message")
            assert viewer.is_disabled("#pace-apply") and viewer.is_disabled("#nod")

            # Before any trial ends, each row says so rather than "0 of 0 trials".
            rows = page.inner_text("#progress")
            assert "no trial finished yet" in rows and " 0 of 0 " not in rows

            undone = killed = False
            seen_noop = seen_move = False
            digest_before_nod = None
            for _ in range(1500):
                seen = page.evaluate(READ_PAGE)
                if seen["learned"] and seen["phase"] == "object":
                    break
                view = as_view(seen)
                message = teacher.next_message(view)
                if seen["phase"] == "guidance":
                    send(page, message)
                    after = page.evaluate(READ_PAGE)
                    # The action is shown before any feedback is asked for.
                    assert after["phase"] == "feedback" and "Nod or shake?" in after["said"]
                    if "nothing changed" in after["said"]:
                        assert after["table"] == seen["table"]
                        seen_noop = True
                    else:
                        assert after["table"] != seen["table"]
                        seen_move = True
                    continue
                if message["type"] == "feedback" and message["value"] == -1 and not undone:
                    # A slip: a nod for a wrong action, taken back at once.
                    digest_before_nod = api_view(port)["digest"]
                    page.keyboard.press("y")
                    settle(page)
                    assert page.is_enabled("#undo")
                    page.keyboard.press("z")
                    settle(page)
                    undone = True
                    digest = api_view(port)["digest"]
                    assert digest == digest_before_nod
                    # SIGKILL between the undo and the next step; the page reconnects.
                    server.stop(signal.SIGKILL)
                    page.wait_for_selector("body[data-role=disconnected]", timeout=TIMEOUT_MS)
                    server = Server(*flags, port=port)
                    page.wait_for_selector(
                        "body[data-role=teacher][data-busy=false]", timeout=TIMEOUT_MS
                    )
                    resumed = api_view(port)
                    assert resumed["digest"] == digest and resumed["phase"] == "feedback"
                    killed = True
                    viewer.wait_for_selector("body[data-role=viewer]", timeout=TIMEOUT_MS)
                send(page, message)
            else:
                raise AssertionError("the robot did not learn through the page")
            assert undone and killed and seen_move
            assert page.inner_text("#learned").startswith("The robot has learned")
            progress = page.query_selector_all("#progress li[data-alone=true]")
            assert len(progress) == 6

            # The page is accessible, wide and narrow, and never scrolls sideways.
            assert audit(page) == []
            page.set_viewport_size({"width": 900, "height": 900})
            assert page.evaluate("document.documentElement.scrollWidth <= window.innerWidth")
            assert audit(page) == []
            assert "steps" in page.inner_text("#chart-text")
            # Teaching-Model headers tell the actions apart; the full name is the tooltip.
            heads = page.query_selector_all("#heatmap th.action-name")
            assert [h.inner_text() for h in heads][1:3] == ["LHMoveLeft", "LHMoveRight"]
            assert heads[1].get_attribute("title") == "LeftHandMoveLeft"
            label = page.get_attribute("#palette button[data-gesture='0']", "aria-label")
            assert label and label.startswith("gesture 1")

            # The end: a summary of Table I beside the paper's, and a new session.
            steps = api_view(port)["counters"]["steps"]
            page.click("#end-session")
            page.click("#confirm-end")
            page.wait_for_selector("#summary[open]", timeout=TIMEOUT_MS)
            row = page.inner_text("#summary-table tr[data-key=steps]")
            assert row.split("\t")[1:] == [f"{steps}.0", "135"] or str(steps) in row, row
            assert audit(page) == []
            page.select_option("#new-learner", "fb")
            page.click("#new-session")
            page.wait_for_selector("#summary", state="hidden", timeout=TIMEOUT_MS)
            settle(page)
            assert "session 2 · FB" in page.inner_text("#session-info")
            assert page.is_visible("#palette-note") and "feedback only" in page.inner_text(
                "#palette-note"
            )

            # The viewer teaches once the teaching tab closes.
            page.close()
            viewer.wait_for_selector("body[data-role=teacher]", timeout=TIMEOUT_MS)
            assert viewer.is_enabled("#pace-apply")
            browser.close()
    finally:
        server.stop()

    store = EventStore(db)
    events = store.events(1)
    store.close()
    assert [e.kind for e in events].count(UNDO) == 1
    assert events[-1].kind in ("close", "open")
    del seen_noop
