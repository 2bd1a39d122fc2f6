"""`svfb teach` as a real process: start, teach over the WebSocket, SIGKILL, resume; and the CLIs."""

from __future__ import annotations

import json
import re
import signal
import sqlite3

import pytest
from conftest import Server, svfb

from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import plan_intended_actions


def exchange(ws, message: dict) -> tuple[dict, dict | None]:
    """Send; return (answer, the view that follows an ack)."""
    ws.send(json.dumps(message))
    while True:
        reply = json.loads(ws.recv(timeout=10))
        if reply["type"] in ("ack", "error", "digest"):
            break
    view = json.loads(ws.recv(timeout=10)) if reply["type"] == "ack" else None
    return reply, view


def opening(ws) -> dict:
    welcome = json.loads(ws.recv(timeout=10))
    assert welcome["type"] == "welcome"
    return json.loads(ws.recv(timeout=10))


def test_a_killed_server_resumes_with_the_same_learner_and_every_acknowledged_event(tmp_path):
    db = tmp_path / "teaching.db"
    task = make_sorting_task(condition="large", take_picture=True)
    intended = plan_intended_actions(task)
    server = Server("--db", str(db), "--pace", "teacher", "--seed", "11", "--resume", "no")
    acked: list[int] = []
    try:
        with server.tab() as ws:
            view = opening(ws)
            for i in range(40):
                if view["phase"] == "object":
                    message = {"type": "place", "object": i % 6, "id": i}
                elif view["phase"] == "guidance":
                    message = {
                        "type": "guide",
                        "gesture": int(intended[view["perceived"]["index"]]),
                        "id": i,
                    }
                else:
                    right = view["last"]["action"] == intended[view["last"]["state"]]
                    message = {"type": "feedback", "value": 1 if right else -1, "id": i}
                reply, view = exchange(ws, message)
                assert reply["type"] == "ack", reply
                acked.append(reply["seq"])
            before, _ = exchange(ws, {"type": "digest", "id": "d"})
            phase_before = view["phase"]
    finally:
        server.stop(signal.SIGKILL)
    assert server.process.returncode == -signal.SIGKILL

    # Every acknowledged event is in the file the killed server left.
    with sqlite3.connect(db) as raw:
        stored = {seq for (seq,) in raw.execute("SELECT seq FROM events WHERE session = 1")}
    assert set(acked) <= stored

    server = Server(
        "--db", str(db), "--pace", "teacher"
    )  # not a terminal: resumes the latest session
    try:
        assert any("resuming session 1" in line for line in server.lines), server.lines
        with server.tab() as ws:
            view = opening(ws)
            after, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert after["digest"] == before["digest"] and after["steps"] == before["steps"]
            assert view["phase"] == phase_before
            # It carries on from where it was.
            if view["phase"] == "feedback":
                reply, view = exchange(ws, {"type": "feedback", "value": 1})
                assert reply["type"] == "ack"
    finally:
        server.stop()

    listing = svfb("sessions", "--db", str(db))
    assert listing.returncode == 0, listing.stderr
    assert re.search(r"^\s+1\s.*svfb\s+large\s+yes", listing.stdout, re.M), listing.stdout

    out = tmp_path / "report"
    report = svfb("report", "1", "--db", str(db), "--out", str(out))
    assert report.returncode == 0, report.stderr
    robot = json.loads((out / "robot.json").read_text())
    row = robot["conditions"]["large"]["svfb"]
    assert row["steps"] == after["steps"] + (1 if phase_before == "feedback" else 0)
    assert row["training_time_minutes"] > 0
    assert set(row) >= {
        "steps",
        "feedback",
        "negative_feedback",
        "guidance",
        "states",
        "undesired_states",
        "steps_in_undesired_states",
        "q_values",
        "training_time_minutes",
    }
    assert (out / "fig6.png").stat().st_size > 1000
    assert "#negative feedback" in (out / "report.md").read_text()


def test_a_second_server_on_one_database_and_a_port_in_use_are_refused(tmp_path):
    db = tmp_path / "teaching.db"
    server = Server("--db", str(db), "--pace", "teacher")
    try:
        with server.tab() as ws:
            opening(ws)
            reply, view = exchange(ws, {"type": "place", "object": "random", "id": 1})
            assert reply["type"] == "ack" and view["phase"] == "guidance"
        second = svfb("teach", "--db", str(db), "--port", "0")
        assert second.returncode == 2 and "already serving" in second.stderr, second.stderr
        busy = svfb("teach", "--db", str(tmp_path / "other.db"), "--port", str(server.port))
        assert busy.returncode == 2 and "already in use" in busy.stderr, busy.stderr
        assert "Traceback" not in busy.stderr + second.stderr
    finally:
        server.stop()


@pytest.mark.parametrize("content", [b"this is not a database at all" * 100, "foreign"])
def test_a_corrupt_or_foreign_database_gets_one_line(tmp_path, content, capsys):
    from svfb.cli import main

    db = tmp_path / "teaching.db"
    if content == "foreign":
        with sqlite3.connect(db) as raw:
            raw.execute("CREATE TABLE invoices (id INTEGER)")
    else:
        db.write_bytes(content)
    for command in (["teach", "--port", "0"], ["sessions"], ["report", "1"]):
        assert main([*command, "--db", str(db)]) == 2, command
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and (
            "not a usable SQLite" in lines[0] or "something else" in lines[0]
        ), lines


def test_a_kill_between_an_undo_and_the_next_step_resumes_exactly(tmp_path):
    db = tmp_path / "teaching.db"
    server = Server("--db", str(db), "--pace", "teacher", "--seed", "8", "--resume", "no")
    try:
        with server.tab() as ws:
            opening(ws)
            assert exchange(ws, {"type": "place", "object": 4, "id": 1})[0]["type"] == "ack"
            assert exchange(ws, {"type": "guide", "gesture": 2, "id": 2})[0]["type"] == "ack"
            before, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert exchange(ws, {"type": "feedback", "value": 1, "id": 3})[0]["type"] == "ack"
            reply, view = exchange(ws, {"type": "undo", "id": 4})
            assert reply["type"] == "ack" and view["phase"] == "feedback"
            undone, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert undone["digest"] == before["digest"]
    finally:
        server.stop(signal.SIGKILL)
    server = Server("--db", str(db), "--pace", "teacher")
    try:
        with server.tab() as ws:
            view = opening(ws)
            after, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert after["digest"] == before["digest"] and view["phase"] == "feedback"
            assert after["steps"] == 0
    finally:
        server.stop()
    listing = svfb("sessions", "--db", str(db))
    # Its one trial is under way (the step was undone): 0 ended, 1 unfinished, 0 steps.
    assert re.search(r"^\s+1\s.*\s0 \+ 1 unfinished\s+0$", listing.stdout, re.M), listing.stdout


def test_with_a_token_even_loopback_clients_need_it(tmp_path):
    import urllib.error
    import urllib.request

    token = "k" * 24
    server = Server("--db", str(tmp_path / "t.db"), "--token", token)
    try:
        assert any(f"?token={token}" in line for line in server.lines), server.lines
        base = f"http://127.0.0.1:{server.port}"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"{base}/api/view", timeout=10)
        assert refused.value.code == 401
        with urllib.request.urlopen(f"{base}/api/view?token={token}", timeout=10) as response:
            assert json.loads(response.read())["type"] == "view"
        from websockets.exceptions import InvalidStatus
        from websockets.sync.client import connect

        with pytest.raises(InvalidStatus, match="403"):
            with server.tab() as ws:
                ws.recv(timeout=10)

        with connect(f"ws://127.0.0.1:{server.port}/ws?token={token}", open_timeout=10) as ws:
            assert opening(ws)["type"] == "view"
        # A page of another site cannot connect even with the token.
        with pytest.raises(InvalidStatus, match="403"):
            with connect(
                f"ws://127.0.0.1:{server.port}/ws?token={token}",
                open_timeout=10,
                origin="http://attacker.example",
            ) as ws:
                ws.recv(timeout=10)
    finally:
        server.stop()
