"""Frozen behaviour: the step records and the studies' JSON must not change under a refactor.

Every step-record column of every learner under several teachers and two seeds is
digested by value (not by dtype, so a narrower column type keeps its digest), and the
JSON of ``svfb reproduce`` and of every ``svfb study`` at a small budget is compared
whole. A change of behaviour that is meant must regenerate the files on purpose:

    SVFB_REGENERATE_GOLDEN=1 python -m pytest tests/test_golden.py

and say why in its commit.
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
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig

GOLDEN = Path(__file__).parent / "golden"
REGENERATE = os.environ.get("SVFB_REGENERATE_GOLDEN") == "1"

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


def _digest(values: np.ndarray) -> str:
    # By value: integers as int64, reals as float64, so only a change of content shows.
    array = np.asarray(values)
    wide = array.astype(np.float64 if array.dtype.kind == "f" else np.int64)
    return hashlib.sha256(np.ascontiguousarray(wide).tobytes()).hexdigest()[:16]


def _record_digests() -> dict[str, dict[str, str]]:
    tasks = {
        "large": make_sorting_task(condition="large", take_picture=False),
        "small-picture": make_sorting_task(condition="small", take_picture=True),
    }
    digests: dict[str, dict[str, str]] = {}
    for learner_name in LEARNERS:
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


def _check(name: str, actual) -> None:
    path = GOLDEN / name
    if REGENERATE:
        path.write_text(json.dumps(actual, indent=1, sort_keys=True) + "\n")
        return
    expected = json.loads(path.read_text())
    assert actual == expected, f"{name} changed: behaviour is frozen (see this module's docstring)"


def test_step_records_are_frozen():
    _check("step_records.json", _record_digests())


def test_reproduce_json_is_frozen(tmp_path):
    argv = ["reproduce", "--runs", "4", "--trials", "30", "--seed", "3", "--out", str(tmp_path)]
    assert svfb.cli.main(argv) == 0
    for name in ("simulation.json", "robot.json"):
        data = json.loads((tmp_path / name).read_text())
        _check(f"reproduce-{name}", _without_timings(data))


@pytest.mark.parametrize("study", ["robustness", "relearning", "cost", "wrong-feedback"])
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
    _check(f"study-{study}.json", _without_timings(data))
