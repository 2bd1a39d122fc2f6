"""A teaching session's Table I column beside the paper's: for the page's end and ``svfb report``.

The session is replayed into a one-run step record and measured with the simulation's
own metrics code; a session with no steps yet has a column of zeros, not an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.metrics import cumulative_by_step, run_metrics
from svfb.studies.paper import PAPER_TABLE_ONE, TABLE_ONE_LABELS, TABLE_ONE_ROWS, table_one
from svfb.teach.replay import (
    Replayed,
    TrialCount,
    q_values_learned,
    replay,
    step_record,
    training_minutes,
    trial_count,
)
from svfb.teach.settings import SessionSettings
from svfb.teach.store import Event
from svfb.teacher import plan_intended_actions


@dataclass(frozen=True)
class SessionTable:
    """Table I for one session, the paper's mean for its cell, and its Fig. 6 curves."""

    settings: SessionSettings
    row: dict[str, float]
    paper: dict[str, float] | None  # None for a learner or task the paper did not test with people
    row_keys: tuple[
        str, ...
    ]  # Table I's rows that apply: the undesired ones only where the task has such states
    curves: tuple[np.ndarray, np.ndarray]  # cumulative guidance, cumulative negative feedback
    trials: TrialCount

    def rows(self) -> list[dict[str, Any]]:
        """Table I as label, this session's value and the paper's, training time first."""
        keys = ("training_time_minutes", *self.row_keys)
        return [
            {
                "key": key,
                "label": TABLE_ONE_LABELS[key],
                "session": round(self.row[key], 1),
                "paper": None if self.paper is None else self.paper[key],
            }
            for key in keys
        ]


def session_table(events: list[Event], rebuilt: Replayed | None = None) -> SessionTable:
    """Measure a stored session (``rebuilt`` saves replaying it again)."""
    rebuilt = replay(events) if rebuilt is None else rebuilt
    task = rebuilt.run.task
    record = step_record(
        rebuilt.steps, task, plan_intended_actions(task), q_values_learned(rebuilt.run)
    )
    if record.n_steps:
        row = table_one(run_metrics(record, task.undesired))
        curves = (
            cumulative_by_step(record, (record.guidance >= 0).astype(float)),
            cumulative_by_step(record, (record.feedback < 0).astype(float)),
        )
    else:
        row = {key: 0.0 for key in TABLE_ONE_ROWS}
        row["q_values"] = float(q_values_learned(rebuilt.run))
        curves = (np.zeros(0), np.zeros(0))
    row["training_time_minutes"] = training_minutes(events)
    settings = rebuilt.settings
    condition = condition_of(settings)
    cell = PAPER_TABLE_ONE.get(condition, {}).get(settings.learner) if condition else None
    paper = None if cell is None else {k: float(v) for k, v in cell.items()}
    keys = tuple(k for k in TABLE_ONE_ROWS if task.undesired.any() or k not in UNDESIRED_ROWS)
    return SessionTable(settings, row, paper, keys, curves, trial_count(events))


UNDESIRED_ROWS = ("undesired_states", "steps_in_undesired_states")
"""Table I's rows about undesired states: only a task that marks some has them."""


def condition_of(settings: SessionSettings) -> str | None:
    """The paper's condition a session teaches, or None when it is not the paper's task
    (a session on any other task, or on a changed sorting task, has no paper column)."""
    if not settings.task:
        return settings.condition
    from svfb.tasks.sorting import SortingTask

    task = settings.make_task()
    if not isinstance(task, SortingTask) or task.config.swapped_rule:
        return None
    return task.config.condition
