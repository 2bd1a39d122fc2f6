"""The lab's consoles are participants' consoles: the protocol's transparency, checked in one
line, and what a participant's socket and frame are sent."""

from __future__ import annotations

import json

import pytest
from lab_protocols import SMALL_STUDY
from participant_view import RESEARCHERS_ONLY, keys_of
from test_lab_server import bearer, greeted, join, make_client, send, to_teaching

from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import ProtocolError, parse_protocol


def with_transparency(study: str | None = None, first: str | None = None) -> str:
    """SMALL_STUDY with a study-wide transparency and one for its first condition."""
    text = SMALL_STUDY
    if study is not None:
        text = text.replace("gestures = 10\n", f'gestures = 10\ntransparency = "{study}"\n', 1)
    if first is not None:
        text = text.replace(
            'id = "svfb"\nlearner = "svfb"\n',
            f'id = "svfb"\nlearner = "svfb"\ntransparency = "{first}"\n',
            1,
        )
    return text


def test_transparency_is_none_unless_the_study_or_its_condition_chooses():
    conditions = lambda text: [c.transparency for c in parse_protocol(text, "s.toml").conditions]  # noqa: E731
    assert conditions(SMALL_STUDY) == ["none", "none"]
    assert conditions(with_transparency("robot-screen")) == ["robot-screen", "robot-screen"]
    assert conditions(with_transparency(first="robot-screen")) == ["robot-screen", "none"]
    assert conditions(with_transparency("robot-screen", "none")) == ["none", "robot-screen"]


@pytest.mark.parametrize(
    ("text", "key"),
    [
        (with_transparency("full"), "study.transparency"),
        (with_transparency(first="heatmap"), "conditions[0].transparency"),
    ],
)
def test_an_unknown_transparency_is_one_line_naming_its_key(text, key):
    with pytest.raises(ProtocolError) as caught:
        parse_protocol(text, "s.toml")
    message = str(caught.value)
    assert "\n" not in message and f"{key}: must be one of none, robot-screen" in message
    assert message.startswith("s.toml:")


def test_a_participants_console_socket_and_frame_show_only_what_the_study_chooses(tmp_path):
    study = StudyDatabase(
        tmp_path / "study.db", parse_protocol(with_transparency(first="robot-screen"), "s.toml")
    )
    try:
        with make_client(study) as client:
            pid, token = join(client)
            state = to_teaching(client, pid, token)
            condition = study.participant(pid).conditions[0]
            frame = client.get(f"/p/{pid}/console/", headers=bearer(token)).text
            assert 'data-audience="participant"' in frame and 'id="heatmap"' not in frame
            with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
                greeted(socket)
                socket.send_text(json.dumps({"type": "view", "id": 1}))
                view = json.loads(socket.receive_text())
                assert send(socket, {"type": "digest", "id": 2})["type"] == "error"
                wanted = state["schedule"][0]
                assert send(socket, {"type": "place", "object": wanted, "id": 3})["type"] == "ack"
                placed = json.loads(socket.receive_text())
    finally:
        study.close()
    for shown in (view, placed):
        assert shown["type"] == "view"
        assert not keys_of(shown) & RESEARCHERS_ONLY, keys_of(shown) & RESEARCHERS_ONLY
        assert shown["audience"]["participant"] is True
    expected = "robot-screen" if condition == "svfb" else "none"
    assert placed["audience"]["transparency"] == expected
    assert (placed["perceived"] is not None) == (expected == "robot-screen")
    if placed["perceived"] is not None:
        assert "index" not in placed["perceived"]
