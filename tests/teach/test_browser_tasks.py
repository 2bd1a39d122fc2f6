"""A real browser teaches tasks other than sorting: FrozenLake drawn by its own render(), and
the example gridworld of ``examples/`` in the generic panel.

The scripted teacher's own planner gives the right actions; it guides with palette
gestures (its own mapping, which the software never sees) and nods or shakes.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import CHROMIUM, Server, have_chromium
from teacher_script import PlannedTeacher, random_gesture_mapping
from test_browser import CHROMIUM_ARGS, READ_PAGE, TIMEOUT_MS, api_view, as_view, audit, send

from svfb.tasks.specs import load_task_spec
from svfb.teach.store import ACT, OBJECT, EventStore
from svfb.teacher import plan_intended_actions

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]

GRIDWORLD = Path(__file__).resolve().parents[2] / "examples" / "teach_a_gridworld.py"


def teach_until_learned(page, teacher: PlannedTeacher, budget: int) -> int:
    """Teach through the page until it says the robot has learned; the messages sent."""
    for sent in range(budget):
        seen = page.evaluate(READ_PAGE)
        if seen["learned"] and seen["phase"] == "object":
            return sent
        send(page, teacher.next_message(as_view(seen)))
    raise AssertionError("the robot did not learn through the page")


def last_trial_actions(db: Path) -> tuple[list[int], list[int]]:
    """The states and actions of the session's last trial, from the store."""
    store = EventStore(db)
    events = store.events(1)
    store.close()
    last_start = max(i for i, e in enumerate(events) if e.kind == OBJECT)
    acts = [e.payload for e in events[last_start:] if e.kind == ACT]
    return [a["state"] for a in acts], [a["action"] for a in acts]


def launch(playwright):
    return playwright.chromium.launch(
        executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
    )


def test_frozen_lake_is_taught_through_the_page_until_it_walks_to_the_goal(tmp_path):
    from playwright.sync_api import sync_playwright

    db = tmp_path / "teaching.db"
    spec, kwargs = "gymnasium:FrozenLake-v1", {"is_slippery": False}
    task = load_task_spec(spec, kwargs)
    teacher = PlannedTeacher(task, random_gesture_mapping(task.n_actions, 12, seed=21), 1)
    server = Server(
        *("--db", str(db), "--task", spec, "--task-kwargs", "is_slippery=false"),
        *("--pace", "teacher", "--seed", "5", "--resume", "no"),
    )
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_page(viewport={"width": 1440, "height": 900})
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")
            # The guide says this task, not the sorting rule.
            guide = page.inner_text("#guide")
            assert "frozen lake" in guide and "Plain" not in guide
            page.click("#close-guide")
            assert page.inner_text("#start-title") == "Start a trial"
            assert "row 0, column 0" in page.inner_text("#objects")

            send(page, {"type": "place", "object": 0})
            # The world is the environment's own ansi render, the robot on S.
            frame = page.inner_text("#task-frame pre.ansi")
            assert frame.split() == ["SFFF", "FHFH", "FFFH", "HFFG"]
            assert page.inner_text("#task-frame mark") == "S"
            assert "tile" in page.inner_text("#p-task-fields")
            assert not page.is_visible("#p-lh")  # the sorting task's fields are hidden
            teacher.started = 1

            sent = teach_until_learned(page, teacher, budget=300)
            assert sent > 0
            assert page.inner_text("#outcome") == "Last trial: goal reached."
            assert page.inner_text("#learned").startswith("The robot has learned")
            assert audit(page) == []
            browser.close()
        steps = api_view(server.port)["counters"]["steps"]
    finally:
        server.stop()
    # The last trial: the robot alone, every action the planner's, all the way to G.
    states, actions = last_trial_actions(db)
    intended = plan_intended_actions(task)
    assert actions == [int(intended[s]) for s in states]
    assert len(actions) == 6 and steps >= 6  # the shortest path on the 4x4 map


def test_the_example_gridworld_is_taught_through_the_page(tmp_path):
    from playwright.sync_api import sync_playwright

    db = tmp_path / "teaching.db"
    spec = f"module:{GRIDWORLD}:task"
    task = load_task_spec(spec)
    teacher = PlannedTeacher(task, random_gesture_mapping(task.n_actions, 12, seed=4), 5)
    server = Server("--db", str(db), "--task", spec, "--pace", "teacher", "--seed", "2")
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_page(viewport={"width": 1440, "height": 900})
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")
            page.click("#close-guide")
            assert len(page.query_selector_all("#objects button.start")) == 5

            send(page, {"type": "place", "object": 2})
            # No render hook: the generic panel names the state and the actions.
            assert page.inner_text("#task-frame .state-name") == "state: (2, 0)"
            assert page.inner_text("#task-frame ul.actions").split() == [
                "up",
                "down",
                "left",
                "right",
            ]
            teacher.started = 3  # the next start after the one placed by hand
            teach_until_learned(page, teacher, budget=800)
            assert len(page.query_selector_all("#progress li[data-alone=true]")) == 5

            # The end: Table I without the sorting task's rows, and no paper column.
            page.click("#end-session")
            page.click("#confirm-end")
            page.wait_for_selector("#summary[open]", timeout=TIMEOUT_MS)
            table = page.inner_text("#summary-table")
            assert "undesired" not in table and "paper" not in table
            assert "#steps" in table
            browser.close()
    finally:
        server.stop()


def test_a_render_hook_s_svg_is_drawn_on_the_page(tmp_path):
    from playwright.sync_api import sync_playwright

    example = GRIDWORLD.with_name("gridworld_picture.py")
    server = Server("--db", str(tmp_path / "t.db"), "--task", f"module:{example}:build")
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")
            page.click("#close-guide")
            send(page, {"type": "place", "object": 0})
            page.wait_for_function(
                "document.querySelector('#task-frame img').naturalWidth === 200",
                timeout=TIMEOUT_MS,
            )
            assert page.inner_text("#table-text") == "The world is in state (0, 0)."
            browser.close()
    finally:
        server.stop()


def test_a_picture_that_breaks_mid_session_leaves_a_note_and_the_panel_starts_each_trial_fresh(
    tmp_path,
):
    from playwright.sync_api import sync_playwright

    kitchen = Path(__file__).resolve().parents[1] / "fixtures" / "kitchen.py"
    background = tmp_path / "background.txt"
    background.write_text("#fff")
    server = Server(
        *("--db", str(tmp_path / "t.db"), "--task", f"module:{kitchen}:kitchen_with_pictures_from"),
        *(
            "--task-kwargs",
            f"folder={tmp_path}",
            "time_limit=2",
            "--pace",
            "teacher",
            "--seed",
            "3",
        ),
    )
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")
            page.click("#close-guide")
            send(page, {"type": "place", "object": 0})
            assert page.is_visible("#task-frame img")
            # One row per meaning: the task's "state" and the robot's state number.
            labels = [t.strip() for t in page.locator("#transparency dt:visible").all_inner_texts()]
            assert len(labels) == len(set(labels)), labels
            for message in ({"type": "guide", "gesture": 0}, {"type": "feedback", "value": 1}) * 2:
                send(page, message)
            assert page.inner_text("#chosen") != "–"  # the trial's last action, at its end
            send(page, {"type": "place", "object": 1})  # a new trial: nothing chosen yet
            assert page.inner_text("#chosen") == "–" and page.inner_text("#reward") == "–"
            background.unlink()  # the picture breaks
            send(page, {"type": "guide", "gesture": 1})
            assert "picture of this state failed" in page.inner_text("#frame-note")
            assert page.inner_text("#task-frame .state-name").startswith("state: at the ")
            send(page, {"type": "feedback", "value": -1})
            page.click("#end-session")
            page.click("#confirm-end")
            page.wait_for_selector("#summary[open]", timeout=TIMEOUT_MS)
            assert page.inner_text("#summary-trials").startswith("1 trial and 1 unfinished")
            browser.close()
    finally:
        server.stop()
