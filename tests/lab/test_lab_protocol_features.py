"""The protocol's keys for studies with people: practice, instructions, time limits, forms,
debrief, crowd parameters, drawn strokes, and the palette's size against the task's actions."""

from __future__ import annotations

import subprocess
import sys

import pytest
from lab_protocols import PEOPLE_STUDY, SMALL_STUDY
from test_lab_enforcement import Clock
from test_lab_server import bearer, greeted, join, make_client, send, to_teaching

from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import ProtocolError, parse_protocol


def test_the_people_study_reads_whole():
    protocol = parse_protocol(PEOPLE_STUDY)
    assert protocol.practice is not None and protocol.practice.presentations == 1
    assert protocol.schedule(protocol.practice, 1) == [5]  # the first of its order only
    assert [c.signal for c in protocol.conditions] == ["gesture", "strokes"]
    assert protocol.asked_at_start == ("about-you",)
    assert protocol.after_each_condition == ("nasa-tlx", "ease")
    assert protocol.at_end == ("sus",) and protocol.asked_at_end == ("sus", "comments")
    assert "two ways" in protocol.debrief and protocol.abandon_after == 90.0


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("gestures = 10", "gestures = 6", "study.gestures: 6 gestures cannot guide the 9 actions"),
        (
            'state_space = "small"\n\n[[conditions]]\nid = "fb"',
            'state_space = "small"\ngrounding = "clustering"\n\n[[conditions]]\nid = "fb"',
            'applies only to signal = "strokes"',
        ),
        (
            'id = "fb"\nlearner = "fb"',
            'id = "fb"\nlearner = "fb"\nat_time_limit = "end"',
            "needs a time_limit",
        ),
        (
            'id = "fb"\nlearner = "fb"',
            'id = "fb"\nlearner = "fb"\ntime_limit = 0',
            "must be minutes above 0",
        ),
        (
            'id = "fb"\nlearner = "fb"',
            'id = "fb"\nlearner = "fb"\nat_time_limit = "stop"',
            "must be one of end, notify",
        ),
        (
            "seed = 3",
            "seed = 3\nabandon_after = -1",
            "study.abandon_after: must be minutes above 0",
        ),
        ("seed = 3", 'seed = 3\ndecline_redirect = "javascript:x"', "must be an http(s) URL"),
        ("seed = 3", 'seed = 3\nstudy_param = "a b"', "must be a URL parameter name"),
        # A placeholder the server does not fill in would reach the platform as written.
        (
            "seed = 3",
            'seed = 3\ncompletion_redirect = "https://p.example/done?cc={cod}"',
            "study.completion_redirect: {cod} is not filled in; only {code} and {participant}",
        ),
        (
            "seed = 3",
            'seed = 3\ndecline_redirect = "https://p.example/no?cc={code}"',
            "study.decline_redirect: {code} is not filled in; only {participant} is",
        ),
        # The link's own token, or one parameter read as two ids, would store the wrong id.
        (
            "seed = 3",
            'seed = 3\nparticipant_param = "token"',
            "study.participant_param: 'token' is the study link's own parameter",
        ),
        (
            "seed = 3",
            'seed = 3\nparticipant_param = "PID"\nsession_param = "PID"',
            "study.session_param: 'PID' is already participant_param",
        ),
        ('at_end = ["sus"]', 'at_end = ["sus"]\nat_start = ["sus"]', "at_start lists [[form]] ids"),
    ],
)
def test_each_new_key_is_checked_in_one_line(old, new, words):
    assert old in SMALL_STUDY
    with pytest.raises(ProtocolError) as error:
        parse_protocol(SMALL_STUDY.replace(old, new, 1), "s.toml")
    assert words in str(error.value) and "\n" not in str(error.value)
    assert str(error.value).startswith("s.toml:")


@pytest.mark.parametrize(
    "item, words",
    [
        ('{ id = "a", text = "A", kind = "date" }', "kind must be one of text, number, choice"),
        (
            '{ id = "a", text = "A", kind = "choice", options = ["x"] }',
            "two or more different strings",
        ),
        (
            '{ id = "a", text = "A", kind = "choice", options = ["x", "y"], expect = "z" }',
            "names one of its options",
        ),
        ('{ id = "a", text = "A", kind = "text", min = 1 }', 'for kind = "number"'),
        ('{ id = "a", text = "A", kind = "number", min = 5, max = 1 }', "min is above max"),
        ('{ id = "a", text = "A", colour = "red" }', "must be a table of"),
    ],
)
def test_form_items_are_checked(item, words):
    text = SMALL_STUDY.replace('at_end = ["sus"]', 'at_end = ["sus", "f"]') + (
        f'\n[[form]]\nid = "f"\nitems = [{item}]\n'
    )
    with pytest.raises(ProtocolError, match=r"form\[0\]\.items") as error:
        parse_protocol(text)
    assert words in str(error.value)


@pytest.mark.parametrize("command", [["check"], ["simulate", "--participants", "1"]])
def test_svfb_lab_check_refuses_too_few_gestures_in_one_line(tmp_path, command):
    """``check`` says so; ``simulate`` (which once died with an IndexError) too, before it starts."""
    path = tmp_path / "few.toml"
    path.write_text(SMALL_STUDY.replace("gestures = 10", "gestures = 6"))
    db = tmp_path / "study.db"
    extra = ["--db", str(db)] if command[0] == "simulate" else []
    done = subprocess.run(
        [sys.executable, "-m", "svfb.cli", "lab", command[0], str(path), *command[1:], *extra],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert "6 gestures cannot guide the 9 actions of condition 'svfb'" in line
    assert not db.exists()


TIMED = SMALL_STUDY.replace(
    'id = "svfb"\nlearner = "svfb"', 'id = "svfb"\nlearner = "svfb"\ntime_limit = 5'
).replace(
    'id = "fb"\nlearner = "fb"',
    'id = "fb"\nlearner = "fb"\ntime_limit = 5\nat_time_limit = "notify"',
)


@pytest.mark.parametrize("design_row, ends", [(0, True), (1, False)])
def test_at_the_time_limit_a_condition_ends_or_the_page_says_so(tmp_path, design_row, ends):
    clock = Clock()
    study = StudyDatabase(tmp_path / "timed.db", parse_protocol(TIMED), clock=clock)
    try:
        with make_client(study) as client:
            if design_row == 1:
                join(client)  # the first row goes to someone else
            pid, token = join(client)
            state = to_teaching(client, pid, token)
            assert state["time_left"] == 300.0
            with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
                greeted(socket)
                assert (
                    send(socket, {"type": "place", "object": state["schedule"][0], "id": 1})["type"]
                    == "ack"
                )
                clock.now += 301.0
                state = client.get(f"/p/{pid}/api/state", headers=bearer(token)).json()
                reply = send(socket, {"type": "act", "id": 2})
            if ends:  # "end": the condition is over, its questionnaires follow
                assert state["step"] == "questionnaire"
                assert reply["type"] == "error" and "over" in reply["message"]
                assert study.condition_session(pid, 0).finished is not None
            else:  # "notify": the page says the time is up; teaching goes on
                assert state["step"] == "teaching" and state["time_up"]
                assert reply["type"] == "ack"
    finally:
        study.close()


REDIRECTS = SMALL_STUDY.replace(
    "seed = 3",
    'seed = 3\nabandon_after = 30\nparticipant_param = "PROLIFIC_PID"\n'
    'decline_redirect = "https://platform.example/declined?who={participant}"\n'
    'timeout_redirect = "https://platform.example/timeout?who={participant}"',
)


def test_a_decline_and_a_timeout_send_the_participant_back_to_the_platform(tmp_path):
    clock = Clock()
    study = StudyDatabase(tmp_path / "redirects.db", parse_protocol(REDIRECTS), clock=clock)
    try:
        with make_client(study) as client:
            no, no_token = join(client, "?PROLIFIC_PID=w1")
            late, late_token = join(client, "?PROLIFIC_PID=w2")
            reply = client.post(
                f"/p/{no}/api/consent", json={"agree": False}, headers=bearer(no_token)
            )
            assert reply.json()["step"] == "declined"
            assert reply.json()["redirect"] == "https://platform.example/declined?who=w1"
            clock.now += 31 * 60
            state = client.get(f"/p/{late}/api/state", headers=bearer(late_token)).json()
            assert state["step"] == "timeout"
            assert state["redirect"] == "https://platform.example/timeout?who=w2"
    finally:
        study.close()
