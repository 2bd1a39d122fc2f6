"""The study database: participants, consent, questionnaire answers and their console sessions, in one SQLite file.

The lab's tables (``lab_*``) sit beside the teaching console's event store
(:mod:`svfb.teach.store`) in the same file: each condition a participant teaches is a
console session, referenced by its id. Every write is one transaction, committed
(WAL journal, ``synchronous=FULL``) before the call returns. Withdrawal is the one
deletion: it removes a participant's rows from the lab's tables and the console's.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import re
import secrets
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from svfb.errors import SessionError, StoreError
from svfb.lab.design import assignment_arms, least_filled, lowest_least_filled
from svfb.lab.protocol import Condition, Protocol, parse_protocol
from svfb.teach.replay import SessionSettings
from svfb.teach.store import EventStore

APPLICATION = "svfb-lab"
SCHEMA_VERSION = 1
CONSOLE_SCHEMA_VERSION = 1  # the console tables' layout that withdrawal deletes from

# A participant's states, in the order a participant goes through them.
ENROLLED = "enrolled"
CONSENTED = "consented"
DECLINED = "declined"
TEACHING = "teaching"
COMPLETED = "completed"

PARTICIPANT_ID = re.compile(r"[A-Za-z0-9_-]{1,64}")

_SCHEMA = """
CREATE TABLE lab_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE lab_participants (
    id TEXT PRIMARY KEY,
    serial INTEGER NOT NULL UNIQUE,
    token_hash TEXT NOT NULL,
    created REAL NOT NULL,
    arm INTEGER NOT NULL,
    conditions TEXT NOT NULL,
    presentation_order INTEGER NOT NULL,
    state TEXT NOT NULL,
    position INTEGER NOT NULL DEFAULT 0,
    completion_code TEXT
);
CREATE TABLE lab_consents (
    participant TEXT NOT NULL REFERENCES lab_participants(id),
    time REAL NOT NULL,
    agreed INTEGER NOT NULL,
    text_sha256 TEXT NOT NULL
);
CREATE TABLE lab_condition_sessions (
    participant TEXT NOT NULL REFERENCES lab_participants(id),
    position INTEGER NOT NULL,
    condition TEXT NOT NULL,
    session INTEGER NOT NULL UNIQUE REFERENCES sessions(id),
    started REAL NOT NULL,
    finished REAL,
    PRIMARY KEY (participant, position)
);
CREATE TABLE lab_answers (
    participant TEXT NOT NULL REFERENCES lab_participants(id),
    questionnaire TEXT NOT NULL,
    condition TEXT NOT NULL,
    item TEXT NOT NULL,
    value INTEGER NOT NULL,
    time REAL NOT NULL,
    PRIMARY KEY (participant, questionnaire, condition, item)
);
"""

AT_END = ""  # the ``condition`` of answers to the questionnaires at the end


class ParticipantError(SessionError):
    """A participant command that does not fit: an unknown id, a step out of order."""


@dataclass(frozen=True)
class Enrollment:
    """A new participant: the token is shown once and only its hash is stored."""

    participant: str
    token: str
    conditions: tuple[str, ...]
    presentation_order: int


@dataclass(frozen=True)
class Participant:
    id: str
    serial: int
    created: float
    arm: int
    conditions: tuple[str, ...]
    presentation_order: int
    state: str
    position: int
    completion_code: str | None


@dataclass(frozen=True)
class ConditionSession:
    participant: str
    position: int
    condition: str
    session: int
    started: float
    finished: float | None


@dataclass(frozen=True)
class Answer:
    participant: str
    questionnaire: str
    condition: str  # AT_END for the questionnaires at the end
    item: str
    value: int
    time: float


@dataclass(frozen=True)
class Withdrawal:
    """What a withdrawal deleted, table by table."""

    participant: str
    rows: dict[str, int]
    sessions: tuple[int, ...]
    log_cleared: bool  # False while another connection kept old pages in the write-ahead log

    def describe(self) -> str:
        parts = ", ".join(f"{n} {table}" for table, n in self.rows.items())
        ids = ", ".join(str(s) for s in self.sessions) or "none"
        text = f"withdrew {self.participant}: deleted {parts} (console sessions: {ids})"
        if not self.log_cleared:
            text += "; old copies stay in the write-ahead log until the server stops"
        return text


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


class StudyDatabase:
    """One study's SQLite file.

    Args:
        path: the database file.
        protocol: the study's protocol; needed to create the study, checked against the
            stored one otherwise. ``None`` opens an existing study with its stored protocol.
    """

    def __init__(self, path: str | Path, protocol: Protocol | None = None) -> None:
        self.path = Path(path)
        if protocol is None and not (self.path.is_file() and self.path.stat().st_size > 0):
            raise StoreError(f"{self.path}: no such study database")
        new_file = not self.path.exists()
        self.store = EventStore(self.path)
        # Re-entrant: a write re-reads the participant inside its own transaction.
        self._lock = threading.RLock()
        try:
            self._db = sqlite3.connect(
                self.path, check_same_thread=False, isolation_level=None, timeout=10.0
            )
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA foreign_keys=ON")
            # Withdrawn data are overwritten, not just unlinked from the file's pages.
            self._db.execute("PRAGMA secure_delete=ON")
            tables = {
                r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
            if "lab_meta" in tables:
                self.protocol = self._stored_protocol(protocol)
            elif protocol is None:
                raise StoreError(f"{self.path} is a teaching store without a study in it")
            else:
                self._create(protocol)
                self.protocol = protocol
        except sqlite3.DatabaseError as error:
            self._abandon(new_file)
            raise StoreError(f"{self.path} is damaged or unusable ({error})") from None
        except StoreError:
            self._abandon(new_file)
            raise

    def _abandon(self, new_file: bool) -> None:
        """Close after a failed open; a file this call created is removed, not left half made."""
        self.close()
        if new_file:
            for suffix in ("", "-wal", "-shm"):
                Path(f"{self.path}{suffix}").unlink(missing_ok=True)

    def _create(self, protocol: Protocol) -> None:
        meta = {
            "application": APPLICATION,
            "schema_version": str(SCHEMA_VERSION),
            "protocol": protocol.text,
            "protocol_sha256": protocol.sha256,
            # Where its relative module: task paths start, for every later reading of it.
            "protocol_folder": protocol.folder or "",
            "created": repr(time.time()),
            "enrolled": "0",
        }
        with self._transaction():
            for statement in _SCHEMA.strip().split(";"):
                if statement.strip():
                    self._db.execute(statement)
            self._db.executemany("INSERT INTO lab_meta VALUES (?, ?)", meta.items())

    def _stored_protocol(self, given: Protocol | None) -> Protocol:
        meta = dict(self._db.execute("SELECT key, value FROM lab_meta").fetchall())
        if meta.get("application") != APPLICATION:
            raise StoreError(f"{self.path} is not a svfb study database")
        if meta.get("schema_version") != str(SCHEMA_VERSION):
            raise StoreError(
                f"{self.path} has study schema {meta.get('schema_version')}; this svfb reads {SCHEMA_VERSION}"
            )
        console = dict(self._db.execute("SELECT key, value FROM meta").fetchall())
        if console.get("schema_version") != str(CONSOLE_SCHEMA_VERSION):
            raise StoreError(
                f"{self.path} has console schema {console.get('schema_version')}; this svfb lab reads {CONSOLE_SCHEMA_VERSION}"
            )
        if given is not None and given.sha256 != meta["protocol_sha256"]:
            raise StoreError(
                f"{self.path} holds a study run with another protocol; use a new database for a changed protocol"
            )
        if given is not None:
            return given
        return parse_protocol(meta["protocol"], f"{self.path}", meta.get("protocol_folder") or None)

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    @contextmanager
    def _writing(self) -> Iterator[None]:
        with self._lock:
            try:
                with self._transaction():
                    yield
            except sqlite3.Error as error:
                raise StoreError(f"could not write to {self.path}: {error}") from None

    def close(self) -> None:
        if hasattr(self, "_db"):
            self._db.close()
        self.store.close()

    # --- participants ----------------------------------------------------------------

    def enroll(self, participant: str | None = None) -> Enrollment:
        """A new participant with an assigned order (or group), and their secret token.

        Args:
            participant: a pseudonymous id taken from the study link; one is made if ``None``.
        """
        if participant is not None and not PARTICIPANT_ID.fullmatch(participant):
            raise ParticipantError(
                "a participant id is 1-64 letters, digits, '-' or '_'"
                + (f", got {participant[:70]!r}" if isinstance(participant, str) else "")
            )
        token = secrets.token_urlsafe(24)
        conditions = [c.id for c in self.protocol.conditions]
        with self._writing():
            if participant is None:
                participant = "p-" + secrets.token_hex(5)
            exists = self._db.execute(
                "SELECT 1 FROM lab_participants WHERE id = ?", (participant,)
            ).fetchone()
            if exists:
                raise ParticipantError(f"participant {participant} is already enrolled")
            draw = int(
                self._db.execute("SELECT value FROM lab_meta WHERE key = 'enrolled'").fetchone()[0]
            )
            arms = self.arms()
            counts = [0] * len(arms)
            for (arm,) in self._db.execute("SELECT arm FROM lab_participants"):
                counts[arm] += 1
            if self.protocol.design == "within":
                arm = lowest_least_filled(counts)
            else:
                arm = least_filled(counts, self.protocol.seed, draw)
            # Presentation orders are balanced within each arm first, then across the study.
            in_arm = [0] * self.protocol.order_count
            overall = [0] * self.protocol.order_count
            for other_arm, other_order in self._db.execute(
                "SELECT arm, presentation_order FROM lab_participants"
            ):
                overall[other_order] += 1
                in_arm[other_order] += other_arm == arm
            order = min(range(len(overall)), key=lambda i: (in_arm[i], overall[i], i))
            assigned = [conditions[i] for i in arms[arm]]
            self._db.execute(
                "INSERT INTO lab_participants (id, serial, token_hash, created, arm, conditions, presentation_order, state)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    participant,
                    draw,
                    hash_token(token),
                    time.time(),
                    arm,
                    json.dumps(assigned),
                    order,
                    ENROLLED,
                ),
            )
            self._db.execute(
                "UPDATE lab_meta SET value = ? WHERE key = 'enrolled'", (str(draw + 1),)
            )
        return Enrollment(participant, token, tuple(assigned), order)

    def arms(self) -> list[list[int]]:
        """The condition orders participants are assigned to (indices into the conditions)."""
        return assignment_arms(self.protocol.design, len(self.protocol.conditions))

    def token_matches(self, participant: str, token: str) -> bool:
        """Whether ``token`` is this participant's (in constant time); False for an unknown id."""
        with self._lock:
            row = self._db.execute(
                "SELECT token_hash FROM lab_participants WHERE id = ?", (participant,)
            ).fetchone()
        expected = row[0] if row else hash_token(secrets.token_urlsafe(24))
        return hmac.compare_digest(expected, hash_token(token)) and row is not None

    def participant(self, participant: str) -> Participant:
        with self._lock:
            row = self._db.execute(
                "SELECT id, serial, created, arm, conditions, presentation_order, state, position, completion_code"
                " FROM lab_participants WHERE id = ?",
                (participant,),
            ).fetchone()
        if row is None:
            raise ParticipantError(f"no participant {participant!r} in {self.path}")
        return _participant(row)

    def participants(self) -> list[Participant]:
        with self._lock:
            rows = self._db.execute(
                "SELECT id, serial, created, arm, conditions, presentation_order, state, position, completion_code"
                " FROM lab_participants ORDER BY serial"
            ).fetchall()
        return [_participant(r) for r in rows]

    def record_consent(self, participant: str, agreed: bool) -> None:
        """Store the participant's answer to the consent text, with the text's fingerprint."""
        digest = hashlib.sha256(self.protocol.consent.encode()).hexdigest()
        with self._writing():
            # Checked inside the transaction, so two tabs cannot both consent.
            if self.participant(participant).state != ENROLLED:
                raise ParticipantError(
                    f"participant {participant} has already answered the consent"
                )
            self._db.execute(
                "INSERT INTO lab_consents VALUES (?, ?, ?, ?)",
                (participant, time.time(), int(agreed), digest),
            )
            self._db.execute(
                "UPDATE lab_participants SET state = ? WHERE id = ?",
                (CONSENTED if agreed else DECLINED, participant),
            )

    # --- conditions --------------------------------------------------------------------

    def session_settings(self, participant: Participant, position: int) -> SessionSettings:
        condition = self.protocol.condition(participant.conditions[position])
        seed = int.from_bytes(
            hashlib.sha256(
                f"{self.protocol.seed}:{participant.serial}:{condition.id}".encode()
            ).digest()[:4],
            "big",
        ) % (2**31)
        return SessionSettings(
            learner=condition.learner,
            condition=condition.state_space,
            picture=condition.take_picture,
            gestures=self.protocol.gestures,
            seed=seed,
            pace=condition.pace,  # type: ignore[arg-type]
            # A sorting condition's task is its state space and picture; any other is its spec.
            task="" if condition.sorting else str(condition.task),
            task_kwargs=dict(condition.task_kwargs),
        )

    def start_condition(self, participant: str, position: int) -> ConditionSession:
        """The console session of the participant's ``position``-th condition, created if new.

        The session's settings name the participant and position, so a session created
        just before a crash is found and adopted, never duplicated, when asked again.
        """
        current = self.participant(participant)
        if current.state not in (CONSENTED, TEACHING):
            raise ParticipantError(
                f"participant {participant} is {current.state}; conditions follow consent"
            )
        if not 0 <= position < len(current.conditions) or position > current.position:
            raise ParticipantError(
                f"participant {participant} is at condition {current.position + 1} of {len(current.conditions)}, not {position + 1}"
            )
        existing = self.condition_session(participant, position)
        if existing is not None:
            return existing
        settings = self.session_settings(current, position)
        condition_id = current.conditions[position]
        with self._lock:
            row = self._db.execute(
                "SELECT id FROM sessions WHERE json_extract(settings, '$.study_participant') = ?"
                " AND json_extract(settings, '$.study_position') = ? ORDER BY id LIMIT 1",
                (participant, position),
            ).fetchone()
        if row is not None:
            session = int(row[0])
        else:
            session = self.store.create_session(
                {
                    **settings.to_dict(),
                    "study": self.protocol.name,
                    "study_participant": participant,
                    "study_position": position,
                    "study_condition": condition_id,
                }
            )
        started = time.time()
        with self._writing():
            raced = self.condition_session(participant, position)
            if raced is not None:  # another request started it meanwhile
                return raced
            self._db.execute(
                "INSERT INTO lab_condition_sessions VALUES (?, ?, ?, ?, ?, NULL)",
                (participant, position, condition_id, session, started),
            )
            self._db.execute(
                "UPDATE lab_participants SET state = ? WHERE id = ?", (TEACHING, participant)
            )
        return ConditionSession(participant, position, condition_id, session, started, None)

    def finish_condition(self, participant: str, position: int) -> None:
        """Mark the condition taught; the participant moves on to the next one."""
        with self._writing():
            existing = self.condition_session(participant, position)
            if existing is None:
                raise ParticipantError(
                    f"participant {participant} has not started condition {position + 1}"
                )
            if existing.finished is not None:
                return
            self._db.execute(
                "UPDATE lab_condition_sessions SET finished = ? WHERE participant = ? AND position = ?",
                (time.time(), participant, position),
            )
            self._db.execute(
                "UPDATE lab_participants SET position = ? WHERE id = ?",
                (position + 1, participant),
            )

    def condition_session(self, participant: str, position: int) -> ConditionSession | None:
        with self._lock:
            row = self._db.execute(
                "SELECT participant, position, condition, session, started, finished"
                " FROM lab_condition_sessions WHERE participant = ? AND position = ?",
                (participant, position),
            ).fetchone()
        return None if row is None else ConditionSession(*row)

    def condition_sessions(self) -> list[ConditionSession]:
        with self._lock:
            rows = self._db.execute(
                "SELECT c.participant, c.position, c.condition, c.session, c.started, c.finished"
                " FROM lab_condition_sessions c JOIN lab_participants p ON p.id = c.participant"
                " ORDER BY p.serial, c.position"
            ).fetchall()
        return [ConditionSession(*r) for r in rows]

    def condition(self, session: ConditionSession) -> Condition:
        return self.protocol.condition(session.condition)

    # --- questionnaires ----------------------------------------------------------------

    def record_answers(
        self,
        participant: str,
        questionnaire: str,
        answers: dict[str, Any],
        condition: str = AT_END,
    ) -> None:
        """Store one questionnaire's answers, all items in one transaction; answers are final."""
        current = self.participant(participant)
        if questionnaire not in self.protocol.questionnaires:
            raise ParticipantError(f"this study has no questionnaire {questionnaire!r}")
        wanted = self.protocol.after_each_condition if condition != AT_END else self.protocol.at_end
        if questionnaire not in wanted:
            raise ParticipantError(
                f"questionnaire {questionnaire!r} is not asked "
                + ("at the end" if condition == AT_END else "after a condition")
            )
        if condition != AT_END and condition not in current.conditions:
            raise ParticipantError(f"participant {participant} does not teach {condition!r}")
        checked = self.protocol.questionnaires[questionnaire].check(answers)
        now = time.time()
        with self._writing():
            done = self._db.execute(
                "SELECT 1 FROM lab_answers WHERE participant = ? AND questionnaire = ? AND condition = ?",
                (participant, questionnaire, condition),
            ).fetchone()
            if done:
                raise ParticipantError(
                    f"participant {participant} has already answered {questionnaire}"
                    + (f" for {condition}" if condition else "")
                )
            self._db.executemany(
                "INSERT INTO lab_answers VALUES (?, ?, ?, ?, ?, ?)",
                [
                    (participant, questionnaire, condition, item, value, now)
                    for item, value in checked.items()
                ],
            )

    def answered(self, participant: str) -> set[tuple[str, str]]:
        """The (questionnaire, condition) pairs ``participant`` has answered."""
        with self._lock:
            rows = self._db.execute(
                "SELECT DISTINCT questionnaire, condition FROM lab_answers WHERE participant = ?",
                (participant,),
            ).fetchall()
        return {(q, c) for q, c in rows}

    def answers(self) -> list[Answer]:
        with self._lock:
            rows = self._db.execute(
                "SELECT a.participant, a.questionnaire, a.condition, a.item, a.value, a.time"
                " FROM lab_answers a JOIN lab_participants p ON p.id = a.participant"
                " ORDER BY p.serial, a.time, a.questionnaire, a.condition, a.item"
            ).fetchall()
        return [Answer(*r) for r in rows]

    def complete(self, participant: str) -> str:
        """Finish the participant's study; returns their completion code (the same code if asked again)."""
        code = secrets.token_hex(4).upper()
        with self._writing():
            current = self.participant(participant)
            if current.completion_code is not None:
                return current.completion_code
            if current.position < len(current.conditions):
                raise ParticipantError(
                    f"participant {participant} has taught {current.position} of {len(current.conditions)} conditions"
                )
            self._db.execute(
                "UPDATE lab_participants SET state = ?, completion_code = ? WHERE id = ?",
                (COMPLETED, code, participant),
            )
        return code

    # --- withdrawal ------------------------------------------------------------------

    def withdraw(self, participant: str) -> Withdrawal:
        """Delete everything of ``participant``, lab rows and console sessions, in one transaction."""
        rows: dict[str, int] = {}
        with self._writing():
            known = self._db.execute(
                "SELECT 1 FROM lab_participants WHERE id = ?", (participant,)
            ).fetchone()
            if not known:
                raise ParticipantError(f"no participant {participant!r} in {self.path}")
            sessions = sorted(
                {
                    int(r[0])
                    for r in self._db.execute(
                        "SELECT session FROM lab_condition_sessions WHERE participant = ?"
                        " UNION SELECT id FROM sessions"
                        " WHERE json_extract(settings, '$.study_participant') = ?",
                        (participant, participant),
                    )
                }
            )
            marks = ",".join("?" * len(sessions))
            for table, statement, values in (
                (
                    "condition references",
                    "DELETE FROM lab_condition_sessions WHERE participant = ?",
                    (participant,),
                ),
                ("console events", f"DELETE FROM events WHERE session IN ({marks})", sessions),
                ("console sessions", f"DELETE FROM sessions WHERE id IN ({marks})", sessions),
                (
                    "questionnaire answers",
                    "DELETE FROM lab_answers WHERE participant = ?",
                    (participant,),
                ),
                (
                    "consent records",
                    "DELETE FROM lab_consents WHERE participant = ?",
                    (participant,),
                ),
                ("participant rows", "DELETE FROM lab_participants WHERE id = ?", (participant,)),
            ):
                rows[table] = self._db.execute(statement, tuple(values)).rowcount
        # Old copies of the deleted pages may sit in the write-ahead log until a checkpoint.
        with self._lock:
            busy = self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()[0]
        return Withdrawal(participant, rows, tuple(sessions), log_cleared=not busy)


def _participant(row: tuple) -> Participant:
    pid, serial, created, arm, conditions, order, state, position, code = row
    return Participant(
        pid, serial, created, arm, tuple(json.loads(conditions)), order, state, position, code
    )
