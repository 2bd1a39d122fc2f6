"""``svfb report``: Table I and Fig. 6 for a stored teaching session, as ``svfb reproduce`` writes them.

The session is replayed into a one-run step record and measured with the simulation's
own metrics code; its training time comes from the events' timestamps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from svfb.cli import CommandError
from svfb.cli.args import parse, require_output_folder


@dataclass(frozen=True)
class ReportFlags:
    """Flags of ``svfb report``."""

    session: tyro.conf.Positional[int]
    """The session to report (see ``svfb sessions``)."""
    db: Path = Path("teaching.db")
    """SQLite file written by ``svfb teach``."""
    out: Path = Path("session-report")
    """Folder for robot.json, fig6.png and report.md."""


def main(argv: list[str]) -> int:
    flags = parse(
        ReportFlags,
        argv,
        prog="svfb report",
        description="Table I and Fig. 6 for a stored teaching session.",
    )
    from svfb.cli.sessions import open_existing_store
    from svfb.teach.replay import ReplayError
    from svfb.teach.store import StoreError

    store = open_existing_store(flags.db)
    try:
        events = store.events(flags.session)
        table = session_table(events)
    except (StoreError, ReplayError) as error:
        raise CommandError(str(error)) from None
    written = write_session_report(flags.session, table, require_output_folder(flags.out))
    print(
        f"svfb report: session {flags.session}: {table['row']['steps']:.0f} steps; wrote {', '.join(str(p) for p in written)}"
    )
    return 0


def session_table(events) -> dict:
    """The session's Table I column, and its Fig. 6 curves (zeros for a session with no steps)."""
    from svfb.teach.summary import session_table as measure

    table = measure(events)
    return {
        "settings": table.settings,
        "row": table.row,
        "curves": table.curves,
        "trials": table.trials,
    }


def write_session_report(session: int, table: dict, out: Path) -> list[Path]:
    from svfb.report.figures import plot_fig6
    from svfb.studies.paper import PAPER_TABLE_ONE, TABLE_ONE_LABELS

    settings = table["settings"]
    condition, learner, row = settings.condition, settings.learner, table["row"]
    out.mkdir(parents=True, exist_ok=True)
    robot = out / "robot.json"
    payload = {
        "session": session,
        "settings": settings.to_dict(),
        "conditions": {condition: {learner: row}},
    }
    temporary = robot.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(payload, indent=1))
    temporary.replace(robot)
    figure = plot_fig6({condition: {learner: table["curves"]}}, out / "fig6.png")
    # The paper taught only svfb and fb with people; other learners have no column to compare.
    paper = PAPER_TABLE_ONE[condition].get(learner, dict.fromkeys(TABLE_ONE_LABELS, "—"))
    lines = [
        f"# Teaching session {session}",
        "",
        f"Learner {learner}, {condition} condition, {'with' if settings.picture else 'without'} TakePicture, "
        f"{table['trials']} trials, taught by a person.",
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
        value = row[key]
        lines.append(
            f"| {TABLE_ONE_LABELS[key]} | {value:.1f} | {paper[key]} |"
            if key == "training_time_minutes"
            else f"| {TABLE_ONE_LABELS[key]} | {value:.0f} | {paper[key]} |"
        )
    lines += ["", "## Fig. 6", "", "![cumulative guidance and negative feedback](fig6.png)", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines))
    return [robot, Path(figure), report]
