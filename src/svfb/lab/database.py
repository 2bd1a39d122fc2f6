"""The study database: participants, consent, questionnaire answers and their console sessions, in one SQLite file.

The lab's tables (``lab_*``) sit beside the teaching console's event store
(:mod:`svfb.teach.store`) in the same file: each condition a participant teaches is a
console session, referenced by its id. Every write is one transaction, committed
(WAL journal, ``synchronous=FULL``) before the call returns. Withdrawal is the one
deletion: it removes a participant's rows from the lab's tables and, through the
store, the console's.

The protocol is enforced here, where every write passes: nothing is stored for a
participant who has not consented, who declined, timed out or completed; a condition
starts only once the previous one's questionnaires are answered; answers are taken only
for the questionnaire due now. A refusal is a :class:`ParticipantError` and stores nothing.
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
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from svfb.errors import SessionError, StoreError
from svfb.lab.design import assignment_arms, least_filled, lowest_least_filled
from svfb.lab.protocol import CONSOLE_SIGNALS, Condition, Protocol, parse_protocol
from svfb.teach.settings import SessionSettings
from svfb.teach.store import EventStore, connect

APPLICATION = "svfb-lab"
SCHEMA_VERSION = 2
CONSOLE_SCHEMA_VERSION = 1  # the console tables' layout that withdrawal deletes from

# A participant's states, in the order a participant goes through them.
ENROLLED = "enrolled"
CONSENTED = "consented"
DECLINED = "declined"
TEACHING = "teaching"
COMPLETED = "completed"
TIMED_OUT = "timed-out"  # not completed within the protocol's abandon_after
# States that hold their Latin-square row (or group): a decline or a timeout frees it.
HOLDS_ROW = (ENROLLED, CONSENTED, TEACHING, COMPLETED)
PRACTICE = -1  # the practice round's position among a participant's condition sessions
AT_START = "@start"  # the ``condition`` of forms answered before the first condition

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
    completion_code TEXT,
    platform_id TEXT,
    platform_study TEXT,
    platform_session TEXT,
    finished REAL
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
CREATE TABLE lab_responses (
    participant TEXT NOT NULL REFERENCES lab_participants(id),
    form TEXT NOT NULL,
    condition TEXT NOT NULL,
    item TEXT NOT NULL,
    value TEXT NOT NULL,
    time REAL NOT NULL,
    PRIMARY KEY (participant, form, condition, item)
);
CREATE TABLE lab_forms_done (
    participant TEXT NOT NULL REFERENCES lab_participants(id),
    form TEXT NOT NULL,
    condition TEXT NOT NULL,
    time REAL NOT NULL,
    PRIMARY KEY (participant, form, condition)
);
CREATE TABLE lab_withdrawals (
    date TEXT NOT NULL,
    deleted TEXT NOT NULL,
    token_hash TEXT NOT NULL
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
class PlatformIds:
    """What a crowdsourcing platform's study link says of the participant (all optional)."""

    participant: str | None = None
    study: str | None = None
    session: str | None = None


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
    platform_id: str | None = None
    platform_study: str | None = None
    platform_session: str | None = None
    finished: float | None = None  # when they completed, declined or timed out


@dataclass(frozen=True)
class ConditionSession:
    participant: str
    position: int  # PRACTICE for the practice round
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
class Response:
    """One answered item of a form (text, a number or a choice, stored as text)."""

    participant: str
    form: str
    condition: str  # AT_START, AT_END or the condition it followed
    item: str
    value: str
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


_PARTICIPANT_COLUMNS = (
    "id, serial, created, arm, conditions, presentation_order, state, position,"
    " completion_code, platform_id, platform_study, platform_session, finished"
)
_REFUSED_STATES = {
    ENROLLED: "has not consented: nothing is stored before consent",
    DECLINED: "declined to take part: nothing more is stored",
    TIMED_OUT: "ran out of the study's time: nothing more is stored",
    COMPLETED: "has completed the study: nothing more is stored",
}


class StudyDatabase:
    """One study's SQLite file.

    Args:
        path: the database file.
        protocol: the study's protocol; needed to create the study, checked against the
            stored one otherwise. ``None`` opens an existing study with its stored protocol.
        clock: the time in seconds (``time.time``); the tests move it to time participants out.
    """

    def __init__(
        self,
        path: str | Path,
        protocol: Protocol | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.path = Path(path)
        self.clock = clock
        if protocol is None and not (self.path.is_file() and self.path.stat().st_size > 0):
            raise StoreError(f"{self.path}: no such study database")
        new_file = not self.path.exists()
        self.store = EventStore(self.path)
        # Re-entrant: a write re-reads the participant inside its own transaction.
        self._lock = threading.RLock()
        try:
            self._db = connect(self.path, timeout=10.0)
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

    def _rows(self, sql: str, arguments: tuple = ()) -> list[tuple]:
        """The rows of one read; a damaged file is a :class:`StoreError`, as a failed write is."""
        with self._lock:
            try:
                return self._db.execute(sql, arguments).fetchall()
            except sqlite3.Error as error:
                raise StoreError(f"could not read {self.path}: {error}") from None

    def close(self) -> None:
        if hasattr(self, "_db"):
            self._db.close()
        self.store.close()

    # --- participants ----------------------------------------------------------------

    def enroll(
        self, participant: str | None = None, platform: PlatformIds | None = None
    ) -> Enrollment:
        """A new participant with an assigned order (or group), and their secret token.

        Args:
            participant: the id to enroll under (the simulation's); one is made if ``None``.
            platform: the ids a crowdsourcing platform's link gave, stored beside it.

        Only participants who hold their row count towards its balance: a decline, a
        timeout or a withdrawal frees it for the next participant.
        """
        if participant is not None and not PARTICIPANT_ID.fullmatch(participant):
            raise ParticipantError(
                "a participant id is 1-64 letters, digits, '-' or '_'"
                + (f", got {participant[:70]!r}" if isinstance(participant, str) else "")
            )
        platform = PlatformIds() if platform is None else platform
        token = secrets.token_urlsafe(24)
        conditions = [c.id for c in self.protocol.conditions]
        with self._writing():
            self._time_out_overdue()
            if participant is None:
                participant = "p-" + secrets.token_hex(6)
            exists = self._db.execute(
                "SELECT 1 FROM lab_participants WHERE id = ?", (participant,)
            ).fetchone()
            if exists:
                raise ParticipantError(f"participant {participant} is already enrolled")
            draw = int(
                self._db.execute("SELECT value FROM lab_meta WHERE key = 'enrolled'").fetchone()[0]
            )
            arms = self.arms()
            holding = self._db.execute(
                "SELECT arm, presentation_order FROM lab_participants WHERE state IN"
                f" ({','.join('?' * len(HOLDS_ROW))})",
                HOLDS_ROW,
            ).fetchall()
            counts = [0] * len(arms)
            for arm, _ in holding:
                counts[arm] += 1
            if self.protocol.design == "within":
                arm = lowest_least_filled(counts)
            else:
                arm = least_filled(counts, self.protocol.seed, draw)
            # Presentation orders are balanced within each arm first, then across the study.
            in_arm = [0] * self.protocol.order_count
            overall = [0] * self.protocol.order_count
            for other_arm, other_order in holding:
                overall[other_order] += 1
                in_arm[other_order] += other_arm == arm
            order = min(range(len(overall)), key=lambda i: (in_arm[i], overall[i], i))
            assigned = [conditions[i] for i in arms[arm]]
            self._db.execute(
                "INSERT INTO lab_participants (id, serial, token_hash, created, arm, conditions,"
                " presentation_order, state, platform_id, platform_study, platform_session)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    participant,
                    draw,
                    hash_token(token),
                    self.clock(),
                    arm,
                    json.dumps(assigned),
                    order,
                    ENROLLED,
                    platform.participant,
                    platform.study,
                    platform.session,
                ),
            )
            self._db.execute(
                "UPDATE lab_meta SET value = ? WHERE key = 'enrolled'", (str(draw + 1),)
            )
        return Enrollment(participant, token, tuple(assigned), order)

    def _time_out_overdue(self, participant: str | None = None) -> None:
        """Mark as timed out whoever has not completed ``abandon_after`` minutes after joining.

        Runs inside the caller's write transaction.
        """
        limit = self.protocol.abandon_after
        if limit is None:
            return
        now = self.clock()
        sql = (
            "UPDATE lab_participants SET state = ?, finished = ?"
            " WHERE state IN (?, ?, ?) AND created < ?"
        )
        arguments: tuple = (TIMED_OUT, now, ENROLLED, CONSENTED, TEACHING, now - 60.0 * limit)
        if participant is not None:
            sql += " AND id = ?"
            arguments += (participant,)
        self._db.execute(sql, arguments)

    def current(self, participant: str) -> Participant:
        """The participant as they are now: timed out first if their time has run out."""
        record = self.participant(participant)
        limit = self.protocol.abandon_after
        if (
            limit is not None
            and record.state in (ENROLLED, CONSENTED, TEACHING)
            and self.clock() - record.created > 60.0 * limit
        ):
            with self._writing():
                self._time_out_overdue(participant)
            record = self.participant(participant)
        return record

    def _active(
        self, participant: str, allowed: tuple[str, ...] = (CONSENTED, TEACHING)
    ) -> Participant:
        """The participant, if their state lets them do this; a one-line refusal otherwise."""
        record = self.current(participant)
        if record.state not in allowed:
            reason = _REFUSED_STATES.get(record.state, f"is {record.state}")
            raise ParticipantError(f"participant {participant} {reason}")
        return record

    def arms(self) -> list[list[int]]:
        """The condition orders participants are assigned to (indices into the conditions)."""
        return assignment_arms(self.protocol.design, len(self.protocol.conditions))

    def token_matches(self, participant: str, token: str) -> bool:
        """Whether ``token`` is this participant's (in constant time); False for an unknown id."""
        rows = self._rows("SELECT token_hash FROM lab_participants WHERE id = ?", (participant,))
        expected = rows[0][0] if rows else hash_token(secrets.token_urlsafe(24))
        return hmac.compare_digest(expected, hash_token(token)) and bool(rows)

    def token_withdrawn(self, token: str) -> bool:
        """Whether ``token`` belonged to a participant who withdrew (their page says so)."""
        return bool(
            self._rows("SELECT 1 FROM lab_withdrawals WHERE token_hash = ?", (hash_token(token),))
        )

    def reissue_token(self, participant: str) -> str:
        """A new personal link's token for ``participant``; the old one stops working."""
        token = secrets.token_urlsafe(24)
        with self._writing():
            updated = self._db.execute(
                "UPDATE lab_participants SET token_hash = ? WHERE id = ?",
                (hash_token(token), participant),
            ).rowcount
            if not updated:
                raise ParticipantError(f"no participant {participant!r} in {self.path}")
        return token

    def participant(self, participant: str) -> Participant:
        rows = self._rows(
            f"SELECT {_PARTICIPANT_COLUMNS} FROM lab_participants WHERE id = ?", (participant,)
        )
        if not rows:
            raise ParticipantError(f"no participant {participant!r} in {self.path}")
        return _participant(rows[0])

    def participants(self) -> list[Participant]:
        rows = self._rows(f"SELECT {_PARTICIPANT_COLUMNS} FROM lab_participants ORDER BY serial")
        return [_participant(r) for r in rows]

    def record_consent(self, participant: str, agreed: bool) -> None:
        """Store the participant's answer to the consent text, with the text's fingerprint."""
        digest = hashlib.sha256(self.protocol.consent.encode()).hexdigest()
        self.current(participant)
        with self._writing():
            # Checked inside the transaction, so two tabs cannot both consent.
            state = self.participant(participant).state
            if state != ENROLLED:
                raise ParticipantError(
                    f"participant {participant} has already answered the consent"
                    if state in (CONSENTED, TEACHING, DECLINED, COMPLETED)
                    else f"participant {participant} {_REFUSED_STATES[state]}"
                )
            now = self.clock()
            self._db.execute(
                "INSERT INTO lab_consents VALUES (?, ?, ?, ?)",
                (participant, now, int(agreed), digest),
            )
            self._db.execute(
                "UPDATE lab_participants SET state = ?, finished = ? WHERE id = ?",
                (CONSENTED if agreed else DECLINED, None if agreed else now, participant),
            )

    # --- where a participant is ----------------------------------------------------------

    def due(self, record: Participant) -> tuple[str, str] | None:
        """The questionnaire or form due now, with its condition (AT_START, a condition, AT_END)."""
        protocol = self.protocol
        answered = self.answered(record.id)
        for form in protocol.asked_at_start:
            if (form, AT_START) not in answered:
                return form, AT_START
        if record.position > 0:
            done = record.conditions[record.position - 1]
            for questionnaire in protocol.asked_after_each:
                if (questionnaire, done) not in answered:
                    return questionnaire, done
        if record.position >= len(record.conditions):
            for questionnaire in protocol.asked_at_end:
                if (questionnaire, AT_END) not in answered:
                    return questionnaire, AT_END
        return None

    def practice_done(self, participant: str) -> bool:
        """Whether the practice round is behind the participant (true where there is none)."""
        if self.protocol.practice is None:
            return True
        reference = self.condition_session(participant, PRACTICE)
        return reference is not None and reference.finished is not None

    # --- conditions --------------------------------------------------------------------

    def condition_of(self, record: Participant, position: int) -> Condition:
        """The condition at ``position`` of the participant's order (or the practice round)."""
        if position == PRACTICE:
            assert self.protocol.practice is not None
            return self.protocol.practice
        return self.protocol.condition(record.conditions[position])

    def session_settings(self, participant: Participant, position: int) -> SessionSettings:
        condition = self.condition_of(participant, position)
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
            signals=CONSOLE_SIGNALS[condition.signal],
            grounding=condition.grounding,  # type: ignore[arg-type]
        )

    def session_settings_of(self, session: int) -> SessionSettings:
        """The settings a condition's console session was created with."""
        return SessionSettings.from_dict(self.store.settings(session))

    def _check_can_start(self, current: Participant, position: int) -> None:
        participant = current.id
        due = self.due(current)
        if due is not None:
            raise ParticipantError(
                f"participant {participant} has {due[0]!r} to answer first"
                + (f" (after {due[1]})" if due[1] not in (AT_START, AT_END) else "")
            )
        if position == PRACTICE:
            if self.protocol.practice is None:
                raise ParticipantError("this study has no practice round")
            if current.position > 0:
                raise ParticipantError(f"participant {participant} is past the practice round")
            return
        if not 0 <= position < len(current.conditions) or position != current.position:
            raise ParticipantError(
                f"participant {participant} is at condition {current.position + 1} of {len(current.conditions)}, not {position + 1}"
            )
        if not self.practice_done(participant):
            raise ParticipantError(f"participant {participant} has the practice round first")

    def start_condition(self, participant: str, position: int) -> ConditionSession:
        """The console session of the participant's ``position``-th condition, created if new.

        ``position`` is PRACTICE for the practice round. The session's settings name the
        participant and position, so a session created just before a crash is found and
        adopted, never duplicated, when asked again.
        """
        current = self._active(participant)
        existing = self.condition_session(participant, position)
        if existing is not None:
            return existing
        self._check_can_start(current, position)
        settings = self.session_settings(current, position)
        condition_id = self.condition_of(current, position).id
        adopted = [
            s
            for s in self.store.sessions_with_setting("study_participant", participant)
            if self.store.settings(s).get("study_position") == position
        ]
        if adopted:
            session = adopted[0]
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
        started = self.clock()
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
        self._active(participant)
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
                (self.clock(), participant, position),
            )
            if position != PRACTICE:
                self._db.execute(
                    "UPDATE lab_participants SET position = ? WHERE id = ?",
                    (position + 1, participant),
                )

    def condition_session(self, participant: str, position: int) -> ConditionSession | None:
        rows = self._rows(
            "SELECT participant, position, condition, session, started, finished"
            " FROM lab_condition_sessions WHERE participant = ? AND position = ?",
            (participant, position),
        )
        return None if not rows else ConditionSession(*rows[0])

    def condition_sessions(self) -> list[ConditionSession]:
        """Every counted condition session (the practice rounds are left out)."""
        rows = self._rows(
            "SELECT c.participant, c.position, c.condition, c.session, c.started, c.finished"
            " FROM lab_condition_sessions c JOIN lab_participants p ON p.id = c.participant"
            " WHERE c.position >= 0 ORDER BY p.serial, c.position"
        )
        return [ConditionSession(*r) for r in rows]

    def condition(self, session: ConditionSession) -> Condition:
        if session.position == PRACTICE and self.protocol.practice is not None:
            return self.protocol.practice
        return self.protocol.condition(session.condition)

    # --- questionnaires ----------------------------------------------------------------

    def record_answers(
        self,
        participant: str,
        questionnaire: str,
        answers: dict[str, Any],
        condition: str = AT_END,
    ) -> None:
        """Store one questionnaire's (or form's) answers, in one transaction; answers are final.

        Only the questionnaire due now is taken (:meth:`due`); every scored item must be
        answered, and a form's required items.
        """
        protocol = self.protocol
        scale = protocol.questionnaires.get(questionnaire)
        form = protocol.forms.get(questionnaire)
        if scale is None and form is None:
            raise ParticipantError(f"this study has no questionnaire {questionnaire!r}")
        self._active(participant)
        checked: dict[str, Any] = (
            form.check(answers) if form is not None else scale.check(answers)  # type: ignore[union-attr]
        )
        now = self.clock()
        with self._writing():
            current = self.participant(participant)
            if (questionnaire, condition) in self.answered(participant):
                raise ParticipantError(
                    f"participant {participant} has already answered {questionnaire}"
                    + (f" for {condition}" if condition not in (AT_START, AT_END) else "")
                )
            due = self.due(current)
            if due != (questionnaire, condition):
                raise ParticipantError(
                    f"{questionnaire!r} is not due now for participant {participant}: "
                    + ("nothing is" if due is None else f"{due[0]!r} is")
                )
            if form is not None:
                self._db.executemany(
                    "INSERT INTO lab_responses VALUES (?, ?, ?, ?, ?, ?)",
                    [
                        (participant, questionnaire, condition, k, v, now)
                        for k, v in checked.items()
                    ],
                )
                self._db.execute(
                    "INSERT INTO lab_forms_done VALUES (?, ?, ?, ?)",
                    (participant, questionnaire, condition, now),
                )
            else:
                self._db.executemany(
                    "INSERT INTO lab_answers VALUES (?, ?, ?, ?, ?, ?)",
                    [
                        (participant, questionnaire, condition, k, v, now)
                        for k, v in checked.items()
                    ],
                )

    def answered(self, participant: str) -> set[tuple[str, str]]:
        """The (questionnaire or form, condition) pairs ``participant`` has answered."""
        rows = self._rows(
            "SELECT DISTINCT questionnaire, condition FROM lab_answers WHERE participant = ?"
            " UNION SELECT form, condition FROM lab_forms_done WHERE participant = ?",
            (participant, participant),
        )
        return {(q, c) for q, c in rows}

    def answers(self) -> list[Answer]:
        rows = self._rows(
            "SELECT a.participant, a.questionnaire, a.condition, a.item, a.value, a.time"
            " FROM lab_answers a JOIN lab_participants p ON p.id = a.participant"
            " ORDER BY p.serial, a.time, a.questionnaire, a.condition, a.item"
        )
        return [Answer(*r) for r in rows]

    def responses(self) -> list[Response]:
        """Every answered form item."""
        rows = self._rows(
            "SELECT r.participant, r.form, r.condition, r.item, r.value, r.time"
            " FROM lab_responses r JOIN lab_participants p ON p.id = r.participant"
            " ORDER BY p.serial, r.time, r.form, r.condition, r.item"
        )
        return [Response(*r) for r in rows]

    def complete(self, participant: str) -> str:
        """Finish the participant's study; returns their completion code (the same code if asked again)."""
        code = secrets.token_hex(4).upper()
        record = self.current(participant)
        if record.completion_code is not None:
            return record.completion_code
        self._active(participant)
        with self._writing():
            current = self.participant(participant)
            if current.completion_code is not None:
                return current.completion_code
            if current.position < len(current.conditions):
                raise ParticipantError(
                    f"participant {participant} has taught {current.position} of {len(current.conditions)} conditions"
                )
            due = self.due(current)
            if due is not None:
                raise ParticipantError(f"participant {participant} has {due[0]!r} to answer first")
            self._db.execute(
                "UPDATE lab_participants SET state = ?, completion_code = ?, finished = ? WHERE id = ?",
                (COMPLETED, code, self.clock(), participant),
            )
        return code

    # --- balance -------------------------------------------------------------------------

    def row_counts(self) -> list[dict[str, Any]]:
        """Per Latin-square row (or group): its conditions and how many participants are where.

        ``completed`` is the balance that counts; ``holding`` includes those under way;
        declines, timeouts and withdrawals (gone) hold no row.
        """
        with self._writing():
            self._time_out_overdue()
        conditions = [c.id for c in self.protocol.conditions]
        result = [
            {
                "row": i,
                "conditions": [conditions[c] for c in arm],
                "completed": 0,
                "under_way": 0,
                "declined": 0,
                "timed_out": 0,
            }
            for i, arm in enumerate(self.arms())
        ]
        key = {COMPLETED: "completed", DECLINED: "declined", TIMED_OUT: "timed_out"}
        for arm, state, n in self._rows(
            "SELECT arm, state, COUNT(*) FROM lab_participants GROUP BY arm, state"
        ):
            result[arm][key.get(state, "under_way")] += n
        return result

    # --- withdrawal ------------------------------------------------------------------

    def withdrawals(self) -> list[tuple[str, dict[str, int]]]:
        """The withdrawal log: the date of each withdrawal and what it deleted (never the id)."""
        return [
            (date, json.loads(deleted))
            for date, deleted in self._rows("SELECT date, deleted FROM lab_withdrawals")
        ]

    def withdraw(self, participant: str) -> Withdrawal:
        """Delete everything of ``participant``, lab rows and console sessions, in one transaction.

        ``participant`` is the study's id, or the id a crowdsourcing platform gave (every
        enrolment under it is withdrawn). The withdrawal log keeps the date and the counts.
        """
        rows: dict[str, int] = {}
        store = self.store
        with self._writing():
            found = self._db.execute(
                "SELECT id, token_hash FROM lab_participants WHERE id = ? OR platform_id = ?",
                (participant, participant),
            ).fetchall()
            if not found:
                raise ParticipantError(f"no participant {participant!r} in {self.path}")
            ids = [pid for pid, _ in found]
            marks = ",".join("?" * len(ids))
            sessions = {
                int(r[0])
                for r in self._db.execute(
                    f"SELECT session FROM lab_condition_sessions WHERE participant IN ({marks})",
                    ids,
                )
            }
            for pid in ids:
                sessions.update(store.sessions_with_setting("study_participant", pid, self._db))
            ordered = sorted(sessions)
            rows["condition references"] = self._delete("lab_condition_sessions", ids)
            events, console_sessions = store.delete_sessions(ordered, within=self._db)
            rows["console events"], rows["console sessions"] = events, console_sessions
            rows["questionnaire answers"] = self._delete("lab_answers", ids)
            rows["form answers"] = self._delete("lab_responses", ids)
            self._delete("lab_forms_done", ids)
            rows["consent records"] = self._delete("lab_consents", ids)
            rows["participant rows"] = self._delete("lab_participants", ids, column="id")
            date = time.strftime("%Y-%m-%d", time.gmtime(self.clock()))
            self._db.executemany(
                "INSERT INTO lab_withdrawals VALUES (?, ?, ?)",
                [(date, json.dumps(rows), token_hash) for _, token_hash in found],
            )
        # Old copies of the deleted pages may sit in the write-ahead log until a checkpoint.
        with self._lock:
            busy = self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()[0]
        return Withdrawal(participant, rows, tuple(ordered), log_cleared=not busy)

    def _delete(self, table: str, ids: list[str], column: str = "participant") -> int:
        marks = ",".join("?" * len(ids))
        return self._db.execute(f"DELETE FROM {table} WHERE {column} IN ({marks})", ids).rowcount


def _participant(row: tuple) -> Participant:
    pid, serial, created, arm, conditions, order, state, position, code, *rest = row
    return Participant(
        pid,
        serial,
        created,
        arm,
        tuple(json.loads(conditions)),
        order,
        state,
        position,
        code,
        *rest,
    )
