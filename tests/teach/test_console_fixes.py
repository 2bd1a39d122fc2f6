"""Issue 10's protocol fixes: undo, end and new session, the access policy, and the bugs."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest
from conftest import Tab, make_client
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from teacher_script import ScriptedTeacher, random_gesture_mapping

from svfb.teach.access import TOKEN_COOKIE, AccessPolicy
from svfb.teach.live import LiveSession
from svfb.teach.replay import effective_events, learner_digest, replay
from svfb.teach.server import create_app
from svfb.teach.settings import SessionSettings
from svfb.teach.store import ACT, UNDO, EventStore


def snapshot_equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def teach(tab: Tab, teacher: ScriptedTeacher, messages: int) -> None:
    for _ in range(messages):
        assert tab.send(teacher.next_message(tab.view))["type"] == "ack"


def test_undo_gives_back_exactly_the_learner_that_never_got_the_signal(store):
    client, live = make_client(store, condition="small", gestures=12)
    teacher = ScriptedTeacher(live.task, random_gesture_mapping(live.task.n_actions, 12, seed=3))
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "undo"})["type"] == "error"  # nothing yet
        teach(tab, teacher, 25)
        while tab.view["phase"] != "feedback":
            teach(tab, teacher, 1)
        # A wrong nod, taken back: the learner is bit-for-bit the one before the nod.
        before = live.run.snapshot()
        assert tab.send({"type": "feedback", "value": 1})["type"] == "ack"
        assert not snapshot_equal(before, live.run.snapshot())
        assert tab.view["undoable"] == "feedback"
        assert tab.send({"type": "undo"})["type"] == "ack"
        assert snapshot_equal(before, live.run.snapshot())
        assert tab.view["phase"] == "feedback"
        # The right feedback now, then a guidance taken back with the act it caused.
        assert tab.send({"type": "feedback", "value": -1})["type"] == "ack"
        if tab.view["phase"] == "object":
            teach(tab, teacher, 1)
        before_guide = live.run.snapshot()
        assert tab.send({"type": "guide", "gesture": 11})["type"] == "ack"
        assert tab.send({"type": "undo"})["type"] == "ack"
        assert tab.view["phase"] == "guidance"
        assert snapshot_equal(before_guide, live.run.snapshot())
        digest = tab.view["digest"]
    # Nothing from before the object on the table can be taken back.
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        while tab.view["phase"] != "object":
            teach(tab, teacher, 1)
        teach(tab, teacher, 1)
        reply = tab.send({"type": "undo"})
        assert reply["type"] == "error" and "nothing to undo" in reply["message"]
        assert tab.send({"type": "act"})["type"] == "ack"
        reply = tab.send({"type": "undo"})
        assert reply["type"] == "error" and "unguided" in reply["message"]
        digest = tab.view["digest"]
    events = store.events(live.session)
    assert [e.kind for e in events].count(UNDO) == 2  # appended, nothing deleted
    # The log without the undone signals replays to the same learner.
    assert len(effective_events(events)) == len(events) - 4
    assert learner_digest(replay(events).run) == digest
    fresh = EventStore(store.path)
    assert learner_digest(LiveSession(fresh, live.session, fresh.events(live.session)).run) == (
        digest
    )
    fresh.close()


def test_the_session_ends_with_its_table_one_and_a_new_session_starts_from_the_page(store):
    client, live = make_client(store, condition="small", learner="fb")
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "new_session"})["type"] == "error"  # end first
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
        assert tab.send({"type": "act"})["type"] == "ack"
        assert tab.send({"type": "feedback", "value": -1})["type"] == "ack"
        assert tab.send({"type": "end"})["type"] == "ack"
        view = tab.view
        assert view["ended"] and view["phase"] == "ended"
        rows = {r["key"]: r for r in view["summary"]["rows"]}
        assert rows["steps"]["session"] == 1 and rows["negative_feedback"]["session"] == 1
        assert rows["steps"]["paper"] == 135 * 0 + 235  # small fb, the paper's mean
        reply = tab.send({"type": "place", "object": 1})
        assert reply["type"] == "error" and "ended" in reply["message"]
        reply = tab.send({"type": "new_session", "learner": "svfb"})
        assert reply["type"] == "ack" and reply["session"] == live.session + 1
        assert tab.view["session"] == live.session + 1 and tab.view["learner"] == "svfb"
        assert tab.view["phase"] == "object" and not tab.view["ended"]
        bad = tab.send({"type": "new_session", "learner": "q-learning"})
        assert bad["type"] == "error"


def test_a_session_with_no_steps_has_a_table_of_zeros(store, tmp_path, capsys):
    from svfb.cli import main

    live = LiveSession.start(store, SessionSettings(seed=1))
    live.place_object(0)
    assert (
        main(["report", str(live.session), "--db", str(store.path), "--out", str(tmp_path / "r")])
        == 0
    )
    robot = json.loads((tmp_path / "r" / "robot.json").read_text())
    assert robot["conditions"]["large"]["svfb"]["steps"] == 0


def test_resume_mid_trial_names_no_outcome_and_a_late_nod_is_told_the_window_closed(store):
    live = LiveSession.start(store, SessionSettings(seed=2, condition="small"))
    live.place_object(3)
    live.act(None)
    live.give_feedback(1)
    assert live.view()["last_outcome"] is None  # the trial goes on
    resumed = LiveSession.resume(store, live.session)
    assert resumed.view()["last_outcome"] is None and resumed.view()["phase"] == "guidance"
    resumed.act(None, window_closed=True)
    resumed.give_feedback(None, window_closed=True)
    with pytest.raises(Exception, match="feedback window closed"):
        resumed.give_feedback(1)


@pytest.mark.parametrize(
    "text, words",
    [
        ("[" * 1900 + "]" * 1900, "nested too deeply"),
        ('{"type": "guide", "gesture": null}', "needs a 'gesture' number"),
    ],
)
def test_bad_messages_are_answered_and_the_socket_stays(store, text, words):
    client, live = make_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
        socket.send_text(text)
        reply = tab.receive()
        assert reply["type"] == "error" and words in reply["message"], reply
        assert tab.send({"type": "digest"})["type"] == "digest"
    assert [e.kind for e in store.events(live.session)].count(ACT) == 0


def test_the_host_and_the_origin_are_checked(store):
    client, live = make_client(store)
    with client:
        assert client.get("/api/view").status_code == 200
        rebinding = client.get("/api/view", headers={"Host": "attacker.example"})
        assert rebinding.status_code == 403 and "Host" in rebinding.text
        assert client.get("/", headers={"Origin": "http://attacker.example"}).status_code == 403
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect(
                "/ws", headers={"Origin": "http://attacker.example"}
            ) as socket:
                socket.receive_text()
        with client.websocket_connect("/ws", headers={"Origin": "http://testserver"}) as socket:
            assert Tab(socket).welcome["role"] == "teacher"


def test_with_a_token_nothing_is_served_without_it(store):
    live = LiveSession.start(store, SessionSettings(seed=3, pace="teacher"))
    token = "t" * 32
    client = TestClient(create_app(live, AccessPolicy(frozenset({"testserver"}), token)))
    with client:
        for path in ("/", "/api/view", "/static/console.js"):
            assert client.get(path).status_code == 401, path
        assert client.get("/api/view?token=wrong").status_code == 401
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect("/ws") as socket:
                socket.receive_text()
        page = client.get(f"/?token={token}")
        assert page.status_code == 200 and page.cookies.get(TOKEN_COOKIE) == token
        assert client.get("/api/view").status_code == 200  # the cookie carries it now
        with client.websocket_connect("/ws") as socket:
            assert Tab(socket).welcome["role"] == "teacher"
        client.cookies.clear()
        assert (
            client.get("/api/view", headers={"Authorization": f"Bearer {token}"}).status_code == 200
        )


def test_binding_beyond_loopback_needs_a_token():
    with pytest.raises(ValueError, match="token"):
        AccessPolicy.for_binding("0.0.0.0", None)
    assert AccessPolicy.for_binding("0.0.0.0", "x" * 20).hosts == frozenset()
    assert "localhost" in AccessPolicy.for_binding("127.0.0.1", None).hosts


def test_the_viewer_teaches_once_the_teaching_tab_closes(store):
    client, live = make_client(store)
    with client, client.websocket_connect("/ws") as second_holder:
        with client.websocket_connect("/ws") as viewer_socket:
            pass  # a viewer that leaves changes nothing
        first = Tab(second_holder)
        assert first.welcome["role"] == "teacher"
        with client.websocket_connect("/ws") as other:
            viewer = Tab(other)
            assert viewer.welcome["role"] == "viewer"
            second_holder.close()
            welcome = viewer.receive()
            while welcome["type"] != "welcome":
                welcome = viewer.receive()
            assert welcome["role"] == "teacher"
            assert viewer.send({"type": "place", "object": 0})["type"] == "ack"
    del viewer_socket


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--gestures", "0"], "gestures must be between 1 and 24"),
        (["--gestures", "25"], "gestures must be between 1 and 24"),
        (["--port", "70000"], "port must be"),
        (["--learner", "q-learning"], "learner must be one a person can teach"),
        (["--pace", "timed", "--guidance-window", "0"], "guidance window"),
    ],
)
def test_refused_flags_leave_no_file_behind(tmp_path, capsys, flags, words):
    from svfb.cli import main

    db = tmp_path / "teaching.db"
    assert main(["teach", "--db", str(db), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_a_database_damaged_inside_its_pages_is_one_line_everywhere(tmp_path, capsys):
    from svfb.cli import main

    db = tmp_path / "teaching.db"
    store = EventStore(db)
    live = LiveSession.start(store, SessionSettings(seed=4, condition="small"))
    for i in range(400):
        if live.phase.value == "object":
            live.place_object(i % 6)
        elif live.phase.value == "guidance":
            live.act(None)
        else:
            live.give_feedback(-1)
    store.close()
    with sqlite3.connect(db) as raw:
        raw.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(db.read_bytes())
    page = 4096
    assert len(data) > 6 * page
    data[3 * page : 5 * page] = b"\xa5" * (2 * page)
    db.write_bytes(bytes(data))
    for command in (["teach", "--port", "0"], ["sessions"], ["report", "1"]):
        assert main([*command, "--db", str(db)]) == 2, command
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and ("damaged" in lines[0] or "not a usable" in lines[0]), lines
    assert db.exists()  # never ours to delete


def test_a_teaching_tab_that_reconnects_takes_its_role_back(store):
    client, live = make_client(store)
    with client, client.websocket_connect("/ws?was=viewer") as first:
        viewer_first = Tab(first)
        assert viewer_first.welcome["role"] == "teacher"  # nobody else was there
        with client.websocket_connect("/ws?was=teacher") as second:
            back = Tab(second)
            assert back.welcome["role"] == "teacher"
            demoted = viewer_first.receive()
            assert demoted["type"] == "welcome" and demoted["role"] == "viewer"
            assert back.send({"type": "place", "object": 1})["type"] == "ack"
