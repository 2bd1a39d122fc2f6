"""A task's render hook: checked on every reachable state before a session starts, and a
picture that still fails mid-session falls back to the generic panel -- the session goes
on, replays and resumes exactly (tests/fixtures/kitchen.py)."""

from __future__ import annotations

import json
import logging
import re
import signal
from pathlib import Path

import pytest
from conftest import Server, svfb

from svfb.errors import ConfigError
from svfb.tasks.specs import load_task_spec
from svfb.tasks.views import task_view
from svfb.teach.live import LiveSession
from svfb.teach.settings import SessionSettings

KITCHEN = Path(__file__).resolve().parents[1] / "fixtures" / "kitchen.py"


def spec(name: str) -> str:
    return f"module:{KITCHEN}:{name}"


@pytest.mark.parametrize(
    ("name", "said"),
    [
        # The named starts draw well; the spilled cup, met only later, does not.
        ("broken_render_fails_later", "its render hook fails on 'spilled': KeyError"),
        ("broken_render_not_svg", "its render hook must return an SVG string"),
    ],
)
def test_teach_refuses_a_picture_that_fails_on_any_reachable_state(tmp_path, name, said):
    db = tmp_path / "teaching.db"
    done = svfb("teach", "--task", spec(name), "--db", str(db), "--port", "0")
    assert done.returncode == 2, done.stdout + done.stderr
    assert said in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert not db.exists()  # refused before anything was written
    with pytest.raises(ConfigError, match=re.escape(said)):
        SessionSettings(task=spec(name)).validate()


def test_a_picture_that_fails_later_falls_back_to_the_names_and_is_logged_once(tmp_path, caplog):
    (tmp_path / "background.txt").write_text("#fff")
    task = load_task_spec(spec("kitchen_with_pictures_from"), {"folder": str(tmp_path)})
    view = task_view(task, "module:kitchen")
    view.check()
    assert view.frame(0, None)["kind"] == "image"
    (tmp_path / "background.txt").unlink()
    with caplog.at_level(logging.WARNING, logger="svfb.teach"):
        frames = [view.frame(0, None) for _ in range(5)] + [view.frame(1, 2)]
    assert all(f["kind"] == "generic" for f in frames)
    assert frames[0]["state"] == "at the shelf with no cup" and frames[0]["actions"] is None
    assert "FileNotFoundError" in frames[0]["note"]
    # One line per state that failed, however often it is drawn (no storm on reconnect).
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2 and all("\n" not in line for line in lines), lines
    assert "its render hook fails on 'at the shelf with no cup'" in lines[0]


def _teach_some_steps(live: LiveSession, steps: int) -> None:
    for _ in range(steps):
        if live.phase.value == "object":
            live.start_trial(0)
        elif live.phase.value == "guidance":
            live.act(0)
        else:
            live.give_feedback(1 if live.view()["last"]["action"] % 2 else -1)


def test_a_session_whose_picture_breaks_goes_on_and_resumes_exactly(tmp_path, store):
    (tmp_path / "background.txt").write_text("#fff")
    settings = SessionSettings(
        task=spec("kitchen_with_pictures_from"),
        task_kwargs={"folder": str(tmp_path)},
        seed=4,
        pace="teacher",
    )
    live = LiveSession.start(store, settings)
    _teach_some_steps(live, 9)
    assert live.view()["frame"]["kind"] == "image"
    (tmp_path / "background.txt").unlink()  # the picture breaks mid-session
    view = live.view()
    assert view["frame"]["kind"] == "generic" and "picture" in view["frame"]["note"]
    _teach_some_steps(live, 12)  # teaching goes on
    digest, steps = live.digest(), len(live.steps)
    # A stored session replays without drawing: it resumes while the picture is broken.
    resumed = LiveSession.resume(store, live.session)
    assert resumed.digest() == digest and len(resumed.steps) == steps
    assert resumed.view()["frame"]["kind"] == "generic"
    _teach_some_steps(resumed, 3)


def exchange(ws, message: dict) -> tuple[dict, dict | None]:
    ws.send(json.dumps(message))
    while True:
        reply = json.loads(ws.recv(timeout=10))
        if reply["type"] in ("ack", "error", "digest"):
            break
    view = json.loads(ws.recv(timeout=10)) if reply["type"] == "ack" else None
    return reply, view


def opening(ws) -> dict:
    assert json.loads(ws.recv(timeout=10))["type"] == "welcome"
    return json.loads(ws.recv(timeout=10))


def teach(ws, view: dict, count: int, first_id: int) -> dict:
    for i in range(first_id, first_id + count):
        if view["phase"] == "object":
            message = {"type": "start", "start": i % 3, "id": i}
        elif view["phase"] == "guidance":
            message = {"type": "guide", "gesture": i % 5, "id": i}
        else:
            message = {
                "type": "feedback",
                "value": 1 if view["last"]["action"] > 1 else -1,
                "id": i,
            }
        reply, view = exchange(ws, message)
        assert reply["type"] == "ack", reply
        assert view is not None
    return view


def test_kill_and_resume_a_served_session_whose_picture_broke(tmp_path):
    db = tmp_path / "teaching.db"
    background = tmp_path / "background.txt"
    background.write_text("#fff")
    task = ("--task", spec("kitchen_with_pictures_from"), "--task-kwargs", f"folder={tmp_path}")
    server = Server("--db", str(db), *task, "--pace", "teacher", "--seed", "8", "--resume", "no")
    try:
        with server.tab() as ws:
            view = teach(ws, opening(ws), 10, 0)
            assert view["frame"]["kind"] == "image"
            background.unlink()
            view = teach(ws, view, 10, 100)
        for _ in range(4):  # reconnects: each gets the page, none a traceback
            with server.tab() as ws:
                view = opening(ws)
                assert view["frame"] is None or view["frame"]["kind"] == "generic"
        with server.tab() as ws:
            view = teach(ws, opening(ws), 5, 200)
            before, _ = exchange(ws, {"type": "digest", "id": "d"})
    finally:
        server.stop(signal.SIGKILL)
    first_log = server.process.stdout.read()

    server = Server("--db", str(db), *task, "--pace", "teacher")  # resumes session 1
    try:
        assert any("resuming session 1" in line for line in server.lines), server.lines
        with server.tab() as ws:
            view = opening(ws)
            after, _ = exchange(ws, {"type": "digest", "id": "d"})
            assert (after["digest"], after["steps"]) == (before["digest"], before["steps"])
            view = teach(ws, view, 6, 300)
            exchange(ws, {"type": "end", "id": "e"})
    finally:
        server.stop()
    for log in (first_log, server.process.stdout.read()):
        assert "Traceback" not in log
        fallbacks = [line for line in log.splitlines() if "render hook fails" in line]
        # Each server says it once per state that failed, however often it drew it.
        assert fallbacks and len(fallbacks) == len(set(fallbacks)), fallbacks

    # One count of trials: the listing, the report and the end-of-session summary agree.
    trials = view_summary_trials(db)
    listing = svfb("sessions", "--db", str(db))
    assert listing.returncode == 0, listing.stderr
    report = svfb("report", "1", "--db", str(db), "--out", str(tmp_path / "report"))
    assert report.returncode == 0, report.stderr
    assert trials in (tmp_path / "report" / "report.md").read_text()
    assert trials in report.stdout
    column = trials.split()[0] + (" + 1 unfinished" if "unfinished" in trials else "")
    assert re.search(rf"^\s+1\s.*\s{re.escape(column)}\s+\d+\s", listing.stdout, re.M), (
        listing.stdout
    )


def view_summary_trials(db: Path) -> str:
    from svfb.teach.store import EventStore

    store = EventStore(db)
    try:
        live = LiveSession(store, 1, store.events(1))
        return live.summary()["trials_text"]
    finally:
        store.close()
