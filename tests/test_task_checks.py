"""A task a user writes is checked when it is built, each mistake refused in one line:
the kitchen task of tests/fixtures/kitchen.py, broken one way per fixture."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from svfb.errors import TaskError, UserError
from svfb.tasks.custom import build_task
from svfb.tasks.finite import FiniteTask
from svfb.tasks.specs import load_task_spec

KITCHEN = Path(__file__).resolve().parent / "fixtures" / "kitchen.py"
CLI = "import sys; from svfb.cli import main; sys.exit(main(sys.argv[1:]))"


def spec(name: str) -> str:
    return f"module:{KITCHEN}:{name}"


def svfb(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=240, cwd=cwd
    )


def test_the_working_kitchen_task_loads_and_reaches_its_states():
    task = load_task_spec(spec("kitchen"))
    assert (task.n_states, task.n_actions) == (17, 5)
    # The spilled cup is reachable (released full anywhere but the table); every start
    # can serve the cup.
    reachable = {task.world_names[w] for w in task.reachable_worlds()}
    assert {"served", "spilled", "at the tap with a full cup"} <= reachable
    assert len(reachable) == 17  # a full cup can be carried back to the shelf, too
    assert task.worlds_that_can_succeed()[task.start_probability > 0].all()


BROKEN = [
    ("broken_goal_never_true", "task 'kitchen': no outcome reaches a goal"),
    (
        "broken_goal_unreachable_from_one_start",
        "task 'kitchen': no goal can be reached from the start 'at the table with no cup'",
    ),
    ("broken_duplicate_actions", "task 'kitchen': action 'grasp' is listed twice"),
    (
        "broken_duplicate_state_names",
        "task 'kitchen': states 'served' and 'spilled' are both named 'spilled'",
    ),
    ("broken_undesired_set", "task 'kitchen': undesired must be a function, got set"),
    (
        "broken_transition_raises",
        "task 'kitchen': transition((2, True, False), 'fill') raised ValueError: wave",
    ),
    (
        "broken_probabilities",
        "task 'kitchen': transition((2, True, False), 'fill') probabilities sum to 0.9",
    ),
    (
        "broken_start_not_a_state",
        "task 'kitchen': start state (7, False, False) is not among the states",
    ),
]


@pytest.mark.parametrize(("name", "message"), BROKEN)
def test_each_broken_kitchen_is_refused_in_one_line_naming_the_mistake(name, message):
    with pytest.raises(TaskError) as raised:
        load_task_spec(spec(name))
    said = str(raised.value)
    assert said.startswith(message), said
    assert "\n" not in said and isinstance(raised.value, UserError)
    assert "bad task arguments" not in said  # the --task-kwargs were fine


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("broken_goal_never_true", "no outcome reaches a goal"),
        ("broken_duplicate_actions", "action 'grasp' is listed twice"),
        ("broken_undesired_set", "undesired must be a function, got set"),
    ],
)
def test_svfb_run_refuses_a_broken_task_before_any_run(tmp_path, name, message):
    done = svfb(
        "run", "--task", spec(name), "--runs", "5", "--trials", "10", "--out", str(tmp_path / "o")
    )
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()  # nothing half written, nothing "converged"


def test_a_failing_function_is_named_with_its_arguments_whatever_it_is():
    def corridor(**changes):
        settings = dict(
            name="corridor",
            states=range(4),
            actions=["left", "right"],
            transition=lambda c, a: min(3, c + 1) if a == "right" else max(0, c - 1),
            start_states=[0],
            is_goal=lambda c: c == 3,
        )
        return build_task(**{**settings, **changes})

    with pytest.raises(TaskError, match=re.escape("is_goal(2) raised ZeroDivisionError")):
        corridor(is_goal=lambda c: 1 / (c - 2) > 5)
    with pytest.raises(TaskError, match=re.escape("undesired(0) raised KeyError: 'x'")):
        corridor(undesired=lambda c: {}["x"])
    with pytest.raises(TaskError, match=re.escape("reward(0, 'left', 0) raised")):
        corridor(reward=lambda s, a, t: None + 1)
    with pytest.raises(TaskError, match=re.escape("reward(0, 'left') is not a number: 'much'")):
        corridor(reward=lambda s, a, t: "much")
    with pytest.raises(TaskError, match=re.escape("state_name(0) returned int, not text")):
        corridor(state_name=lambda c: c)
    with pytest.raises(TaskError, match="render must be a function, got str"):
        corridor(render="<svg/>")
    with pytest.raises(TaskError, match="gives 1 the probability 'half', which is not a number"):
        corridor(transition=lambda c, a: {1: "half"})
    with pytest.raises(TaskError, match=r"leads to \[1\], which is not among the states"):
        corridor(transition=lambda c, a: [1])
    with pytest.raises(TaskError, match="start state 0 has a negative weight"):
        corridor(start_states={0: -1.0, 1: 2.0})
    # A message with line breaks in it is still printed in one line.
    with pytest.raises(TaskError) as raised:
        corridor(transition=lambda c, a: (_ for _ in ()).throw(ValueError("two\nlines")))
    assert "\n" not in str(raised.value) and "two lines" in str(raised.value)


def test_a_type_error_inside_the_task_is_not_blamed_on_its_arguments(tmp_path):
    path = tmp_path / "typed.py"
    path.write_text("def build(length=3):\n    return len(5)  # a bug of the task's own\n")
    with pytest.raises(TaskError, match="building the task raised TypeError"):
        load_task_spec(f"module:{path}:build", {"length": 4})
    with pytest.raises(TaskError, match=r"bad task arguments \{'width': 4\}"):
        load_task_spec(f"module:{path}:build", {"width": 4})


def test_a_hand_made_finite_task_gets_the_reachability_check_too(tmp_path):
    """A task built from arrays (not build_task) is checked when its spec loads it."""
    path = tmp_path / "arrays.py"
    path.write_text(
        "import numpy as np\n"
        "from svfb.tasks.finite import FiniteTask\n"
        "z = np.zeros((2, 1, 1))\n"
        "task = FiniteTask(name='stuck', state_names=('a', 'b'), action_names=('stay',),\n"
        "    next_world=np.array([[[0]], [[1]]]), probability=np.ones((2, 1, 1)), reward=z,\n"
        "    terminal=z.astype(bool), success=z.astype(bool), observation=np.arange(2),\n"
        "    start_probability=np.array([1.0, 0.0]), undesired=np.zeros(2, bool))\n"
    )
    with pytest.raises(TaskError, match="task 'stuck': no outcome reaches a goal"):
        load_task_spec(f"module:{path}:task")


def test_reachability_by_hand_on_a_corridor_with_a_wall():
    """Cells 0..4, goal 4, a wall between 2 and 3 (right from 2 and left from 3 stay put).
    Worked by hand: only 3 can still succeed (the goal itself ends the trial, it is not
    acted in); a trial from 3 is in 3 or ends in 4."""
    task = build_task(
        "walled",
        range(5),
        ["left", "right"],
        lambda c, a: (c if c == 2 else c + 1) if a == "right" else (c if c == 3 else max(0, c - 1)),
        [3],
        lambda c: c == 4,
    )
    assert task.worlds_that_can_succeed().tolist() == [False, False, False, True, False]
    assert task.reachable_worlds().tolist() == [3, 4]
    with pytest.raises(TaskError, match="no goal can be reached from the start '0'"):
        build_task(
            "walled",
            range(5),
            ["left", "right"],
            lambda c, a: (
                (c if c == 2 else c + 1) if a == "right" else (c if c == 3 else max(0, c - 1))
            ),
            [3, 0],
            lambda c: c == 4,
        )


def test_a_stochastic_outcome_of_positive_probability_counts_as_a_way_to_the_goal():
    task = build_task(
        "slippery",
        range(3),
        ["go"],
        lambda c, a: {c: 0.9, c + 1: 0.1},
        [0],
        lambda c: c == 2,
    )
    assert task.worlds_that_can_succeed().tolist() == [True, True, False]  # 2 is the goal
    np.testing.assert_array_equal(task.reachable_worlds(), [0, 1, 2])


def test_a_tasks_repr_is_short():
    task = load_task_spec(spec("kitchen"))
    assert (
        repr(task) == "FiniteTask(name='kitchen', states=17, actions=5, worlds=17, time_limit=40)"
    )
    from svfb.tasks.sorting import make_sorting_task

    assert len(repr(make_sorting_task(condition="large"))) < 120


def test_a_python_spec_imports_from_the_working_folder(tmp_path, monkeypatch):
    (tmp_path / "my_kitchen_tasks.py").write_text(
        f"import runpy\nkitchen = runpy.run_path({str(KITCHEN)!r})['kitchen']\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    task = load_task_spec("python:my_kitchen_tasks:kitchen")
    assert task.name == "kitchen"
    assert str(tmp_path) not in sys.path  # the folder was on the path only while importing
    sys.modules.pop("my_kitchen_tasks", None)


def test_svfb_run_finds_a_python_task_in_the_working_folder(tmp_path):
    """As the docs say: no PYTHONPATH needed for a module in the folder svfb runs in."""
    (tmp_path / "my_kitchen_tasks.py").write_text(
        f"import runpy\nkitchen = runpy.run_path({str(KITCHEN)!r})['kitchen']\n"
    )
    out = tmp_path / "out"
    done = svfb(
        "run",
        "--task",
        "python:my_kitchen_tasks:kitchen",
        "--runs",
        "2",
        "--trials",
        "30",
        "--out",
        str(out),
        "--steps",
        str(out / "steps.parquet"),
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "run.json").read_text())["task"]["name"] == "kitchen"
    # Every file written has the same mode (a Parquet file was 0600, run.json 0644).
    modes = {p.name: p.stat().st_mode & 0o777 for p in out.iterdir()}
    assert len(set(modes.values())) == 1, modes


def test_svfb_run_help_names_every_spec_form():
    done = svfb("run", "--help")
    assert done.returncode == 0
    text = " ".join(done.stdout.split())
    for form in (
        "gymnasium:ENV_ID",
        "sorting:small",
        "python:MODULE:FUNCTION",
        "module:PATH.py:NAME",
    ):
        assert form in text.split("╭")[0], form  # in the description, before the flags


def test_a_finite_task_is_what_the_checks_return():
    assert isinstance(load_task_spec(spec("kitchen")), FiniteTask)
