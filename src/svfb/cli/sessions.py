"""``svfb sessions``: list the teaching sessions a database holds."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from svfb.cli import CommandError
from svfb.cli.args import parse


@dataclass(frozen=True)
class SessionsFlags:
    """Flags of ``svfb sessions``."""

    db: Path = Path("teaching.db")
    """SQLite file written by ``svfb teach``."""


def open_existing_store(db: Path):
    """The event store in ``db``, which must exist; a bad file is one line, never a traceback."""
    from svfb.teach.store import EventStore, StoreError

    if not db.exists():
        raise CommandError(f"{db} does not exist; `svfb teach --db {db}` creates it")
    try:
        return EventStore(db)
    except StoreError as error:
        raise CommandError(str(error)) from None


def main(argv: list[str]) -> int:
    flags = parse(
        SessionsFlags,
        argv,
        prog="svfb sessions",
        description="List the teaching sessions stored in a database.",
    )
    from svfb.teach.replay import ReplayError, trial_count
    from svfb.teach.store import StoreError

    store = open_existing_store(flags.db)
    try:
        sessions = store.sessions()
    except StoreError as error:
        raise CommandError(str(error)) from None
    if not sessions:
        print(f"no sessions in {flags.db}")
        return 0
    print(
        f"{'session':>7}  {'started':<16}  {'last event':<16}  {'learner':<7}  {'condition':<9}  {'picture':<7}  {'trials':>17}  {'steps':>6}  task"
    )
    for s in sessions:
        try:
            # The one count of trials (svfb report and the page's summary say the same).
            count = trial_count(store.events(s.id))
            trials = f"{count.finished}" + (" + 1 unfinished" if count.unfinished else "")
        except (StoreError, ReplayError, KeyError, TypeError, ValueError):
            trials = "?"  # a damaged log: svfb report on it says what is wrong
        # The sorting task's columns; a session on another task names it in the last one.
        sorting = not s.settings.get("task")
        condition = s.settings.get("condition", "?") if sorting else "-"
        picture = ("yes" if s.settings.get("picture") else "no") if sorting else "-"
        line = (
            f"{s.id:>7}  {_when(s.created):<16}  {_when(s.last_time):<16}  {s.settings.get('learner', '?'):<7}  "
            f"{condition:<9}  {picture:<7}  {trials:>17}  {s.steps:>6}  {'' if sorting else _task(s.settings)}"
        )
        print(line.rstrip())
    store.close()
    return 0


def _task(settings: dict) -> str:
    """The session's task spec and arguments, as ``svfb teach --task`` was given them."""
    kwargs = " ".join(f"{k}={v}" for k, v in sorted(settings.get("task_kwargs", {}).items()))
    return f"{settings.get('task')} {kwargs}".strip()


def _when(seconds: float) -> str:
    return time.strftime("%Y-%m-%d %H:%M", time.localtime(seconds))
