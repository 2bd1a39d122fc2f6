"""The camera mode over the console's WebSocket, without a browser: recognised nods and
shakes and held hand poses as the page sends them; bad messages, teaching, undo, replay,
kill -9."""

from __future__ import annotations

import json
import signal
from itertools import pairwise

import numpy as np
import pytest
from conftest import Server, Tab
from fastapi.testclient import TestClient

from svfb.signals.posing_teacher import PosingTeacher
from svfb.tasks.sorting import make_sorting_task
from svfb.teach import modes
from svfb.teach.access import AccessPolicy
from svfb.teach.modes.camera import HAND_POSE, HEAD, CameraSession
from svfb.teach.server import create_app
from svfb.teach.settings import MAX_GESTURES, SessionSettings
from svfb.teach.store import ACT, FEEDBACK, UNDO
from svfb.teacher import plan_intended_actions


def camera_client(store, **settings) -> tuple[TestClient, CameraSession]:
    settings = {
        "seed": 3,
        "pace": "teacher",
        "condition": "small",
        "signals": "camera",
        "gestures": MAX_GESTURES,
        **settings,
    }
    live = modes.start(store, SessionSettings(**settings))
    assert isinstance(live, CameraSession)
    return TestClient(create_app(live, AccessPolicy(frozenset({"testserver"})))), live


class CameraPerson:
    """Places objects in turn, holds the intended action's pose, nods right and shakes wrong.

    The messages are the page's: a ``pose`` when the segmenter saw a pose held still, a
    ``head`` when the recogniser saw a nod or shake (times on the page's clock)."""

    def __init__(self, task, seed: int) -> None:
        self.intended = plan_intended_actions(task)
        self.hands = PosingTeacher(task.n_actions, np.random.default_rng(seed))
        self.placed = 0
        self.clock = 0.0
        self.posed_for: dict[int, int] = {}  # state -> the action last posed for it

    def message(self, view: dict) -> dict:
        self.clock += 1.5
        if view["phase"] == "object":
            self.placed += 1
            return {"type": "place", "object": (self.placed - 1) % 6}
        if view["phase"] == "guidance":
            state = view["perceived"]["index"]
            wanted = int(self.intended[state])
            if self.posed_for.get(state) != wanted:
                self.posed_for[state] = wanted
                pose, _ = self.hands.draw_for(wanted)
                return {"type": "pose", **pose.to_json()}
            return {"type": "act"}
        last = view["last"]
        right = last["action"] == self.intended[last["state"]]
        if not right:
            self.posed_for.pop(last["state"], None)  # misread or not yet learned: pose again
        return head(1 if right else -1, self.clock)


def head(value: int, at: float) -> dict:
    return {"type": "head", "value": value, "start": at - 0.45, "time": at}


def a_pose() -> dict:
    pose, _ = PosingTeacher(4, np.random.default_rng(0)).draw_for(1)
    return pose.to_json()


BAD_MESSAGES = [
    ("pose", {}, "hand pose must be"),
    ("pose", {"hands": []}, "one or two hands"),
    ("pose", {"hands": [{"side": "middle", "landmarks": [[0, 0, 0]] * 21}]}, "side"),
    ("pose", {"hands": [{"side": "left", "landmarks": [[0, 0, 0]] * 20}]}, "21 landmarks"),
    ("pose", {"hands": [{"side": "left", "landmarks": [[float("nan"), 0, 0]] * 21}]}, "finite"),
    ("pose", {"hands": [{"side": "left", "landmarks": [[1, 1, 1]] * 21}]}, "degenerate"),
    ("pose", {"hands": "a fist"}, "hand pose must be"),
    ("head", {"value": 2, "start": 0, "time": 1}, "1 (nod) or -1 (shake)"),
    ("head", {"value": True, "start": 0, "time": 1}, "1 (nod) or -1 (shake)"),
    ("head", {"start": 0, "time": 1}, "1 (nod) or -1 (shake)"),
    ("head", {"value": 1, "start": "now", "time": 1}, "'start' must be a number"),
    # Infinity never reaches the mode: the socket's strict JSON refuses it first, in one line.
    ("head", {"value": 1, "start": 0, "time": 1e999}, "Infinity is not a number"),
    ("head", {"value": 1, "start": 2, "time": 1}, "cannot begin"),
]


@pytest.mark.parametrize(("kind", "fields", "expected"), BAD_MESSAGES)
def test_a_bad_camera_message_gets_one_line_and_stores_nothing(store, kind, fields, expected):
    client, live = camera_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
        if kind == "head":
            assert tab.send({"type": "act"})["type"] == "ack"
        before = store.events(live.session)
        digest = live.digest()
        reply = tab.send({"type": kind, **fields})
        assert reply["type"] == "error", reply
        assert expected in reply["message"] and "\n" not in reply["message"], reply
        assert store.events(live.session) == before and live.digest() == digest


def test_camera_signals_are_refused_out_of_turn_and_in_other_sessions(store):
    client, live = camera_client(store)
    pose = {"type": "pose", **a_pose()}
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert "place one first" in tab.send(pose)["message"]
        assert "has not acted" in tab.send(head(1, 1.0))["message"]
        tab.send({"type": "place", "object": 0})
        assert "has not acted" in tab.send(head(-1, 2.0))["message"]
        # No palette in a camera session: a gesture number is refused, naming the modes.
        reply = tab.send({"type": "guide", "gesture": 0})
        assert reply["type"] == "error" and "--signals palette" in reply["message"]
        assert tab.send(pose)["type"] == "ack"
        assert "waits for feedback" in tab.send(pose)["message"]
        # The keyboard's controls work beside the camera: feedback by key, undo, act unguided.
        assert tab.send({"type": "feedback", "value": 1})["type"] == "ack"
        assert tab.send({"type": "undo"})["type"] == "ack"
        assert tab.send(head(1, 3.0))["type"] == "ack"
    assert [e.kind for e in store.events(live.session)].count(HEAD) == 1
    palette = TestClient(
        create_app(
            modes.start(store, SessionSettings(seed=1, pace="teacher")),
            AccessPolicy(frozenset({"testserver"})),
        )
    )
    with palette, palette.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        tab.send({"type": "place", "object": 0})
        reply = tab.send(pose)
        assert reply["type"] == "error" and "--signals camera" in reply["message"]


def teach_until_learned(tab: Tab, person: CameraPerson) -> None:
    for _ in range(600):
        if tab.view["learned"] and tab.view["phase"] == "object":
            return
        reply = tab.send(person.message(tab.view))
        assert reply["type"] == "ack", reply
    raise AssertionError("the robot did not learn from hand poses and head gestures")


@pytest.mark.parametrize("grounding", ["feedback", "clustering"])
def test_poses_and_nods_teach_the_robot_and_a_replay_is_exact(store, grounding):
    task = make_sorting_task(condition="small", take_picture=True)
    client, live = camera_client(store, grounding=grounding)
    person = CameraPerson(task, seed=4)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        teach_until_learned(tab, person)
        camera = tab.view["camera"]
        assert camera["grounding"] == grounding and camera["gestures"]
        assert tab.view["gestures"] == 0  # no palette keys
        assert camera["last_head"]["gesture"] in ("nod", "shake")
    events = store.events(live.session)
    assert any(e.kind == HAND_POSE for e in events) and any(e.kind == HEAD for e in events)
    for before, after in pairwise(events):
        if before.kind == HAND_POSE:  # stored raw, right before the act it guided
            assert after.kind == ACT and after.payload["guidance"] == before.payload["gesture"]
            assert len(before.payload["hands"][0]["landmarks"]) == 21
        if before.kind == HEAD:  # what was recognised, right before the feedback it gave
            assert after.kind == FEEDBACK and after.payload["value"] == before.payload["value"]
            assert before.payload["time"] - before.payload["start"] == pytest.approx(0.45)
    rebuilt = modes.rebuilt(store, live.session, events)
    assert isinstance(rebuilt, CameraSession)
    assert rebuilt.digest() == live.digest()
    assert rebuilt.grounder.grounding.labels.tolist() == live.grounder.grounding.labels.tolist()
    assert rebuilt.view()["camera"] == live.view()["camera"]


def test_undoing_a_recognised_nod_takes_back_its_feedback_and_keeps_what_was_seen(store):
    task = make_sorting_task(condition="small", take_picture=True)
    client, live = camera_client(store)
    person = CameraPerson(task, seed=9)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        for _ in range(30):
            tab.send(person.message(tab.view))
        while tab.view["phase"] != "feedback":
            tab.send(person.message(tab.view))
        before = live.digest()
        reply = tab.send(head(1, 500.0))
        assert reply["type"] == "ack"
        nod = store.events(live.session)[-2]
        assert nod.kind == HEAD and nod.payload["gesture"] == "nod"
        assert tab.view["camera"]["last_head"] == {"seq": nod.seq, **nod.payload}
        assert tab.view["phase"] != "feedback" and live.digest() != before
        assert tab.send({"type": "undo"})["type"] == "ack"
        assert live.digest() == before and tab.view["phase"] == "feedback"
        assert modes.rebuilt(store, live.session, store.events(live.session)).digest() == before
        # A shake given instead is the step's feedback now.
        assert tab.send(head(-1, 501.0))["type"] == "ack"
        assert live.steps[-1].feedback == -1
    kinds = [e.kind for e in store.events(live.session)]
    assert kinds.count(UNDO) == 1
    assert kinds[-5:] == [HEAD, FEEDBACK, UNDO, HEAD, FEEDBACK]


def exchange(ws, message: dict) -> tuple[dict, dict | None]:
    ws.send(json.dumps(message))
    while True:
        reply = json.loads(ws.recv(timeout=10))
        if reply["type"] in ("ack", "error", "digest"):
            break
    view = json.loads(ws.recv(timeout=10)) if reply["type"] == "ack" else None
    return reply, view


def test_a_killed_camera_session_resumes_with_the_same_learner_and_grounding(tmp_path):
    db = tmp_path / "teaching.db"
    task = make_sorting_task(condition="small", take_picture=True)
    person = CameraPerson(task, seed=2)
    flags = ("--db", str(db), "--signals", "camera", "--condition", "small", "--pace", "teacher")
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
        assert any("camera: head gestures and hand poses" in line for line in server.lines)
        with server.tab() as ws:
            json.loads(ws.recv(timeout=10))
            resumed = json.loads(ws.recv(timeout=10))
            after, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert after["digest"] == before["digest"] and "-" in after["digest"]
            assert resumed["camera"] == view["camera"]
            # The resumed session goes on taking the camera's messages.
            reply, _ = exchange(ws, {**person.message(resumed), "id": "next"})
            assert reply["type"] == "ack", reply
    finally:
        server.stop()
