"""``svfb lab``: a user study with many participants: check, serve, simulate, withdraw, export, analyze.

Each action has its own flags (``svfb lab ACTION --help``). A bad protocol file, database
or flag is one line on stderr and exit status 2.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import tyro

from svfb.cli import CommandError
from svfb.cli.args import parse, require_output_folder
from svfb.cli.database_lock import hold
from svfb.cli.listening import listen

if TYPE_CHECKING:
    from svfb.lab.database import StudyDatabase
    from svfb.lab.outcomes import TaughtCondition
    from svfb.lab.protocol import Protocol


@dataclass(frozen=True)
class CheckFlags:
    """Flags of ``svfb lab check``."""

    protocol: tyro.conf.Positional[Path]
    """The study's protocol file (TOML), e.g. examples/paper-study.toml."""


@dataclass(frozen=True)
class ServeFlags:
    """Flags of ``svfb lab serve``."""

    protocol: tyro.conf.Positional[Path]
    """The study's protocol file (TOML)."""
    db: Path = Path("study.db")
    """The study database (SQLite); created with the protocol if missing, resumed otherwise."""
    host: str = "127.0.0.1"
    """Address to listen on. Loopback by default; any other address needs the study link's token."""
    port: int = 8765
    """Port to listen on (0 picks a free one)."""
    token: str | None = None
    """The study link's token (at least 16 characters), which lets a new participant join; made when serving beyond loopback. Each participant then gets a link of their own."""
    admin_token: str | None = None
    """The admin page's token (at least 16 characters); made if not given."""
    lsl: bool = False
    """Send every signal, action and feedback as a Lab Streaming Layer marker (needs the 'lab' extra)."""
    rate: float = 30.0
    """Messages a second each participant may send (a burst of twice that is allowed)."""
    join_rate: float = 5.0
    """People who may join a second, all together (a burst of ten times that is allowed)."""


@dataclass(frozen=True)
class SimulateFlags:
    """Flags of ``svfb lab simulate``."""

    protocol: tyro.conf.Positional[Path]
    """The study's protocol file (TOML)."""
    participants: int = 12
    """How many simulated participants take part, all at once."""
    db: Path = Path("study.db")
    """The study database of the server this command starts (not used with --url)."""
    url: str | None = None
    """A running svfb lab serve (e.g. http://127.0.0.1:8765) to drive instead of starting one."""
    token: str | None = None
    """With --url: the study link's token, if that server needs one."""
    seed: int = 0
    """Seeds the participants' slips, gestures and answers."""
    signal_delay: float = 0.05
    """Mean seconds a participant takes before each signal in the console (0 for none)."""
    questionnaire_delay: float = 0.2
    """Mean seconds a participant takes over each questionnaire."""
    reading_delay: float = 0.2
    """Mean seconds a participant takes over the consent and the instructions."""
    wrong_feedback: float = 0.02
    """Probability of a nod for a wrong action or a shake for a right one."""
    missing_guidance: float = 0.05
    """Probability that a state due for guidance is left unguided."""
    wrong_guidance: float = 0.02
    """Probability that the gesture shown is the one meant for another action."""


@dataclass(frozen=True)
class WithdrawFlags:
    """Flags of ``svfb lab withdraw``."""

    participant: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="ID")]]
    """The participant's id (p-..., as the admin page and the export give it) or platform id."""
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
    "serve": "Serve the study to many participants at once, with an admin page of their progress.",
    "simulate": "Simulated participants take a real svfb lab serve through the whole study.",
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
    if not argv:
        print(_usage(), file=sys.stderr)
        return 2
    if argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    action, rest = argv[0], argv[1:]
    handlers: dict[str, Callable[[list[str]], int]] = {
        "check": check,
        "serve": serve,
        "simulate": simulate,
        "withdraw": withdraw,
        "export": export,
        "analyze": analyze,
    }
    if action not in handlers:
        raise CommandError(f"unknown action {action!r}; choose from {', '.join(ACTIONS)}")
    return handlers[action](rest)


def check(argv: list[str]) -> int:
    flags = parse(CheckFlags, argv, prog="svfb lab check", description=ACTIONS["check"])
    from svfb.lab.design import assignment_arms
    from svfb.lab.protocol import load_protocol

    protocol = load_protocol(flags.protocol)
    rows = len(assignment_arms(protocol.design, len(protocol.conditions)))
    practice = [protocol.practice] if protocol.practice is not None else []
    cameras = [c.id for c in (*protocol.conditions, *practice) if c.signal == "camera"]
    print(
        f"{flags.protocol}: study {protocol.name!r}, {protocol.design}-subject, "
        f"{len(protocol.conditions)} conditions ({', '.join(c.id for c in protocol.conditions)}), "
        f"{rows} {'orders' if protocol.design == 'within' else 'groups'}, "
        f"{len(protocol.orders) or 'no'} object presentation orders"
        + (
            f"; a practice round of {protocol.practice.presentations} presentations"
            if protocol.practice is not None
            else ""
        )
        + (
            f"; before the start: {', '.join(protocol.asked_at_start)}"
            if protocol.asked_at_start
            else ""
        )
        + f"; questionnaires after each condition: {', '.join(protocol.asked_after_each) or 'none'}"
        + f"; at the end: {', '.join(protocol.asked_at_end) or 'none'}"
        + (
            f"; the camera in {', '.join(cameras)}; the consent text says what it records"
            if cameras
            else ""
        )
        + (
            f"; abandoned after {protocol.abandon_after:g} minutes"
            if protocol.abandon_after
            else ""
        )
    )
    return 0


def serve(argv: list[str]) -> int:
    flags = parse(ServeFlags, argv, prog="svfb lab serve", description=ACTIONS["serve"])
    import uvicorn

    from svfb.lab.database import StudyDatabase
    from svfb.lab.protocol import load_protocol
    from svfb.lab.server import (
        RateLimit,
        StudyServer,
        binding_policy,
        create_lab_app,
        uvicorn_options,
    )
    from svfb.teach.access import is_loopback, new_token

    # Everything a flag or the protocol can get wrong is refused before any file is made.
    for name, value in (("--token", flags.token), ("--admin-token", flags.admin_token)):
        if value is not None and (len(value) < 16 or not value.isprintable() or " " in value):
            raise CommandError(f"{name} must be at least 16 printable characters, without spaces")
    for flag, rate in (("--rate", flags.rate), ("--join-rate", flags.join_rate)):
        if not 0 < rate <= 10_000:
            raise CommandError(f"{flag} must be above 0 and at most 10000, got {rate}")
    protocol = load_protocol(flags.protocol)
    join_token = flags.token
    if join_token is None and not is_loopback(flags.host):
        join_token = new_token()
    admin_token = flags.admin_token or new_token()
    outlet = None
    if flags.lsl:
        from svfb.lab.lsl import MarkerOutlet

        outlet = MarkerOutlet(protocol.name, loopback=is_loopback(flags.host))
    listener = listen(flags.host, flags.port)
    try:
        # One server per study database: two would each think they hold the participants' consoles.
        lock = hold(flags.db, f"another svfb lab serve is already serving {flags.db}")
    except CommandError:
        listener.close()
        raise
    try:
        database = StudyDatabase(flags.db, protocol)
    except BaseException:
        # A refusal leaves nothing behind that was not there before.
        listener.close()
        lock.release()
        raise
    try:
        server = StudyServer(
            database,
            admin_token,
            join_token,
            RateLimit(flags.rate, 2 * flags.rate),
            outlet,
            RateLimit(flags.join_rate, 10 * flags.join_rate),
        )
        host, port = listener.getsockname()[:2]
        if host in ("0.0.0.0", "::"):
            host = "127.0.0.1" if host == "0.0.0.0" else "::1"
        shown = f"[{host}]" if ":" in host else host
        base = f"http://{shown}:{port}"
        link = f"{base}/join" + (f"?token={join_token}" if join_token else "")
        if protocol.participant_param:
            link += ("&" if join_token else "?") + f"{protocol.participant_param}=ID"
        if not is_loopback(flags.host):
            print(
                f"svfb lab serve: serving beyond this machine ({flags.host}); each participant gets a link of their own",
                flush=True,
            )
        print(
            f"svfb lab serve: study {protocol.name!r}, {len(database.participants())} participants so far",
            flush=True,
        )
        print(f"svfb lab serve: participants join at {link}", flush=True)
        print(f"svfb lab serve: admin page at {base}/admin/?token={admin_token}", flush=True)
        if outlet is not None:
            print(f"svfb lab serve: LSL markers on stream {outlet.name!r}", flush=True)
        app = create_lab_app(server, binding_policy(flags.host))
        uvicorn.Server(uvicorn.Config(app, **uvicorn_options())).run(sockets=[listener])
    finally:
        database.close()
        listener.close()
        lock.release()
        if outlet is not None:
            outlet.close()
    return 0


def simulate(argv: list[str]) -> int:
    flags = parse(SimulateFlags, argv, prog="svfb lab simulate", description=ACTIONS["simulate"])
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from svfb.lab.protocol import load_protocol
    from svfb.lab.remote import HumanDelays, LabServerProcess, run_participants
    from svfb.lab.simulated import SimulatedParticipant

    protocol = load_protocol(flags.protocol)
    if flags.participants < 1:
        raise CommandError(f"--participants must be 1 or more, got {flags.participants}")
    for name in ("signal_delay", "questionnaire_delay", "reading_delay"):
        value = getattr(flags, name)
        if not (math.isfinite(value) and value >= 0):
            raise CommandError(f"--{name.replace('_', '-')} must be a number of seconds, 0 or more")
    delays = HumanDelays(flags.signal_delay, flags.questionnaire_delay, flags.reading_delay)
    # Checked here, not by SimulatedParticipant.validate, so that the error names the flag.
    for name in ("wrong_feedback", "missing_guidance", "wrong_guidance"):
        value = getattr(flags, name)
        if not 0.0 <= value <= 1.0:
            raise CommandError(f"--{name.replace('_', '-')} must be a probability from 0 to 1")
    behaviour = SimulatedParticipant(
        flags.wrong_feedback, flags.missing_guidance, flags.wrong_guidance
    )
    server = None
    url = flags.url
    if url is None:
        server = LabServerProcess(flags.protocol, flags.db)
        url = server.url
    elif not url.startswith("http://"):
        raise CommandError(f"--url must be an http:// address, got {url!r}")
    else:
        _check_reachable(url)
    console = Console(stderr=True)
    total = flags.participants * _conditions_each(protocol)
    try:
        with Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=console,
            disable=not console.is_terminal,
        ) as progress:
            task = progress.add_task(f"{flags.participants} participants teaching", total=total)
            logs = run_participants(
                url,
                protocol,
                flags.participants,
                flags.seed,
                behaviour,
                delays,
                on_condition=lambda log: progress.advance(task),
                join_token=flags.token,
            )
    finally:
        if server is not None:
            server.stop()
    import numpy as np

    latencies = np.array([x for log in logs for x in log.latencies]) * 1000
    completed = sum(log.code is not None for log in logs)
    events = sum(len(log.acked) for log in logs)
    where = f" into {flags.db}" if flags.url is None else f" at {url}"
    print(
        f"svfb lab simulate: {completed} of {len(logs)} participants completed{where}; "
        f"{events} events acknowledged, median {np.median(latencies):.1f} ms, "
        f"p99 {np.percentile(latencies, 99):.1f} ms"
    )
    return 0


def _check_reachable(url: str) -> None:
    """Refuse at once a --url nothing listens at.

    The participants wait out a server that goes away mid-study (a restart), so without
    this check an address that never answered would take their whole patience to refuse.
    """
    import socket
    from urllib.parse import urlsplit

    try:
        parts = urlsplit(url)
        host, port = parts.hostname, parts.port or 80
    except ValueError as error:
        raise CommandError(f"--url {url!r}: {error}") from None
    if not host:
        raise CommandError(f"--url {url!r} names no host")
    try:
        socket.create_connection((host, port), timeout=5).close()
    except OSError as error:
        reason = error.strerror or str(error) or type(error).__name__
        raise CommandError(f"--url: nothing answers at {host}:{port} ({reason})") from None


def _conditions_each(protocol: Protocol) -> int:
    return len(protocol.conditions) if protocol.design == "within" else 1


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
    from svfb.report.lab_report import write_lab_report

    with _study(flags.db) as database:
        out = require_output_folder(flags.out)
        taught = _replay_with_progress(database)
        written = write_lab_report(database, out, taught)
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


def _replay_with_progress(database: StudyDatabase) -> list[TaughtCondition]:
    from rich.console import Console
    from rich.progress import Progress

    from svfb.lab.outcomes import taught_conditions

    console = Console(stderr=True)
    with Progress(console=console, transient=True, disable=not console.is_terminal) as progress:
        task = progress.add_task("replaying sessions", total=None)

        def advance(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        return taught_conditions(database, advance)
