"""Frozen behaviour: the step records and the studies' JSON must not change under a refactor.

Every registered learner's step-record columns under several teachers and two seeds are
digested by value (not by dtype, so a narrower column type keeps its digest), and the
JSON of ``svfb reproduce`` and of every other study of ``svfb study`` at a small budget
is compared whole. The learners and the studies come from their registries, so a new
one is covered as soon as it is registered, and fails until its output is frozen. A
change of behaviour that is meant, or a new learner or study, freezes its output on
purpose:

    SVFB_REGENERATE_GOLDEN=1 python -m pytest tests/test_golden.py

and says why in its commit (a new learner's entries are added; the others must stay).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

import svfb.cli
from svfb.engine import STEP_FIELDS, Experiment, simulate
from svfb.learners import LEARNERS, make_learner
from svfb.studies import PAPER_STUDIES, STUDIES
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig

GOLDEN = Path(__file__).parent / "golden"
STEP_RECORDS = GOLDEN / "step_records.json"
REGENERATE = os.environ.get("SVFB_REGENERATE_GOLDEN") == "1"
HOW_TO_FREEZE = "freeze it on purpose with SVFB_REGENERATE_GOLDEN=1 (see tests/test_golden.py)"

TEACHERS = {
    "perfect": TeacherConfig(),
    "robot-protocol": TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG),
    "imperfect": TeacherConfig(
        wrong_feedback=0.1, missing_feedback=0.2, wrong_guidance=0.2, missing_guidance=0.1
    ),
    "synonyms-late": TeacherConfig(synonyms=2, late_feedback=1, feedback_decay=0.98),
}
SEEDS = (0, 1)
COLUMNS = STEP_FIELDS
REGISTERED_LEARNERS = tuple(LEARNERS)  # as registered by the package, before any test adds one
OTHER_STUDIES = tuple(name for name in STUDIES if name not in PAPER_STUDIES)
"""The studies ``svfb reproduce`` does not run: each is frozen through ``svfb study``."""


def _digest(values: np.ndarray) -> str:
    # By value: integers as int64, reals as float64, so only a change of content shows.
    array = np.asarray(values)
    wide = array.astype(np.float64 if array.dtype.kind == "f" else np.int64)
    return hashlib.sha256(np.ascontiguousarray(wide).tobytes()).hexdigest()[:16]


def _record_digests(learner_name: str) -> dict[str, dict[str, str]]:
    tasks = {
        "large": make_sorting_task(condition="large", take_picture=False),
        "small-picture": make_sorting_task(condition="small", take_picture=True),
    }
    digests: dict[str, dict[str, str]] = {}
    for teacher_name, teacher in TEACHERS.items():
        for task_name, task in tasks.items():
            for seed in SEEDS:
                experiment = Experiment(task, make_learner(learner_name), teacher, n_trials=25)
                record = simulate(experiment, n_runs=3, seed=seed, workers=2, chunk_size=1)
                columns = {c: _digest(getattr(record, c)) for c in COLUMNS}
                columns["run_offsets"] = _digest(record.run_offsets)
                columns["q_values_learned"] = _digest(record.q_values_learned)
                digests[f"{learner_name}/{teacher_name}/{task_name}/seed{seed}"] = columns
    return digests


def _without_timings(data):
    if isinstance(data, dict):
        return {k: _without_timings(v) for k, v in data.items() if k != "seconds"}
    if isinstance(data, list):
        return [_without_timings(v) for v in data]
    return data


def _write(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def _check(name: str, actual) -> None:
    path = GOLDEN / name
    if REGENERATE:
        _write(path, actual)
        return
    if not path.exists():
        pytest.fail(f"no golden file {path.name} for this output: {HOW_TO_FREEZE}")
    expected = json.loads(path.read_text())
    assert actual == expected, f"{name} changed: behaviour is frozen (see this module's docstring)"


def _learner_of(key: str) -> str:
    return key.split("/", 1)[0]


@pytest.mark.parametrize("learner_name", REGISTERED_LEARNERS)
def test_step_records_are_frozen(learner_name):
    actual = _record_digests(learner_name)
    golden = json.loads(STEP_RECORDS.read_text())
    if REGENERATE:
        kept = {k: v for k, v in golden.items() if _learner_of(k) != learner_name}
        _write(STEP_RECORDS, {**kept, **actual})
        return
    expected = {k: v for k, v in golden.items() if _learner_of(k) == learner_name}
    if not expected:
        pytest.fail(
            f"{STEP_RECORDS.name} has no entries for learner {learner_name!r}: {HOW_TO_FREEZE}"
        )
    assert actual == expected, f"{learner_name}'s step records changed: behaviour is frozen"


def test_step_records_hold_only_registered_learners():
    # An entry for a learner that is gone is a stale file, not a frozen behaviour.
    golden = json.loads(STEP_RECORDS.read_text())
    assert {_learner_of(k) for k in golden} <= set(REGISTERED_LEARNERS)


def test_reproduce_json_is_frozen(tmp_path):
    argv = ["reproduce", "--runs", "4", "--trials", "30", "--seed", "3", "--out", str(tmp_path)]
    assert svfb.cli.main(argv) == 0
    stamped = []
    for name in ("simulation.json", "robot.json"):
        data = json.loads((tmp_path / name).read_text())
        stamped.append(data["study"])
        _check(f"reproduce-{name}", _without_timings(data))
    assert tuple(stamped) == PAPER_STUDIES


@pytest.mark.parametrize("study", OTHER_STUDIES)
def test_study_json_is_frozen(tmp_path, study):
    argv = [
        "study",
        study,
        "--runs",
        "3",
        "--trials",
        "20",
        "--seed",
        "2",
        "--no-figures",
        "--out",
        str(tmp_path),
    ]
    assert svfb.cli.main(argv) == 0
    data = json.loads((tmp_path / f"{study}.json").read_text())
    assert data["study"] == study
    _check(f"study-{study}.json", _without_timings(data))
