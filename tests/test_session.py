"""The interactive run drives the engine's own learner code: fed the same signals, it acts the same."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import Experiment, deal_runs, simulate
from svfb.errors import ConfigError
from svfb.learners import LEARNERS, make_learner
from svfb.seeding import run_stream
from svfb.session import InteractiveRun, Phase, SessionError
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig
from svfb.world import Outcome


def replay_engine_run(task, learner, seed=4, n_trials=12, teacher=None):
    """Drive an InteractiveRun with an engine run's objects and signals; check it acts alike.

    The record's feedback is what landed on each step, so a late teacher replays too.
    """
    experiment = Experiment(task, learner, teacher or TeacherConfig(), n_trials=n_trials)
    record = simulate(experiment, 1, seed=seed)
    setup = deal_runs(task, experiment.teacher, 1, n_trials, seed)
    session = InteractiveRun(task, learner, n_signals=experiment.n_signals, seed=0)
    # The session's stream is seeded by its own seed; give it the engine run's stream.
    session.stream[0] = setup.streams[0]
    steps = record.run(0)
    trial = -1
    for i in range(len(steps["state"])):
        if steps["trial"][i] != trial:
            trial = steps["trial"][i]
            session.start_trial(int(setup.starts[0, trial]))
        guidance = int(steps["guidance"][i])
        result = session.act(None if guidance < 0 else guidance)
        assert (result.state, result.recalled, result.action, result.outcome) == (
            steps["state"][i],
            steps["recalled"][i],
            steps["action"][i],
            steps["outcome"][i],
        ), f"step {i}"
        assert result.reward == steps["reward"][i]
        feedback = int(steps["feedback"][i])
        session.give_feedback(None if feedback == 0 else feedback)
    assert session.phase is Phase.OBJECT
    assert session.values_learned() == record.q_values_learned[0]
    return record


@pytest.mark.parametrize("name", [n for n, c in LEARNERS.items() if c.teachable_by_person()])
def test_session_replays_an_engine_run_exactly(small_picture_task, name):
    replay_engine_run(small_picture_task, make_learner(name))


@pytest.mark.parametrize("name", ["svfb", "fb", "tamer"])
def test_session_credits_late_feedback_as_the_engine_does(small_picture_task, name):
    learner = make_learner(name, feedback_credit="auto")
    record = replay_engine_run(
        small_picture_task, learner, n_trials=25, teacher=TeacherConfig(late_feedback=2)
    )
    assert np.any(record.feedback != 0)


def test_session_of_svfb_counts_task_model_values(small_picture_task):
    session = InteractiveRun(small_picture_task, make_learner("svfb"), n_signals=3, seed=0)
    session.start_trial(small_picture_task.start_world(0))
    session.act(None)
    session.give_feedback(-1)
    assert int((session.learner_state.task_values != 0.5).sum()) == session.values_learned() == 1


def test_the_example_learner_runs_in_the_engine_and_the_session(
    small_picture_task, example_learner
):
    learner = make_learner("average-feedback")
    record = replay_engine_run(small_picture_task, learner, n_trials=30)
    # A perfect teacher's feedback: the mean of a tried action is +1 or -1, so the
    # learner settles within a few trials of each state.
    assert record.n_steps > 30
    with pytest.raises(ConfigError, match="initial_value"):
        make_learner("average-feedback", initial_value=2.0)


def test_session_refuses_out_of_phase_and_out_of_range_input(small_picture_task):
    session = InteractiveRun(small_picture_task, make_learner("svfb"), n_signals=10, seed=1)
    with pytest.raises(SessionError, match="not about to act"):
        session.act(None)
    session.start_trial(small_picture_task.start_world(0))
    with pytest.raises(SessionError, match="not acted"):
        session.give_feedback(1)
    with pytest.raises(SessionError, match="out of range"):
        session.act(10)
    result = session.act(3)
    assert result.guidance == 3 and result.recalled == 3
    with pytest.raises(SessionError, match="feedback must be"):
        session.give_feedback(2)
    session.give_feedback(-1)
    assert session.step_in_trial == 1


def test_sessions_with_the_same_seed_and_signals_are_identical(large_picture_task):
    runs = []
    for _ in range(2):
        session = InteractiveRun(large_picture_task, make_learner("svfb"), n_signals=10, seed=42)
        actions = []
        for obj in (0, 3, 5):
            session.start_trial(large_picture_task.start_world(obj))
            for _ in range(6):
                result = session.act(obj % 10)
                actions.append(result.action)
                session.give_feedback(-1 if result.action % 2 else 1)
                if session.phase is Phase.OBJECT:
                    break
            if session.phase is not Phase.OBJECT:
                break
        runs.append((actions, session.snapshot()))
    assert runs[0][0] == runs[1][0]
    for key in runs[0][1]:
        np.testing.assert_array_equal(runs[0][1][key], runs[1][1][key])


def test_seed_streams_are_reproducible():
    a, b = run_stream(3), run_stream(3)
    assert a[0] == b[0] and a.dtype == np.uint64
    setup = deal_runs(make_sorting_task(), TeacherConfig(), 5, 1, 3)
    assert run_stream(3, 4)[0] == setup.streams[4]  # run 4 alone has run 4's stream
    assert Outcome.SUCCEEDED == 1


def test_learners_told_the_meanings_cannot_be_taught_by_a_person(small_picture_task):
    with pytest.raises(SessionError, match="told the signals' meanings"):
        InteractiveRun(small_picture_task, make_learner("preprogrammed"), n_signals=10)
