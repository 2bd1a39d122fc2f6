"""``svfb lab serve`` in a subprocess, driven by simulated participants: the whole study, a kill -9, the CLI's refusals."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest
from lab_protocols import SMALL_STUDY

from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import parse_protocol
from svfb.lab.remote import HumanDelays, LabServerProcess, run_participants

QUICK = HumanDelays(signal=0.0, questionnaire=0.0, reading=0.0)
CLI = "import sys; from svfb.cli import main; sys.exit(main(sys.argv[1:]))"


def svfb(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=cwd,
    )


@pytest.fixture
def protocol_file(tmp_path):
    path = tmp_path / "small-study.toml"
    path.write_text(SMALL_STUDY)
    return path


def test_simulate_then_analyze_runs_the_study_with_no_human(tmp_path, protocol_file):
    db = tmp_path / "study.db"
    done = svfb(
        "lab",
        "simulate",
        str(protocol_file),
        "--participants",
        "2",
        "--db",
        str(db),
        "--signal-delay",
        "0",
        "--questionnaire-delay",
        "0",
        "--reading-delay",
        "0",
    )
    assert done.returncode == 0, done.stderr
    assert "2 of 2 participants completed" in done.stdout
    report = svfb("lab", "analyze", "--db", str(db), "--out", str(tmp_path / "report"))
    assert report.returncode == 0, report.stderr
    assert "2 participants, 4 condition sessions" in report.stdout
    study = StudyDatabase(db)
    try:
        assert [p.state for p in study.participants()] == ["completed", "completed"]
    finally:
        study.close()


def test_a_killed_server_loses_nothing_acknowledged_and_everyone_resumes(tmp_path, protocol_file):
    db = tmp_path / "study.db"
    protocol = parse_protocol(SMALL_STUDY)
    server = LabServerProcess(protocol_file, db)
    logs: list = []
    crowd = threading.Thread(
        target=lambda: logs.extend(
            run_participants(server.url, protocol, 3, seed=5, delays=HumanDelays(0.002, 0, 0))
        )
    )
    try:
        crowd.start()
        deadline = time.monotonic() + 60
        # Kill it once the participants are teaching.
        while time.monotonic() < deadline:
            study = StudyDatabase(db)
            try:
                events = sum(s.events for s in study.store.sessions())
            finally:
                study.close()
            if events > 40:
                break
            time.sleep(0.05)
        server.kill()
        time.sleep(0.3)
        server.start()  # the same port, the same database
        crowd.join(timeout=180)
        assert not crowd.is_alive()
    finally:
        server.stop()
    assert len(logs) == 3 and all(log.code is not None for log in logs)
    assert sum(log.reconnects for log in logs) > 0
    study = StudyDatabase(db)
    try:
        for log in logs:
            for session, seq, kind in log.acked:
                stored = [e for e in study.store.events(session) if e.seq == seq]
                assert [e.kind for e in stored] == [kind]
        for reference in study.condition_sessions():
            record = study.participant(reference.participant)
            placed = [e for e in study.store.events(reference.session) if e.kind == "object"]
            expected = protocol.schedule(
                protocol.condition(reference.condition), record.presentation_order
            )
            assert [e.payload["object"] for e in placed] == expected  # none lost, none twice
    finally:
        study.close()


def test_serve_refuses_a_bad_protocol_or_token_in_one_line_and_makes_nothing(
    tmp_path, protocol_file
):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL_STUDY.replace('kind = "within"', 'kind = "sideways"'))
    db = tmp_path / "study.db"
    refused = svfb("lab", "serve", str(bad), "--db", str(db), "--port", "0")
    assert refused.returncode == 2
    assert refused.stderr.count("\n") == 1 and "design.kind" in refused.stderr
    weak = svfb("lab", "serve", str(protocol_file), "--db", str(db), "--admin-token", "short")
    assert weak.returncode == 2 and "--admin-token" in weak.stderr and weak.stderr.count("\n") == 1
    assert not db.exists()
