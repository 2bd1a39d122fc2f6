"""The report of one stored teaching session: its Table I column and Fig. 6, as ``svfb reproduce`` writes them.

The session is replayed into a one-run step record and measured with the simulation's
own metrics code; its training time comes from the events' timestamps.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from svfb.errors import ConfigError, StoreError
from svfb.report.cells import NO_VALUE, convergence_number
from svfb.report.output import write_json, write_text
from svfb.studies.paper import PAPER_TABLE_ONE, TABLE_ONE_LABELS
from svfb.teach.summary import SessionTable, condition_of


def session_table(events: Sequence[Any]) -> SessionTable:
    """Replay a session's events and measure them (the console's end-of-session summary).

    Raises:
        StoreError: the events do not replay (a corrupt or foreign log).
    """
    from svfb.teach.replay import ReplayError
    from svfb.teach.summary import session_table as measure

    try:
        return measure(list(events))
    except (ReplayError, ConfigError) as error:
        raise StoreError(f"the session does not replay: {error}") from None
    except ValueError as error:
        # Settings a stored log holds are validated with ValueError until the session
        # settings raise ConfigError themselves; here they are a corrupt store.
        raise StoreError(f"the session's stored settings are unusable: {error}") from None


def write_session_report(session: int, table: SessionTable, out: Path) -> list[Path]:
    """Write robot.json, fig6.png and report.md for ``session`` into ``out``; return their paths."""
    from svfb.report.figures import plot_fig6

    settings = table.settings
    condition = condition_of(settings) or settings.make_task().name
    learner, row = settings.learner, table.row
    out.mkdir(parents=True, exist_ok=True)
    robot = out / "robot.json"
    payload = {
        "session": session,
        "settings": settings.to_dict(),
        "trials": {"finished": table.trials.finished, "unfinished": table.trials.unfinished},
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
    condition, learner, row = condition_of(settings), settings.learner, table.row
    # The paper's own numbers as it printed them; a learner or task it did not test has none.
    cell = PAPER_TABLE_ONE.get(condition, {}).get(learner) if condition else None
    paper: dict[str, object] = dict(cell) if cell else dict.fromkeys(TABLE_ONE_LABELS, NO_VALUE)
    lines = [
        f"# Teaching session {session}",
        "",
        f"{settings.describe().capitalize()}; {table.trials}, taught by a person.",
        "",
        "## Table I",
        "",
    ]
    if condition is not None:
        lines += [f"| | this session | paper ({condition} {learner}, mean of 4) |", "|---|---|---|"]
    else:
        lines += ["| | this session |", "|---|---|"]
    for key in ("training_time_minutes", *table.row_keys):
        digits = 1 if key == "training_time_minutes" else 0
        value = convergence_number(row[key], digits)
        paper_cell = f" {paper[key]} |" if condition is not None else ""
        lines.append(f"| {TABLE_ONE_LABELS[key]} | {value} |{paper_cell}")
    lines += ["", "## Fig. 6", "", "![cumulative guidance and negative feedback](fig6.png)", ""]
    return "\n".join(lines)
