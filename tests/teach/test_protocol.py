"""The console's WebSocket protocol, through FastAPI's TestClient."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import Tab, make_client
from teacher_script import ScriptedTeacher, random_gesture_mapping

from svfb.teach.replay import learner_digest, replay
from svfb.teach.store import ACT, FEEDBACK, OBJECT


def teach_until_sorted(tab: Tab, teacher: ScriptedTeacher, max_messages: int = 3000) -> list[dict]:
    acks = []
    for _ in range(max_messages):
        if teacher.done(tab.view):
            return acks
        reply = tab.send(teacher.next_message(tab.view))
        assert reply["type"] == "ack", reply
        acks.append(reply)
    raise AssertionError("the scripted teacher did not get the six objects sorted")


@pytest.mark.parametrize("learner", ["svfb", "fb"])
def test_a_consistent_teacher_teaches_the_sorting_task(store, learner):
    client, live = make_client(store, learner=learner, condition="small", picture=True, gestures=12)
    mapping = random_gesture_mapping(live.task.n_actions, 12, seed=7)
    teacher = ScriptedTeacher(live.task, mapping, uses_guidance=learner == "svfb")
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.welcome["role"] == "teacher"
        acks = teach_until_sorted(tab, teacher)
        view = tab.view
    events = store.events(live.session)
    # Every acknowledged event is in the store, under the number the ack gave.
    assert {a["seq"] for a in acks} <= {e.seq for e in events}
    assert sum(e.kind == FEEDBACK for e in events) == view["counters"]["steps"]
    assert sum(e.kind == OBJECT for e in events) == teacher.objects_placed
    if learner == "svfb":
        used = {int(g) for g in (e.payload["guidance"] for e in events if e.kind == ACT) if g >= 0}
        meaning_of = {g: a for a, g in mapping.items()}
        meanings = view["teaching"]["meanings"]
        assert used, "the teacher gave guidance"
        for g in used:
            assert meanings[g] == meaning_of[g], (g, meanings[g], meaning_of[g])
        assert all(meanings[g] == -1 for g in range(12) if g not in used)
        assert view["counters"]["guidance"] > 0
    else:
        assert view["counters"]["guidance"] == 0
    # The log replays to exactly the learner the server holds.
    assert learner_digest(replay(events).run) == view["digest"]


def test_bad_input_gets_one_line_and_stores_nothing(store):
    client, live = make_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        before = len(store.events(live.session))
        bad = [
            "not json {",
            "[1, 2]",
            '{"no": "type"}',
            '{"type": "dance"}',
        ]
        for text in bad:
            socket.send_text(text)
            reply = tab.receive()
            assert reply["type"] == "error" and "\n" not in reply["message"], reply
        for message, words in [
            ({"type": "feedback", "value": 1}, "not acted"),
            ({"type": "guide", "gesture": 0}, "place one first"),
            ({"type": "place", "object": 6}, "object must be"),
            ({"type": "place", "object": "3"}, "object must be"),
        ]:
            reply = tab.send(message)
            assert reply["type"] == "error" and words in reply["message"], reply
        assert tab.send({"type": "place", "object": 2})["type"] == "ack"
        for message, words in [
            ({"type": "guide", "gesture": 10}, "out of range"),
            ({"type": "guide", "gesture": -3}, "out of range"),
            ({"type": "guide", "gesture": "a"}, "is a number"),
            ({"type": "guide", "gesture": True}, "is a number"),
            ({"type": "guide"}, "needs a 'gesture'"),
            ({"type": "feedback", "value": 1}, "not acted"),
            ({"type": "place", "object": 1}, "already on the table"),
            ({"type": "pace", "pace": "fast"}, "pace must be"),
            ({"type": "pace", "pace": "timed", "guidance_window": -1}, "between"),
        ]:
            reply = tab.send(message)
            assert reply["type"] == "error" and words in reply["message"], (message, reply)
        assert tab.send({"type": "guide", "gesture": 4})["type"] == "ack"
        for message in (
            {"type": "feedback", "value": 2},
            {"type": "feedback", "value": "yes"},
            {"type": "feedback"},
        ):
            assert tab.send(message)["type"] == "error"
        assert tab.send({"type": "act"})["type"] == "error"
        assert tab.send({"type": "feedback", "value": -1})["type"] == "ack"
        # The server still answers after all that.
        assert tab.send({"type": "digest"})["type"] == "digest"
    kinds = [e.kind for e in store.events(live.session)[before:]]
    assert kinds == [OBJECT, ACT, FEEDBACK]


def test_a_second_tab_is_read_only(store):
    client, live = make_client(store)
    with (
        client,
        client.websocket_connect("/ws") as first,
        client.websocket_connect("/ws") as second,
    ):
        teacher, viewer = Tab(first), Tab(second)
        assert teacher.welcome["role"] == "teacher"
        assert viewer.welcome["role"] == "viewer" and "read-only" in viewer.welcome["message"]
        reply = viewer.send({"type": "place", "object": 0})
        assert reply["type"] == "error" and "read-only" in reply["message"]
        assert teacher.send({"type": "place", "object": 0})["type"] == "ack"
        assert viewer.receive()["phase"] == "guidance"  # the viewer still sees the session
    assert [e.kind for e in store.events(live.session)].count(OBJECT) == 1


def test_the_timed_pace_gives_null_signals_when_its_windows_close(store):
    client, live = make_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
        assert (
            tab.send(
                {"type": "pace", "pace": "timed", "guidance_window": 0.2, "feedback_window": 0.2}
            )["type"]
            == "ack"
        )
        deadline = time.time() + 10
        while tab.view["counters"]["steps"] < 2 and time.time() < deadline:
            tab.view = tab.receive()
    events = store.events(live.session)
    acts = [e for e in events if e.kind == ACT]
    feedbacks = [e for e in events if e.kind == FEEDBACK]
    assert len(acts) >= 2 and acts[0].payload["guidance"] == -1
    assert feedbacks and all(e.payload["value"] == 0 for e in feedbacks)
    steps = replay(events).steps
    assert np.all([s.feedback == 0 for s in steps])
