"""Refusals of ``svfb lab``: fast, one line, and nothing left behind."""

from __future__ import annotations

import socket
import time

from lab_protocols import SMALL_STUDY

from svfb.cli import main
from svfb.cli.database_lock import lock_path
from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import parse_protocol


def test_serve_refusing_another_protocols_database_leaves_no_lock(tmp_path, capsys):
    db = tmp_path / "study.db"
    StudyDatabase(db, parse_protocol(SMALL_STUDY, "small-study.toml")).close()
    other = tmp_path / "other.toml"
    other.write_text(SMALL_STUDY.replace("seed = 3", "seed = 4"))
    assert main(["lab", "serve", str(other), "--db", str(db), "--port", "0"]) == 2
    error = capsys.readouterr().err
    assert "another protocol" in error and error.count("\n") == 1
    assert not lock_path(db).exists()


def test_simulate_at_a_closed_port_fails_at_once(tmp_path, capsys):
    protocol = tmp_path / "small.toml"
    protocol.write_text(SMALL_STUDY)
    with socket.socket() as probe:  # a port that was free a moment ago, and is closed
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    started = time.monotonic()
    argv = ["lab", "simulate", str(protocol), "--url", f"http://127.0.0.1:{port}"]
    assert main(argv) == 2
    elapsed = time.monotonic() - started
    error = capsys.readouterr().err
    assert f"nothing answers at 127.0.0.1:{port}" in error and error.count("\n") == 1, error
    assert elapsed < 10, elapsed  # the participants' patience is 60 s


def test_simulate_refuses_a_url_with_a_bad_port(tmp_path, capsys):
    protocol = tmp_path / "small.toml"
    protocol.write_text(SMALL_STUDY)
    assert main(["lab", "simulate", str(protocol), "--url", "http://127.0.0.1:99999"]) == 2
    error = capsys.readouterr().err
    assert "--url" in error and error.count("\n") == 1, error
