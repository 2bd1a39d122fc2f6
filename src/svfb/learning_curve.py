"""Learning-curve metrics that no single slip decides.

Steps to convergence (strict: every action of every later trial intended) end at a run's
last incorrect trial, so one late misread stroke moves it by the whole run. Two readings
of the same trials that a lone slip does not decide:

- the share of a run's trials done right (every action intended);
- steps to *settled* learning: steps through the end of the last incorrect trial that
  came within ``window`` trials of an earlier incorrect one. An incorrect trial with no
  other in the ``window`` trials before it is an isolated slip and is forgiven; where no
  trial is forgiven this is steps to convergence exactly. NaN where the run's last trial
  is incorrect and not isolated (its mistakes went on to the end).
"""

from __future__ import annotations

import numpy as np

from svfb.metrics import trial_correctness
from svfb.record import StepRecord

SLIP_WINDOW = 20
"""Trials within which a second incorrect trial means learning was not yet settled."""


def correct_share(record: StepRecord) -> np.ndarray:
    """``float [R]``: the share of each run's trials whose every action was intended."""
    return trial_correctness(record).mean(axis=1)


def settled_trial(correct: np.ndarray, window: int = SLIP_WINDOW) -> np.ndarray:
    """``float [R]``: per run, the index of the last incorrect trial that is not an isolated slip.

    ``correct`` is ``bool [R, T]``. -1 where every incorrect trial is isolated (or none is
    incorrect); NaN where that trial is the run's last.
    """
    if window < 1:
        raise ValueError(f"the slip window must be at least one trial, got {window}")
    n_runs, n_trials = correct.shape
    out = np.full(n_runs, -1.0)
    for run in range(n_runs):
        wrong = np.flatnonzero(~correct[run])
        clustered = wrong[1:][np.diff(wrong) <= window]  # each has another incorrect before it
        if clustered.size:
            last = int(clustered[-1])
            out[run] = np.nan if last == n_trials - 1 else last
    return out


def steps_to_settled(record: StepRecord, window: int = SLIP_WINDOW) -> np.ndarray:
    """``float [R]``: steps through the end of each run's last incorrect trial that is not an isolated slip.

    0 where every incorrect trial is isolated; NaN where the run's mistakes went on to its
    last trial.
    """
    last = settled_trial(trial_correctness(record), window)
    # Steps through the end of each trial: the cumulative count of the run's steps.
    out = np.full(record.n_runs, np.nan)
    for run in range(record.n_runs):
        if np.isnan(last[run]):
            continue
        if last[run] < 0:
            out[run] = 0.0
            continue
        trials = record.run(run)["trial"]
        out[run] = float(np.searchsorted(trials, int(last[run]), side="right"))
    return out
