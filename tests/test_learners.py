"""Each learner's updates on small hand-worked traces, checked against exact numbers.

alpha = 0.3 and every value starts at 0.5 throughout, so each expected number below can
be followed by hand: 0.5 + 0.3 * (-1 - 0.5) = 0.05, and so on.
"""

from __future__ import annotations

import numpy as np
import pytest

from svfb.learners import LearnerSpec, dispatch, fresh_state, make_learner
from svfb.learners.contingency import get_contingency, update_contingency


def fresh(name, n_states=2, n_actions=3, n_signals=2):
    config = make_learner(name)
    return config.params(), fresh_state(config, n_states, n_actions, n_signals)


def stream():
    return np.array([12345], np.uint64)


def test_svfb_three_step_trace():
    params, st = fresh("svfb")
    # Step 1: state 0 is new and gets signal 1; nothing is known of signal 1 yet.
    g = dispatch.perceive(params, st, 0, 1)
    assert g == 1
    np.testing.assert_allclose(st.task_values[0], [0.5, 0.5, 0.5])  # line 8 moves 0.5 towards 0.5
    dispatch.learn(params, st, 0, g, 2, -1.0, True, 1, False)  # action 2 is punished
    assert st.task_values[0, 2] == pytest.approx(0.05)  # line 12
    assert st.teaching_values[1, 2] == pytest.approx(0.05)  # line 14
    # Step 2: state 1 is new and gets the same signal: line 8 transfers what signal 1 taught.
    g = dispatch.perceive(params, st, 1, 1)
    np.testing.assert_allclose(st.task_values[1], [0.5, 0.5, 0.365])
    dispatch.learn(params, st, 1, g, 0, 1.0, True, 0, False)  # action 0 is rewarded
    assert st.task_values[1, 0] == pytest.approx(0.65)
    assert st.teaching_values[1, 0] == pytest.approx(0.65)
    # Step 3: back in state 0, no signal given: the recalled one transfers both lessons.
    g = dispatch.perceive(params, st, 0, -1)
    assert g == 1
    np.testing.assert_allclose(st.task_values[0], [0.545, 0.5, 0.05])
    assert dispatch.choose(params, st, 0, stream()) == 0  # a unique maximum: no random draw
    dispatch.learn(params, st, 0, g, 0, 0.0, False, 0, False)  # a null reward changes nothing
    np.testing.assert_allclose(st.task_values[0], [0.545, 0.5, 0.05])
    np.testing.assert_allclose(st.teaching_values[1], [0.65, 0.5, 0.05])
    np.testing.assert_allclose(st.teaching_values[0], [0.5, 0.5, 0.5])


def test_svfb_step_without_guidance_or_reward_changes_nothing():
    params, st = fresh("svfb")
    assert dispatch.perceive(params, st, 0, -1) == -1
    dispatch.learn(params, st, 0, -1, 1, 0.0, False, 0, False)
    assert np.all(st.task_values == 0.5) and np.all(st.teaching_values == 0.5)
    assert np.all(st.signal_counts == 0)


def test_svfb_reward_without_signal_updates_only_task_model():
    params, st = fresh("svfb")
    dispatch.learn(params, st, 0, -1, 1, 1.0, True, 0, False)
    assert st.task_values[0, 1] == pytest.approx(0.65)
    assert np.all(st.teaching_values == 0.5)


def test_feedback_learner_two_punishments():
    params, st = fresh("fb")
    assert dispatch.perceive(params, st, 0, 1) == -1  # FB ignores guidance
    dispatch.learn(params, st, 0, -1, 1, -1.0, True, 0, False)
    assert st.task_values[0, 1] == pytest.approx(0.05)
    dispatch.learn(params, st, 0, -1, 1, -1.0, True, 0, False)
    assert st.task_values[0, 1] == pytest.approx(-0.265)
    # FB keeps no signal tables at all, and with the paper's credit rule no candidate delays.
    assert not any(name.startswith(("teaching", "signal")) for name in type(st)._fields)
    assert st.credit_task.shape[0] == 0


def test_q_learning_three_step_trace():
    params, st = fresh("q-learning")
    dispatch.learn(params, st, 0, -1, 1, 0.0, True, 1, False)  # 0.5 + 0.3 (0 + 0.75 * 0.5 - 0.5)
    assert st.task_values[0, 1] == pytest.approx(0.4625)
    dispatch.learn(params, st, 1, -1, 2, 1.0, True, 0, True)  # terminal: no bootstrap
    assert st.task_values[1, 2] == pytest.approx(0.65)
    dispatch.learn(params, st, 0, -1, 1, 0.0, True, 1, False)  # bootstraps on max Q[1] = 0.65
    assert st.task_values[0, 1] == pytest.approx(0.47)


def test_svrl_three_step_trace():
    params, st = fresh("svrl")
    g = dispatch.perceive(params, st, 0, 0)
    dispatch.learn(params, st, 0, g, 1, 0.0, True, 1, False)
    assert st.task_values[0, 1] == pytest.approx(0.4625)
    assert st.teaching_values[0, 1] == pytest.approx(
        0.4625
    )  # state 1 has no signal: bootstrap on Q^S[1]
    g = dispatch.perceive(params, st, 1, 0)
    np.testing.assert_allclose(st.task_values[1], [0.5, 0.48875, 0.5])
    dispatch.learn(params, st, 1, g, 2, 1.0, True, 0, True)
    assert st.task_values[1, 2] == pytest.approx(0.65)
    assert st.teaching_values[0, 2] == pytest.approx(0.65)
    g = dispatch.perceive(params, st, 0, -1)
    np.testing.assert_allclose(st.task_values[0], [0.5, 0.4625, 0.545])
    dispatch.learn(params, st, 0, g, 1, 0.0, True, 1, False)
    assert st.task_values[0, 1] == pytest.approx(0.47)  # on max Q^S[1] = 0.65
    assert st.teaching_values[0, 1] == pytest.approx(0.47)  # on max Q^G[g(1)] = 0.65


def test_epsilon_decays_to_zero_after_100_steps():
    params, st = fresh("q-learning")
    s = stream()
    for _ in range(100):
        dispatch.choose(params, st, 0, s)
    # 100 subtractions of 0.001 from 0.1, each rounded by at most half an ulp of 0.1:
    # what is left is within 100 ulps of 0.1 of zero (or exactly zero, clamped).
    assert st.exploration[0] == pytest.approx(0.0, abs=100 * np.spacing(0.1))
    dispatch.choose(params, st, 0, s)
    assert st.exploration[0] == 0.0


def test_contingency_recalls_most_frequent_then_most_recent():
    _, st = fresh("svfb", n_signals=3)
    assert get_contingency(st, 0) == -1
    update_contingency(st, 0, 0)
    assert get_contingency(st, 0) == 0
    update_contingency(st, 0, 1)  # 1 vs 1: the newest signal wins the tie
    assert get_contingency(st, 0) == 1
    update_contingency(st, 0, 0)  # 2 vs 1
    assert get_contingency(st, 0) == 0
    update_contingency(st, 0, 2)  # 2, 1, 1: still the most frequent
    assert get_contingency(st, 0) == 0
    update_contingency(st, 0, 1)  # 2 vs 2: the newest
    assert get_contingency(st, 0) == 1


def test_ties_are_broken_uniformly():
    params, st = fresh("fb", n_actions=4)
    st.task_values[0] = [0.5, 0.7, 0.7, 0.7]
    s = stream()
    picks = np.bincount([dispatch.choose(params, st, 0, s) for _ in range(6000)], minlength=4)
    assert picks[0] == 0
    # Each of three tied actions: 2000 expected, sd ~ 36.5; 5 sd margins.
    assert np.all(np.abs(picks[1:] - 2000) < 185)


def test_a_spec_names_its_fields_and_takes_compiled_functions_only():
    from dataclasses import replace

    from svfb.learners import feedback

    with pytest.raises(TypeError):
        LearnerSpec(feedback.FeedbackConfig, *([feedback.learn] * 5), "values")  # type: ignore[misc]
    with pytest.raises(TypeError, match="FeedbackConfig's learn is not compiled"):
        replace(feedback.SPEC, learn=feedback.learn.py_func)
    assert replace(feedback.SPEC, value_meaning="moved").learn is feedback.SPEC.learn


def test_an_alias_must_name_a_registered_learner():
    from dataclasses import dataclass, replace
    from typing import ClassVar

    from svfb.errors import ConfigError
    from svfb.learners import LEARNERS, feedback, register_learner

    @dataclass(frozen=True)
    class StrayConfig(feedback.FeedbackConfig):
        name: ClassVar[str] = "stray"
        alias_of: ClassVar[str | None] = "sarsa"

    with pytest.raises(ConfigError, match="alias of 'sarsa', which is not registered"):
        register_learner(replace(feedback.SPEC, config=StrayConfig))
    assert "stray" not in LEARNERS
    assert LEARNERS["tamer"].alias_of == "fb"
