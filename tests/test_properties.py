"""Properties that must hold for any input, checked on many generated cases (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from svfb.learners import fresh_state, make_learner
from svfb.learners.base import argmax_random_ties
from svfb.learners.contingency import get_contingency, update_contingency
from svfb.metrics import steps_to_convergence
from svfb.record import STEP_COLUMNS, StepRecord


# No deadline: the first example may compile the function under test.
@settings(deadline=None)
@given(st.lists(st.integers(0, 4), min_size=1, max_size=40))
def test_contingency_recalls_the_most_recent_of_the_most_frequent(signals):
    state = fresh_state(make_learner("svfb"), 1, 3, 5)
    for g in signals:
        update_contingency(state, 0, g)
    counts = np.bincount(signals, minlength=5)
    most = np.flatnonzero(counts == counts.max())
    last_seen = {g: i for i, g in enumerate(signals)}
    assert get_contingency(state, 0) == max(most, key=last_seen.get)


@settings(deadline=None)
@given(
    st.lists(st.sampled_from([0.0, 0.5, 1.0, -1.0]), min_size=1, max_size=9), st.integers(0, 2**63)
)
def test_argmax_random_ties_returns_a_maximum(values, seed):
    row = np.array(values)
    choice = argmax_random_ties(row, np.array([seed], np.uint64))
    assert row[choice] == row.max()


def naive_steps_to_convergence(trials: list[list[bool]]) -> float:
    """Steps through the last trial with a wrong action; NaN if that is the last trial."""
    bad = [i for i, trial in enumerate(trials) if not all(trial)]
    if not bad:
        return 0.0
    if bad[-1] == len(trials) - 1:
        return math.nan
    return float(sum(len(t) for t in trials[: bad[-1] + 1]))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.lists(st.lists(st.booleans(), min_size=1, max_size=5), min_size=1, max_size=6),
        min_size=1,
        max_size=4,
    ).filter(lambda runs: len({len(r) for r in runs}) == 1)
)
def test_steps_to_convergence_matches_its_definition(runs):
    n_trials = len(runs[0])
    trial, action, offsets = [], [], [0]
    for run in runs:
        for t, steps in enumerate(run):
            trial += [t] * len(steps)
            action += [0 if ok else 1 for ok in steps]  # the intended action is always 0
        offsets.append(len(trial))
    n = len(trial)
    columns = {name: np.zeros(n, dtype) for name, dtype in STEP_COLUMNS.items()}
    columns.update(
        trial=np.array(trial, STEP_COLUMNS["trial"]),
        action=np.array(action, STEP_COLUMNS["action"]),
        guidance=np.full(n, -1, STEP_COLUMNS["guidance"]),
        recalled=np.full(n, -1, STEP_COLUMNS["recalled"]),
    )
    record = StepRecord(
        run_offsets=np.array(offsets, np.int64),
        q_values_learned=np.zeros(len(runs), np.int32),
        n_trials=n_trials,
        **columns,
    )
    got = steps_to_convergence(record)
    for r, run in enumerate(runs):
        expected = naive_steps_to_convergence(run)
        assert (math.isnan(expected) and math.isnan(got[r])) or got[r] == expected
