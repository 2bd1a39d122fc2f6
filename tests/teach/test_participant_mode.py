"""The participant's console: what the server sends a participant's page, and what it refuses.

A participant's page is sent the table, the robot's action, the signals, feedback, undo and
progress; never the learner's name, its Teaching Model, the chart's history, state numbers,
the pace or Table I. With the paper's robot screen it is sent the perceived state (in words),
the recalled signal, the action and the perceived reward as well, and nothing more.
"""

from __future__ import annotations

import json

import pytest
from conftest import Tab, svfb
from fastapi.testclient import TestClient
from participant_view import RESEARCHERS_ONLY, keys_of

from svfb.teach import modes
from svfb.teach.access import AccessPolicy
from svfb.teach.audience import Audience
from svfb.teach.server import create_app
from svfb.teach.settings import SessionSettings


def participant_client(store, transparency="none", **settings):
    settings = {"seed": 3, "pace": "teacher", "condition": "small", **settings}
    live = modes.start(store, SessionSettings(**settings))
    audience = Audience(True, transparency, "Sort the objects; nod when right.")
    app = create_app(live, AccessPolicy(frozenset({"testserver"})), audience)
    return TestClient(app), live


def teach_a_little(tab: Tab, guide: dict | None = None) -> list[dict]:
    """Two trials' first steps: place, (guide or) act, nod; every view the tab got."""
    views = [tab.view]
    for obj in (0, 1):
        assert tab.send({"type": "place", "object": obj})["type"] == "ack"
        views.append(tab.view)
        assert tab.send(guide or {"type": "act"})["type"] == "ack"
        views.append(tab.view)
        assert tab.send({"type": "feedback", "value": 1})["type"] == "ack"
        views.append(tab.view)
        while tab.view["phase"] != "object":  # finish the trial unguided
            assert tab.send({"type": "act"})["type"] == "ack"
            views.append(tab.view)
            assert tab.send({"type": "feedback", "value": -1})["type"] == "ack"
            views.append(tab.view)
            if len(views) > 200:
                break
        if tab.view["phase"] != "object":
            break
    return views


def test_a_participant_is_sent_none_of_the_learners_insides(store):
    client, live = participant_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        views = teach_a_little(tab)
        assert tab.send({"type": "undo"})["type"] == "ack"
        views.append(tab.view)
        views.append(client.get("/api/view").json())
    for view in views:
        assert view["type"] == "view"
        assert not keys_of(view) & RESEARCHERS_ONLY, keys_of(view) & RESEARCHERS_ONLY
        assert view["perceived"] is None and view["recalled"] is None
        assert view["audience"] == {
            "participant": True,
            "transparency": "none",
            "instructions": "Sort the objects; nod when right.",
        }
        assert '"svfb"' not in json.dumps(view)  # the learner's name, anywhere
        if view["last"] is not None:
            assert set(view["last"]) == {"trial", "action", "action_name", "changed", "outcome"}
    assert any(v["last"] is not None for v in views)
    assert views[-2]["undoable"] is None or views[-2]["undoable"] in ("act", "feedback")
    # The researcher's view of the same session holds it all.
    assert {"teaching", "summary", "digest", "learner"} <= set(live.view())


def test_the_robot_screen_shows_what_the_papers_robot_showed_and_nothing_more(store):
    client, _ = participant_client(store, "robot-screen")
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        views = teach_a_little(tab, {"type": "guide", "gesture": 2})
    for view in views:
        assert not keys_of(view) & RESEARCHERS_ONLY, keys_of(view) & RESEARCHERS_ONLY
        assert view["audience"]["transparency"] == "robot-screen"
    guided = next(v for v in views if v["phase"] == "feedback")
    perceived = guided["perceived"]
    assert "index" not in perceived
    assert {"left_hand", "location", "type", "fields"} <= set(perceived)
    last = guided["last"]
    assert last["recalled"] == 2 and last["reward"] is None and "index" not in last["perceived"]
    judged = next(v for v in views[views.index(guided) :] if v["phase"] != "feedback")
    assert judged["last"]["reward"] == 1  # the nod, as the robot perceived it


@pytest.mark.parametrize(
    ("message", "words"),
    [
        ({"type": "pace", "pace": "timed", "guidance_window": 1, "feedback_window": 1}, "pace"),
        ({"type": "new_session", "learner": "fb"}, "study"),
        ({"type": "digest"}, "digest"),
    ],
)
def test_a_participants_console_refuses_the_researchers_messages_in_one_line(store, message, words):
    client, live = participant_client(store)
    before = len(store.events(live.session))
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        reply = tab.send(message)
    assert reply["type"] == "error" and words in reply["message"]
    assert "\n" not in reply["message"]
    assert len(store.events(live.session)) == before  # nothing stored


def test_the_participants_page_holds_no_researcher_panel(store):
    client, _ = participant_client(store)
    with client:
        page = client.get("/").text
        researcher = client.get("/static/index.html").text
    assert 'data-audience="participant"' in page
    for marker in (
        'id="heatmap"',
        'id="chart"',
        'id="pace-form"',
        'id="summary"',
        'id="counters"',
        'id="perceived"',  # the state number
        "Table I",
        "Teaching Model",
        "random",
        "learner",
    ):
        assert marker not in page, marker
        # The researcher's page has them (so the markers are the right ones).
        assert marker in researcher or marker in ("random", "learner"), marker


def test_a_participants_stroke_session_is_sent_no_gesture_meaning(store):
    from svfb.teach.modes.strokes import stamp_stroke

    for transparency in ("none", "robot-screen"):
        client, _ = participant_client(
            store, transparency, signals="strokes", grounding="clustering", gestures=24
        )
        with client, client.websocket_connect("/ws") as socket:
            tab = Tab(socket)
            assert tab.send({"type": "place", "object": 0})["type"] == "ack"
            points = stamp_stroke(1).points.tolist()
            assert tab.send({"type": "stroke", "points": points})["type"] == "ack"
            view = tab.view
        assert not keys_of(view) & RESEARCHERS_ONLY
        strokes = view["strokes"]
        reading = strokes["last_reading"]
        if transparency == "none":
            assert set(reading) == {"seq", "thumbnail"} and strokes["gestures"] == []
        else:
            assert {"gesture", "new"} <= set(reading)
            assert all(set(g) == {"gesture", "thumbnail"} for g in strokes["gestures"])


def test_transparency_and_instructions_need_the_participant_flag(tmp_path):
    done = svfb("teach", "--db", str(tmp_path / "t.db"), "--transparency", "robot-screen")
    assert done.returncode != 0
    last_line = done.stderr.strip().splitlines()[-1]
    assert last_line.endswith("--transparency and --instructions apply only with --participant")
    assert not (tmp_path / "t.db").exists()


def test_guidance_to_a_learner_that_takes_none_is_refused_without_naming_it(store):
    for signals in ("palette", "strokes"):
        client, live = participant_client(store, learner="fb", signals=signals)
        with client, client.websocket_connect("/ws") as socket:
            tab = Tab(socket)
            assert tab.send({"type": "place", "object": 0})["type"] == "ack"
            before = len(store.events(live.session))
            reply = tab.send({"type": "guide", "gesture": 1})
        assert reply["type"] == "error" and "takes no guidance" in reply["message"]
        assert "fb" not in reply["message"].lower().split()
        assert len(store.events(live.session)) == before
