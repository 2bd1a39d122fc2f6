"""Tasks users write themselves (svfb.tasks.custom) and the example that defines one."""

import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from svfb import Experiment, make_learner, simulate
from svfb.metrics import run_metrics
from svfb.tasks import TaskError
from svfb.tasks.custom import build_task
from svfb.teacher import plan_intended_actions

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def corridor(length=4, slip=0.0, **overrides):
    """Cells 0..length; the goal is the last cell, a pit lies left of cell 0 (state -1)."""

    def move(cell, action):
        step = 1 if action == "right" else -1
        if slip:
            return {cell + step: 1 - slip, cell: slip}
        return cell + step

    settings = dict(
        name="corridor",
        states=range(-1, length + 1),
        actions=["left", "right"],
        transition=move,
        start_states=[0, 1],
        is_goal=lambda cell: cell == length,
        is_failure=lambda cell: cell == -1,
    )
    return build_task(**{**settings, **overrides})


def test_tables_follow_the_transition_function():
    task = corridor()
    assert task.state_names == ("-1", "0", "1", "2", "3", "4")
    assert task.action_names == ("left", "right")
    right = task.action_names.index("right")
    # World index = position in `states`: cell c is world c + 1.
    assert task.next_world[1:5, right, 0].tolist() == [2, 3, 4, 5]
    assert task.success[4, right, 0] and task.reward[4, right, 0] == 1.0
    assert task.terminal[1, 0, 0] and not task.success[1, 0, 0] and task.reward[1, 0, 0] == -1.0
    assert not task.terminal[2, :, 0].any()
    np.testing.assert_allclose(task.start_probability, [0, 0.5, 0.5, 0, 0, 0])
    assert plan_intended_actions(task)[1:5].tolist() == [right] * 4


def test_stochastic_transitions_keep_their_probabilities():
    task = corridor(slip=0.25)
    assert task.probability.shape[2] == 2
    np.testing.assert_allclose(task.probability[2, 1], [0.75, 0.25])
    assert task.next_world[2, 1].tolist() == [3, 2]


def test_svfb_learns_a_user_task():
    task = corridor(length=6)
    record = simulate(Experiment(task, make_learner("svfb"), n_trials=60), n_runs=8, seed=1)
    assert run_metrics(record).converged.all()


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (dict(transition=lambda cell, action: 99), "leads to 99, which is not among the states"),
        (dict(transition=lambda cell, action: {cell: 0.5}), "sum to 0.5"),
        (dict(start_states=[7]), "start state 7 is not among the states"),
        (dict(start_states=[4]), "is a goal or a failure"),
        (dict(states=[0, 0, 1]), "listed twice"),
    ],
)
def test_mistakes_are_named(overrides, message):
    with pytest.raises(TaskError, match=message):
        corridor(**overrides)


def test_the_example_is_short_and_runs():
    script = EXAMPLES / "teach_a_gridworld.py"
    assert len(script.read_text().splitlines()) < 50
    namespace = runpy.run_path(str(script))  # defines the task without teaching it
    assert namespace["task"].n_states == 21
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "svfb: 50/50 runs converged" in done.stdout


def test_svfb_run_teaches_a_task_named_by_its_python_function(tmp_path, monkeypatch):
    import json

    from svfb.cli import main

    (tmp_path / "my_corridor.py").write_text(
        "from svfb.tasks.custom import build_task\n\n"
        "def corridor(length=4, time_limit=100):\n"
        "    return build_task('corridor', range(length + 1), ['left', 'right'],\n"
        "                      lambda c, a: min(length, c + 1) if a == 'right' else max(0, c - 1),\n"
        "                      [0], lambda c: c == length, time_limit=time_limit)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    argv = ["run", "--task", "python:my_corridor:corridor", "--task-kwargs", "length=3"]
    assert main([*argv, "--runs", "2", "--trials", "20", "--out", str(out)]) == 0
    written = json.loads((out / "run.json").read_text())
    assert written["task"]["name"] == "corridor" and written["task"]["states"] == 4


def test_a_python_spec_that_returns_no_task_is_named():
    from svfb.tasks.specs import load_task_spec

    with pytest.raises(TaskError, match="returned dict, not a FiniteTask"):
        load_task_spec("python:builtins:dict")
