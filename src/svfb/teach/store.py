"""The teaching console's event store: every event of every session, in SQLite, as it happens.

Each event is one row written in its own transaction (WAL journal, ``synchronous=FULL``),
so once :meth:`EventStore.append` returns, the event survives a killed process. The page
is told an event happened only after that. Nothing is ever updated; the one deletion is a
study participant's withdrawal (:meth:`EventStore.delete_sessions`). A session's learner
is rebuilt by replaying its events (:mod:`svfb.teach.replay`).
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import time
from collections.abc import Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from svfb.errors import StoreError

APPLICATION = "svfb-teach"
SCHEMA_VERSION = 1

# Event kinds, in the order a session produces them.
SETTINGS = "settings"  # the session's settings, its first event
OPEN = "open"  # a server opened the session (first start or resume)
PACE = "pace"  # the step rhythm changed
OBJECT = "object"  # the teacher put an object on z2: a trial starts
ACT = "act"  # the robot perceived, recalled a signal and acted (guidance given, if any)
FEEDBACK = "feedback"  # the teacher's feedback on the last action: +1, -1 or 0 for none
UNDO = "undo"  # the teacher took back the latest signal ({"undoes": its seq}); nothing is deleted
CLOSE = "close"  # the teacher ended the session
EVENT_KINDS = (SETTINGS, OPEN, PACE, OBJECT, ACT, FEEDBACK, UNDO, CLOSE)
"""Every session's event kinds. A signal mode adds its own (a drawn stroke's ``stroke``,
:mod:`svfb.teach.modes`); the session checks each kind it writes, the store keeps any."""

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    created REAL NOT NULL,
    settings TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    session INTEGER NOT NULL REFERENCES sessions(id),
    seq INTEGER NOT NULL,
    time REAL NOT NULL,
    kind TEXT NOT NULL,
    payload TEXT NOT NULL,
    UNIQUE (session, seq)
);
"""


def connect(path: str | os.PathLike[str], timeout: float = 5.0) -> sqlite3.Connection:
    """An SQLite connection as every svfb store uses it: WAL journal, ``synchronous=FULL``,
    foreign keys, transactions begun explicitly, usable from the server's threads."""
    connection = sqlite3.connect(
        path, check_same_thread=False, isolation_level=None, timeout=timeout
    )
    connection.execute("PRAGMA journal_mode=WAL")
    connection.execute("PRAGMA synchronous=FULL")
    connection.execute("PRAGMA foreign_keys=ON")
    return connection


@dataclass(frozen=True)
class Event:
    """One stored event."""

    session: int
    seq: int  # 0, 1, 2, ... within its session
    time: float  # seconds since the epoch
    kind: str
    payload: dict[str, Any]


@dataclass(frozen=True)
class SessionSummary:
    """A session as ``svfb sessions`` lists it."""

    id: int
    created: float
    settings: dict[str, Any]
    events: int
    steps: int
    trials: int
    last_time: float


class EventStore:
    """An SQLite file of teaching sessions.

    Args:
        path: the database file; created if missing. A file that is not an SQLite
            database, or an SQLite database of something else, raises :class:`StoreError`.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a directory, not a database file")
        existed = self.path.exists() and self.path.stat().st_size > 0
        try:
            # Calls come from the server's event loop and, under test clients, from
            # their worker thread; the lock serialises them.
            self._db = connect(self.path)
            tables = {
                r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
        except sqlite3.DatabaseError as error:
            raise StoreError(f"{self.path} is not a usable SQLite database ({error})") from None
        if existed and tables and "meta" not in tables:
            self._db.close()
            raise StoreError(
                f"{self.path} is an SQLite database of something else, not a svfb teaching store"
            )
        try:
            if "meta" in tables:
                self._check_meta()
                # Damage inside the data pages shows only when they are read: look now,
                # so every command that opens the store says so in one line.
                (verdict,) = self._db.execute("PRAGMA quick_check").fetchone()
                if verdict != "ok":
                    raise sqlite3.DatabaseError(verdict)
            else:
                # One script, one transaction: a store is created whole or not at all.
                self._db.executescript(
                    "BEGIN IMMEDIATE;"
                    + _SCHEMA
                    + f"INSERT INTO meta VALUES ('application', '{APPLICATION}');"
                    + f"INSERT INTO meta VALUES ('schema_version', '{SCHEMA_VERSION}');"
                    + "COMMIT;"
                )
        except sqlite3.DatabaseError as error:
            self._db.close()
            raise StoreError(f"{self.path} is damaged ({error})") from None

    def _check_meta(self) -> None:
        meta = dict(self._db.execute("SELECT key, value FROM meta").fetchall())
        if meta.get("application") != APPLICATION:
            self._db.close()
            raise StoreError(
                f"{self.path} is an SQLite database of something else, not a svfb teaching store"
            )
        if meta.get("schema_version") != str(SCHEMA_VERSION):
            self._db.close()
            raise StoreError(
                f"{self.path} has store schema {meta.get('schema_version')}; this svfb reads {SCHEMA_VERSION}"
            )

    def _transaction(self) -> AbstractContextManager[None]:
        store = self

        class _Transaction:
            def __enter__(self_inner) -> None:
                store._db.execute("BEGIN IMMEDIATE")

            def __exit__(
                self_inner,
                kind: type[BaseException] | None,
                value: BaseException | None,
                traceback: TracebackType | None,
            ) -> Literal[False]:
                if kind is None:
                    store._db.execute("COMMIT")
                else:
                    store._db.execute("ROLLBACK")
                return False

        return _Transaction()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    # --- writing ---------------------------------------------------------------------

    def create_session(self, settings: dict[str, Any]) -> int:
        """A new session whose first event records ``settings``; returns its id."""
        now = time.time()
        text = json.dumps(settings, sort_keys=True)
        with self._lock:
            try:
                with self._transaction():
                    cursor = self._db.execute(
                        "INSERT INTO sessions (created, settings) VALUES (?, ?)", (now, text)
                    )
                    session = int(cursor.lastrowid or 0)
                    self._db.execute(
                        "INSERT INTO events (session, seq, time, kind, payload) VALUES (?, 0, ?, ?, ?)",
                        (session, now, SETTINGS, text),
                    )
            except sqlite3.Error as error:
                raise StoreError(f"could not write to {self.path}: {error}") from None
        return session

    def append(self, session: int, kind: str, payload: dict[str, Any]) -> Event:
        """Store one event and commit it; returns it once it is durable."""
        if not (kind.isidentifier() and kind.islower()):
            raise ValueError(f"an event kind is a lower-case word, got {kind!r}")
        now = time.time()
        text = json.dumps(payload, sort_keys=True)
        with self._lock:
            try:
                with self._transaction():
                    row = self._db.execute(
                        "SELECT MAX(seq) FROM events WHERE session = ?", (session,)
                    ).fetchone()
                    if row[0] is None:
                        raise StoreError(f"session {session} does not exist")
                    seq = int(row[0]) + 1
                    self._db.execute(
                        "INSERT INTO events (session, seq, time, kind, payload) VALUES (?, ?, ?, ?, ?)",
                        (session, seq, now, kind, text),
                    )
            except sqlite3.Error as error:
                raise StoreError(f"could not write to {self.path}: {error}") from None
        return Event(session, seq, now, kind, payload)

    def delete_sessions(
        self, sessions: Sequence[int], within: sqlite3.Connection | None = None
    ) -> tuple[int, int]:
        """Delete whole sessions, events and all: the one deletion, for a study's withdrawal.

        With ``within`` (another connection to this file, in an open transaction) the
        rows go in that transaction, so the caller's other deletions and these commit
        together; otherwise in one transaction of this store's own. Returns the numbers
        of events and sessions deleted.
        """
        marks = ",".join("?" * len(sessions))
        ids = tuple(int(s) for s in sessions)

        def delete(connection: sqlite3.Connection) -> tuple[int, int]:
            events = connection.execute(f"DELETE FROM events WHERE session IN ({marks})", ids)
            removed = connection.execute(f"DELETE FROM sessions WHERE id IN ({marks})", ids)
            return events.rowcount, removed.rowcount

        if within is not None:
            return delete(within)
        with self._lock:
            try:
                with self._transaction():
                    return delete(self._db)
            except sqlite3.Error as error:
                raise StoreError(f"could not write to {self.path}: {error}") from None

    def sessions_with_setting(
        self, key: str, value: Any, within: sqlite3.Connection | None = None
    ) -> list[int]:
        """The ids of the sessions whose settings hold ``key`` = ``value``, oldest first."""
        sql = "SELECT id FROM sessions WHERE json_extract(settings, ?) = ? ORDER BY id"
        arguments = (f"$.{key}", value)
        if within is not None:
            return [int(r[0]) for r in within.execute(sql, arguments)]
        return [int(r[0]) for r in self._read(sql, arguments)]

    # --- reading ---------------------------------------------------------------------

    def _read(self, sql: str, arguments: tuple = ()) -> list[tuple]:
        """Rows of one query; a file damaged inside its pages is a :class:`StoreError`."""
        with self._lock:
            try:
                return self._db.execute(sql, arguments).fetchall()
            except sqlite3.DatabaseError as error:
                raise StoreError(f"{self.path} is damaged ({error})") from None

    def events(self, session: int) -> list[Event]:
        """Every event of ``session`` in order."""
        rows = self._read(
            "SELECT seq, time, kind, payload FROM events WHERE session = ? ORDER BY seq",
            (session,),
        )
        if not rows:
            raise StoreError(f"no session {session} in {self.path}")
        return [Event(session, seq, t, kind, json.loads(payload)) for seq, t, kind, payload in rows]

    def settings(self, session: int) -> dict[str, Any]:
        rows = self._read("SELECT settings FROM sessions WHERE id = ?", (session,))
        row = rows[0] if rows else None
        if row is None:
            raise StoreError(f"no session {session} in {self.path}")
        return json.loads(row[0])

    def sessions(self) -> list[SessionSummary]:
        """Every session, oldest first."""
        rows = self._read(
            """
            SELECT s.id, s.created, s.settings, COUNT(e.id),
                   SUM(e.kind = 'feedback') - SUM(e.kind = 'undo' AND e.payload LIKE '%"feedback"%'),
                   SUM(e.kind = 'object'), MAX(e.time)
            FROM sessions s LEFT JOIN events e ON e.session = s.id
            GROUP BY s.id ORDER BY s.id
            """
        )
        return [
            SessionSummary(
                int(i),
                float(c),
                json.loads(s),
                int(n),
                int(steps or 0),
                int(trials or 0),
                float(last or c),
            )
            for i, c, s, n, steps, trials, last in rows
        ]

    def latest_session(self) -> int | None:
        (row,) = self._read("SELECT MAX(id) FROM sessions")
        return None if row[0] is None else int(row[0])
