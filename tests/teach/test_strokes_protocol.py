"""Drawn guidance over the console's WebSocket: bad strokes, teaching, undo, replay, kill -9."""

from __future__ import annotations

import json
import signal

import numpy as np
import pytest
from conftest import Server, Tab, svfb
from fastapi.testclient import TestClient

from svfb.signals.drawing_teacher import DrawingTeacher
from svfb.tasks.sorting import make_sorting_task
from svfb.teach import modes
from svfb.teach.access import AccessPolicy
from svfb.teach.modes.strokes import STROKE, StrokeSession
from svfb.teach.server import create_app
from svfb.teach.settings import MAX_GESTURES, SessionSettings
from svfb.teach.store import ACT, UNDO
from svfb.teacher import plan_intended_actions


def stroke_client(store, **settings) -> tuple[TestClient, StrokeSession]:
    settings = {
        "seed": 3,
        "pace": "teacher",
        "condition": "small",
        "signals": "strokes",
        "gestures": MAX_GESTURES,
        **settings,
    }
    live = modes.start(store, SessionSettings(**settings))
    assert isinstance(live, StrokeSession)
    return TestClient(create_app(live, AccessPolicy(frozenset({"testserver"})))), live


class DrawingPerson:
    """Places objects in turn, draws the intended action's shape, nods right and shakes wrong."""

    def __init__(self, task, seed: int) -> None:
        self.intended = plan_intended_actions(task)
        self.hand = DrawingTeacher(task.n_actions, np.random.default_rng(seed))
        self.placed = 0
        self.drawn_for: dict[int, int] = {}  # state -> the action last drawn for it

    def message(self, view: dict) -> dict:
        if view["phase"] == "object":
            self.placed += 1
            return {"type": "place", "object": (self.placed - 1) % 6}
        if view["phase"] == "guidance":
            state = view["perceived"]["index"]
            wanted = int(self.intended[state])
            if self.drawn_for.get(state) != wanted:
                self.drawn_for[state] = wanted
                stroke, _ = self.hand.draw_for(wanted)
                return {
                    "type": "stroke",
                    "points": stroke.points.tolist(),
                    "times": stroke.times.tolist(),
                    "pointer": "pen",
                }
            return {"type": "act"}
        last = view["last"]
        right = last["action"] == self.intended[last["state"]]
        if not right:
            # The drawing was misread or not yet learned: draw it again next time.
            self.drawn_for.pop(last["state"], None)
        return {"type": "feedback", "value": 1 if right else -1}


BAD_STROKES = [
    ({"points": []}, "at least 2 points"),
    ({"points": [[1, 2]]}, "at least 2 points"),
    ({"points": [[1, 2], [float("nan"), 3]]}, "finite"),
    ({"points": [[1, 2], [1e999, 3]]}, "finite"),
    ({"points": [[0, 0]] * 10_001}, "at most 10000 points"),
    ({"points": "a circle"}, "list of (x, y) pairs"),
    ({"points": 7}, "list of (x, y) pairs"),
    ({"points": None}, "list of (x, y) pairs"),
    ({"points": [[1, "a"], [2, 3]]}, "numbers"),
    ({"points": [[1, 2, 3], [4, 5, 6]]}, "(x, y) pairs"),
    ({"points": [[1, 2], [3, 4]], "times": [0.0]}, "2 points but 1 timestamps"),
    ({"points": [[1, 2], [3, 4]], "times": [1.0, 0.5]}, "backwards"),
    ({"points": [[1, 2], [3, 4]], "times": "now"}, "timestamps"),
    ({"points": [[5, 5], [5, 5], [5, 5]]}, "must move"),
    ({"points": [[1, 2], [3, 4]], "pointer": "nose"}, "pointer"),
]


@pytest.mark.parametrize(("fields", "expected"), BAD_STROKES)
def test_a_bad_stroke_gets_one_line_and_stores_nothing(store, fields, expected):
    client, live = stroke_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
        before = store.events(live.session)
        digest = live.digest()
        reply = tab.send({"type": "stroke", **fields})
        assert reply["type"] == "error", reply
        assert expected in reply["message"] and "\n" not in reply["message"]
        assert store.events(live.session) == before and live.digest() == digest
        assert live.phase.value == "guidance"


def test_a_hundred_thousand_points_are_refused_before_they_are_parsed(store):
    client, live = stroke_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        tab.send({"type": "place", "object": 0})
        before = store.events(live.session)
        reply = tab.send({"type": "stroke", "points": [[1.5, 2.5]] * 100_000})
        assert reply["type"] == "error" and "too long" in reply["message"]
        assert "\n" not in reply["message"]
        assert store.events(live.session) == before


def test_strokes_are_refused_out_of_turn_and_in_a_palette_session(store):
    client, live = stroke_client(store)
    good = {"type": "stroke", "points": [[0, 0], [100, 0]]}
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert "place one first" in tab.send(good)["message"]
        tab.send({"type": "place", "object": 0})
        assert tab.send(good)["type"] == "ack"
        assert "waits for feedback" in tab.send(good)["message"]
    palette = TestClient(
        create_app(
            modes.start(store, SessionSettings(seed=1, pace="teacher")),
            AccessPolicy(frozenset({"testserver"})),
        )
    )
    with palette, palette.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        tab.send({"type": "place", "object": 0})
        reply = tab.send(good)
        assert reply["type"] == "error" and "--signals strokes" in reply["message"]


def teach(tab: Tab, person: DrawingPerson, steps: int) -> None:
    for _ in range(steps):
        reply = tab.send(person.message(tab.view))
        assert reply["type"] == "ack", reply


@pytest.mark.parametrize("grounding", ["feedback", "clustering"])
def test_strokes_teach_the_robot_and_a_replay_rebuilds_learner_and_grounding(store, grounding):
    task = make_sorting_task(condition="small", take_picture=True)
    client, live = stroke_client(store, grounding=grounding)
    person = DrawingPerson(task, seed=4)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        for _ in range(600):
            if tab.view["learned"] and tab.view["phase"] == "object":
                break
            reply = tab.send(person.message(tab.view))
            assert reply["type"] == "ack", reply
        else:
            raise AssertionError("the robot did not learn from drawn strokes")
        strokes = tab.view["strokes"]
        assert strokes["grounding"] == grounding
        assert strokes["gestures"] and all(g["thumbnail"] for g in strokes["gestures"])
        assert len(tab.view["teaching"]["values"]) >= len(strokes["gestures"])
        # Every stroke is stored raw, right before the act it guided.
        events = store.events(live.session)
        for before, after in zip(events, events[1:], strict=False):
            if before.kind == STROKE:
                assert after.kind == ACT and after.payload["guidance"] == before.payload["gesture"]
                assert before.payload["pointer"] == "pen" and len(before.payload["times"]) >= 12
        rebuilt = StrokeSession(store, live.session, events)
        assert rebuilt.digest() == live.digest()
        assert rebuilt.grounder.grounding.labels.tolist() == live.grounder.grounding.labels.tolist()


def test_undoing_a_stroke_undoes_its_grounding_and_feedback_reaches_the_grounding(store):
    task = make_sorting_task(condition="small", take_picture=True)
    client, live = stroke_client(store)
    person = DrawingPerson(task, seed=9)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        teach(tab, person, 30)
        while tab.view["phase"] != "guidance":
            tab.send(person.message(tab.view))
        before = live.digest()
        read_before = live.grounder.grounding.n_signals
        hand = DrawingTeacher(task.n_actions, np.random.default_rng(1))
        stroke, _ = hand.draw_for(0)
        reply = tab.send({"type": "stroke", "points": stroke.points.tolist()})
        assert reply["type"] == "ack" and live.grounder.grounding.n_signals == read_before + 1
        assert tab.view["strokes"]["last_reading"]["seq"] == reply["seq"] - 1
        assert tab.send({"type": "undo"})["type"] == "ack"
        assert live.digest() == before and live.grounder.grounding.n_signals == read_before
        assert StrokeSession(store, live.session, store.events(live.session)).digest() == before
        # A stamp from the palette (the keyboard's path) is read like a drawing.
        assert tab.send({"type": "guide", "gesture": 3})["type"] == "ack"
        stamp = [e for e in store.events(live.session) if e.kind == STROKE][-1]
        assert stamp.payload["pointer"] == "stamp"
        # Feedback moves the grounding's evidence, and undoing the feedback moves it back.
        after_act = live.digest()
        tab.send({"type": "feedback", "value": -1})
        assert live.digest() != after_act
        tab.send({"type": "undo"})
        assert live.digest() == after_act
    assert [e.kind for e in store.events(live.session)].count(UNDO) == 2


def exchange(ws, message: dict) -> tuple[dict, dict | None]:
    ws.send(json.dumps(message))
    while True:
        reply = json.loads(ws.recv(timeout=10))
        if reply["type"] in ("ack", "error", "digest"):
            break
    view = json.loads(ws.recv(timeout=10)) if reply["type"] == "ack" else None
    return reply, view


def test_a_killed_stroke_session_resumes_with_the_same_learner_and_grounding(tmp_path):
    db = tmp_path / "teaching.db"
    task = make_sorting_task(condition="small", take_picture=True)
    person = DrawingPerson(task, seed=2)
    flags = ("--db", str(db), "--signals", "strokes", "--condition", "small", "--pace", "teacher")
    server = Server(*flags, "--seed", "8", "--resume", "no")
    try:
        with server.tab() as ws:
            json.loads(ws.recv(timeout=10))
            view = json.loads(ws.recv(timeout=10))
            for i in range(60):
                reply, view = exchange(ws, {**person.message(view), "id": i})
                assert reply["type"] == "ack", reply
            before, _ = exchange(ws, {"type": "digest", "id": "d"})
        server.stop(signal.SIGKILL)
        server = Server(*flags, "--resume", "yes")
        assert any("drawn strokes, feedback grounding" in line for line in server.lines)
        with server.tab() as ws:
            json.loads(ws.recv(timeout=10))
            resumed = json.loads(ws.recv(timeout=10))
            after, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert after["digest"] == before["digest"] and "-" in after["digest"]
            assert resumed["strokes"]["strokes_read"] == view["strokes"]["strokes_read"]
    finally:
        server.stop()
    # svfb report measures a stroke session like any other.
    report = svfb("report", "1", "--db", str(db), "--out", str(tmp_path / "report"))
    assert report.returncode == 0, report.stderr
    assert " steps;" in report.stdout and (tmp_path / "report" / "report.md").exists()
    sessions = svfb("sessions", "--db", str(db))
    assert sessions.returncode == 0, sessions.stderr


def test_sessions_stored_before_strokes_stay_palette_sessions_and_resume_picks_the_kind(store):
    old = SessionSettings(seed=2, pace="teacher").to_dict()
    del old["signals"], old["grounding"]
    assert SessionSettings.from_dict(old).signals == "palette"
    palette = modes.start(store, SessionSettings(seed=2, pace="teacher"))
    _, strokes = stroke_client(store)
    assert not isinstance(modes.resume(store, palette.session), StrokeSession)
    assert isinstance(modes.resume(store, strokes.session), StrokeSession)
    assert "strokes" not in palette.view()
