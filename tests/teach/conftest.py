"""Fixtures of the teaching-console tests: a store in a temporary folder, a live app."""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from websockets.sync.client import connect

from svfb.teach.access import AccessPolicy
from svfb.teach.live import LiveSession
from svfb.teach.server import create_app
from svfb.teach.settings import SessionSettings
from svfb.teach.store import EventStore

CHROMIUM = Path("/usr/bin/chromium")


@pytest.fixture
def store(tmp_path):
    store = EventStore(tmp_path / "teaching.db")
    yield store
    store.close()


def make_client(store: EventStore, **settings) -> tuple[TestClient, LiveSession]:
    live = LiveSession.start(store, SessionSettings(**{"seed": 3, "pace": "teacher", **settings}))
    # The test client calls itself "testserver"; it is this machine's only name here.
    policy = AccessPolicy(frozenset({"testserver"}))
    return TestClient(create_app(live, policy)), live


class Tab:
    """One WebSocket tab: sends commands, collects replies until its own answer."""

    def __init__(self, socket) -> None:
        self.socket = socket
        self.next_id = 1
        self.welcome = self.receive()
        self.view = self.receive()

    def receive(self) -> dict:
        return json.loads(self.socket.receive_text())

    def send(self, message: dict) -> dict:
        """Send a command; return the ack or error it got, keeping the latest view."""
        message = {**message, "id": self.next_id}
        self.next_id += 1
        self.socket.send_text(json.dumps(message))
        return self.answer(message["id"])

    def answer(self, wanted_id) -> dict:
        while True:
            reply = self.receive()
            if reply["type"] == "view":
                self.view = reply
                continue
            if reply.get("id") == wanted_id or reply.get("id") is None and reply["type"] == "error":
                if reply["type"] == "ack":
                    self.view = self.receive()  # every change is followed by the new view
                return reply


def have_chromium() -> bool:
    return CHROMIUM.exists() and shutil.which(str(CHROMIUM)) is not None


CLI = "import sys; from svfb.cli import main; sys.exit(main(sys.argv[1:]))"


def svfb(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=timeout
    )


class Server:
    """``svfb teach`` in a subprocess, on a free port of 127.0.0.1."""

    def __init__(self, *args: str, port: int = 0) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-c", CLI, "teach", "--port", str(port), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            stdin=subprocess.DEVNULL,
        )
        self.lines = []
        deadline = time.time() + 60
        while time.time() < deadline:
            line = self.process.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            found = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
            if found:
                self.port = int(found.group(1))
                return
        self.process.kill()
        raise AssertionError("svfb teach did not print its address:\n" + "".join(self.lines))

    def tab(self):
        return connect(f"ws://127.0.0.1:{self.port}/ws", open_timeout=10)

    def stop(self, sig=signal.SIGTERM) -> None:
        self.process.send_signal(sig)
        self.process.wait(timeout=20)
