"""``svfb report``: Table I and Fig. 6 for a stored teaching session (svfb.report.session_report)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from svfb.cli.args import parse, require_output_folder, writing_into
from svfb.errors import StoreError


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
    from svfb.report.session_report import session_table, write_session_report

    store = open_existing_store(flags.db)
    try:
        events = store.events(flags.session)
    except json.JSONDecodeError as error:
        raise StoreError(
            f"{flags.db}: session {flags.session} holds an event that is not JSON ({error.msg})"
        ) from None
    table = session_table(events)
    out = require_output_folder(flags.out)
    with writing_into(out):
        written = write_session_report(flags.session, table, out)
    print(
        f"svfb report: session {flags.session}: {table.trials}, {table.row['steps']:.0f} steps;"
        f" wrote {', '.join(str(p) for p in written)}"
    )
    return 0
