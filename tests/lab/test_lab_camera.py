"""A lab condition taught by camera: the protocol key, the consent text, `lab check`, the
simulated participants and the server's checks on the camera's messages."""

from __future__ import annotations

import hashlib
import itertools
import subprocess
import sys

import numpy as np
import pytest
from lab_protocols import SMALL_STUDY
from test_lab_server import bearer, events_of, greeted, join, make_client, send, to_teaching

from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import CAMERA_CONSENT, ProtocolError, parse_protocol
from svfb.lab.simulated import fill_study
from svfb.signals.posing_teacher import PosingTeacher
from svfb.teach import modes
from svfb.teach.modes.camera import HAND_POSE, HEAD, CameraSession

CAMERA_STUDY = SMALL_STUDY.replace(
    'id = "svfb"\nlearner = "svfb"\nstate_space = "small"',
    'id = "camera"\nlearner = "svfb"\nstate_space = "small"\nsignal = "camera"\n'
    'grounding = "clustering"',
)


def test_a_camera_condition_is_read_and_the_consent_names_the_camera():
    assert CAMERA_STUDY != SMALL_STUDY
    protocol = parse_protocol(CAMERA_STUDY, "camera.toml")
    camera = protocol.condition("camera")
    assert (camera.signal, camera.grounding) == ("camera", "clustering")
    assert protocol.consent == f"You agree to take part.\n\n{CAMERA_CONSENT}"
    for words in ("camera", "never leaves", "no picture or video is sent or stored", "21"):
        assert words in protocol.consent
    # Without the camera, the consent is the protocol's own text.
    assert parse_protocol(SMALL_STUDY).consent == "You agree to take part."


def test_the_camera_in_the_practice_round_alone_is_named_in_the_consent():
    text = SMALL_STUDY.replace(
        "[consent]",
        '[practice]\nlearner = "fb"\nstate_space = "small"\nsignal = "camera"\n\n[consent]',
    )
    protocol = parse_protocol(text)
    assert protocol.practice is not None and protocol.practice.signal == "camera"
    assert protocol.consent.endswith(CAMERA_CONSENT)


@pytest.mark.parametrize(
    "old, new, words",
    [
        ('signal = "camera"', 'signal = "webcam"', "must be one of gesture, strokes, camera"),
        ('signal = "camera"\n', "", 'grounding: applies only to signal = "strokes" or "camera"'),
        ('grounding = "clustering"', 'grounding = "kinect"', "must be one of feedback, clustering"),
    ],
)
def test_a_bad_camera_condition_is_one_line(old, new, words):
    assert old in CAMERA_STUDY
    with pytest.raises(ProtocolError) as error:
        parse_protocol(CAMERA_STUDY.replace(old, new, 1), "c.toml")
    message = str(error.value)
    assert words in message and "\n" not in message and message.startswith("c.toml:")


def test_lab_check_says_the_camera_is_used_and_refuses_a_bad_signal(tmp_path):
    good, bad = tmp_path / "camera.toml", tmp_path / "bad.toml"
    good.write_text(CAMERA_STUDY)
    bad.write_text(CAMERA_STUDY.replace('signal = "camera"', 'signal = "video"'))

    def check(path):
        return subprocess.run(
            [sys.executable, "-m", "svfb.cli", "lab", "check", str(path)],
            capture_output=True,
            text=True,
            timeout=120,
        )

    ok = check(good)
    assert ok.returncode == 0, ok.stderr
    assert "the camera in camera; the consent text says what it records" in ok.stdout
    refused = check(bad)
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    (line,) = refused.stderr.strip().splitlines()
    assert "conditions[0].signal: must be one of gesture, strokes, camera, got 'video'" in line


def test_simulated_participants_teach_by_camera_and_it_replays(tmp_path):
    protocol = parse_protocol(CAMERA_STUDY, "camera.toml")
    database = StudyDatabase(tmp_path / "study.db", protocol)
    try:
        ids = fill_study(database, 2, seed=4)
        (digest,) = {row[0] for row in database._rows("SELECT text_sha256 FROM lab_consents")}
        assert digest == hashlib.sha256(protocol.consent.encode()).hexdigest()
        camera_sessions = 0
        assert len(ids) == 2
        for reference in database.condition_sessions():
            settings = database.session_settings_of(reference.session)
            events = database.store.events(reference.session)
            kinds = [e.kind for e in events]
            if database.condition(reference).signal != "camera":
                assert settings.signals == "palette" and HEAD not in kinds
                continue
            camera_sessions += 1
            assert settings.signals == "camera"
            # Every feedback is a nod or shake stored right before it; every guided
            # act is a hand pose stored right before it.
            assert kinds.count(HEAD) == kinds.count("feedback") > 0
            assert all(
                b.kind == "feedback" for a, b in itertools.pairwise(events) if a.kind == HEAD
            )
            assert kinds.count(HAND_POSE) > 0
            assert all(
                b.kind == "act" for a, b in itertools.pairwise(events) if a.kind == HAND_POSE
            )
            # Rebuilding checks every logged act, and every pose's reading, against the log.
            live = modes.rebuilt(database.store, reference.session, events)
            assert isinstance(live, CameraSession)
            assert live.view()["camera"]["poses_read"] == kinds.count(HAND_POSE)
        assert camera_sessions == 2
    finally:
        database.close()


def test_the_camera_s_messages_follow_the_protocol_and_stop_at_a_withdrawal(tmp_path):
    study = StudyDatabase(tmp_path / "camera.db", parse_protocol(CAMERA_STUDY, "camera.toml"))
    try:
        with make_client(study) as client:
            pid, token = join(client)
            assert study.participant(pid).conditions[0] == "camera"
            state = client.get(f"/p/{pid}/api/state", headers=bearer(token)).json()
            assert state["step"] == "consent" and CAMERA_CONSENT in state["text"]
            state = to_teaching(client, pid, token)
            pose, _ = PosingTeacher(9, np.random.default_rng(0)).draw_for(0)
            hands = pose.to_json()["hands"]
            with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
                greeted(socket)
                place = {"type": "place", "object": state["schedule"][0], "id": 1}
                assert send(socket, place)["type"] == "ack"
                assert send(socket, {"type": "pose", "hands": hands, "id": 2})["type"] == "ack"
                head = {"type": "head", "value": 1, "start": 3.0, "time": 3.5, "id": 3}
                assert send(socket, head)["type"] == "ack"
                stored = events_of(study)
                (session,) = [s.session for s in study.condition_sessions()]
                kinds = [e.kind for e in study.store.events(session)][-4:]
                assert kinds == [HAND_POSE, "act", HEAD, "feedback"]
                study.withdraw(pid)
                # A pose after the withdrawal is refused before the console stores it.
                reply = send(socket, {"type": "pose", "hands": hands, "id": 4})
                assert reply["type"] == "error" and "withdrawn and deleted" in reply["message"]
            assert stored > 0 and events_of(study) == 0
    finally:
        study.close()


def test_remote_participants_teach_a_camera_condition_through_the_server(tmp_path):
    from svfb.lab.remote import HumanDelays, LabServerProcess, run_participants

    path, db = tmp_path / "camera.toml", tmp_path / "study.db"
    path.write_text(CAMERA_STUDY)
    protocol = parse_protocol(CAMERA_STUDY)
    with LabServerProcess(path, db) as server:
        (log,) = run_participants(server.url, protocol, 1, seed=2, delays=HumanDelays(0, 0, 0))
    assert log.code is not None
    study = StudyDatabase(db)
    try:
        for reference in study.condition_sessions():
            kinds = [e.kind for e in study.store.events(reference.session)]
            camera = study.condition(reference).signal == "camera"
            assert (kinds.count(HEAD) == kinds.count("feedback") > 0) == camera
            assert (HAND_POSE in kinds) == camera
    finally:
        study.close()
