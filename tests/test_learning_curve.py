"""Learning-curve metrics on hand-made trial records."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.learning_curve import correct_share, settled_trial, steps_to_settled
from svfb.metrics import steps_to_convergence
from svfb.record import STEP_COLUMNS, StepRecord
from svfb.tasks.sorting import make_sorting_task


def record_of(trials: list[list[bool]]) -> StepRecord:
    """One run per list: trial i has two steps, the second wrong where the flag is False."""
    columns: dict[str, list] = {name: [] for name in STEP_COLUMNS}
    offsets = [0]
    for run in trials:
        for t, right in enumerate(run):
            for step in range(2):
                good = right or step == 0
                for name, value in (
                    ("trial", t), ("state", 0), ("guidance", -1), ("recalled", -1),
                    ("action", 1 if good else 2), ("intended", 1), ("feedback", 1 if good else -1),
                    ("reward", 0.0), ("outcome", 0 if step == 0 else 1),
                ):  # fmt: skip
                    columns[name].append(value)
        offsets.append(len(columns["trial"]))
    return StepRecord(
        run_offsets=np.array(offsets, np.int64),
        q_values_learned=np.zeros(len(trials), np.int32),
        n_trials=len(trials[0]),
        **{name: np.array(values, STEP_COLUMNS[name]) for name, values in columns.items()},
    )


def test_a_lone_late_slip_is_forgiven_and_a_cluster_is_not():
    right, wrong = True, False
    early = [wrong, wrong, right] + [right] * 27  # learnt by trial 2
    lone_slip = early[:25] + [wrong] + early[26:]  # one slip at trial 25, 23 trials after
    two_slips = early[:25] + [wrong, right, wrong] + early[28:]  # trials 25 and 27
    record = record_of([early, lone_slip, two_slips])
    np.testing.assert_array_equal(
        settled_trial(np.array([early, lone_slip, two_slips])), [1, 1, 27]
    )
    # Strict convergence: through trial 1 (4 steps), trial 25 (52), trial 27 (56).
    np.testing.assert_array_equal(steps_to_convergence(record), [4, 52, 56])
    # Settled: the lone slip is forgiven; the pair 25, 27 is not.
    np.testing.assert_array_equal(steps_to_settled(record), [4, 4, 56])
    np.testing.assert_allclose(correct_share(record), [28 / 30, 27 / 30, 26 / 30])


def test_mistakes_to_the_end_never_settle_and_none_settle_at_once():
    right, wrong = True, False
    record = record_of([[right] * 5 + [wrong] * 5, [right] * 10, [wrong] + [right] * 9])
    settled = steps_to_settled(record)
    assert np.isnan(settled[0])
    assert settled[1] == 0 and settled[2] == 0  # a first-trial slip alone is isolated too


def test_the_window_must_hold_a_trial():
    with pytest.raises(ValueError, match="slip window"):
        settled_trial(np.ones((1, 3), bool), window=0)


def test_without_slips_settled_is_strict_convergence():
    task = make_sorting_task()
    record = simulate(Experiment(task, make_learner("svfb"), n_trials=60), 20, seed=4)
    strict = steps_to_convergence(record)
    settled = steps_to_settled(record)
    assert np.all((settled <= strict) | np.isnan(strict))
    # SVFB's mistakes with exact signals come early and together: nothing to forgive.
    np.testing.assert_array_equal(settled, strict)
