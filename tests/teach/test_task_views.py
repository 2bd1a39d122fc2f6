"""The console on tasks other than sorting: task views, named and drawn starts, `svfb teach
--task`, reports, bad specs and hooks refused before the server starts, and an exact resume
after SIGKILL on a stochastic task (slippery FrozenLake)."""

from __future__ import annotations

import base64
import dataclasses
import json
import signal
from pathlib import Path

import numpy as np
import pytest
from conftest import Server, Tab, make_client, svfb
from test_kill_and_resume import exchange, opening

from svfb.errors import TaskError
from svfb.tasks.custom import build_task
from svfb.tasks.specs import absolute_spec, load_task_spec
from svfb.tasks.views import GymnasiumView, HookView, SortingView, TaskView, ansi_to_html, task_view
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.replay import ReplayError, drawn_start, replay
from svfb.teach.settings import SessionSettings
from svfb.teach.store import OBJECT, EventStore
from svfb.teacher import plan_intended_actions

GRIDWORLD = Path(__file__).resolve().parents[2] / "examples" / "teach_a_gridworld.py"
LAKE = ("gymnasium:FrozenLake-v1", {"is_slippery": False})


def corridor(**extra):
    """Three cells in a row; the goal is on the right."""
    return build_task(
        "corridor",
        states=[0, 1, 2],
        actions=["left", "right"],
        transition=lambda s, a: max(0, s - 1) if a == "left" else s + 1,
        start_states=[0],
        is_goal=lambda s: s == 2,
        **extra,
    )


def test_each_kind_of_task_gets_its_view():
    assert isinstance(task_view(load_task_spec("sorting:small")), SortingView)
    lake = task_view(load_task_spec(*LAKE), *LAKE)
    assert isinstance(lake, GymnasiumView) and lake.mode in ("rgb_array", "ansi")
    assert [s.name for s in lake.named_starts] == ["row 0, column 0, tile S (start)"]
    assert lake.perceived_fields(5) == [("row", "1"), ("column", "1"), ("tile", "H (hole)")]
    generic = task_view(load_task_spec(f"module:{GRIDWORLD}:task"))
    assert type(generic) is TaskView
    assert [s.name for s in generic.named_starts] == [f"({r}, 0)" for r in range(5)]
    assert generic.frame(0, None) == {"kind": "generic", "state": "(0, 0)", "actions": None}


def test_the_lake_is_drawn_by_its_own_ansi_render_escaped():
    lake = task_view(load_task_spec(*LAKE), *LAKE)
    if lake.mode != "ansi":
        pytest.skip("pygame is installed: the lake is drawn as rgb_array frames")
    frame = lake.frame(6, 2)
    assert frame["kind"] == "text"
    assert frame["html"] == '  (Right)\nSFFF\nFH<mark class="red">F</mark>H\nFFFH\nHFFG\n'
    assert ansi_to_html("<b>\x1b[41mx\x1b[0m&") == '&lt;b&gt;<mark class="red">x</mark>&amp;'
    assert ansi_to_html("\x1b[34;1mR\x1b[0m\x1b[1mB\x1b[0m") == (
        '<mark class="blue">R</mark><mark>B</mark>'
    )
    # Taxi colours its taxi again where it stands on the passenger's stand: marks nest.
    taxi = "\x1b[34;1m\x1b[43mR\x1b[0m\x1b[0m:"
    assert ansi_to_html(taxi) == '<mark class="blue"><mark class="yellow">R</mark></mark>:'


def test_a_render_hook_draws_an_svg_image_or_names_the_state_and_actions():
    svg = task_view(corridor(render=lambda s: f"<svg><text>{s}</text></svg>"))
    assert isinstance(svg, HookView)
    assert svg.frame(1, None)["src"].startswith("data:image/svg+xml;base64,")
    named = task_view(corridor(render=lambda s: {"state": f"cell {s}", "actions": ["<", ">"]}))
    assert named.frame(1, 0) == {"kind": "generic", "state": "cell 1", "actions": ["<", ">"]}
    for bad, words in (
        (lambda s: 1 / 0, "ZeroDivisionError"),
        (lambda s: "plain text", "must return an SVG string"),
        (lambda s: {"actions": ["only one"]}, "must name all 2 actions"),
        (lambda s: 3, "returned int"),
    ):
        with pytest.raises(TaskError, match=words):
            task_view(corridor(render=bad)).check()


def test_a_drawn_start_stores_its_seed_and_replays_exactly(store):
    settings = SessionSettings(task=f"module:{GRIDWORLD}:task", seed=1, pace="teacher")
    live = LiveSession.start(store, settings)
    with pytest.raises(CommandError, match="start one first"):
        live.act(None)
    with pytest.raises(CommandError, match="start must be 0..4 or 'random'"):
        live.start_trial(5)
    event = live.start_trial("random")
    assert event.payload["random"] and "draw_seed" in event.payload
    assert live.task_view.named_starts[event.payload["object"]].world == event.payload["world"]
    events = store.events(live.session)
    assert replay(events).run.world == event.payload["world"]
    seed = event.payload["draw_seed"]
    other = next(
        s for s in range(seed + 1, seed + 100) if drawn_start(live.task, s) != live.run.world
    )
    tampered = [
        dataclasses.replace(e, payload={**e.payload, "draw_seed": other}) if e.kind == OBJECT else e
        for e in events
    ]
    with pytest.raises(ReplayError, match="drawn from seed"):
        replay(tampered)


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--task", "gymnasium:NoSuchEnv-v0"], "unknown or unusable Gymnasium environment"),
        (["--task", "gymnasium:svfb/Sorting-v0"], "no transition model P"),
        (["--task", "gymnasium:CartPole-v1"], "not finite"),
        (["--task", "module:missing.py:build"], "missing.py:build: no such file"),
        (["--task-kwargs", "is_slippery=false"], "--task-kwargs needs --task"),
        (["--task", "HOOK"], "its render hook fails on '0': ZeroDivisionError"),
    ],
)
def test_a_bad_task_is_one_line_before_the_server_starts(tmp_path, flags, words):
    hook = tmp_path / "my_task.py"
    hook.write_text(
        "from svfb.tasks.custom import build_task\n"
        "def build():\n"
        "    return build_task('t', [0, 1], ['go'], lambda s, a: 1, [0], lambda s: s == 1,\n"
        "                      render=lambda s: 1 / 0)\n"
    )
    flags = [f"module:{hook}:build" if f == "HOOK" else f for f in flags]
    db = tmp_path / "teaching.db"
    result = svfb("teach", "--db", str(db), "--port", "0", *flags)
    assert result.returncode == 2, result.stderr
    error = result.stderr.strip()
    assert words in error and "\n" not in error and "Traceback" not in error, error
    assert not db.exists() and not Path(f"{db}.lock").exists()


def test_svfb_report_on_a_gridworld_session_has_no_undesired_rows_nor_paper_column(tmp_path):
    db = tmp_path / "teaching.db"
    store = EventStore(db)
    settings = SessionSettings(task=f"module:{GRIDWORLD}:task", seed=1, pace="teacher")
    live = LiveSession.start(store, settings)
    intended = plan_intended_actions(live.task)
    live.start_trial(0)
    while live.phase.value != "object":
        live.act(None)
        last = live.view()["last"]
        live.give_feedback(1 if last["action"] == intended[last["state"]] else -1)
    live.end()
    rows = [r["key"] for r in live.summary()["rows"]]
    assert "undesired_states" not in rows and "steps" in rows
    assert all(r["paper"] is None for r in live.summary()["rows"])
    store.close()
    listed = svfb("sessions", "--db", str(db))
    assert f"module:{GRIDWORLD}:task" in listed.stdout
    out = tmp_path / "report"
    result = svfb("report", "1", "--db", str(db), "--out", str(out))
    assert result.returncode == 0, result.stderr
    report = (out / "report.md").read_text()
    assert "undesired" not in report and "paper" not in report and "#steps" in report
    assert json.loads((out / "robot.json").read_text())["settings"]["task"].startswith("module:")


def test_a_sorting_task_spec_keeps_the_paper_column(store):
    live = LiveSession.start(store, SessionSettings(task="sorting:large-picture", pace="teacher"))
    live.end()
    rows = {r["key"]: r for r in live.summary()["rows"]}
    assert rows["undesired_states"]["paper"] is not None


def test_a_killed_server_resumes_a_slippery_lake_exactly(tmp_path):
    db = tmp_path / "teaching.db"
    flags = ("--db", str(db), "--task", "gymnasium:FrozenLake-v1", "--pace", "teacher")
    task = load_task_spec("gymnasium:FrozenLake-v1")  # slippery, as registered
    assert task.probability[0].max() < 1  # the world draws the outcome of each step
    intended = plan_intended_actions(task)
    server = Server(*flags, "--seed", "7", "--resume", "no")
    try:
        with server.tab() as ws:
            view = opening(ws)
            for i in range(60):
                if view["phase"] == "object":
                    message = {"type": "place", "object": "random", "id": i}
                elif view["phase"] == "guidance":
                    gesture = int(intended[view["perceived"]["index"]])
                    message = {"type": "guide", "gesture": gesture, "id": i}
                else:
                    right = view["last"]["action"] == intended[view["last"]["state"]]
                    message = {"type": "feedback", "value": 1 if right else -1, "id": i}
                reply, view = exchange(ws, message)
                assert reply["type"] == "ack", reply
            before, _ = exchange(ws, {"type": "digest", "id": "d"})
        server.stop(signal.SIGKILL)
        server = Server(*flags, "--resume", "yes")
        with server.tab() as ws:
            resumed = opening(ws)
            after, _ = exchange(ws, {"type": "digest", "id": "d"})
        assert after["digest"] == before["digest"]
        assert resumed["phase"] == view["phase"] and resumed["counters"] == view["counters"]
        assert resumed["frame"] == view["frame"]
    finally:
        server.stop()


def test_the_start_command_starts_a_trial_at_a_named_start_over_the_socket(store):
    client, live = make_client(store, task=LAKE[0], task_kwargs=LAKE[1])
    with client, client.websocket_connect("/ws") as ws:
        tab = Tab(ws)
        assert tab.view["starts"] == [{"index": 0, "name": "row 0, column 0, tile S (start)"}]
        assert tab.send({"type": "start", "start": 1})["type"] == "error"
        assert tab.send({"type": "start", "start": 0})["type"] == "ack"
        assert tab.view["phase"] == "guidance" and tab.view["frame"]["kind"] in ("text", "image")
        assert tab.view["perceived"]["fields"][2] == ["tile", "S (start)"]


def test_the_example_with_a_picture_draws_its_room_as_an_svg_image():
    view = task_view(load_task_spec(f"module:{GRIDWORLD.with_name('gridworld_picture.py')}:build"))
    assert isinstance(view, HookView)
    view.check()
    src = view.frame(0, None)["src"]
    assert src.startswith("data:image/svg+xml;base64,")
    assert b"<circle" in base64.b64decode(src.split(",", 1)[1])


def test_an_rgb_array_frame_is_sent_as_a_png_image():
    lake = task_view(load_task_spec(*LAKE), *LAKE)
    assert isinstance(lake, GymnasiumView)

    class Frames:  # what an environment in rgb_array mode returns, without pygame
        unwrapped = lake.env.unwrapped

        def render(self):
            return np.full((8, 8, 3), 200, np.uint8)

    lake.env, lake.mode = Frames(), "rgb_array"
    src = lake.frame(0, None)["src"]
    assert src.startswith("data:image/png;base64,")
    assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_module_spec_is_stored_with_its_absolute_path(monkeypatch, tmp_path):
    monkeypatch.chdir(GRIDWORLD.parents[1])
    assert absolute_spec("module:examples/teach_a_gridworld.py:task") == f"module:{GRIDWORLD}:task"
    assert absolute_spec("gymnasium:FrozenLake-v1") == "gymnasium:FrozenLake-v1"


def test_a_task_with_too_many_starts_to_name_draws_them_and_counts_them_in_one_row(store):
    live = LiveSession.start(store, SessionSettings(task="gymnasium:Taxi-v4", pace="teacher"))
    assert live.view()["starts"] == []
    with pytest.raises(CommandError, match="start must be 'random'"):
        live.start_trial(0)
    live.start_trial("random")
    live.act(None)
    view = live.view()
    assert view["frame"]["kind"] in ("text", "image")
    assert [f[0] for f in view["perceived"]["fields"]] == [
        "taxi row",
        "taxi column",
        "passenger",
        "destination",
    ]
    assert [p["label"] for p in view["progress"]] == ["drawn starts"] and not view["learned"]
