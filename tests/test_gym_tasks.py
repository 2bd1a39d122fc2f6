"""Finite tasks built from Gymnasium models: the tables, the teacher's plan, and teaching Taxi."""

from collections import deque

import gymnasium
import numpy as np
import pytest

from svfb import Experiment, make_learner, simulate
from svfb.metrics import run_metrics
from svfb.tasks import TaskError
from svfb.tasks.gym import DEFAULT_TIME_LIMIT, finite_task_from_gymnasium
from svfb.teacher import plan_intended_actions

ENVIRONMENTS = [
    ("Taxi-v4", {}),
    ("Taxi-v4", {"is_rainy": True}),
    ("FrozenLake-v1", {}),
    ("FrozenLake-v1", {"is_slippery": False}),
    ("FrozenLake8x8-v1", {}),
    ("CliffWalking-v1", {}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), ENVIRONMENTS)
def test_transition_table_is_the_environments_model(env_id, kwargs):
    task = finite_task_from_gymnasium(env_id, **kwargs)
    env = gymnasium.make(env_id, **kwargs)
    model = env.unwrapped.P
    for s in range(task.n_worlds):
        for a in range(task.n_actions):
            listed = model[s][a]
            k = len(listed)
            assert task.next_world[s, a, :k].tolist() == [int(o[1]) for o in listed]
            assert task.probability[s, a, :k].tolist() == [float(o[0]) for o in listed]
            assert task.reward[s, a, :k].tolist() == [float(o[2]) for o in listed]
            assert task.terminal[s, a, :k].tolist() == [bool(o[3]) for o in listed]
            assert np.all(task.probability[s, a, k:] == 0)
    np.testing.assert_allclose(task.start_probability, env.unwrapped.initial_state_distrib)
    assert task.time_limit == (env.spec.max_episode_steps or DEFAULT_TIME_LIMIT)
    assert np.array_equal(task.observation, np.arange(task.n_worlds))


def test_success_is_reaching_the_goal():
    lake = finite_task_from_gymnasium("FrozenLake-v1", is_slippery=False)
    # Only stepping right from 14 into the goal (15) succeeds (11, above it, is a hole).
    assert [tuple(map(int, i)) for i in zip(*np.nonzero(lake.success[:, :, 0]), strict=True)] == [
        (14, 2)
    ]
    assert lake.terminal[5].all() and not lake.success[5].any()
    cliff = finite_task_from_gymnasium("CliffWalking-v1")
    assert cliff.time_limit == DEFAULT_TIME_LIMIT
    assert set(cliff.next_world[cliff.success]) == {47}
    taxi = finite_task_from_gymnasium("Taxi-v4")
    assert np.all(taxi.reward[taxi.success] == 20) and np.array_equal(
        taxi.success, taxi.terminal & (taxi.reward == 20)
    )


def _shortest_distance(task, start):
    """Breadth-first steps from ``start`` to a successful outcome (deterministic tasks)."""
    distance = {start: 0}
    queue = deque([start])
    while queue:
        w = queue.popleft()
        for a in range(task.n_actions):
            if task.success[w, a, 0]:
                return distance[w] + 1
            nxt = int(task.next_world[w, a, 0])
            if not task.terminal[w, a, 0] and nxt not in distance:
                distance[nxt] = distance[w] + 1
                queue.append(nxt)
    raise AssertionError("goal unreachable")


def _follow(task, policy, start):
    w, steps = start, 0
    while steps < task.time_limit:
        a = policy[w]
        steps += 1
        if task.terminal[w, a, 0]:
            assert task.success[w, a, 0], "the plan ends the episode without reaching the goal"
            return steps
        w = int(task.next_world[w, a, 0])
    raise AssertionError("the plan never reaches the goal")


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [("FrozenLake-v1", {"is_slippery": False}), ("CliffWalking-v1", {}), ("Taxi-v4", {})],
)
def test_teachers_plan_is_a_shortest_path(env_id, kwargs):
    task = finite_task_from_gymnasium(env_id, **kwargs)
    policy = plan_intended_actions(task, discount=0.99)
    for start in np.flatnonzero(task.start_probability):
        assert _follow(task, policy, int(start)) == _shortest_distance(task, int(start))
    if env_id == "CliffWalking-v1":
        # Up, eleven steps right along the cliff's edge, then down.
        assert _follow(task, policy, 36) == 13


def test_svfb_teaches_taxi_in_fewer_signals_than_feedback_alone():
    task = finite_task_from_gymnasium("Taxi-v4")
    signals = {}
    for learner in ("svfb", "fb"):
        record = simulate(Experiment(task, make_learner(learner), n_trials=300), n_runs=16, seed=3)
        metrics = run_metrics(record, task.undesired)
        signals[learner] = metrics.teaching_signals
        if learner == "svfb":
            assert metrics.converged.all()
    # A run of FB that did not converge (NaN) counts as more signals than any that did.
    fb = np.where(np.isnan(signals["fb"]), np.inf, signals["fb"])
    assert np.median(signals["svfb"]) < np.median(fb)
    assert np.max(signals["svfb"]) < np.min(fb)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "message"),
    [
        ("NoSuchEnv-v0", {}, "unknown or unusable Gymnasium environment"),
        ("CartPole-v1", {}, "not finite"),
        ("Blackjack-v1", {}, "not finite"),
        ("FrozenLake-v1", {"no_such_option": 1}, "bad environment arguments"),
        (
            "FrozenLake-v1",
            {"map_name": "9x9"},
            "bad environment arguments",
        ),  # raises KeyError inside
        ("FrozenLake-v1", {"is_slippery": "maybe"}, "is_slippery must be true or false"),
        ("Taxi-v4", {"fickle_passenger": True}, "outside P"),
    ],
)
def test_bad_environments_fail_in_one_line(env_id, kwargs, message):
    with pytest.raises(TaskError, match=message) as caught:
        finite_task_from_gymnasium(env_id, **kwargs)
    assert "\n" not in str(caught.value)


def test_an_environment_without_a_model_is_refused():
    class Modelless(gymnasium.Env):
        observation_space = gymnasium.spaces.Discrete(3)
        action_space = gymnasium.spaces.Discrete(2)

    gymnasium.register(id="svfb-test/Modelless-v0", entry_point=lambda: Modelless())
    with pytest.raises(TaskError, match=r"no transition model \(unwrapped.P\)"):
        finite_task_from_gymnasium("svfb-test/Modelless-v0")
