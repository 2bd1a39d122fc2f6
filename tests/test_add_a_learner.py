"""docs/add-a-learner.md, walked: its example learner is its module and one registry call, its
oracle in tests/oracle.py, and from there every study its flags select and the lab take it.

The golden files are left alone: the example is registered for each test only, so the
registry-parametrised golden tests never see it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from test_engine import TEACHERS, compare_with_oracle

from svfb.lab.analysis import analyze
from svfb.lab.database import StudyDatabase
from svfb.lab.protocol import ProtocolError, lab_learners, parse_protocol
from svfb.lab.simulated import fill_study
from svfb.learners import LEARNERS
from svfb.report.lab_report import write_lab_report
from svfb.studies import STUDIES, study_json

EXAMPLE = "average-feedback"

LAB_STUDY = """
[study]
name = "example-learner"
seed = 1
gestures = 10

[design]
kind = "within"

[presentation]
orders = [[0, 1, 2, 3, 4, 5]]
per_object = { small = 1 }

[[conditions]]
id = "example"
learner = "LEARNER"
state_space = "small"

[[conditions]]
id = "fb"
learner = "fb"
state_space = "small"

[consent]
text = "You agree to take part."

[instructions]
text = "Teach the robot to sort."

[questionnaires]
after_each_condition = ["nasa-tlx"]
"""


def _names_in(data: object) -> set[str]:
    """Every dict key and string anywhere in a study's JSON."""
    if isinstance(data, dict):
        return set(data) | {n for value in data.values() for n in _names_in(value)}
    if isinstance(data, list):
        return {n for value in data for n in _names_in(value)}
    return {data} if isinstance(data, str) else set()


@pytest.mark.parametrize("teacher", ["perfect", "imperfect", "late and tiring"])
def test_the_example_matches_its_oracle_step_by_step(large_task, example_learner, teacher):
    compare_with_oracle(large_task, EXAMPLE, TEACHERS[teacher])


def test_the_studies_its_flags_select_are_the_ones_that_run_it(example_learner):
    config = LEARNERS[EXAMPLE]
    assert config.uses_feedback and not config.uses_guidance and config.alias_of is None
    selecting = [name for name, study in STUDIES.items() if EXAMPLE in study.learners()]
    # Every learner (robustness) and every learner taught by feedback (the other two); the
    # paper's comparisons name their learners and take no other.
    assert selecting == ["robustness", "relearning", "wrong-feedback"]


@pytest.mark.parametrize("name", list(STUDIES))
def test_every_study_its_flags_select_runs_it(example_learner, name):
    if EXAMPLE not in STUDIES[name].learners():
        pytest.skip(f"{name} does not select it by its flags")
    study = STUDIES[name].from_budget(runs=2, trials=4, seed=0)
    data = json.loads(json.dumps(study_json(STUDIES[name], study.run())))
    assert data["study"] == name
    assert EXAMPLE in _names_in(data)


def test_a_study_that_compares_named_learners_leaves_it_out(example_learner):
    study = STUDIES["cost"].from_budget(runs=1, trials=2, seed=0)
    assert EXAMPLE not in _names_in(study_json(STUDIES["cost"], study.run()))


def test_it_is_a_lab_condition_taught_by_simulated_participants(tmp_path, example_learner):
    assert EXAMPLE in lab_learners()  # it takes feedback and is told nothing
    protocol = parse_protocol(LAB_STUDY.replace("LEARNER", EXAMPLE), "example.toml")
    database = StudyDatabase(tmp_path / "study.db", protocol)
    try:
        fill_study(database, 2, seed=0)
        analysis = analyze(database)
        write_lab_report(database, tmp_path / "analysis")
    finally:
        database.close()
    assert analysis.table["example"]["steps"].n == 2
    assert analysis.table["example"]["steps"].mean > 0
    # The paper's Table I has figures for SVFB and FB only: none beside the example's column.
    assert "| example | fb |" in (tmp_path / "analysis" / "report.md").read_text()


def test_a_learner_a_person_cannot_teach_is_no_lab_condition():
    told = [n for n, c in LEARNERS.items() if c.told_signal_meanings]
    assert told and not set(told) & set(lab_learners())
    with pytest.raises(ProtocolError, match="learner"):
        parse_protocol(LAB_STUDY.replace("LEARNER", told[0]), "told.toml")
    with pytest.raises(ProtocolError, match="learner"):
        parse_protocol(LAB_STUDY.replace("LEARNER", EXAMPLE), "unregistered.toml")


def test_the_page_shows_the_example_and_its_oracle_as_they_are():
    """Every line of code on docs/add-a-learner.md is in the example or in tests/oracle.py."""
    root = Path(__file__).parents[1]
    page = (root / "docs" / "add-a-learner.md").read_text()
    sources = (root / "examples" / "average_feedback_learner.py").read_text()
    sources += (root / "tests" / "oracle.py").read_text()
    known = {line.split("  #")[0].strip() for line in sources.splitlines()}
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    shown = [line.split("  #")[0].strip() for block in blocks for line in block.splitlines()]
    assert blocks and [line for line in shown if line and line not in known] == []
