"""A study whose conditions name a task spec: checked, simulated through the CLI, analysed."""

from __future__ import annotations

import re
import subprocess
import sys
from importlib import resources

import pytest
from lab_protocols import MIXED_TASK_STUDY

from svfb.lab.protocol import ProtocolError, parse_protocol

CLI = "import sys; from svfb.cli import main; sys.exit(main(sys.argv[1:]))"


def svfb(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=240
    )


def test_a_non_sorting_condition_presents_its_named_starts_in_a_seeded_order():
    protocol = parse_protocol(MIXED_TASK_STUDY)
    lake = protocol.condition("lake")
    assert not lake.sorting and lake.starts == 1
    assert lake.task_kwargs == {"is_slippery": False}
    assert protocol.schedule(lake, 0) == [0, 0]  # its one start, per_object.start times
    assert protocol.schedule(protocol.condition("sorting"), 0) == [0, 1, 2, 3, 4, 5]


@pytest.mark.parametrize(
    ("task", "message"),
    [
        ('"gymnasium:NoSuchEnv-v0"', "conditions[0].task: cannot load"),
        ('"sorting:huge"', "conditions[0].task: the sorting task is"),
    ],
)
def test_a_task_that_does_not_load_is_a_one_line_error(task, message):
    text = MIXED_TASK_STUDY.replace('"gymnasium:FrozenLake-v1"', task)
    with pytest.raises(ProtocolError, match=re.escape(message)) as error:
        parse_protocol(text)
    assert "\n" not in str(error.value) and ":17:" in str(error.value)


def test_simulate_then_analyze_a_frozen_lake_condition_beside_a_sorting_one(tmp_path):
    protocol = tmp_path / "mixed.toml"
    protocol.write_text(MIXED_TASK_STUDY)
    db = tmp_path / "study.db"
    delays = ("--signal-delay", "0", "--questionnaire-delay", "0", "--reading-delay", "0")
    done = svfb("lab", "simulate", str(protocol), "--participants", "2", "--db", str(db), *delays)
    assert done.returncode == 0, done.stderr
    assert "2 of 2 participants completed" in done.stdout
    out = tmp_path / "report"
    analyzed = svfb("lab", "analyze", "--db", str(db), "--out", str(out))
    assert analyzed.returncode == 0, analyzed.stderr
    report = next(out.glob("*.md")).read_text()
    lake = report.split("### `gymnasium:FrozenLake-v1`")[1].split("###")[0]
    sorting = report.split("### the sorting task")[1].split("##")[0]
    assert "| lake |" in lake
    assert "undesired" not in lake
    assert "undesired" in sorting


def test_a_non_sorting_part_names_its_start_not_an_object_on_z2(tmp_path):
    """The study page's banner and the refusals speak of the task's starts, not of sorting."""
    from test_lab_server import bearer, greeted, join, make_client, send, to_teaching

    from svfb.lab.database import StudyDatabase

    study = StudyDatabase(tmp_path / "study.db", parse_protocol(MIXED_TASK_STUDY))
    try:
        with make_client(study) as client:
            joined = [join(client) for _ in range(2)]  # the two rows: one starts with the lake
            pid, token = next(j for j in joined if study.participant(j[0]).conditions[0] == "lake")
            state = to_teaching(client, pid, token)
            assert state["start_word"] == "start"
            assert state["next_label"] == "row 0, column 0, tile S (start)"
            again = client.get(f"/p/{pid}/api/state", headers=bearer(token)).json()
            assert again["start_word"] == "start"
            with client.websocket_connect(f"/ws?participant={pid}&token={token}") as socket:
                greeted(socket)
                refused = send(socket, {"type": "end", "id": 1})
            assert refused["type"] == "error" and "present all 2 starts first" in refused["message"]
            assert "z2" not in refused["message"] and "object" not in refused["message"]
    finally:
        study.close()
    page = (resources.files("svfb.lab") / "static" / "participant.js").read_text()
    # The page's banner takes the word from the server: "put ... on the table" for objects only.
    assert 'state.start_word === "object"' in page and "Next: start from" in page
