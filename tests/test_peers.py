"""The peer learners' updates, checked against numbers worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from svfb.engine import Experiment, simulate
from svfb.learners import LEARNERS, advise, coach, fresh_state, make_learner, preprogrammed
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig

STREAM = np.array([12345], np.uint64)


def fresh(name, n_actions=3, n_signals=0, meanings=None):
    return fresh_state(make_learner(name), 1, n_actions, n_signals, meanings)


def test_coach_follows_the_policy_gradient_with_feedback_as_advantage():
    params = make_learner("coach", alpha=1.0).params()
    state = fresh("coach")
    # Step 1: uniform policy (1/3 each), +1 on action 0: θ += (1 - 1/3, -1/3, -1/3).
    coach.learn(params, state, 0, -1, 0, 1.0, True, 0, False)
    np.testing.assert_allclose(state.preferences[0], [2 / 3, -1 / 3, -1 / 3])
    # Step 2: π = (e, 1, 1)/(e + 2) = (0.576117, 0.211942, 0.211942); -1 on action 1.
    coach.learn(params, state, 0, -1, 1, -1.0, True, 0, False)
    np.testing.assert_allclose(state.preferences[0], [1.242784, -1.121391, -0.121391], atol=1e-6)
    # Step 3: no feedback, no change.
    coach.learn(params, state, 0, -1, 2, 1.0, False, 0, False)
    np.testing.assert_allclose(state.preferences[0], [1.242784, -1.121391, -0.121391], atol=1e-6)


def test_coach_samples_its_softmax_policy():
    params = make_learner("coach").params()
    state = fresh("coach")
    state.preferences[0] = [math.log(6.0), math.log(3.0), 0.0]  # π = (0.6, 0.3, 0.1)
    state.totals[0] = coach.softmax_terms(state.preferences[0], state.weights[0])
    stream = np.array([7], np.uint64)
    counts = np.bincount(
        [coach.choose(params, state, 0, stream) for _ in range(20000)], minlength=3
    )
    # 20000 draws: the standard error of a share is at most 0.0035; 4 of them is 0.014.
    np.testing.assert_allclose(counts / 20000, [0.6, 0.3, 0.1], atol=0.014)


def test_advise_combines_feedback_labels_and_advice_by_consistency():
    params = make_learner("advise-guided", consistency=0.8, advice_consistency=0.9).params()
    state = fresh("advise-guided", n_signals=3, meanings=[0, 1, 2])
    for a, r in [(0, 1.0), (0, 1.0), (1, -1.0)]:
        advise.learn(params, state, 0, -1, a, r, True, 0, False)
    np.testing.assert_array_equal(state.feedback_labels[0], [2.0, -1.0, 0.0])
    scores = np.array([advise.action_probability(params, state, 0, a) for a in range(3)])
    # C^Δ/(C^Δ+(1-C)^Δ): Δ=2 → .64/.68, Δ=-1 → .2, Δ=0 → .5; no advice yet: × 0.5 each.
    np.testing.assert_allclose(scores, [0.941176 * 0.5, 0.2 * 0.5, 0.5 * 0.5], atol=1e-6)
    # Advice "action 2" (C_g = 0.9): action 2 scores 0.5 × 0.9 = 0.45, still below 0.4706.
    assert advise.perceive(params, state, 0, 2) == 2
    assert advise.choose(params, state, 0, STREAM) == 0
    # One more negative label on action 0: Δ = 1 → 0.8 × 0.5 = 0.4 < 0.45: the advice wins.
    advise.learn(params, state, 0, -1, 0, -1.0, True, 0, False)
    assert advise.choose(params, state, 0, STREAM) == 2
    # With C_g = 0.8 the advice would only tie (0.4 = 0.4): consistency decides.
    tied = make_learner("advise-guided", consistency=0.8, advice_consistency=0.8).params()
    scores = np.array([advise.action_probability(tied, state, 0, a) for a in range(3)])
    assert scores[0] == pytest.approx(scores[2])


def test_advise_on_feedback_alone_ignores_meanings_it_is_not_told():
    assert not LEARNERS["advise"].uses_guidance and LEARNERS["advise-guided"].told_signal_meanings
    params = make_learner("advise").params()
    state = fresh("advise", n_signals=3)  # signal_meaning stays -1: nothing is told
    advise.perceive(params, state, 0, 1)
    np.testing.assert_array_equal(state.advice_labels[0], [0.0, 0.0, 0.0])


def test_preprogrammed_takes_the_guided_action_until_feedback_overrules_it():
    params = make_learner("preprogrammed").params()
    state = fresh("preprogrammed", n_signals=3, meanings=[2, 0, 1])  # signal 0 means action 2
    assert preprogrammed.perceive(params, state, 0, 0) == 0
    assert preprogrammed.choose(params, state, 0, STREAM) == 2
    # -1 on action 2: Q = 0.5 + 0.3 (-1 - 0.5) = 0.05, below the others' 0.5.
    preprogrammed.learn(params, state, 0, 0, 2, -1.0, True, 0, False)
    assert state.task_values[0, 2] == pytest.approx(0.05)
    assert preprogrammed.choose(params, state, 0, STREAM) in (0, 1)
    # +1 on action 0: 0.5 + 0.3 × 0.5 = 0.65, now the greedy choice.
    preprogrammed.learn(params, state, 0, 0, 0, 1.0, True, 0, False)
    assert state.task_values[0, 0] == pytest.approx(0.65)
    assert preprogrammed.choose(params, state, 0, STREAM) == 0


def test_tabular_tamer_is_fb_with_its_credit_window():
    """Knox & Stone's update with one-hot features, Ĥ(s,a) += α (h - Ĥ(s,a)), acting greedily
    on Ĥ, replayed on FB's own trace: every action FB took is greedy on that Ĥ. TAMER's
    credit window is all that tells it from FB: with the paper's credit rule it is FB step
    for step, and under an on-time, consistent teacher so is its own rule."""
    task = make_sorting_task()
    teacher = TeacherConfig(wrong_feedback=0.2)  # disagreeing labels, so values are not just signs
    fb = simulate(Experiment(task, make_learner("fb"), teacher, n_trials=30), 4, seed=3)
    tamer = simulate(
        Experiment(task, make_learner("tamer", feedback_credit="none"), teacher, n_trials=30),
        4,
        seed=3,
    )
    consistent = simulate(Experiment(task, make_learner("fb"), n_trials=30), 4, seed=3)
    windowed = simulate(Experiment(task, make_learner("tamer"), n_trials=30), 4, seed=3)
    np.testing.assert_array_equal(consistent.action, windowed.action)
    np.testing.assert_array_equal(consistent.q_values_learned, windowed.q_values_learned)
    np.testing.assert_array_equal(fb.action, tamer.action)
    np.testing.assert_array_equal(fb.feedback, tamer.feedback)
    alpha = make_learner("tamer").alpha
    for i in range(fb.n_runs):
        run = fb.run(i)
        h = np.full((task.n_states, task.n_actions), 0.5)
        for s, a, f in zip(run["state"], run["action"], run["feedback"], strict=True):
            assert h[s, a] == h[s].max()
            if f != 0:
                h[s, a] += alpha * (f - h[s, a])
