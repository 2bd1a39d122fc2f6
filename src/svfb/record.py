"""What a simulation keeps of its runs: every step (:class:`StepRecord`), or only each
run's counts (:class:`RunSummary`), and the operations on them.

:data:`STEP_COLUMNS` is the one declaration of a step's columns, and :class:`SummaryCount`
the one list of a run summary's counts: the engine's buffers, the metrics, a session's
replay and the tests derive theirs from them.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import NamedTuple

import numpy as np

STEP_COLUMNS: dict[str, type[np.generic]] = {
    "trial": np.int32,  # the trial's index within its run
    "state": np.int32,  # perceived state
    "guidance": np.int16,  # signal given by the teacher this step, -1 for none
    "recalled": np.int16,  # signal the learner recalled (Algorithm 1, line 5), -1 for none
    "action": np.int8,
    "intended": np.int8,  # the teacher's intended action
    "feedback": np.int8,  # +1, -1, or 0 where none was given
    "reward": np.float32,  # the task's goal-based reward, whatever the learner used
    "outcome": np.int8,  # an svfb.world.Outcome
}
"""Every column of a step record and its dtype."""

STEP_FIELDS = tuple(STEP_COLUMNS)

StepBuffers = namedtuple("StepBuffers", STEP_FIELDS)  # type: ignore[misc]
"""One array per step column: what the compiled engine writes steps into."""


def new_step_buffers(size: int) -> tuple:
    """Uninitialised buffers for ``size`` steps: the engine writes every step it records."""
    return StepBuffers(*(np.empty(size, dtype) for dtype in STEP_COLUMNS.values()))


class SummaryCount(IntEnum):
    """The per-run counts of a run summary: column ``c`` of ``RunSummary.counts`` is ``c``.

    "Before" counts run up to convergence, through the end of the run's last incorrect
    trial (the whole run where it did not converge).
    """

    FEEDBACK = 0  # feedback given, whole run
    NEGATIVE_FEEDBACK = 1
    GUIDANCE = 2
    FEEDBACK_BEFORE = 3  # the same three up to convergence
    NEGATIVE_FEEDBACK_BEFORE = 4
    GUIDANCE_BEFORE = 5
    STATES = 6  # distinct perceived states met
    UNDESIRED_STATES = 7  # distinct undesired states met
    UNDESIRED_STEPS = 8  # steps in undesired states
    CORRECT_TRIALS = 9  # trials whose every action was the intended one


@dataclass(frozen=True)
class RunSummary:
    """What the engine keeps of each run without its steps: everything metrics need.

    ``steps_to_convergence`` counts steps through the end of the run's last incorrect
    trial (0 if none, NaN if its last trial is incorrect); ``counts[:, c]`` is the
    :class:`SummaryCount` ``c``. :func:`svfb.metrics.summary_metrics` turns it into
    ``RunMetrics``. ``off_policy[i]`` is :func:`svfb.policy.off_policy_states`'s count
    for run ``i``, from its final values; -1 where the experiment has no greedy policy
    to check (:func:`svfb.policy.has_greedy_policy`).
    """

    steps: np.ndarray  # int64 [R]: steps of each run
    values_learned: np.ndarray  # int32 [R]
    steps_to_convergence: np.ndarray  # float64 [R]
    counts: np.ndarray  # int64 [R, len(SummaryCount)]
    n_trials: int
    off_policy: np.ndarray  # int64 [R]

    @property
    def n_runs(self) -> int:
        return len(self.steps)

    @classmethod
    def empty(cls, n_runs: int, n_trials: int) -> RunSummary:
        return cls(
            np.zeros(n_runs, np.int64),
            np.zeros(n_runs, np.int32),
            np.zeros(n_runs),
            np.zeros((n_runs, len(SummaryCount)), np.int64),
            n_trials,
            np.full(n_runs, -1, np.int64),
        )

    def rows(self, first: int, last: int) -> RunOutputs:
        """Views of runs ``first..last-1``, for the compiled engine to fill."""
        return RunOutputs(
            self.steps[first:last],
            self.values_learned[first:last],
            self.steps_to_convergence[first:last],
            self.counts[first:last],
            self.off_policy[first:last],
        )


class RunOutputs(NamedTuple):
    """The per-run arrays of a chunk of runs the compiled engine writes (views of a RunSummary)."""

    steps: np.ndarray
    values_learned: np.ndarray
    steps_to_convergence: np.ndarray
    counts: np.ndarray
    off_policy: np.ndarray


@dataclass(frozen=True)
class StepRecord:
    """What happened at every step of every run, runs laid end to end.

    Steps of run ``i`` are ``run_offsets[i]:run_offsets[i+1]``. The step columns are
    those of :data:`STEP_COLUMNS` (see there for their meaning and dtype).
    ``q_values_learned`` counts, per run, the learner's values that moved from their
    initial value; what a "value" is, each learner's spec says (``value_meaning``):
    Q-values for most, COACH's preferences, Advise's label counts.
    ``off_policy_states`` is, per run, :func:`svfb.policy.off_policy_states`'s count
    that the engine took from the run's final values (None: not counted, or no greedy
    policy to check).
    """

    run_offsets: np.ndarray  # int64 [R+1]
    trial: np.ndarray
    state: np.ndarray
    guidance: np.ndarray
    recalled: np.ndarray
    action: np.ndarray
    intended: np.ndarray
    feedback: np.ndarray
    reward: np.ndarray
    outcome: np.ndarray
    q_values_learned: np.ndarray  # int32 [R]
    n_trials: int
    off_policy_states: np.ndarray | None = None  # int64 [R]

    @property
    def n_runs(self) -> int:
        return len(self.run_offsets) - 1

    @property
    def n_steps(self) -> int:
        return int(self.run_offsets[-1])

    def run(self, i: int) -> dict[str, np.ndarray]:
        """The steps of run ``i`` as a dict of arrays."""
        lo, hi = self.run_offsets[i], self.run_offsets[i + 1]
        return {name: getattr(self, name)[lo:hi] for name in STEP_FIELDS}

    def columns(self) -> dict[str, np.ndarray]:
        """Every step column, by name."""
        return {name: getattr(self, name) for name in STEP_FIELDS}

    def run_of_step(self) -> np.ndarray:
        """``int [n_steps]``: the run each step belongs to."""
        return np.repeat(np.arange(self.n_runs), np.diff(self.run_offsets))


assert {f.name for f in fields(StepRecord)} >= set(STEP_COLUMNS), "a step column has no field"


def trials_between(record: StepRecord, first: int, last: int | None = None) -> StepRecord:
    """The steps of trials ``first..last-1`` of every run, as a record of their own.

    Trials are renumbered from 0, so convergence, steps and teaching signals computed on
    it count from trial ``first`` on: relearning after a task changes at ``first``.
    """
    last = record.n_trials if last is None else last
    if not 0 <= first < last <= record.n_trials:
        raise ValueError(f"trials {first}..{last} are not inside 0..{record.n_trials}")
    keep = (record.trial >= first) & (record.trial < last)
    lengths = np.bincount(record.run_of_step()[keep], minlength=record.n_runs)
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
