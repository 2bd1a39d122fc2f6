"""Per-run metrics: convergence, teaching signals, the counts behind Table I, and curves.

The per-run metrics are one compiled pass over a step record (two over each run's
steps) that counts with the engine kernel's own run counter (:mod:`svfb.run_counter`),
or, without a record, the engine's per-run summary (:func:`summary_metrics`, the same
numbers). A run that has not converged is never given a number: its
``steps_to_convergence`` is NaN here and ``null`` in JSON. Summaries of the per-run
values (medians, IQM, bootstrap intervals) live in :mod:`svfb.stats`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from svfb import engine
from svfb.compiled import step_function
from svfb.engine import Experiment
from svfb.record import RunSummary, StepRecord, SummaryCount, trials_between
from svfb.run_counter import count_step, no_counts, store_counts

# The summaries and the record's trials_between were defined here first: their old
# names keep working for code written against them.
from svfb.stats import (
    Resamples,
    Summary,
    bootstrap_ci,
    interquartile_mean,
    summarize,
    summarize_many,
)

__all__ = [
    "Resamples",
    "RunMetrics",
    "Summary",
    "bootstrap_ci",
    "concatenate_metrics",
    "cumulative_by_step",
    "interquartile_mean",
    "run_metrics",
    "simulate_metrics",
    "steps_to_convergence",
    "summarize",
    "summarize_many",
    "summary_metrics",
    "trial_correctness",
    "trials_between",
]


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
    return _record_metrics(record, None).correct


def steps_to_convergence(record: StepRecord) -> np.ndarray:
    """Steps up to and including each run's last incorrect trial; NaN where the last trial is incorrect.

    Returns:
        float array ``[R]``; 0 for a run whose every trial is correct.
    """
    return _record_metrics(record, None).steps_to_convergence


def run_metrics(record: StepRecord, undesired: np.ndarray | None = None) -> RunMetrics:
    """Every per-run metric of a step record.

    Args:
        record: the simulation's (or a session's) step record.
        undesired: ``bool [S]`` the task's undesired-state flags (none if omitted).
    """
    per_run = _record_metrics(record, undesired)
    return _metrics_of(
        per_run.steps_to_convergence,
        per_run.counts,
        np.diff(record.run_offsets),
        record.q_values_learned,
    )


def summary_metrics(summary: RunSummary) -> RunMetrics:
    """Every per-run metric of a simulation that kept no steps (``simulate(record=False)``).

    Equal to ``run_metrics`` of the same runs' record with the task's undesired states.
    """
    return _metrics_of(
        summary.steps_to_convergence, summary.counts, summary.steps, summary.values_learned
    )


def simulate_metrics(
    experiment: Experiment,
    n_runs: int,
    seed: int = 0,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunMetrics:
    """The per-run metrics of ``n_runs`` runs, computed as they go, keeping no steps."""
    summary = engine.simulate(
        experiment,
        n_runs,
        seed=seed,
        workers=workers,
        chunk_size=chunk_size,
        progress=progress,
        record=False,
    )
    return summary_metrics(summary)


def concatenate_metrics(parts: Sequence[RunMetrics]) -> RunMetrics:
    """The metrics of consecutive blocks of runs as those of all of them, in order."""
    return RunMetrics(
        **{
            field.name: np.concatenate([getattr(part, field.name) for part in parts])
            for field in fields(RunMetrics)
        }
    )


def _metrics_of(
    stc: np.ndarray, counts: np.ndarray, total_steps: np.ndarray, q_values: np.ndarray
) -> RunMetrics:
    converged = ~np.isnan(stc)

    def up_to(count: SummaryCount) -> np.ndarray:
        values = counts[:, count].astype(float)
        values[~converged] = np.nan
        return values

    def total(count: SummaryCount) -> np.ndarray:
        return counts[:, count].copy()

    feedback_up_to = up_to(SummaryCount.FEEDBACK_BEFORE)
    guidance_up_to = up_to(SummaryCount.GUIDANCE_BEFORE)
    return RunMetrics(
        converged=converged,
        steps_to_convergence=stc,
        teaching_signals=feedback_up_to + guidance_up_to,
        feedback=feedback_up_to,
        negative_feedback=up_to(SummaryCount.NEGATIVE_FEEDBACK_BEFORE),
        guidance=guidance_up_to,
        total_steps=np.asarray(total_steps, np.int64),
        total_feedback=total(SummaryCount.FEEDBACK),
        total_negative_feedback=total(SummaryCount.NEGATIVE_FEEDBACK),
        total_guidance=total(SummaryCount.GUIDANCE),
        states=total(SummaryCount.STATES),
        undesired_states=total(SummaryCount.UNDESIRED_STATES),
        steps_in_undesired_states=total(SummaryCount.UNDESIRED_STEPS),
        q_values=np.asarray(q_values).astype(np.int64),
        correct_trials=total(SummaryCount.CORRECT_TRIALS),
    )


@dataclass(frozen=True)
class _PerRun:
    steps_to_convergence: np.ndarray  # float [R]
    correct: np.ndarray  # bool [R, T]
    counts: np.ndarray  # int64 [R, len(SummaryCount)]


def _record_metrics(record: StepRecord, undesired: np.ndarray | None) -> _PerRun:
    n_runs, n_trials = record.n_runs, record.n_trials
    n_states = int(record.state.max()) + 1 if record.n_steps else 1
    if record.n_steps and (record.trial.min() < 0 or record.trial.max() >= n_trials):
        raise ValueError(f"the step record holds a trial index outside 0..{n_trials - 1}")
    if undesired is None:
        flags = np.zeros(n_states, np.bool_)
    else:
        flags = np.asarray(undesired, np.bool_)
        if n_states > len(flags):
            raise ValueError(
                f"the record meets state {n_states - 1}; undesired flags only {len(flags)} states"
            )
    stc = np.empty(n_runs)
    correct = np.empty((n_runs, n_trials), np.bool_)
    counts = np.zeros((n_runs, len(SummaryCount)), np.int64)
    _count_runs(
        np.asarray(record.run_offsets, np.int64),
        record.trial,
        record.state,
        record.action,
        record.intended,
        record.feedback,
        record.guidance,
        flags,
        n_states,
        stc,
        correct,
        counts,
    )
    return _PerRun(stc, correct, counts)


@njit(cache=True, nogil=True)
def _count_runs(
    offsets: np.ndarray,
    trial: np.ndarray,
    state: np.ndarray,
    action: np.ndarray,
    intended: np.ndarray,
    feedback: np.ndarray,
    guidance: np.ndarray,
    undesired: np.ndarray,
    n_states: int,
    out_stc: np.ndarray,
    out_correct: np.ndarray,
    out_counts: np.ndarray,
) -> None:
    """One pass over each run's steps for its trials, a second for its counts: those of
    the run counter the engine's kernel keeps as it simulates (``svfb.run_counter``)."""
    n_runs, n_trials = out_correct.shape
    wrong = np.zeros(n_trials, np.bool_)
    present = np.zeros(n_trials, np.bool_)
    trial_end = np.empty(n_trials, np.int64)
    met_in_run = np.empty(n_states, np.int64)
    met_in_run[:] = -1
    for run in range(n_runs):
        lo, hi = offsets[run], offsets[run + 1]
        _mark_trials(trial[lo:hi], action[lo:hi], intended[lo:hi], wrong, present, trial_end)
        stc, n_correct = _convergence(wrong, present, trial_end, out_correct[run])
        out_stc[run] = stc
        # Steps up to convergence; a run that did not converge counts its whole length
        # (the caller discards its counts up to convergence as NaN).
        limit = hi - lo if np.isnan(stc) else int(stc)
        counts = no_counts()
        before = counts
        for i in range(lo, hi):
            counts = count_step(
                counts, met_in_run, run, state[i], undesired, feedback[i], guidance[i]
            )
            if i - lo + 1 == limit:
                before = counts
        store_counts(out_counts[run], counts, before, n_correct)


@step_function
def _mark_trials(
    trial: np.ndarray,
    action: np.ndarray,
    intended: np.ndarray,
    wrong: np.ndarray,
    present: np.ndarray,
    trial_end: np.ndarray,
) -> None:
    """Of one run's steps: which trials have a step, which an unintended action, and the
    position of each trial's last step (-1 for none)."""
    wrong[:] = False
    present[:] = False
    trial_end[:] = -1
    for i in range(trial.shape[0]):
        t = trial[i]
        present[t] = True
        if action[i] != intended[i]:
            wrong[t] = True
        if i > trial_end[t]:
            trial_end[t] = i


@step_function
def _convergence(
    wrong: np.ndarray, present: np.ndarray, trial_end: np.ndarray, correct: np.ndarray
) -> tuple[float, int]:
    """Fill ``correct`` (a trial with a step and no unintended action) and return the
    steps to convergence (0 if every trial is correct, NaN if the last is not) and the
    number of correct trials."""
    n_trials = correct.shape[0]
    last_bad = -1
    n_correct = 0
    for t in range(n_trials):
        good = present[t] and not wrong[t]
        correct[t] = good
        if good:
            n_correct += 1
        else:
            last_bad = t
    if last_bad < 0:
        return 0.0, n_correct
    if last_bad == n_trials - 1:
        return np.nan, n_correct
    return float(trial_end[last_bad] + 1), n_correct


def cumulative_by_step(
    record: StepRecord, flags: np.ndarray, length: int | None = None
) -> np.ndarray:
    """Mean over runs of the running count of ``flags`` after each step (Fig. 6's curves).

    A run that has ended keeps its final count. Returns float ``[length]``.
    """
    lengths = np.diff(record.run_offsets)
    length = int(lengths.max()) if length is None else length
    table = np.zeros((record.n_runs, length))
    run_of_step = record.run_of_step()
    position = np.arange(record.n_steps) - record.run_offsets[run_of_step]
    inside = position < length
    table[run_of_step[inside], position[inside]] = flags[inside]
    return np.cumsum(table, axis=1).mean(axis=0)
