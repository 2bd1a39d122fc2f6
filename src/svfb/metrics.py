"""Metrics computed from a step record: convergence, teaching signals, Table I, summaries.

Pure numpy. A run that has not converged is never given a number: its
``steps_to_convergence`` is NaN here and ``null`` in JSON.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from svfb.engine import STEP_COLUMNS, StepRecord


@dataclass(frozen=True)
class RunMetrics:
    """Per-run metrics, one entry per run.

    "Up to convergence" counts run through the end of the run's last incorrect trial;
    they are NaN for runs that did not converge. Totals cover the whole run.
    """

    converged: np.ndarray  # bool
    steps_to_convergence: np.ndarray  # float, NaN if not converged
    teaching_signals: np.ndarray  # float, feedback + guidance up to convergence
    feedback: np.ndarray  # float, up to convergence
    negative_feedback: np.ndarray  # float, up to convergence
    guidance: np.ndarray  # float, up to convergence
    total_steps: np.ndarray  # int
    total_feedback: np.ndarray  # int
    total_negative_feedback: np.ndarray  # int
    total_guidance: np.ndarray  # int
    states: np.ndarray  # int, distinct perceived states met
    undesired_states: np.ndarray  # int, distinct undesired states met
    steps_in_undesired_states: np.ndarray  # int
    q_values: np.ndarray  # int, Task Model values learned
    correct_trials: np.ndarray  # int, trials in which every action was the intended one

    @property
    def n_runs(self) -> int:
        return len(self.converged)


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


def cumulative_by_step(
    record: StepRecord, flags: np.ndarray, length: int | None = None
) -> np.ndarray:
    """Mean over runs of the running count of ``flags`` after each step (Fig. 6's curves).

    A run that has ended keeps its final count. Returns float ``[length]``.
    """
    lengths = np.diff(record.run_offsets)
    length = int(lengths.max()) if length is None else length
    table = np.zeros((record.n_runs, length))
    run_of_step = _run_of_step(record)
    position = np.arange(record.n_steps) - record.run_offsets[run_of_step]
    inside = position < length
    table[run_of_step[inside], position[inside]] = flags[inside]
    return np.cumsum(table, axis=1).mean(axis=0)


def _run_of_step(record: StepRecord) -> np.ndarray:
    return np.repeat(np.arange(record.n_runs), np.diff(record.run_offsets))


# --- summaries -------------------------------------------------------------------------


@dataclass(frozen=True)
class Summary:
    """A distribution over runs. Runs that did not converge count as +inf."""

    n: int
    n_converged: int
    median: float
    median_ci: tuple[float, float]
    iqm: float
    iqm_ci: tuple[float, float]
    mean: float
    maximum: float

    def as_dict(self) -> dict[str, object]:
        def clean(x: float) -> float | None:
            return None if not np.isfinite(x) else float(x)

        return {
            "n": self.n,
            "converged": self.n_converged,
            "median": clean(self.median),
            "median_ci95": [clean(self.median_ci[0]), clean(self.median_ci[1])],
            "iqm": clean(self.iqm),
            "iqm_ci95": [clean(self.iqm_ci[0]), clean(self.iqm_ci[1])],
            "mean": clean(self.mean),
            "max": clean(self.maximum),
        }


def interquartile_mean(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Mean of the middle 50% of values (the IQM of Agarwal et al., 2021).

    Args:
        values: samples; +inf is allowed and sorts last.
        axis: the axis to reduce.

    Returns:
        The IQM along ``axis``; +inf if an infinite value falls in the middle half.
    """
    ordered = np.sort(values, axis=axis)
    n = ordered.shape[axis]
    lo, hi = int(np.floor(n * 0.25)), int(np.ceil(n * 0.75))
    middle = np.take(ordered, np.arange(lo, max(hi, lo + 1)), axis=axis)
    with np.errstate(invalid="ignore"):
        return middle.mean(axis=axis)


def bootstrap_ci(
    values: np.ndarray,
    statistic,
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic(samples, axis=1)``.

    Args:
        values: the samples (1-D).
        statistic: a function of ``(array [B, n], axis)`` returning ``[B]``.
        rng: the source of resampling indices.
        n_resamples: bootstrap resamples.
        confidence: the interval's coverage.

    Returns:
        (low, high). Quantiles are taken without interpolation so that +inf stays +inf.
    """
    values = np.asarray(values, float)
    if values.size == 0:
        return (np.nan, np.nan)
    resamples = values[rng.integers(0, values.size, size=(n_resamples, values.size))]
    stats = statistic(resamples, axis=1)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(stats, [tail, 1.0 - tail], method="inverted_cdf")
    return float(low), float(high)


def summarize(values: np.ndarray, seed: int = 0, n_resamples: int = 2000) -> Summary:
    """Median, IQM (each with a 95% bootstrap CI), mean and maximum of per-run values.

    Args:
        values: one value per run; NaN marks a run that did not converge and is
            counted as +inf, so a median is finite only if most runs converged.
        seed: seed of the bootstrap resampling.
        n_resamples: bootstrap resamples.
    """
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


def trials_between(record: StepRecord, first: int, last: int | None = None) -> StepRecord:
    """The steps of trials ``first..last-1`` of every run, as a record of their own.

    Trials are renumbered from 0, so convergence, steps and teaching signals computed on
    it count from trial ``first`` on: relearning after a task changes at ``first``.
    """
    last = record.n_trials if last is None else last
    if not 0 <= first < last <= record.n_trials:
        raise ValueError(f"trials {first}..{last} are not inside 0..{record.n_trials}")
    keep = (record.trial >= first) & (record.trial < last)
    run_of_step = _run_of_step(record)
    lengths = np.bincount(run_of_step[keep], minlength=record.n_runs)
    offsets = np.zeros(record.n_runs + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    columns = {name: column[keep] for name, column in record.columns().items()}
    columns["trial"] = (columns["trial"] - first).astype(STEP_COLUMNS["trial"])
    return StepRecord(
        run_offsets=offsets,
        q_values_learned=record.q_values_learned,
        n_trials=last - first,
        **columns,
    )
