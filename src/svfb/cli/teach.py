"""``svfb teach``: serve the teaching console for a new or resumed session."""

from __future__ import annotations

import secrets
import socket
import sys
import webbrowser
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal, Protocol

import tyro

from svfb.cli import CommandError
from svfb.cli.args import parse
from svfb.cli.database_lock import hold
from svfb.cli.listening import listen
from svfb.teach.modes import MODES

if TYPE_CHECKING:
    from svfb.teach.audience import Audience
    from svfb.teach.live import LiveSession
    from svfb.teach.settings import SessionSettings
    from svfb.teach.store import EventStore

    SignalName = str
else:
    SignalName = Literal[tuple(MODES)]  # the registry's names are the flag's choices

SIGNALS_HELP = "How the teacher gives guidance. " + "; ".join(
    f"{name}: {mode.summary}" for name, mode in MODES.items()
)

DEFAULT_SIGNALS: str = next(iter(MODES))  # the first registered mode, the palette


@dataclass(frozen=True)
class TeachFlags:
    """Flags of ``svfb teach``."""

    learner: str = "svfb"
    """The learner to teach: svfb learns from feedback and unlabeled guidance, fb from feedback only; any learner a person can teach (tamer, advise, coach) works too."""
    task: str | None = None
    """The task to teach, as for svfb run: sorting:VARIANT (small, large, small-picture, large-picture), gymnasium:ENV_ID (e.g. gymnasium:FrozenLake-v1), python:MODULE:FUNCTION or module:PATH.py:NAME; default the sorting task that --condition and --picture describe."""
    task_kwargs: tuple[str, ...] = ()
    """The task's keyword arguments as NAME=VALUE, e.g. is_slippery=false (true/false, none, numbers or text)."""
    condition: Literal["small", "large"] = "large"
    """Sorting task (without --task): small: the robot perceives only the object's type; large: type, colour and size."""
    picture: bool = True
    """Sorting task (without --task): trials start with the object unseen; the robot has a TakePicture action (the paper's robot)."""
    port: int = 8765
    """Port to serve on (0 picks a free one)."""
    host: str = "127.0.0.1"
    """Address to bind; the default keeps the console on this machine. Any other address needs an access token (one is generated and printed in the link unless --token gives it)."""
    token: str | None = None
    """Access token every request must carry (the printed link carries it); required beyond loopback, optional on it."""
    db: Path = Path("teaching.db")
    """SQLite file that stores every session's events."""
    open: bool = False
    """Open the console in the default browser."""
    gestures: int = 12
    """How many gesture symbols the palette offers (1 to 24)."""
    seed: int | None = None
    """Seed of the learner's tie-breaking (drawn at random and stored if not given)."""
    pace: Literal["timed", "teacher"] = "timed"
    """timed: the robot waits a short window for each signal; teacher: it waits for the teacher every step."""
    guidance_window: float = 4.0
    """Seconds the robot waits for guidance before it acts (timed pace)."""
    feedback_window: float = 4.0
    """Seconds the robot waits for feedback after it acts (timed pace)."""
    resume: Literal["ask", "yes", "no"] = "ask"
    """Continue the database's latest session: ask (on a terminal; otherwise resume), yes, or no (start a new one)."""
    session: int | None = None
    """Resume this session instead of the latest."""
    signals: Annotated[SignalName, tyro.conf.arg(help=SIGNALS_HELP)] = DEFAULT_SIGNALS
    grounding: Literal["feedback", "clustering"] = "feedback"
    """How a mode's raw signals (drawn strokes) become gestures: feedback lets the feedback re-ground misread ones; clustering joins the nearest known gesture or starts a new one."""
    participant: bool = False
    """Serve the participant's page, as a study shows it: the table, the robot's action, the signals, feedback, undo and progress, without the learner's name, its Teaching Model, the chart, state numbers, the pace or Table I (the server does not send them)."""
    transparency: Literal["none", "robot-screen"] = "none"
    """With --participant: what of the robot the page shows. none: nothing of its insides; robot-screen: the paper's robot screen (the state it perceives, the guidance signal it recalls, its action, the reward it perceived)."""
    instructions: str = ""
    """With --participant: instructions shown in the page's guide, as a study's condition shows its own."""


def _audience(flags: TeachFlags) -> Audience:
    """Whom the page serves: the researcher, or (--participant) a study's participant."""
    from svfb.teach.audience import Audience

    if not flags.participant:
        if flags.transparency != "none" or flags.instructions:
            raise CommandError("--transparency and --instructions apply only with --participant")
        return Audience()
    return Audience(True, flags.transparency, flags.instructions.strip())


def main(argv: list[str]) -> int:
    flags = parse(
        TeachFlags,
        argv,
        prog="svfb teach",
        description="Open the teaching console: teach the robot in a browser.",
    )
    # The web stack is imported only here, so the rest of svfb stays free of it.
    import uvicorn

    from svfb.teach import modes
    from svfb.teach.access import AccessPolicy, is_loopback, new_token
    from svfb.teach.replay import ReplayError
    from svfb.teach.server import MAX_MESSAGE_CHARS, create_app
    from svfb.teach.store import EventStore, StoreError

    # Everything a flag can get wrong is refused before any file is created.
    settings = _settings(flags)
    if flags.session is not None and flags.resume == "no":
        raise CommandError(
            "--session names a session to resume; it cannot be combined with --resume no"
        )
    audience = _audience(flags)
    if flags.token is not None and len(flags.token) < 16:
        raise CommandError("--token must be at least 16 characters")
    token = flags.token
    if token is None and not is_loopback(flags.host):
        token = new_token()
    policy = AccessPolicy.for_binding(flags.host, token)
    listener = listen(flags.host, flags.port)
    created = [p for p in (flags.db,) if not p.exists()]
    try:
        # One server per database: a second would interleave two sessions' commands.
        lock = hold(
            flags.db, f"another svfb teach is already serving {flags.db}; open its address instead"
        )
    except CommandError:
        listener.close()
        raise
    store = None
    try:
        try:
            store = EventStore(flags.db)
            live = _open_session(store, flags, settings, modes)
        except (StoreError, ReplayError) as error:
            raise CommandError(str(error)) from None
        host, port = listener.getsockname()[:2]
        if host in ("0.0.0.0", "::"):
            # Every interface: this machine reaches it on loopback, others by its name.
            print(
                f"svfb teach: from other machines: http://{socket.gethostname()}:{port}/?token={token}",
                flush=True,
            )
            host = "127.0.0.1" if host == "0.0.0.0" else "::1"
        shown = f"[{host}]" if ":" in host else host
        address = f"http://{shown}:{port}/" + (f"?token={token}" if token else "")
        if not is_loopback(flags.host):
            print(
                f"svfb teach: serving beyond this machine ({flags.host}); only the link with its token gets in",
                flush=True,
            )
        print(
            f"svfb teach: console at {address}  (Ctrl+C stops; every event is already saved in {flags.db})",
            flush=True,
        )
        if flags.open:
            webbrowser.open(address)
        server = uvicorn.Server(
            uvicorn.Config(
                create_app(live, policy, audience),
                log_level="warning",
                lifespan="off",
                # A frame beyond the message limit is refused by uvicorn before it is read whole.
                ws_max_size=MAX_MESSAGE_CHARS,
            )
        )
        server.run(sockets=[listener])
    except BaseException:
        # A refusal leaves nothing behind that was not there before.
        if store is not None:
            store.close()
            store = None
        lock.release()
        if not _has_sessions(flags.db):
            for path in created:
                for leftover in (path, Path(f"{path}-wal"), Path(f"{path}-shm")):
                    leftover.unlink(missing_ok=True)
        raise
    finally:
        if store is not None:
            store.close()
        listener.close()
        lock.release()
    return 0


def _settings(flags: TeachFlags) -> SessionSettings:
    """The new session's settings from the flags, checked (one line for what is wrong)."""
    from svfb.errors import ConfigError
    from svfb.tasks.specs import absolute_spec, parse_task_kwargs
    from svfb.teach.modes import mode_named
    from svfb.teach.settings import SessionSettings

    if flags.task is None and flags.task_kwargs:
        raise CommandError(
            "--task-kwargs needs --task (the sorting task's flags are --condition, --picture)"
        )
    try:
        mode = mode_named(flags.signals)
        settings = SessionSettings(
            task=absolute_spec(flags.task) if flags.task else "",
            task_kwargs=parse_task_kwargs(flags.task_kwargs),
            learner=flags.learner,
            condition=flags.condition,
            picture=flags.picture,
            seed=secrets.randbelow(2**31) if flags.seed is None else flags.seed,
            pace=flags.pace,
            guidance_window=flags.guidance_window,
            feedback_window=flags.feedback_window,
            signals=mode.name,
            grounding=flags.grounding,
            gestures=flags.gestures if mode.gestures is None else mode.gestures,
        )
        # The task's pictures are drawn for a new session only (LiveSession.start): a
        # resumed one is never refused for a picture, which falls back to names instead.
        settings.validate(pictures=False)
    except ConfigError as error:
        raise CommandError(str(error)) from None
    return settings


class _Sessions(Protocol):
    """What starts and resumes sessions: :mod:`svfb.teach.modes`."""

    def start(self, store: EventStore, settings: SessionSettings) -> LiveSession: ...

    def resume(self, store: EventStore, session: int) -> LiveSession: ...


def _open_session(
    store: EventStore, flags: TeachFlags, settings: SessionSettings, session_type: _Sessions
) -> LiveSession:
    """Resume the session the flags name (or the latest, unless it ended), or start one."""
    session = flags.session if flags.session is not None else store.latest_session()
    if session is not None and _resumes(store, flags, session):
        live = session_type.resume(store, session)
        print(
            f"svfb teach: resuming session {live.session} ({len(live.steps)} steps so far; "
            f"its stored settings: {_describe(live.settings)})",
            flush=True,
        )
        return live
    live = session_type.start(store, settings)
    print(f"svfb teach: new session {live.session} ({_describe(settings)})", flush=True)
    return live


def _resumes(store: EventStore, flags: TeachFlags, session: int) -> bool:
    """Whether to resume ``session`` rather than start a new one."""
    if flags.resume == "no":
        return False
    if flags.session is None and _ended(store, session):
        print(f"svfb teach: session {session} has ended; starting a new one", flush=True)
        return False
    if flags.resume == "ask" and flags.session is None and sys.stdin.isatty():
        return _ask_to_resume(store, session)
    return True


def _ended(store: EventStore, session: int) -> bool:
    from svfb.teach.store import CLOSE

    return any(e.kind == CLOSE for e in store.events(session))


def _has_sessions(db: Path) -> bool:
    """Whether ``db`` holds a session (so a refusal must not remove it)."""
    import sqlite3

    if not db.exists() or db.stat().st_size == 0:
        return False
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as raw:
            return raw.execute("SELECT COUNT(*) FROM sessions").fetchone()[0] > 0
    except sqlite3.Error:
        return True  # not ours to judge, and never ours to delete


def _describe(settings: SessionSettings) -> str:
    return settings.describe()


def _ask_to_resume(store: EventStore, session: int) -> bool:
    summary = next(s for s in store.sessions() if s.id == session)
    answer = input(
        f"Resume session {session} ({summary.steps} steps, learner {summary.settings.get('learner')})? [Y/n] "
    )
    return answer.strip().lower() not in ("n", "no")
