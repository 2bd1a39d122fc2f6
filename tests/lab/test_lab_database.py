"""The study database: assignment, tokens, the participant's steps, durability and withdrawal."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest
from lab_protocols import SMALL_STUDY

from svfb.errors import StoreError
from svfb.lab.database import (
    CONSENTED,
    DECLINED,
    ParticipantError,
    StudyDatabase,
)
from svfb.lab.protocol import parse_protocol
from svfb.lab.simulated import fill_study
from svfb.teach.replay import replay
from svfb.teach.store import EventStore


def test_within_subject_orders_follow_the_square_and_presentation_orders_balance(study):
    enrolled = [study.enroll() for _ in range(4)]
    assert [e.conditions for e in enrolled] == [
        ("svfb", "fb"),
        ("fb", "svfb"),
        ("svfb", "fb"),
        ("fb", "svfb"),
    ]
    # Each order of conditions meets each presentation order once, balanced overall too.
    assert [e.presentation_order for e in enrolled] == [0, 1, 1, 0]
    # A withdrawal frees its place: the next participant fills it.
    study.withdraw(enrolled[1].participant)
    assert study.enroll().conditions == ("fb", "svfb")


def test_between_subject_assignment_is_least_filled_and_seeded(tmp_path):
    text = SMALL_STUDY.replace('kind = "within"', 'kind = "between"')
    groups = []
    for run in range(2):
        database = StudyDatabase(tmp_path / f"between{run}.db", parse_protocol(text))
        groups.append([database.enroll().conditions for _ in range(6)])
        database.close()
    assert groups[0] == groups[1]
    for first in range(0, 6, 2):
        assert {groups[0][first], groups[0][first + 1]} == {("svfb",), ("fb",)}


def test_tokens_are_checked_and_only_hashed(study):
    a, b = study.enroll("alice"), study.enroll("bob")
    assert study.token_matches("alice", a.token)
    assert not study.token_matches("alice", b.token)
    assert not study.token_matches("alice", "")
    assert not study.token_matches("nobody", a.token)
    with sqlite3.connect(study.path) as raw:
        stored = raw.execute("SELECT token_hash FROM lab_participants").fetchall()
    assert a.token not in str(stored) and b.token not in str(stored)


@pytest.mark.parametrize("bad", ["", "a b", "x" * 65, "../etc", "<script>"])
def test_a_bad_participant_id_is_refused(study, bad):
    with pytest.raises(ParticipantError):
        study.enroll(bad)


def test_steps_out_of_order_are_refused(study):
    pid = study.enroll("carol").participant
    with pytest.raises(ParticipantError, match="has not consented"):
        study.start_condition(pid, 0)
    study.record_consent(pid, True)
    assert study.participant(pid).state == CONSENTED
    with pytest.raises(ParticipantError, match="already answered the consent"):
        study.record_consent(pid, True)
    with pytest.raises(ParticipantError, match="condition 1 of 2, not 2"):
        study.start_condition(pid, 1)
    first = study.start_condition(pid, 0)
    assert study.start_condition(pid, 0) == first  # asked again: the same session
    with pytest.raises(ParticipantError, match="taught 0 of 2"):
        study.complete(pid)
    answers = dict(mental=1, physical=2, temporal=3, performance=4, effort=5, frustration=6)
    condition = study.participant(pid).conditions[0]
    study.finish_condition(pid, 0)
    study.record_answers(pid, "nasa-tlx", answers, condition)
    with pytest.raises(ParticipantError, match="already answered"):
        study.record_answers(pid, "nasa-tlx", answers, condition)
    with pytest.raises(ParticipantError, match="not due now"):
        study.record_answers(pid, "nasa-tlx", answers)
    declined = study.enroll("dan").participant
    study.record_consent(declined, False)
    assert study.participant(declined).state == DECLINED


def test_a_session_created_just_before_a_crash_is_adopted(study):
    pid = study.enroll("erin").participant
    study.record_consent(pid, True)
    settings = study.session_settings(study.participant(pid), 0)
    # What start_condition writes first, as if the process died before the reference.
    orphan = study.store.create_session(
        {**settings.to_dict(), "study_participant": pid, "study_position": 0}
    )
    assert study.start_condition(pid, 0).session == orphan
    assert len(study.store.sessions()) == 1


def test_the_database_refuses_another_protocol_and_foreign_files(tmp_path, small_protocol):
    path = tmp_path / "study.db"
    StudyDatabase(path, small_protocol).close()
    other = parse_protocol(SMALL_STUDY.replace("seed = 3", "seed = 4"))
    with pytest.raises(StoreError, match="another protocol"):
        StudyDatabase(path, other)
    reopened = StudyDatabase(path)  # the stored protocol
    assert reopened.protocol.sha256 == small_protocol.sha256
    reopened.close()
    with pytest.raises(StoreError, match="no such study database"):
        StudyDatabase(tmp_path / "missing.db")
    plain = tmp_path / "plain.db"
    EventStore(plain).close()
    with pytest.raises(StoreError, match="without a study"):
        StudyDatabase(plain)
    garbage = tmp_path / "garbage.db"
    garbage.write_bytes(b"not a database" * 100)
    with pytest.raises(StoreError):
        StudyDatabase(garbage)
    assert garbage.read_bytes() == b"not a database" * 100


def _counts(path) -> dict[str, int]:
    with sqlite3.connect(path) as raw:
        return {
            table: raw.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
            for table in (
                "lab_participants",
                "lab_consents",
                "lab_condition_sessions",
                "lab_answers",
                "sessions",
                "events",
            )
        }


def test_withdrawal_deletes_everything_of_one_participant_and_nothing_else(
    tmp_path, small_protocol
):
    path = tmp_path / "study.db"
    database = StudyDatabase(path, small_protocol)
    leaving, staying = fill_study(database, 2, seed=5)
    sessions = {c.participant: c.session for c in database.condition_sessions()}
    staying_events = {
        c.session: database.store.events(c.session)
        for c in database.condition_sessions()
        if c.participant == staying
    }
    before = _counts(path)
    withdrawal = database.withdraw(leaving)
    after = _counts(path)
    assert withdrawal.rows["participant rows"] == 1
    assert withdrawal.log_cleared
    assert withdrawal.rows["consent records"] == 1
    assert withdrawal.rows["condition references"] == 2
    assert withdrawal.rows["questionnaire answers"] == 2 * (6 + 2) + 10
    assert withdrawal.rows["console sessions"] == 2
    assert len(withdrawal.sessions) == 2 and sessions[leaving] in withdrawal.sessions
    assert after["lab_participants"] == before["lab_participants"] - 1
    assert after["events"] == before["events"] - withdrawal.rows["console events"]
    for table in ("lab_consents", "lab_condition_sessions", "lab_answers", "sessions"):
        with sqlite3.connect(path) as raw:
            column = "id" if table == "sessions" else "participant"
            rows = raw.execute(f"SELECT {column} FROM {table}").fetchall()
        assert all(leaving not in str(r) for r in rows)
    # The other participant's sessions are untouched and still replay.
    for session, events in staying_events.items():
        assert database.store.events(session) == events
        replay(events)
    database.close()
    # Deleted, not just unlinked: the id is nowhere in the file's bytes.
    assert leaving.encode() not in path.read_bytes()
    wal = path.with_name(path.name + "-wal")
    assert not wal.exists() or leaving.encode() not in wal.read_bytes()


def test_svfb_lab_withdraw(tmp_path, small_protocol):
    path = tmp_path / "study.db"
    database = StudyDatabase(path, small_protocol)
    pid = database.enroll("frank").participant
    database.close()
    command = [sys.executable, "-m", "svfb.cli", "lab", "withdraw", pid, "--db", str(path)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("svfb lab withdraw: withdrew frank: deleted ")
    again = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert again.returncode == 2
    assert again.stderr == f"svfb lab: error: no participant 'frank' in {path}\n"
    missing = subprocess.run(
        [*command[:-1], str(tmp_path / "none.db")], capture_output=True, text=True, timeout=120
    )
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert not (tmp_path / "none.db").exists()
