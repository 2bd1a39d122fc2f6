"""The protocol, enforced by the database and the server: each rule, and that a refusal stores nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lab_protocols import SMALL_STUDY
from test_lab_server import ADMIN, bearer, events_of, greeted, join, make_client, send, to_teaching

from svfb.lab.database import (
    COMPLETED,
    DECLINED,
    TIMED_OUT,
    ParticipantError,
    StudyDatabase,
)
from svfb.lab.protocol import parse_protocol
from svfb.lab.questionnaires import AnswerError
from svfb.lab.simulated import SimulatedParticipant, answer_due, fill_study, teach_condition

TLX = dict(mental=10, physical=20, temporal=30, performance=40, effort=50, frustration=60)
EASE = dict(easy=4, tiring=2)
SUS = {f"sus{i}": 3 for i in range(1, 11)}
PERFECT = SimulatedParticipant(0.0, 0.0, 0.0)


def stored(study: StudyDatabase) -> dict[str, int]:
    """Every row the study holds, per table (a refusal changes none of them)."""
    tables = ("lab_participants", "lab_consents", "lab_condition_sessions", "lab_answers")
    counts = {t: study._db.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in tables}
    counts["lab_responses"] = study._db.execute("SELECT COUNT(*) FROM lab_responses").fetchone()[0]
    counts["events"] = events_of(study)
    return counts


def teach(study: StudyDatabase, pid: str, position: int) -> None:
    reference = study.start_condition(pid, position)
    gestures = np.arange(study.protocol.gestures)
    teach_condition(study, pid, reference, gestures, np.random.default_rng(0), PERFECT)
    study.finish_condition(pid, position)


def one_line(reply) -> str:
    message = reply.json()["error"]
    assert "\n" not in message and "Traceback" not in message
    return message


def test_nothing_is_stored_before_consent(client, study):
    pid, token = join(client)
    before = stored(study)
    for path, body in (
        ("api/answers", {"questionnaire": "sus", "condition": "", "answers": SUS}),
        ("api/start", {"condition": 0}),
    ):
        reply = client.post(f"/p/{pid}/{path}", json=body, headers=bearer(token))
        assert reply.status_code == 409 and "has not consented" in one_line(reply)
    with pytest.raises(ParticipantError, match="has not consented"):
        study.complete(pid)
    assert stored(study) == before


def test_nothing_is_stored_after_a_decline(client, study):
    pid, token = join(client)
    client.post(f"/p/{pid}/api/consent", json={"agree": False}, headers=bearer(token))
    before = stored(study)
    for path, body in (
        ("api/answers", {"questionnaire": "sus", "condition": "", "answers": SUS}),
        ("api/start", {"condition": 0}),
        ("api/consent", {"agree": True}),
    ):
        reply = client.post(f"/p/{pid}/{path}", json=body, headers=bearer(token))
        assert reply.status_code == 409, reply.text
        one_line(reply)
    assert client.get(f"/p/{pid}/api/state", headers=bearer(token)).json()["step"] == "declined"
    assert stored(study) == before and study.participant(pid).state == DECLINED


def test_nothing_is_stored_after_a_withdrawal_and_the_page_says_so(client, study):
    pid, token = join(client)
    state = to_teaching(client, pid, token)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        assert (
            send(socket, {"type": "place", "object": state["schedule"][0], "id": 1})["type"]
            == "ack"
        )
        study.withdraw(pid)  # from the command line, while the participant is connected
        reply = send(socket, {"type": "act", "id": 2})
        assert reply["type"] == "error" and "withdrawn and deleted" in reply["message"]
    assert events_of(study) == 0
    reply = client.get(f"/p/{pid}/api/state", headers=bearer(token))
    assert reply.status_code == 410 and "deleted" in one_line(reply)
    assert pid not in json.dumps(study.withdrawals())
    (entry,) = study.withdrawals()
    assert entry[1]["participant rows"] == 1


def test_no_condition_starts_before_the_previous_questionnaires(study):
    pid = study.enroll("ann").participant
    study.record_consent(pid, True)
    first = study.participant(pid).conditions[0]
    teach(study, pid, 0)
    before = stored(study)
    with pytest.raises(ParticipantError, match="'nasa-tlx' to answer first"):
        study.start_condition(pid, 1)
    with pytest.raises(ParticipantError, match="not due now"):  # in the protocol's order
        study.record_answers(pid, "ease", EASE, first)
    assert stored(study) == before
    study.record_answers(pid, "nasa-tlx", TLX, first)
    with pytest.raises(ParticipantError, match="'ease' to answer first"):
        study.start_condition(pid, 1)
    study.record_answers(pid, "ease", EASE, first)
    teach(study, pid, 1)
    answer_due(study, pid, np.random.default_rng(1))  # both after the second, then sus
    assert study.due(study.participant(pid)) is None
    assert study.complete(pid) and study.participant(pid).state == COMPLETED


def test_the_study_does_not_complete_with_questionnaires_pending(study):
    pid = study.enroll("bo").participant
    study.record_consent(pid, True)
    conditions = study.participant(pid).conditions
    teach(study, pid, 0)
    study.record_answers(pid, "nasa-tlx", TLX, conditions[0])
    study.record_answers(pid, "ease", EASE, conditions[0])
    teach(study, pid, 1)
    study.record_answers(pid, "nasa-tlx", TLX, conditions[1])
    study.record_answers(pid, "ease", EASE, conditions[1])
    with pytest.raises(ParticipantError, match="'sus' to answer first"):
        study.complete(pid)


def test_a_missing_or_out_of_range_answer_is_refused_and_nothing_stored(study):
    pid = study.enroll("cy").participant
    study.record_consent(pid, True)
    condition = study.participant(pid).conditions[0]
    teach(study, pid, 0)
    before = stored(study)
    missing = {k: v for k, v in TLX.items() if k != "effort"}
    with pytest.raises(AnswerError, match="'effort' is not answered"):
        study.record_answers(pid, "nasa-tlx", missing, condition)
    with pytest.raises(AnswerError, match=r"whole number 0\.\.100"):
        study.record_answers(pid, "nasa-tlx", {**TLX, "effort": 101}, condition)
    assert stored(study) == before


def test_an_answer_over_http_without_every_item_is_one_line(client, study):
    pid, token = join(client)
    client.post(f"/p/{pid}/api/consent", json={"agree": True}, headers=bearer(token))
    before = stored(study)
    for body in (
        {"questionnaire": "sus", "condition": "", "answers": {"sus1": 3}},
        b'{"questionnaire": "sus", "condition": "", "answers": {"sus1": NaN}}',
        b'{"questionnaire": "sus", "condition": "", "answers": {"sus1": Infinity}}',
        b'{"questionnaire": "sus", "answers": {"sus1": 1' + b"0" * 5000 + b"}}",
        b'{"questionnaire": "sus", "answers": {"sus1": 1e400}}',
    ):
        options = {"json": body} if isinstance(body, dict) else {"content": body}
        reply = client.post(f"/p/{pid}/api/answers", headers=bearer(token), **options)
        assert reply.status_code in (400, 409), reply.text
        one_line(reply)
    assert stored(study) == before


def test_presentations_come_only_from_the_schedule(client, study):
    pid, token = join(client)
    state = to_teaching(client, pid, token)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        before = events_of(study)
        wanted = state["schedule"][0]
        for choice in ("random", (wanted + 1) % 6, None):
            reply = send(socket, {"type": "place", "object": choice, "id": 1})
            assert reply["type"] == "error" and "presents the" in reply["message"]
        assert events_of(study) == before
        assert send(socket, {"type": "place", "object": wanted, "id": 2})["type"] == "ack"


FREE = SMALL_STUDY.replace(
    "per_object = { small = 1 }", "per_object = { small = 1 }\nfree_choice = true"
)


def test_with_free_choice_any_object_is_recorded(tmp_path):
    study = StudyDatabase(tmp_path / "free.db", parse_protocol(FREE))
    try:
        with make_client(study) as client:
            pid, token = join(client)
            state = to_teaching(client, pid, token)
            assert state["free_choice"] and state["next_object"] is None
            with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
                greeted(socket)
                other = (state["schedule"][0] + 1) % 6
                assert send(socket, {"type": "place", "object": other, "id": 1})["type"] == "ack"
    finally:
        study.close()


def test_a_refused_console_message_after_the_part_is_over_closes_the_socket(client, study):
    pid, token = join(client)
    to_teaching(client, pid, token)
    with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
        greeted(socket)
        # The condition ends elsewhere (another tab ended it and the page moved on).
        study.finish_condition(pid, 0)
        reply = send(socket, {"type": "act", "id": 1})
        assert reply["type"] == "error" and "over" in reply["message"]


# --- balance among completers ---------------------------------------------------------------

FOUR = SMALL_STUDY.replace(
    """[[conditions]]
id = "fb"
learner = "fb"
state_space = "small"
""",
    """[[conditions]]
id = "fb"
learner = "fb"
state_space = "small"

[[conditions]]
id = "svfb-b"
learner = "svfb"
state_space = "small"

[[conditions]]
id = "fb-b"
learner = "fb"
state_space = "small"
""",
).replace("seed = 3", "seed = 3\nabandon_after = 30")


class Clock:
    def __init__(self) -> None:
        self.now = 1_000_000.0

    def __call__(self) -> float:
        return self.now


def test_declines_timeouts_and_withdrawals_free_their_rows(tmp_path):
    clock = Clock()
    study = StudyDatabase(tmp_path / "four.db", parse_protocol(FOUR), clock=clock)
    try:
        for n in range(6):  # they consent and walk away: 31 minutes later they have timed out
            study.record_consent(study.enroll(f"gone{n}").participant, True)
        clock.now += 31 * 60
        holders = []
        for n in range(12):
            pid = study.enroll(f"p{n:02d}").participant
            if n % 3 == 2:
                study.record_consent(pid, False)
            else:
                study.record_consent(pid, True)
                holders.append(pid)
            clock.now += 1.0
        rows = study.row_counts()
        assert sum(r["timed_out"] for r in rows) == 6 and sum(r["declined"] for r in rows) == 4
        assert [r["under_way"] for r in rows] == [
            2,
            2,
            2,
            2,
        ]  # 8 holders, as if the rest never came
        arm = study.participant(holders[0]).arm
        study.withdraw(holders[0])
        assert study.participant(study.enroll("next").participant).arm == arm
    finally:
        study.close()


def test_rows_balance_among_those_who_hold_them(tmp_path):
    clock = Clock()
    study = StudyDatabase(tmp_path / "four.db", parse_protocol(FOUR), clock=clock)
    try:
        for n in range(16):
            pid = study.enroll(f"p{n:02d}").participant
            if n % 3 == 1:
                study.record_consent(pid, False)
            clock.now += 60.0
        holding = [r["under_way"] for r in study.row_counts()]
        declined = sum(r["declined"] for r in study.row_counts())
        assert declined == 5 and holding == [
            3,
            3,
            3,
            2,
        ]  # 11 holders over 4 rows, as even as can be
    finally:
        study.close()


def test_a_timed_out_participant_stores_nothing_more(tmp_path):
    clock = Clock()
    study = StudyDatabase(tmp_path / "four.db", parse_protocol(FOUR), clock=clock)
    try:
        pid = study.enroll("slow").participant
        study.record_consent(pid, True)
        clock.now += 31 * 60
        before = stored(study)
        with pytest.raises(ParticipantError, match="ran out of the study's time"):
            study.start_condition(pid, 0)
        assert study.participant(pid).state == TIMED_OUT
        assert stored(study) == before
        assert study.enroll("next").conditions == study.participant(pid).conditions  # row freed
    finally:
        study.close()


def test_completions_per_row_on_the_admin_page(tmp_path, small_protocol):
    study = StudyDatabase(tmp_path / "s.db", small_protocol)
    try:
        fill_study(study, 3, seed=2)
        declined = study.enroll("decliner").participant
        study.record_consent(declined, False)
        with make_client(study) as client:
            rows = client.get("/admin/api/progress", headers=bearer(ADMIN)).json()["rows"]
        assert [(r["completed"], r["declined"]) for r in rows] == [(2, 0), (1, 1)]
    finally:
        study.close()
