"""Limits that bound what one participant (or anyone with the study link) can cost the server."""

from __future__ import annotations

import json

import pytest
from lab_protocols import SMALL_STUDY
from starlette.websockets import WebSocketDisconnect
from test_lab_server import ADMIN, bearer, events_of, greeted, join, make_client, send, to_teaching

import svfb.lab.server as lab_server
from svfb.lab.remote import LabServerProcess
from svfb.lab.server import (
    MAX_FRAME_BYTES,
    MAX_REFUSED_IN_A_ROW,
    MAX_SOCKETS_PER_PARTICIPANT,
    RateLimit,
    uvicorn_options,
)
from svfb.teach.server import MAX_MESSAGE_CHARS


def test_sockets_per_participant_are_capped(client, study):
    pid, token = join(client)
    to_teaching(client, pid, token)
    url = f"/ws?participant={pid}&token={token}"
    opened = [client.websocket_connect(url) for _ in range(MAX_SOCKETS_PER_PARTICIPANT)]
    try:
        for socket in opened:
            socket.__enter__()
            assert json.loads(socket.receive_text())["type"] == "welcome"
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect(url) as extra:
                extra.receive_text()
    finally:
        for socket in opened:
            socket.__exit__(None, None, None)
    with client.websocket_connect(url) as again:  # closed ones are counted out
        assert json.loads(again.receive_text())["type"] == "welcome"


def test_repeated_refused_messages_close_the_socket(client, study):
    pid, token = join(client)
    state = to_teaching(client, pid, token)
    wrong = (state["schedule"][0] + 1) % 6
    before = events_of(study)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        for n in range(MAX_REFUSED_IN_A_ROW - 1):
            assert send(socket, {"type": "place", "object": wrong, "id": n})["type"] == "error"
        # An accepted message between refusals starts the count again.
        assert (
            send(socket, {"type": "place", "object": state["schedule"][0], "id": "ok"})["type"]
            == "ack"
        )
        for n in range(MAX_REFUSED_IN_A_ROW):
            assert send(socket, {"type": "pace", "pace": "timed", "id": n})["type"] == "error"
        closing = json.loads(socket.receive_text())
        assert "connection is closed" in closing["message"]
        with pytest.raises(WebSocketDisconnect):
            socket.receive_text()
    assert events_of(study) == before + 1


def test_a_rate_limited_long_message_is_not_parsed(client, study, monkeypatch):
    calls = []
    real = lab_server.strict_json.loads
    monkeypatch.setattr(lab_server.strict_json, "loads", lambda text: calls.append(1) or real(text))
    text = json.dumps({"type": "act", "id": 1, "pad": "x" * 100_000})
    assert lab_server._message_id(text) is None and calls == []
    assert lab_server._message_id('{"type": "act", "id": 7}') == 7


def test_joins_are_rate_limited_and_a_refused_join_stores_nothing(study):
    with make_client(study, join_limit=RateLimit(rate=0.001, burst=3)) as client:
        for _ in range(3):
            join(client)
        refused = client.post("/api/join")
        assert refused.status_code == 429 and "\n" not in refused.json()["error"]
    assert len(study.participants()) == 3


def test_a_get_of_the_study_link_enrols_no_one(client, study):
    page = client.get("/join?PROLIFIC_PID=someone")
    assert page.status_code == 200 and "Join the study" in page.text
    assert study.participants() == []
    # A form on another site posting to it is refused by its Origin.
    foreign = client.post("/join", headers={"Origin": "http://evil.example"})
    assert foreign.status_code == 403 and study.participants() == []
    joined = client.post("/join", follow_redirects=False)
    assert joined.status_code == 303 and "token=" in joined.headers["location"]
    assert len(study.participants()) == 1


def test_the_admin_page_reissues_a_personal_link(client, study):
    pid, old = join(client)
    reply = client.post(f"/admin/api/link/{pid}", headers=bearer(ADMIN))
    link = reply.json()["link"]
    new = link.split("token=")[1]
    assert client.get(f"/p/{pid}/api/state", headers=bearer(new)).status_code == 200
    assert client.get(f"/p/{pid}/api/state", headers=bearer(old)).status_code == 403
    assert client.post(f"/admin/api/link/{pid}", headers=bearer(old)).status_code == 401


def test_uvicorn_refuses_frames_beyond_the_message_limit_unread(tmp_path):
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    assert uvicorn_options()["ws_max_size"] == MAX_FRAME_BYTES == MAX_MESSAGE_CHARS
    protocol = tmp_path / "small.toml"
    protocol.write_text(SMALL_STUDY)
    with LabServerProcess(protocol, tmp_path / "study.db") as server:
        import urllib.request

        def post(path: str, body: dict, token: str | None = None) -> dict:
            headers = {"Content-Type": "application/json"}
            if token:
                headers["Authorization"] = f"Bearer {token}"
            request = urllib.request.Request(
                server.url + path, json.dumps(body).encode(), headers, method="POST"
            )
            with urllib.request.urlopen(request, timeout=10) as response:
                return json.loads(response.read())

        joined = post("/api/join", {})
        pid, token = joined["participant"], joined["token"]
        post(f"/p/{pid}/api/consent", {"agree": True}, token)
        post(f"/p/{pid}/api/start", {"condition": 0}, token)
        address = server.url.replace("http://", "ws://")
        with connect(f"{address}/ws?participant={pid}&token={token}", max_size=None) as socket:
            json.loads(socket.recv(timeout=10))
            socket.send("x" * (4 * MAX_FRAME_BYTES))
            with pytest.raises(ConnectionClosed) as closed:
                for _ in range(10):
                    socket.recv(timeout=10)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009  # too big


@pytest.mark.parametrize(
    "text, words",
    [
        ('{"type": "feedback", "value": NaN, "id": 9}', "NaN is not a number"),
        ('{"type": "feedback", "value": -Infinity, "id": 9}', "-Infinity is not a number"),
        ('{"type": "feedback", "value": 1e400, "id": 9}', "out of range"),
        ('{"type": "place", "id": 9, "object": 1' + "0" * 5000 + "}", "5001 digits"),
    ],
)
def test_numbers_json_does_not_allow_are_one_line_on_the_lab_socket(client, study, text, words):
    pid, token = join(client)
    state = to_teaching(client, pid, token)
    before = events_of(study)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        socket.send_text(text)
        reply = json.loads(socket.receive_text())
        assert reply["type"] == "error" and words in reply["message"], reply
        assert "\n" not in reply["message"]
        # The socket stays open and the next message is taken.
        placed = send(socket, {"type": "place", "object": state["schedule"][0], "id": 1})
        assert placed["type"] == "ack"
    assert events_of(study) == before + 1


def test_after_a_full_disk_is_freed_the_next_lab_signal_is_taken(client, study, monkeypatch):
    from svfb.errors import StoreError
    from svfb.teach.store import EventStore

    real = EventStore.append
    full = {"on": False}

    def append(self, *arguments, **keywords):
        if full["on"]:
            raise StoreError(f"could not write to {self.path}: database or disk is full")
        return real(self, *arguments, **keywords)

    monkeypatch.setattr(EventStore, "append", append)
    pid, token = join(client)
    state = to_teaching(client, pid, token)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        assert send(socket, {"type": "place", "object": state["schedule"][0], "id": 1})["type"] == (
            "ack"
        )
        full["on"] = True
        refused = send(socket, {"type": "act", "id": 2})
        assert refused["type"] == "error" and "full" in refused["message"], refused
        assert "restart" not in refused["message"] and "\n" not in refused["message"]
        full["on"] = False  # the disk has room again
        assert send(socket, {"type": "act", "id": 3})["type"] == "ack"
        assert send(socket, {"type": "feedback", "value": 1, "id": 4})["type"] == "ack"


def test_the_lab_serves_the_favicon(client):
    """Browsers ask for /favicon.ico before reading the page's link: no 404 on any page."""
    for path in ("/favicon.ico", "/static/favicon.svg"):
        reply = client.get(path)
        assert reply.status_code == 200, path
        assert reply.headers["content-type"].startswith("image/svg+xml")
