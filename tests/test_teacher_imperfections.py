"""Each imperfection of the simulated teacher does what it says, read off the step record.

Shares are checked against their binomial standard error: 4 standard errors either side.
"""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import Experiment, deal_runs, simulate
from svfb.learners import make_learner
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig

TASK = make_sorting_task()


def record_of(learner: str, teacher: TeacherConfig, runs=8, trials=100, seed=1, **kw):
    experiment = Experiment(TASK, make_learner(learner), teacher, n_trials=trials, **kw)
    return simulate(experiment, runs, seed=seed), experiment


def assert_share(hits: np.ndarray, p: float) -> None:
    n = hits.size
    margin = 4 * np.sqrt(p * (1 - p) / n)
    assert abs(hits.mean() - p) <= margin, f"share {hits.mean():.4f} vs {p} ± {margin:.4f} (n={n})"


def meaning_tables(experiment: Experiment, runs: int, seed: int) -> np.ndarray:
    """``[R, G]`` the action each signal means in each run (the last action for a shared one)."""
    setup = deal_runs(TASK, experiment.teacher, runs, experiment.n_trials, seed)
    meanings = np.full((runs, experiment.n_signals), -1)
    for r in range(runs):
        for a, signals in enumerate(setup.signal_tables[r]):
            meanings[r, signals] = a
    return meanings


def run_index(record) -> np.ndarray:
    return np.repeat(np.arange(record.n_runs), np.diff(record.run_offsets))


@pytest.mark.parametrize("p", [0.2, 0.05])
def test_wrong_feedback_flips_that_share_of_signs(p):
    record, _ = record_of("fb", TeacherConfig(wrong_feedback=p))
    given = record.feedback != 0
    meant = np.where(record.action == record.intended, 1, -1)
    assert_share((record.feedback != meant)[given], p)


def test_missing_feedback_leaves_that_share_of_steps_unrewarded():
    record, _ = record_of("fb", TeacherConfig(missing_feedback=0.3))
    assert_share(record.feedback == 0, 0.3)


def test_a_tiring_teacher_gives_feedback_at_a_rate_decaying_by_trial():
    record, _ = record_of("fb", TeacherConfig(feedback_decay=0.98), runs=20)
    for lo, hi in [(0, 10), (40, 50), (90, 100)]:
        steps = (record.trial >= lo) & (record.trial < hi)
        rates = 0.98 ** record.trial[steps]
        given = record.feedback[steps] != 0
        margin = 4 * np.sqrt((rates * (1 - rates)).sum()) / given.size
        assert abs(given.mean() - rates.mean()) <= margin


def test_wrong_guidance_names_another_action_that_often():
    teacher = TeacherConfig(wrong_guidance=0.3)
    record, experiment = record_of("svfb", teacher, runs=40, trials=60)
    meanings = meaning_tables(experiment, 40, 1)
    guided = record.guidance >= 0
    named = meanings[run_index(record)[guided], record.guidance[guided]]
    assert_share(named != record.intended[guided], 0.3)


def test_missing_guidance_leaves_that_share_of_new_states_unguided():
    record, _ = record_of("svfb", TeacherConfig(missing_guidance=0.4), runs=40, trials=60)
    runs = run_index(record)
    n = TASK.n_states
    met = np.unique(runs * n + record.state)
    guided = np.unique(runs[record.guidance >= 0] * n + record.state[record.guidance >= 0])
    assert_share(~np.isin(met, guided), 0.4)


def test_synonyms_are_picked_among_evenly():
    teacher = TeacherConfig(synonyms=3)
    record, experiment = record_of("svfb", teacher, runs=40, trials=60)
    assert experiment.n_signals == 3 * TASK.n_actions
    setup = deal_runs(TASK, teacher, 40, 60, 1)
    runs = run_index(record)
    guided = record.guidance >= 0
    picks = []
    for r, g, a in zip(runs[guided], record.guidance[guided], record.intended[guided], strict=True):
        picks.append(list(setup.signal_tables[r, a]).index(g))  # raises if g does not mean a
    counts = np.bincount(picks, minlength=3)
    assert_share(np.array(picks) == 0, 1 / 3)
    assert counts.min() > 0


def test_shared_signals_each_stand_for_two_actions():
    teacher = TeacherConfig(shared_signal=2)
    setup = deal_runs(TASK, teacher, 50, 1, 0)
    assert teacher.n_signals(TASK.n_actions) == TASK.n_actions - 2
    for table in setup.signal_tables[:, :, 0]:
        uses = np.bincount(table, minlength=TASK.n_actions - 2)
        assert sorted(uses.tolist()) == [1] * (TASK.n_actions - 4) + [2, 2]
    with pytest.raises(ValueError):
        TeacherConfig(shared_signal=-1).validate()


@pytest.mark.parametrize("delay", [1, 3])
def test_late_feedback_lands_that_many_steps_late(delay):
    record, _ = record_of("fb", TeacherConfig(late_feedback=delay), runs=4, trials=30)
    meant = np.where(record.action == record.intended, 1, -1)
    for r in range(record.n_runs):
        lo, hi = record.run_offsets[r], record.run_offsets[r + 1]
        assert np.all(record.feedback[lo : lo + delay] == 0)
        np.testing.assert_array_equal(record.feedback[lo + delay : hi], meant[lo : hi - delay])


def test_the_changed_task_swaps_the_rule_and_the_teacher_guides_again():
    swapped = make_sorting_task(swapped_rule=True)
    record, _ = record_of(
        "svfb", TeacherConfig(), runs=4, trials=60, changed_task=swapped, switch_trial=30
    )
    from svfb.teacher import plan_intended_actions

    before, after = plan_intended_actions(TASK), plan_intended_actions(swapped)
    late = record.trial >= 30
    np.testing.assert_array_equal(record.intended[~late], before[record.state[~late]])
    np.testing.assert_array_equal(record.intended[late], after[record.state[late]])
    runs = run_index(record)
    for r in range(record.n_runs):
        mine = (runs == r) & late & (record.guidance >= 0)
        # Re-guided states are exactly ones whose intended action changed (or were new).
        assert mine.any()
        changed = before[record.state[mine]] != after[record.state[mine]]
        early_states = set(record.state[(runs == r) & ~late].tolist())
        assert all(
            c or s not in early_states for c, s in zip(changed, record.state[mine], strict=True)
        )


def test_punish_first_correct_punishes_the_intended_action_once_per_state():
    record, _ = record_of("fb", TeacherConfig(punish_first_correct=True), runs=4, trials=60)
    runs = run_index(record)
    correct = record.action == record.intended
    for r in range(record.n_runs):
        seen = set()
        for i in np.flatnonzero((runs == r) & correct):
            s = int(record.state[i])
            assert record.feedback[i] == (-1 if s not in seen else 1)
            seen.add(s)
    assert np.all(record.feedback[~correct] == -1)
