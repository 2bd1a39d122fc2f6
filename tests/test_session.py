"""The interactive run drives the engine's own learner code: fed the same signals, it acts the same."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import SUCCEEDED, Experiment, deal_runs, run_stream, simulate
from svfb.learners import make_learner
from svfb.session import InteractiveRun, Phase, SessionError
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig


@pytest.mark.parametrize("name", ["svfb", "fb"])
def test_session_replays_an_engine_run_exactly(small_picture_task, name):
    task, seed = small_picture_task, 4
    experiment = Experiment(task, make_learner(name), n_trials=12)
    record = simulate(experiment, 1, seed=seed)
    setup = deal_runs(task, experiment.teacher, 1, 12, seed)
    session = InteractiveRun(task, make_learner(name), n_signals=experiment.n_signals, seed=0)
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
        assert (result.state, result.recalled, result.action) == (
            steps["state"][i],
            steps["recalled"][i],
            steps["action"][i],
        ), f"step {i}"
        feedback = int(steps["feedback"][i])
        session.give_feedback(None if feedback == 0 else feedback)
    assert session.phase is Phase.OBJECT
    assert int((session.learner_state.task_values != 0.5).sum()) == record.q_values_learned[0]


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
    assert session.steps == 1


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
    assert SUCCEEDED == 1


def test_learners_told_the_meanings_cannot_be_taught_by_a_person(small_picture_task):
    with pytest.raises(SessionError, match="told the signals' meanings"):
        InteractiveRun(small_picture_task, make_learner("preprogrammed"), n_signals=10)
