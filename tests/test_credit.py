"""Credit for late feedback (svfb.learners.credit), on hand-worked traces with exact numbers.

alpha = 0.3, every value starts at 0.5, and ``credit_window=2`` weighs two delays: the
feedback is about the step it lands on (d = 0) or the one before (d = 1). Each candidate
delay keeps its own tables; the robot acts on the candidate with the fewest conflicts.
"""

from __future__ import annotations

import numpy as np
import pytest

from svfb.errors import ConfigError
from svfb.learners import dispatch, fresh_state, make_learner


def fresh(name, **settings):
    config = make_learner(name, feedback_credit="auto", credit_window=2, **settings)
    return config.params(), fresh_state(config, 2, 3, 2)


def test_fb_three_step_trace_finds_the_one_step_delay():
    params, st = fresh("fb")
    # Step 1: action 2 in state 0, shaken. Only d = 0 has a step to credit.
    dispatch.learn(params, st, 0, -1, 2, -1.0, True, 1, False)
    np.testing.assert_allclose(st.credit_task[0], [[0.5, 0.5, 0.05], [0.5, 0.5, 0.5]])
    np.testing.assert_allclose(st.credit_task[1], 0.5)
    assert st.credit_conflicts.tolist() == [0, 0] and st.credit_best[0] == 0
    np.testing.assert_allclose(st.task_values, st.credit_task[0])
    # Step 2: action 0 in state 1, nodded: d = 0 credits (1, 0), d = 1 credits step 1's (0, 2).
    dispatch.learn(params, st, 1, -1, 0, 1.0, True, 0, False)
    np.testing.assert_allclose(st.credit_task[0], [[0.5, 0.5, 0.05], [0.65, 0.5, 0.5]])
    np.testing.assert_allclose(st.credit_task[1], [[0.5, 0.5, 0.65], [0.5, 0.5, 0.5]])
    assert st.credit_conflicts.tolist() == [0, 0] and st.credit_best[0] == 0
    # Step 3: action 2 in state 0 again, nodded. For d = 0 that contradicts step 1's shake
    # of the same (0, 2): a conflict. For d = 1 it is about step 2's (1, 0), nodded before.
    dispatch.learn(params, st, 0, -1, 2, 1.0, True, 1, False)
    # d = 0: 0.05 + 0.3 (1 - 0.05) = 0.335; d = 1: 0.5 + 0.3 (1 - 0.5) = 0.65.
    np.testing.assert_allclose(st.credit_task[0], [[0.5, 0.5, 0.335], [0.65, 0.5, 0.5]])
    np.testing.assert_allclose(st.credit_task[1], [[0.5, 0.5, 0.65], [0.65, 0.5, 0.5]])
    assert st.credit_conflicts.tolist() == [1, 0] and st.credit_best[0] == 1
    # The robot now acts on the one-step-late reading, whole.
    np.testing.assert_allclose(st.task_values, [[0.5, 0.5, 0.65], [0.65, 0.5, 0.5]])
    assert dispatch.choose(params, st, 0, np.array([1], np.uint64)) == 2


def test_svfb_three_step_trace_credits_both_models_per_delay():
    params, st = fresh("svfb")
    # Step 1: state 0 gets signal 1; action 2 is shaken.
    assert dispatch.perceive(params, st, 0, 1) == 1
    dispatch.learn(params, st, 0, 1, 2, -1.0, True, 1, False)
    np.testing.assert_allclose(st.credit_teaching[0, 1], [0.5, 0.5, 0.05])
    np.testing.assert_allclose(st.teaching_values[1], [0.5, 0.5, 0.05])
    np.testing.assert_allclose(st.task_values[0], [0.5, 0.5, 0.05])
    # Step 2: state 1 gets signal 1: d = 0 transfers what it learned, d = 1 knows nothing yet.
    assert dispatch.perceive(params, st, 1, 1) == 1
    np.testing.assert_allclose(st.credit_task[0, 1], [0.5, 0.5, 0.365])  # 0.5 + 0.3 (0.05 - 0.5)
    np.testing.assert_allclose(st.credit_task[1, 1], [0.5, 0.5, 0.5])
    np.testing.assert_allclose(st.task_values[1], [0.5, 0.5, 0.365])
    dispatch.learn(params, st, 1, 1, 0, 1.0, True, 0, False)  # action 0 nodded
    np.testing.assert_allclose(st.credit_teaching[0, 1], [0.65, 0.5, 0.05])
    np.testing.assert_allclose(st.credit_teaching[1, 1], [0.5, 0.5, 0.65])  # step 1's (g 1, a 2)
    # Step 3: back in state 0 with no signal: the recalled signal 1 transfers, per delay.
    assert dispatch.perceive(params, st, 0, -1) == 1
    # d = 0: [0.5, 0.5, 0.05] + 0.3 ([0.65, 0.5, 0.05] - [0.5, 0.5, 0.05]) = [0.545, 0.5, 0.05].
    np.testing.assert_allclose(st.credit_task[0, 0], [0.545, 0.5, 0.05])
    np.testing.assert_allclose(st.credit_task[1, 0], [0.5, 0.5, 0.65])
    np.testing.assert_allclose(st.task_values[0], [0.545, 0.5, 0.05])
    # Action 2 nodded: d = 0 conflicts with step 1's shake; d = 1 credits step 2's (1, 0).
    dispatch.learn(params, st, 0, 1, 2, 1.0, True, 1, False)
    assert st.credit_conflicts.tolist() == [1, 0] and st.credit_best[0] == 1
    np.testing.assert_allclose(st.credit_teaching[0, 1], [0.65, 0.5, 0.335])
    np.testing.assert_allclose(st.task_values, [[0.5, 0.5, 0.65], [0.65, 0.5, 0.5]])
    np.testing.assert_allclose(st.teaching_values, [[0.5, 0.5, 0.5], [0.65, 0.5, 0.65]])


def test_a_step_without_feedback_is_remembered_but_credits_nothing():
    params, st = fresh("fb")
    dispatch.learn(params, st, 0, -1, 1, 0.0, False, 1, False)
    assert st.credit_clock[0] == 1
    np.testing.assert_allclose(st.credit_task, 0.5)
    # The feedback on the next step is, for d = 1, about the silent step's (0, 1).
    dispatch.learn(params, st, 1, -1, 2, -1.0, True, 0, False)
    assert st.credit_task[1, 0, 1] == pytest.approx(0.05)
    assert st.credit_task[0, 1, 2] == pytest.approx(0.05)


def test_the_papers_rule_keeps_no_candidates():
    config = make_learner("svfb")
    assert config.feedback_credit == "none"
    st = fresh_state(config, 2, 3, 2)
    assert st.credit_task.shape == (0, 2, 3) and st.credit_conflicts.shape == (0,)
    assert make_learner("fb").feedback_credit == "none"
    assert make_learner("tamer").feedback_credit == "auto"


@pytest.mark.parametrize(
    ("settings", "named"),
    [
        ({"feedback_credit": "sometimes"}, "feedback_credit"),
        ({"feedback_credit": 1}, "feedback_credit"),
        ({"credit_window": 0}, "credit_window"),
        ({"credit_window": 2.5}, "credit_window"),
        ({"credit_window": float("nan")}, "credit_window"),
    ],
)
def test_bad_credit_settings_are_config_errors(settings, named):
    for learner in ("svfb", "fb", "tamer"):
        with pytest.raises(ConfigError, match=named):
            make_learner(learner, **settings)
