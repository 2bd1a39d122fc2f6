"""The per-run counter: what a run summary counts of each step, in one place.

The kernel counts a run as it simulates it and :func:`svfb.metrics.run_metrics` counts a
recorded run afterwards, both with these functions, so the two cannot disagree on what
"feedback up to convergence" or "distinct states met" mean. Counts up to convergence are
the counts as they stood after the last step of the run's last incorrect trial
(``before = counts`` there); the columns they are stored in are :class:`SummaryCount`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.record import SummaryCount


class RunCounts(NamedTuple):
    """A run's counts so far: a value, which compiled code keeps in registers."""

    feedback: np.int64  # steps with feedback given
    negative_feedback: np.int64
    guidance: np.int64  # steps with a guidance signal given
    states: np.int64  # distinct perceived states met
    undesired_states: np.int64  # distinct undesired states met
    undesired_steps: np.int64  # steps in undesired states


@step_function
def no_counts() -> RunCounts:
    """The counts of a run before its first step."""
    zero = np.int64(0)
    return RunCounts(zero, zero, zero, zero, zero, zero)


@step_function
def count_step(
    counts: RunCounts,
    met_in_run: np.ndarray,
    run: int,
    state: int,
    undesired: np.ndarray,
    feedback: int,
    guidance: int,
) -> RunCounts:
    """The counts after one more step in perceived ``state``.

    Args:
        counts: the counts before the step.
        met_in_run: ``int64 [S]``, the run that last met each state (updated here): no
            table to clear between runs.
        run: the run's index, as ``met_in_run`` holds it.
        state: the step's perceived state.
        undesired: ``bool [S]`` the task's undesired states.
        feedback: +1, -1, or 0 where none was given.
        guidance: the signal given, -1 for none.

    Returns:
        The new counts.
    """
    first_meeting = met_in_run[state] != run
    if first_meeting:
        met_in_run[state] = run
    bad = undesired[state]
    return RunCounts(
        counts.feedback + (feedback != 0),
        counts.negative_feedback + (feedback < 0),
        counts.guidance + (guidance >= 0),
        counts.states + first_meeting,
        counts.undesired_states + (first_meeting and bad),
        counts.undesired_steps + bad,
    )


@step_function
def store_counts(
    row: np.ndarray, counts: RunCounts, before: RunCounts, correct_trials: int
) -> None:
    """Write a run's counts into its row of ``RunSummary.counts`` (``int64 [len(SummaryCount)]``).

    Args:
        row: the run's row.
        counts: the whole run's counts.
        before: the counts up to convergence.
        correct_trials: trials whose every action was the intended one.
    """
    row[SummaryCount.FEEDBACK] = counts.feedback
    row[SummaryCount.NEGATIVE_FEEDBACK] = counts.negative_feedback
    row[SummaryCount.GUIDANCE] = counts.guidance
    row[SummaryCount.FEEDBACK_BEFORE] = before.feedback
    row[SummaryCount.NEGATIVE_FEEDBACK_BEFORE] = before.negative_feedback
    row[SummaryCount.GUIDANCE_BEFORE] = before.guidance
    row[SummaryCount.STATES] = counts.states
    row[SummaryCount.UNDESIRED_STATES] = counts.undesired_states
    row[SummaryCount.UNDESIRED_STEPS] = counts.undesired_steps
    row[SummaryCount.CORRECT_TRIALS] = correct_trials
