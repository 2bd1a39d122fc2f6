"""The report of one stored teaching session: its Table I column and Fig. 6, as ``svfb reproduce`` writes them.

The session is replayed into a one-run step record and measured with the simulation's
own metrics code; its training time comes from the events' timestamps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from svfb.errors import ConfigError, StoreError
from svfb.metrics import cumulative_by_step, run_metrics
from svfb.report.output import write_json, write_text
from svfb.studies.paper import PAPER_TABLE_ONE, TABLE_ONE_LABELS, TABLE_ONE_ROWS, table_one


@dataclass(frozen=True)
class SessionTable:
    """A session's Table I column, the paper's mean for its cell, and its Fig. 6 curves."""

    settings: Any
    """The session's settings (:class:`svfb.teach.replay.SessionSettings`)."""
    row: dict[str, float]
    paper: dict[str, float] | None
    """The paper's Table I cell; None for a learner the paper did not test with people."""
    curves: tuple[np.ndarray, np.ndarray]
    """Cumulative guidance and cumulative negative feedback, by step."""
    trials: int


def session_table(events: Sequence[Any]) -> SessionTable:
    """Replay a session's events and measure them.

    Raises:
        StoreError: the events do not replay (a corrupt or foreign log).
    """
    from svfb.tasks.sorting import SortingTask
    from svfb.teach.replay import (
        ReplayError,
        q_values_learned,
        replay,
        step_record,
        training_minutes,
    )
    from svfb.teacher import plan_intended_actions

    try:
        rebuilt = replay(list(events))
    except (ReplayError, ConfigError) as error:
        raise StoreError(f"the session does not replay: {error}") from None
    except ValueError as error:
        # Settings a stored log holds are validated with ValueError until the session
        # settings raise ConfigError themselves; here they are a corrupt store.
        raise StoreError(f"the session's stored settings are unusable: {error}") from None
    task = rebuilt.run.task
    if not isinstance(task, SortingTask):
        raise StoreError(f"the session's task {task.name!r} is not the sorting task")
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
        # A session with no steps yet has a column of zeros, not an error.
        row = dict.fromkeys(TABLE_ONE_ROWS, 0.0)
        row["q_values"] = float(q_values_learned(rebuilt.run))
        curves = (np.zeros(0), np.zeros(0))
    row["training_time_minutes"] = training_minutes(list(events))
    settings = rebuilt.settings
    cell = PAPER_TABLE_ONE.get(settings.condition, {}).get(settings.learner)
    paper = None if cell is None else {k: float(v) for k, v in cell.items()}
    return SessionTable(settings, row, paper, curves, record.n_trials)


def write_session_report(session: int, table: SessionTable, out: Path) -> list[Path]:
    """Write robot.json, fig6.png and report.md for ``session`` into ``out``; return their paths."""
    from svfb.report.figures import plot_fig6

    settings = table.settings
    condition, learner, row = settings.condition, settings.learner, table.row
    out.mkdir(parents=True, exist_ok=True)
    robot = out / "robot.json"
    payload = {
        "session": session,
        "settings": settings.to_dict(),
        "conditions": {condition: {learner: row}},
    }
    write_json(robot, payload)
    figure = plot_fig6({condition: {learner: table.curves}}, out / "fig6.png")
    report = out / "report.md"
    write_text(report, session_markdown(session, table))
    return [robot, Path(figure), report]


def session_markdown(session: int, table: SessionTable) -> str:
    """The session's report.md: its Table I column beside the paper's, and Fig. 6."""
    settings = table.settings
    condition, learner, row = settings.condition, settings.learner, table.row
    # The paper's own numbers as it printed them; a learner it did not test has none.
    cell = PAPER_TABLE_ONE.get(condition, {}).get(learner)
    paper: dict[str, object] = dict(cell) if cell else dict.fromkeys(TABLE_ONE_LABELS, "—")
    lines = [
        f"# Teaching session {session}",
        "",
        f"Learner {learner}, {condition} condition, {'with' if settings.picture else 'without'} TakePicture, "
        f"{table.trials} trials, taught by a person.",
        "",
        "## Table I",
        "",
        f"| | this session | paper ({condition} {learner}, mean of 4) |",
        "|---|---|---|",
    ]
    for key in (
        "training_time_minutes",
        *[k for k in TABLE_ONE_LABELS if k != "training_time_minutes"],
    ):
        digits = 1 if key == "training_time_minutes" else 0
        lines.append(f"| {TABLE_ONE_LABELS[key]} | {row[key]:.{digits}f} | {paper[key]} |")
    lines += ["", "## Fig. 6", "", "![cumulative guidance and negative feedback](fig6.png)", ""]
    return "\n".join(lines)
