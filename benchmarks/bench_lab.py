"""24 simulated participants at once against one real ``svfb lab serve``, then the same load with a ``kill -9`` in the middle.

Run: ``.venv/bin/python benchmarks/bench_lab.py [--participants 24] [--signal-delay 0.02]``.
Everything is on 127.0.0.1 in a temporary folder; each phase has a deadline, and the
script stops by itself. It prints the acknowledgement latency (median, p99) of the crowd
beside one participant alone, measured in the same run, and checks after each phase that
every acknowledged event is stored exactly as acknowledged and that every participant
presented each scheduled object exactly once (no event lost, none duplicated).
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import parse_protocol
from svfb.lab.remote import HumanDelays, LabServerProcess, ParticipantLog, run_participants

# Two short conditions, each object once: every participant sends a few hundred events.
PROTOCOL = """
[study]
name = "bench"
seed = 7
gestures = 10
[design]
kind = "within"
[presentation]
orders = [[0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0], [2, 0, 4, 1, 5, 3]]
per_object = { small = 1 }
[[conditions]]
id = "svfb"
learner = "svfb"
state_space = "small"
[[conditions]]
id = "fb"
learner = "fb"
state_space = "small"
[consent]
text = "You agree to take part."
[instructions]
text = "Teach the robot to sort."
[questionnaires]
after_each_condition = ["nasa-tlx"]
at_end = ["sus"]
"""
DEADLINE_S = 300


def check(db: Path, logs: list[ParticipantLog]) -> tuple[int, int, int]:
    """(acknowledged, lost, duplicated) over the whole crowd."""
    protocol = parse_protocol(PROTOCOL)
    study = StudyDatabase(db)
    lost = duplicated = acknowledged = 0
    try:
        stored = {}
        for log in logs:
            for session, seq, kind in log.acked:
                if session not in stored:
                    stored[session] = {e.seq: e.kind for e in study.store.events(session)}
                acknowledged += 1
                lost += stored[session].get(seq) != kind
            if len(set(log.acked)) != len(log.acked):
                duplicated += len(log.acked) - len(set(log.acked))
        for reference in study.condition_sessions():
            record = study.participant(reference.participant)
            placed = [
                e.payload["object"]
                for e in study.store.events(reference.session)
                if e.kind == "object"
            ]
            wanted = protocol.schedule(
                protocol.condition(reference.condition), record.presentation_order
            )
            duplicated += max(0, len(placed) - len(wanted))
            lost += placed != wanted[: len(placed)] or (
                reference.finished is not None and len(placed) < len(wanted)
            )
    finally:
        study.close()
    return acknowledged, lost, duplicated


def crowd(url: str, n: int, seed: int, delays: HumanDelays) -> list[ParticipantLog]:
    return run_participants(url, parse_protocol(PROTOCOL), n, seed=seed, delays=delays, patience=60)


def milliseconds(logs: list[ParticipantLog]) -> np.ndarray:
    return np.array([x for log in logs for x in log.latencies]) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--participants", type=int, default=24)
    parser.add_argument(
        "--signal-delay", type=float, default=0.02, help="mean seconds before each signal"
    )
    args = parser.parse_args()
    delays = HumanDelays(signal=args.signal_delay, questionnaire=0.0, reading=0.0)
    folder = Path(tempfile.mkdtemp(prefix="bench-lab-"))
    protocol_file = folder / "bench.toml"
    protocol_file.write_text(PROTOCOL)
    rate = ["--rate", "1000"]  # the benchmark measures the server, not the rate limit

    # 1. One participant alone, then the crowd, against one server.
    db = folder / "load.db"
    with LabServerProcess(protocol_file, db, extra=rate) as server:
        alone = crowd(server.url, 1, seed=1, delays=delays)
        started = time.perf_counter()
        many = crowd(server.url, args.participants, seed=2, delays=delays)
        seconds = time.perf_counter() - started
    acknowledged, lost, duplicated = check(db, alone + many)
    solo, loaded = milliseconds(alone), milliseconds(many)
    print(
        f"load: {args.participants} participants at once, {acknowledged} events acknowledged in {seconds:.1f} s; lost {lost}, duplicated {duplicated}"
    )
    print(
        f"  ack latency, one participant alone: median {np.median(solo):.1f} ms, p99 {np.percentile(solo, 99):.1f} ms ({len(solo)} events)"
    )
    print(
        f"  ack latency, {args.participants} at once:        median {np.median(loaded):.1f} ms, p99 {np.percentile(loaded, 99):.1f} ms ({len(loaded)} events)"
    )
    print(f"  completed: {sum(log.code is not None for log in many)} of {len(many)}")

    # 2. The same load with a kill -9 of the server in the middle.
    db = folder / "kill.db"
    server = LabServerProcess(protocol_file, db, extra=rate)
    logs: list[ParticipantLog] = []
    runner = threading.Thread(
        target=lambda: logs.extend(crowd(server.url, args.participants, 3, delays)), daemon=True
    )
    try:
        runner.start()
        halfway = acknowledged // 2  # about half of a run's events
        deadline = time.monotonic() + DEADLINE_S
        while time.monotonic() < deadline:
            study = StudyDatabase(db)
            try:
                events = sum(s.events for s in study.store.sessions())
            finally:
                study.close()
            if events >= halfway:
                break
            time.sleep(0.1)
        server.kill()
        killed_at = events
        server.start()
        runner.join(timeout=DEADLINE_S)
    finally:
        server.stop()
    if runner.is_alive():
        print("kill -9: the participants did not finish before the deadline")
        return
    acknowledged, lost, duplicated = check(db, logs)
    resumed = sum(log.code is not None for log in logs)
    print(
        f"kill -9 after {killed_at} stored events: {resumed} of {len(logs)} participants resumed and completed; "
        f"{acknowledged} events acknowledged, lost {lost}, duplicated {duplicated}; reconnects {sum(log.reconnects for log in logs)}"
    )


if __name__ == "__main__":
    main()
