"""The numpy metrics the compiled ones replaced, kept as their test oracle.

These are the vectorised formulas ``svfb.metrics`` used before its per-run metrics were
compiled; the compiled ones must give exactly the same numbers.
"""

from __future__ import annotations

import numpy as np

from svfb.metrics import RunMetrics
from svfb.record import StepRecord
from svfb.stats import Summary, bootstrap_ci, interquartile_mean


def trial_correctness(record: StepRecord) -> np.ndarray:
    """``bool [R, T]``: whether every action of each trial was the teacher's intended action.

    A trial with no recorded step (never reached) counts as incorrect.
    """
    n_runs, n_trials = record.n_runs, record.n_trials
    run_of_step = _run_of_step(record)
    key = run_of_step * n_trials + record.trial
    wrong = np.bincount(key, weights=record.action != record.intended, minlength=n_runs * n_trials)
    present = np.bincount(key, minlength=n_runs * n_trials) > 0
    return ((wrong == 0) & present).reshape(n_runs, n_trials)


def steps_to_convergence(record: StepRecord) -> np.ndarray:
    """Steps up to and including each run's last incorrect trial; NaN where the last trial is incorrect.

    Returns:
        float array ``[R]``; 0 for a run whose every trial is correct.
    """
    correct = trial_correctness(record)
    n_runs, n_trials = correct.shape
    incorrect = ~correct
    last_bad = np.where(
        incorrect.any(axis=1), n_trials - 1 - np.argmax(incorrect[:, ::-1], axis=1), -1
    )
    run_of_step = _run_of_step(record)
    position = np.arange(record.n_steps) - record.run_offsets[run_of_step]
    trial_end = np.full(n_runs * n_trials, -1, np.int64)
    np.maximum.at(trial_end, run_of_step * n_trials + record.trial, position)
    result = np.zeros(n_runs)
    has_bad = last_bad >= 0
    result[has_bad] = trial_end[np.flatnonzero(has_bad) * n_trials + last_bad[has_bad]] + 1
    result[last_bad == n_trials - 1] = np.nan
    return result


def run_metrics(record: StepRecord, undesired: np.ndarray | None = None) -> RunMetrics:
    """Every per-run metric of a step record.

    Args:
        record: the simulation's (or a session's) step record.
        undesired: ``bool [S]`` the task's undesired-state flags (none if omitted).
    """
    n_runs = record.n_runs
    run_of_step = _run_of_step(record)
    position = np.arange(record.n_steps) - record.run_offsets[run_of_step]
    stc = steps_to_convergence(record)
    converged = ~np.isnan(stc)
    limit = np.where(converged, stc, np.inf)
    before = position < limit[run_of_step]

    def count(flags: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        weights = flags if mask is None else flags & mask
        return np.bincount(run_of_step, weights=weights, minlength=n_runs).astype(np.int64)

    given_feedback = record.feedback != 0
    negative = record.feedback < 0
    given_guidance = record.guidance >= 0

    def up_to(flags: np.ndarray) -> np.ndarray:
        values = count(flags, before).astype(float)
        values[~converged] = np.nan
        return values

    n_states = int(record.state.max()) + 1 if record.n_steps else 1
    pairs = np.unique(run_of_step * n_states + record.state.astype(np.int64))
    states = np.bincount(pairs // n_states, minlength=n_runs)
    if undesired is None:
        undesired_states = np.zeros(n_runs, np.int64)
        undesired_steps = np.zeros(n_runs, np.int64)
    else:
        flagged = np.asarray(undesired, bool)
        unique_states = pairs % n_states
        undesired_states = np.bincount(
            pairs // n_states, weights=flagged[unique_states], minlength=n_runs
        )
        undesired_steps = count(flagged[record.state])
    feedback_up_to = up_to(given_feedback)
    guidance_up_to = up_to(given_guidance)
    return RunMetrics(
        converged=converged,
        steps_to_convergence=stc,
        teaching_signals=feedback_up_to + guidance_up_to,
        feedback=feedback_up_to,
        negative_feedback=up_to(negative),
        guidance=guidance_up_to,
        total_steps=np.diff(record.run_offsets),
        total_feedback=count(given_feedback),
        total_negative_feedback=count(negative),
        total_guidance=count(given_guidance),
        states=states.astype(np.int64),
        undesired_states=undesired_states.astype(np.int64),
        steps_in_undesired_states=undesired_steps,
        q_values=record.q_values_learned.astype(np.int64),
        correct_trials=trial_correctness(record).sum(axis=1),
    )


def _run_of_step(record: StepRecord) -> np.ndarray:
    return np.repeat(np.arange(record.n_runs), np.diff(record.run_offsets))


def summarize(values: np.ndarray, seed: int = 0, n_resamples: int = 2000) -> Summary:
    """The summary as it was computed before: sorting every resample."""
    values = np.asarray(values, float)
    n_converged = int(np.sum(~np.isnan(values)))
    as_inf = np.where(np.isnan(values), np.inf, values)
    rng = np.random.default_rng(seed)
    if values.size == 0:
        nan = float("nan")
        return Summary(0, 0, nan, (nan, nan), nan, (nan, nan), nan, nan)
    return Summary(
        n=int(values.size),
        n_converged=n_converged,
        median=float(np.median(as_inf)),
        median_ci=bootstrap_ci(as_inf, np.median, rng, n_resamples),
        iqm=float(interquartile_mean(as_inf)),
        iqm_ci=bootstrap_ci(as_inf, interquartile_mean, rng, n_resamples),
        mean=float(np.mean(as_inf)),
        maximum=float(np.max(as_inf)),
    )
