"""The study server: each participant through the study, the security rules, limits, a full disk."""

from __future__ import annotations

import json
import sqlite3

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from svfb.lab.database import StudyDatabase
from svfb.lab.server import RateLimit, StudyServer, admin_progress, create_lab_app
from svfb.teach.access import AccessPolicy
from svfb.teach.server import MAX_MESSAGE_CHARS

ADMIN = "admin-token-for-tests-0123456789"
JOIN = "join-token-for-tests-0123456789"


def make_client(study: StudyDatabase, **options) -> TestClient:
    server = StudyServer(study, ADMIN, **options)
    # The test client calls itself "testserver"; it is this machine's only name here.
    return TestClient(create_lab_app(server, AccessPolicy(frozenset({"testserver"}))))


def join(client: TestClient, query: str = "") -> tuple[str, str]:
    reply = client.post(f"/api/join{query}")
    assert reply.status_code == 200, reply.text
    return reply.json()["participant"], reply.json()["token"]


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def events_of(study: StudyDatabase) -> int:
    return sum(s.events for s in study.store.sessions())


def to_teaching(client: TestClient, pid: str, token: str) -> dict:
    assert client.post(
        f"/p/{pid}/api/consent", json={"agree": True}, headers=bearer(token)
    ).is_success
    reply = client.post(f"/p/{pid}/api/start", json={"condition": 0}, headers=bearer(token))
    assert reply.status_code == 200, reply.text
    return reply.json()


def test_a_participant_goes_from_consent_to_the_first_condition(client, study):
    pid, token = join(client)
    state = client.get(f"/p/{pid}/api/state", headers=bearer(token)).json()
    assert state["step"] == "consent" and state["text"] == study.protocol.consent
    state = to_teaching(client, pid, token)
    assert state["step"] == "teaching" and state["placed"] == 0
    assert state["schedule"] == study.protocol.schedule(
        study.protocol.condition(study.participant(pid).conditions[0]),
        study.participant(pid).presentation_order,
    )


def test_platform_ids_are_stored_and_a_repeated_id_is_answered_as_a_new_one(tmp_path):
    from lab_protocols import SMALL_STUDY

    from svfb.lab.protocol import parse_protocol

    text = SMALL_STUDY.replace(
        "gestures = 10",
        'gestures = 10\nparticipant_param = "PROLIFIC_PID"\nstudy_param = "STUDY_ID"\n'
        'session_param = "SESSION_ID"',
    )
    study = StudyDatabase(tmp_path / "s.db", parse_protocol(text))
    try:
        with make_client(study) as client:
            query = "?PROLIFIC_PID=abc123&STUDY_ID=st-1&SESSION_ID=se-9"
            first = client.post(f"/api/join{query}")
            again = client.post(f"/api/join{query}")
            # The same answer either way: whether an id takes part is never told.
            assert first.status_code == again.status_code == 200
            assert first.json().keys() == again.json().keys()
            assert first.json()["participant"] != again.json()["participant"]
            bad = client.post("/api/join?PROLIFIC_PID=a%20b")
            assert bad.status_code == 400 and "\n" not in bad.json()["error"]
        records = study.participants()
        assert [(r.platform_id, r.platform_study, r.platform_session) for r in records] == [
            ("abc123", "st-1", "se-9")
        ] * 2
        progress = admin_progress(StudyServer(study, ADMIN))["participants"]
        assert [row["repeated_platform_id"] for row in progress] == [True, True]
    finally:
        study.close()


def test_no_participant_reads_or_changes_another_s_data(client, study):
    alice, alice_token = join(client)
    bob, bob_token = join(client)
    for path in ("api/state", ""):
        assert client.get(f"/p/{bob}/{path}").status_code == 401  # no token
        assert client.get(f"/p/{bob}/{path}", headers=bearer(alice_token)).status_code == 403
        assert client.get(f"/p/{bob}/{path}?token={alice_token}").status_code == 403
    refused = client.post(
        f"/p/{bob}/api/consent", json={"agree": True}, headers=bearer(alice_token)
    )
    assert refused.status_code == 403 and "\n" not in refused.json()["error"]
    assert study.participant(bob).state == "enrolled"
    # Alice's cookie names Alice: it is no key to Bob's pages.
    client.cookies.set("svfb_lab", f"{alice}:{alice_token}")
    assert client.get(f"/p/{bob}/api/state").status_code == 401
    assert client.get(f"/p/{alice}/api/state").status_code == 200
    client.cookies.clear()
    # Bob's console socket, with Alice's token, or with none.
    to_teaching(client, bob, bob_token)
    before = events_of(study)
    for query in (f"?participant={bob}&token={alice_token}", f"?participant={bob}"):
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect(f"/ws{query}") as socket:
                socket.receive_text()
    client.cookies.set("svfb_lab", f"{alice}:{alice_token}")
    with pytest.raises(WebSocketDisconnect):  # Alice's own cookie: she teaches nothing yet
        with client.websocket_connect("/ws") as socket:
            socket.receive_text()
    client.cookies.clear()
    assert events_of(study) == before


def test_the_admin_page_needs_its_own_token(client, study):
    pid, token = join(client)
    assert client.get("/admin/api/progress").status_code == 401
    assert client.get("/admin/api/progress", headers=bearer("wrong-" + ADMIN)).status_code == 401
    assert client.get("/admin/api/progress", headers=bearer(token)).status_code == 401
    assert client.get(f"/admin/?token={token}").status_code == 401
    progress = client.get("/admin/api/progress", headers=bearer(ADMIN)).json()
    assert [p["participant"] for p in progress["participants"]] == [pid]
    assert client.get(f"/admin/?token={ADMIN}").status_code == 200
    # The page's own requests carry the cookie it set.
    assert client.get("/admin/api/progress").status_code == 200


def test_host_and_origin_are_checked(client):
    wrong_host = client.get("/join", headers={"Host": "evil.example"})
    assert wrong_host.status_code == 403
    refused = client.post("/api/join", headers={"Origin": "http://evil.example"})
    assert refused.status_code == 403
    # Each refusal is one line naming the lab's own command and pages, not the console's.
    for response in (wrong_host, refused):
        assert "\n" not in response.text.strip()
        assert "svfb teach" not in response.text and "console" not in response.text
    assert "svfb lab serve" in wrong_host.text and "the study" in refused.text


def test_joining_beyond_loopback_needs_the_study_link(study):
    with make_client(study, join_token=JOIN) as client:
        assert client.post("/api/join").status_code == 401
        assert client.post("/api/join?token=not-it").status_code == 401
        assert client.post(f"/api/join?token={JOIN}").status_code == 200


def greeted(socket) -> None:
    welcome = json.loads(socket.receive_text())
    assert welcome["type"] == "welcome" and welcome["role"] == "teacher"
    json.loads(socket.receive_text())  # the view


def send(socket, message: dict) -> dict:
    socket.send_text(json.dumps(message))
    while True:
        reply = json.loads(socket.receive_text())
        if reply["type"] == "error" and reply.get("id") is None:
            return reply  # a message too long or malformed to have its id read
        if reply.get("id") == message.get("id") and reply["type"] in ("ack", "error"):
            return reply


def test_the_console_follows_the_protocol_and_its_limits(study):
    # Nine messages in all: consent, start, and seven in the console; the tenth waits.
    with make_client(study, limit=RateLimit(rate=0.001, burst=9)) as client:
        pid, token = join(client)
        state = to_teaching(client, pid, token)
        with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
            greeted(socket)
            teach_within_limits(socket, study, state)


def wanted_first(state: dict) -> int:
    return state["schedule"][0]


def teach_within_limits(socket, study: StudyDatabase, state: dict) -> None:
    wrong = (state["schedule"][0] + 1) % 6
    before = events_of(study)
    reply = send(socket, {"type": "place", "object": wrong, "id": 1})
    assert reply["type"] == "error" and "presents the" in reply["message"]
    assert "present all 6" in send(socket, {"type": "end", "id": 2})["message"]
    assert "protocol" in send(socket, {"type": "pace", "pace": "timed", "id": 3})["message"]
    assert "next condition" in send(socket, {"type": "new_session", "id": 4})["message"]
    huge = send(socket, {"type": "act", "id": 5, "pad": "x" * (MAX_MESSAGE_CHARS + 1)})
    assert huge["type"] == "error" and "too long" in huge["message"]
    random = send(socket, {"type": "place", "object": "random", "id": 6})
    assert random["type"] == "error" and "presents the" in random["message"]
    assert events_of(study) == before  # every refusal above stored nothing
    assert send(socket, {"type": "place", "object": wanted_first(state), "id": 8})["type"] == "ack"
    assert events_of(study) == before + 1
    limited = send(socket, {"type": "act", "id": 7})
    assert limited["type"] == "error" and limited["limited"]
    assert events_of(study) == before + 1  # nothing stored


class FullAfterFirstWrite:
    """A connection whose disk fills after the first statement of a write: SQLite's SQLITE_FULL."""

    def __init__(self, connection) -> None:
        self.connection = connection
        self.writes = 0

    def execute(self, sql: str, *arguments):
        if sql.lstrip().upper().startswith(("INSERT", "UPDATE")):
            self.writes += 1
            if self.writes > 1:
                raise sqlite3.OperationalError("database or disk is full")
        return self.connection.execute(sql, *arguments)

    def __getattr__(self, name: str):
        return getattr(self.connection, name)


def test_a_full_disk_is_one_line_and_nothing_half_written(client, study):
    pid, token = join(client)
    real = study._db
    study._db = FullAfterFirstWrite(real)  # the consent row goes in, its state change fails
    try:
        reply = client.post(f"/p/{pid}/api/consent", json={"agree": True}, headers=bearer(token))
    finally:
        study._db = real
    assert reply.status_code == 503
    message = reply.json()["error"]
    assert "full" in message and "\n" not in message
    assert study.participant(pid).state == "enrolled"
    assert real.execute("SELECT COUNT(*) FROM lab_consents").fetchone()[0] == 0
    # The disk has room again: the same request is taken, with no restart.
    again = client.post(f"/p/{pid}/api/consent", json={"agree": True}, headers=bearer(token))
    assert again.status_code == 200, again.text
    assert study.participant(pid).state != "enrolled"
    assert real.execute("SELECT COUNT(*) FROM lab_consents").fetchone()[0] == 1


def test_bad_request_bodies_are_one_line(client):
    pid, token = join(client)
    for body in (b"[1, 2]", b"not json", b"x" * 20_000):
        reply = client.post(f"/p/{pid}/api/consent", content=body, headers=bearer(token))
        assert reply.status_code in (400, 413) and "\n" not in reply.json()["error"]
    reply = client.post(
        f"/p/{pid}/api/answers", json={"questionnaire": "sus"}, headers=bearer(token)
    )
    assert reply.status_code == 400


class RecordingOutlet:
    """Stands in for the LSL outlet: keeps what it is asked to send."""

    def __init__(self) -> None:
        self.markers: list[tuple[str, int, str]] = []

    def push(self, participant: str, session: int, kind: str, payload: dict) -> None:
        self.markers.append((participant, session, kind))


def test_every_committed_event_is_sent_as_a_marker(study):
    outlet = RecordingOutlet()
    with make_client(study, outlet=outlet) as client:
        pid, token = join(client)
        state = to_teaching(client, pid, token)
        with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
            greeted(socket)
            placed = send(socket, {"type": "place", "object": state["schedule"][0], "id": 1})
            acted = send(socket, {"type": "act", "id": 2})
            send(socket, {"type": "feedback", "value": 1, "id": 3})
    kinds = [kind for who, _, kind in outlet.markers if who == pid]
    assert kinds == ["open", "object", "act", "feedback"]
    assert placed["type"] == acted["type"] == "ack"


def test_a_closed_tab_comes_back_where_it_was(client, study):
    pid, token = join(client)
    state = to_teaching(client, pid, token)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        assert (
            send(socket, {"type": "place", "object": state["schedule"][0], "id": 1})["type"]
            == "ack"
        )
        assert send(socket, {"type": "act", "id": 2})["type"] == "ack"
    # The participant's cookie alone takes them back, to the robot waiting for feedback.
    client.cookies.set("svfb_lab", f"{pid}:{token}")
    assert client.get(f"/p/{pid}/api/state").json()["step"] == "teaching"
    with client.websocket_connect("/ws") as socket:
        assert json.loads(socket.receive_text())["role"] == "teacher"
        view = json.loads(socket.receive_text())
    assert view["phase"] == "feedback" and view["counters"]["trial"] == 1


def test_the_completion_redirect_carries_the_code(tmp_path):
    from lab_protocols import SMALL_STUDY

    from svfb.lab.protocol import parse_protocol

    text = SMALL_STUDY.replace(
        "gestures = 10",
        'gestures = 10\ncompletion_redirect = "https://platform.example/done?cc={code}&who={participant}"',
    )
    study = StudyDatabase(tmp_path / "s.db", parse_protocol(text))
    try:
        study.enroll("p-1")
        done = StudyServer(study, ADMIN)._completion(study.participant("p-1"), "C0DE")
    finally:
        study.close()
    assert done == {
        "code": "C0DE",
        "redirect": "https://platform.example/done?cc=C0DE&who=p-1",
        "debrief": "",
    }
