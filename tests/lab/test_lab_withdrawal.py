"""Withdrawal of a participant connected to a real server: their page is told, the log keeps no trace."""

from __future__ import annotations

import json
import subprocess
import sys
import time
import urllib.error
import urllib.request

from lab_protocols import SMALL_STUDY

from svfb.lab.database import StudyDatabase
from svfb.lab.remote import LabServerProcess


def post(url: str, body: dict, token: str | None = None) -> dict:
    headers = {"Content-Type": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    request = urllib.request.Request(url, json.dumps(body).encode(), headers, method="POST")
    with urllib.request.urlopen(request, timeout=10) as response:
        return json.loads(response.read())


def test_withdrawing_a_connected_participant_leaves_no_trace_in_the_log(tmp_path):
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    protocol = tmp_path / "small.toml"
    protocol.write_text(SMALL_STUDY)
    db = tmp_path / "study.db"
    with LabServerProcess(protocol, db) as server:
        joined = post(f"{server.url}/api/join", {})
        pid, token = joined["participant"], joined["token"]
        post(f"{server.url}/p/{pid}/api/consent", {"agree": True}, token)
        state = post(f"{server.url}/p/{pid}/api/start", {"condition": 0}, token)
        address = server.url.replace("http://", "ws://")
        with connect(f"{address}/ws?participant={pid}&token={token}") as socket:
            for _ in range(2):
                json.loads(socket.recv(timeout=10))  # welcome, view
            socket.send(json.dumps({"type": "place", "object": state["schedule"][0], "id": 1}))
            withdrawn = subprocess.run(
                [sys.executable, "-m", "svfb.cli", "lab", "withdraw", pid, "--db", str(db)],
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert withdrawn.returncode == 0, withdrawn.stderr
            socket.send(json.dumps({"type": "act", "id": 2}))
            said = []
            try:
                for _ in range(20):
                    said.append(json.loads(socket.recv(timeout=10)))
            except ConnectionClosed:
                pass
        assert any("withdrawn and deleted" in m.get("message", "") for m in said), said
        try:
            post(f"{server.url}/p/{pid}/api/consent", {"agree": True}, token)
            raise AssertionError("a withdrawn participant's request was taken")
        except urllib.error.HTTPError as refused:
            assert refused.code == 410
            assert "deleted" in json.loads(refused.read())["error"]
        time.sleep(0.5)  # the last of the server's stderr
        log = "".join(server.errors)
    assert "Traceback" not in log and pid not in log and token not in log
    study = StudyDatabase(db)
    try:
        assert study.participants() == [] and study.store.sessions() == []
        ((date, deleted),) = study.withdrawals()
        assert len(date) == 10 and deleted["participant rows"] == 1  # the date, never the id
    finally:
        study.close()
