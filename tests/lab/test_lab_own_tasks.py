"""A study of a task a user wrote (tests/fixtures/kitchen.py): its module path is the
protocol file's, its picture is checked before anyone enrols, and its export and report
describe it (the task column, each trial's start, no paper table without sorting)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from svfb.lab.database import StudyDatabase
from svfb.lab.export import study_tables
from svfb.lab.outcomes import taught_conditions
from svfb.lab.protocol import ProtocolError, load_protocol
from svfb.lab.simulated import fill_study
from svfb.report.lab_report import write_lab_report

KITCHEN = Path(__file__).resolve().parents[1] / "fixtures" / "kitchen.py"
CLI = "import sys; from svfb.cli import main; sys.exit(main(sys.argv[1:]))"

KITCHEN_STUDY = """
[study]
name = "kitchen"
seed = 2
gestures = 5

[design]
kind = "within"

[presentation]
per_object = { start = 1 }

[[conditions]]
id = "kitchen-svfb"
learner = "svfb"
task = "module:tasks/kitchen.py:FUNCTION"

[[conditions]]
id = "kitchen-fb"
learner = "fb"
task = "module:tasks/kitchen.py:FUNCTION"

[consent]
text = "You agree to take part."

[instructions]
text = "Teach the robot to serve a cup."
"""


def svfb(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=240, cwd=cwd
    )


def study_folder(tmp_path: Path, function: str = "kitchen") -> Path:
    """A study's folder as a user lays it out: the protocol, and its task beside it."""
    folder = tmp_path / "study"
    (folder / "tasks").mkdir(parents=True)
    shutil.copy(KITCHEN, folder / "tasks" / "kitchen.py")
    (folder / "kitchen.toml").write_text(KITCHEN_STUDY.replace("FUNCTION", function))
    return folder / "kitchen.toml"


def test_a_relative_module_path_is_the_protocol_files_and_orders_are_not_needed(tmp_path):
    protocol_path = study_folder(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = svfb("lab", "check", str(protocol_path), cwd=elsewhere)
    assert done.returncode == 0, done.stderr
    assert "no object presentation orders" in done.stdout
    protocol = load_protocol(protocol_path)
    assert protocol.orders == () and protocol.order_count == 1
    task = protocol.condition("kitchen-svfb").task
    assert task == f"module:{protocol_path.parent.resolve() / 'tasks' / 'kitchen.py'}:kitchen"
    assert protocol.condition("kitchen-svfb").starts == 3


def test_sorting_conditions_still_need_their_orders(tmp_path):
    path = study_folder(tmp_path)
    sorting = '\n[[conditions]]\nid = "sorting"\nlearner = "svfb"\nstate_space = "small"\n'
    path.write_text(path.read_text() + sorting)
    with pytest.raises(ProtocolError, match=r"presentation: missing key 'orders'"):
        load_protocol(path)


@pytest.mark.parametrize(
    ("function", "said"),
    [
        ("broken_render_fails_later", "its render hook fails on 'spilled': KeyError"),
        ("broken_goal_never_true", "task 'kitchen': no outcome reaches a goal"),
        ("no_such_function", "there is no function 'no_such_function'"),
    ],
)
def test_lab_check_and_simulate_refuse_a_broken_task_before_anyone_enrols(tmp_path, function, said):
    protocol_path = study_folder(tmp_path, function)
    db = tmp_path / "study.db"
    for action in (["check"], ["simulate", "--participants", "1", "--db", str(db)]):
        done = svfb("lab", *action, str(protocol_path), cwd=tmp_path)
        assert done.returncode == 2, done.stdout + done.stderr
        line = done.stderr.strip()
        assert said in line and "\n" not in line and "Traceback" not in line
        assert re.search(r"kitchen\.toml:\d+: conditions\[0\]\.task: cannot load", line), line
        # The spec is said once, not twice.
        assert line.count("kitchen.py:" + function) <= 1, line
    assert not db.exists()  # nobody was enrolled


def test_a_missing_task_file_is_named_once(tmp_path):
    protocol_path = study_folder(tmp_path)
    (protocol_path.parent / "tasks" / "kitchen.py").unlink()
    with pytest.raises(ProtocolError) as raised:
        load_protocol(protocol_path)
    said = str(raised.value)
    assert "no such file" in said and said.count("kitchen.py") == 1, said


def test_a_filled_kitchen_study_exports_its_task_and_starts_and_reports_no_paper_table(
    tmp_path,
):
    protocol = load_protocol(study_folder(tmp_path))
    database = StudyDatabase(tmp_path / "study.db", protocol)
    try:
        fill_study(database, participants=2, seed=3)
        taught = taught_conditions(database)
        tables = study_tables(database, taught)
        rows = tables["participant_conditions"]
        assert set(rows["task"]) == {protocol.condition("kitchen-svfb").task}
        steps = tables["steps"]
        # Each step names the named start its trial began at (0..2), as a sorting step
        # names its object.
        assert set(steps["object"]) <= {0, 1, 2} and None not in steps["object"]
        first = 0
        for t in taught:
            # The starts in the order the protocol presents them to this participant.
            shown = protocol.schedule(t.condition, t.participant.presentation_order)
            assert list(t.trial_starts) == shown[: len(t.trial_starts)]
            objects = steps["object"][first : first + len(t.steps)]
            assert objects == [shown[s.trial] for s in t.steps]
            first += len(t.steps)
        out = tmp_path / "analysis"
        write_lab_report(database, out, taught)
        report = (out / "report.md").read_text()
        assert "The paper's Table I" not in report
    finally:
        database.close()
    # The study database reads its protocol's task paths back from any folder.
    reopened = StudyDatabase(tmp_path / "study.db")
    try:
        assert (
            reopened.protocol.condition("kitchen-fb").task == protocol.condition("kitchen-fb").task
        )
    finally:
        reopened.close()
