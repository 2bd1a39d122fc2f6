"""``svfb lab``: a user study with many participants: check its protocol, withdraw, export, analyze.

Each action has its own flags (``svfb lab ACTION --help``). A bad protocol file, database
or flag is one line on stderr and exit status 2.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import tyro

from svfb.cli import CommandError
from svfb.cli.args import parse, require_output_folder
from svfb.errors import UserError


@dataclass(frozen=True)
class CheckFlags:
    """Flags of ``svfb lab check``."""

    protocol: tyro.conf.Positional[Path]
    """The study's protocol file (TOML), e.g. examples/paper-study.toml."""


@dataclass(frozen=True)
class WithdrawFlags:
    """Flags of ``svfb lab withdraw``."""

    participant: tyro.conf.Positional[str]
    """The participant's pseudonymous id."""
    db: Path = Path("study.db")
    """The study database (SQLite)."""


@dataclass(frozen=True)
class ExportFlags:
    """Flags of ``svfb lab export``."""

    db: Path = Path("study.db")
    """The study database (SQLite)."""
    out: Path = Path("study-export")
    """Folder for the CSV and Parquet tables (steps, signals, answers, participant_conditions, participants)."""
    minari: bool = False
    """Also write the taught sessions as Minari datasets (one per condition) in OUT/minari."""


@dataclass(frozen=True)
class AnalyzeFlags:
    """Flags of ``svfb lab analyze``."""

    db: Path = Path("study.db")
    """The study database (SQLite)."""
    out: Path = Path("study-report")
    """Folder for report.md, analysis.json and the figures."""


ACTIONS: dict[str, str] = {
    "check": "Validate a protocol file; each problem names its key and line.",
    "withdraw": "Delete a participant's data everywhere (lab tables and console sessions).",
    "export": "Write the study as tidy CSV and Parquet tables (and optionally Minari datasets).",
    "analyze": "Table I per condition, paired tests, questionnaires and Fig. 6 across participants.",
}


def _usage() -> str:
    width = max(len(a) for a in ACTIONS)
    lines = ["usage: svfb lab ACTION [--help] [FLAGS]", "", "actions:"]
    lines += [f"  {name:<{width}}  {text}" for name, text in ACTIONS.items()]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    action, rest = argv[0], argv[1:]
    handlers: dict[str, Callable[[list[str]], int]] = {
        "check": check,
        "withdraw": withdraw,
        "export": export,
        "analyze": analyze,
    }
    if action not in handlers:
        raise CommandError(f"unknown action {action!r}; choose from {', '.join(ACTIONS)}")
    try:
        return handlers[action](rest)
    except UserError as error:
        raise CommandError(str(error)) from None


def check(argv: list[str]) -> int:
    flags = parse(CheckFlags, argv, prog="svfb lab check", description=ACTIONS["check"])
    from svfb.lab.design import assignment_arms
    from svfb.lab.protocol import load_protocol

    protocol = load_protocol(flags.protocol)
    rows = len(assignment_arms(protocol.design, len(protocol.conditions)))
    print(
        f"{flags.protocol}: study {protocol.name!r}, {protocol.design}-subject, "
        f"{len(protocol.conditions)} conditions ({', '.join(c.id for c in protocol.conditions)}), "
        f"{rows} {'orders' if protocol.design == 'within' else 'groups'}, "
        f"{len(protocol.orders)} presentation orders; questionnaires after each condition: "
        f"{', '.join(protocol.after_each_condition) or 'none'}; at the end: {', '.join(protocol.at_end) or 'none'}"
    )
    return 0


def withdraw(argv: list[str]) -> int:
    flags = parse(WithdrawFlags, argv, prog="svfb lab withdraw", description=ACTIONS["withdraw"])
    with _study(flags.db) as database:
        print(f"svfb lab withdraw: {database.withdraw(flags.participant).describe()}")
    return 0


def export(argv: list[str]) -> int:
    flags = parse(ExportFlags, argv, prog="svfb lab export", description=ACTIONS["export"])
    from svfb.lab.export import export_study

    with _study(flags.db) as database:
        out = require_output_folder(
            flags.out
        )  # after the database: a refused command makes nothing
        if flags.minari:
            import importlib.util

            if importlib.util.find_spec("minari") is None:
                raise CommandError("--minari needs the 'lab' extra: pip install 'svfb[lab]'")
        taught = _replay_with_progress(database)
        written, counts = export_study(database, out, minari=flags.minari, taught=taught)
    rows = ", ".join(f"{n} {name}" for name, n in counts.items())
    print(f"svfb lab export: {rows}; wrote {len(written)} files in {out}")
    return 0


def analyze(argv: list[str]) -> int:
    flags = parse(AnalyzeFlags, argv, prog="svfb lab analyze", description=ACTIONS["analyze"])
    from svfb.lab.analysis import write_analysis

    with _study(flags.db) as database:
        out = require_output_folder(flags.out)
        taught = _replay_with_progress(database)
        written = write_analysis(database, out, taught)
        participants = len(database.participants())
    print(
        f"svfb lab analyze: {participants} participants, {len(taught)} condition sessions; "
        f"wrote {', '.join(str(p) for p in written)}"
    )
    return 0


@contextmanager
def _study(db: Path) -> Iterator:
    from svfb.lab.database import StudyDatabase

    if not db.is_file():
        raise CommandError(f"{db} does not exist or is not a study database file")
    database = StudyDatabase(db)
    try:
        yield database
    finally:
        database.close()


def _replay_with_progress(database) -> list:
    from rich.console import Console
    from rich.progress import Progress

    from svfb.lab.outcomes import taught_conditions

    console = Console(stderr=True)
    with Progress(console=console, transient=True, disable=not console.is_terminal) as progress:
        task = progress.add_task("replaying sessions", total=None)

        def advance(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        return taught_conditions(database, advance)
