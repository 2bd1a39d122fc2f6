"""A refused ``svfb teach`` leaves no lock file behind, whether or not its database existed."""

from __future__ import annotations

from pathlib import Path

import pytest

from svfb.cli import CommandError, main
from svfb.cli.database_lock import hold, lock_path
from svfb.teach.live import LiveSession
from svfb.teach.replay import SessionSettings
from svfb.teach.store import EventStore


def test_a_refusal_on_a_database_with_sessions_leaves_it_and_no_lock(tmp_path, capsys):
    db = tmp_path / "teaching.db"
    store = EventStore(db)
    LiveSession.start(store, SessionSettings(seed=3, pace="teacher"))
    store.close()
    before = db.read_bytes()
    assert main(["teach", "--db", str(db), "--port", "0", "--session", "99"]) == 2
    assert "99" in capsys.readouterr().err
    assert db.read_bytes() == before
    assert not lock_path(db).exists()


def test_a_refusal_on_a_new_database_leaves_nothing(tmp_path, capsys):
    db = tmp_path / "teaching.db"
    assert main(["teach", "--db", str(db), "--port", "0", "--session", "1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_second_server_is_refused_and_the_first_keeps_its_lock(tmp_path, capsys):
    db = tmp_path / "teaching.db"
    first = hold(db, "held")
    try:
        assert main(["teach", "--db", str(db), "--port", "0"]) == 2
        assert "already serving" in capsys.readouterr().err
        assert lock_path(db).exists()
        with pytest.raises(CommandError, match="held"):
            hold(db, "held")
    finally:
        first.release()
    assert not lock_path(db).exists()


def test_a_released_lock_can_be_taken_again_and_release_is_idempotent(tmp_path):
    db = tmp_path / "x.db"
    lock = hold(db, "held")
    lock.release()
    lock.release()
    again = hold(db, "held")
    assert lock_path(db).exists()
    again.release()
    assert not Path(f"{db}.lock").exists()


def test_a_rival_that_opened_the_removed_file_locks_the_new_one(tmp_path, monkeypatch):
    """The holder removes its file as a rival opens it: the rival must not lock the orphan."""
    import fcntl

    db = tmp_path / "x.db"
    first = hold(db, "held")
    real_flock = fcntl.flock
    calls: list[object] = []

    def flock_after_release(handle, operation):
        # The first attempt happens just after the holder removed the file and let go.
        if not calls:
            calls.append(handle)
            first.release()
        return real_flock(handle, operation)

    monkeypatch.setattr(fcntl, "flock", flock_after_release)
    second = hold(db, "held")
    monkeypatch.undo()
    try:
        # The rival holds the file the path names now, so a third is refused.
        with pytest.raises(CommandError, match="held"):
            hold(db, "held")
    finally:
        second.release()
