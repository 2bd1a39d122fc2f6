"""The engine's summary path (no step record) gives exactly the metrics of the record path."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from svfb.engine import Experiment, simulate
from svfb.learners import LEARNERS, make_learner
from svfb.metrics import RunMetrics, run_metrics, simulate_metrics, summary_metrics
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig

TASK = make_sorting_task(condition="small", take_picture=True)

TEACHERS = {
    "perfect": TeacherConfig(),
    "robot-protocol": TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG),
    "wrong-feedback": TeacherConfig(wrong_feedback=0.2),
    "missing-feedback": TeacherConfig(missing_feedback=0.3),
    "decaying-feedback": TeacherConfig(feedback_decay=0.97),
    "wrong-guidance": TeacherConfig(wrong_guidance=0.3),
    "missing-guidance": TeacherConfig(missing_guidance=0.3),
    "synonyms": TeacherConfig(synonyms=3),
    "shared-signal": TeacherConfig(shared_signal=1),
    "late-feedback": TeacherConfig(late_feedback=2),
    "punish-first-correct": TeacherConfig(punish_first_correct=True),
}


def assert_same_metrics(summary: RunMetrics, record: RunMetrics) -> None:
    for field in fields(RunMetrics):
        np.testing.assert_array_equal(
            getattr(summary, field.name), getattr(record, field.name), err_msg=field.name
        )


@pytest.mark.parametrize("teacher_name", TEACHERS)
@pytest.mark.parametrize("learner_name", LEARNERS)
def test_summary_equals_metrics_of_the_record(learner_name: str, teacher_name: str) -> None:
    experiment = Experiment(TASK, make_learner(learner_name), TEACHERS[teacher_name], n_trials=40)
    record = simulate(experiment, 12, seed=3, workers=2, chunk_size=5)
    summary = simulate(experiment, 12, seed=3, workers=2, chunk_size=5, record=False)
    assert_same_metrics(summary_metrics(summary), run_metrics(record, TASK.undesired))
    np.testing.assert_array_equal(summary.steps, np.diff(record.run_offsets))


def test_summary_of_a_changed_task_and_of_runs_that_converge() -> None:
    # Long enough that most runs converge, so counts up to convergence are finite.
    other = make_sorting_task(condition="small", take_picture=True, swapped_rule=True)
    experiment = Experiment(
        TASK, make_learner("svfb"), n_trials=150, changed_task=other, switch_trial=60
    )
    record = simulate(experiment, 20, seed=1)
    metrics = simulate_metrics(experiment, 20, seed=1, workers=1)
    assert metrics.converged.any()
    assert_same_metrics(metrics, run_metrics(record, TASK.undesired))


def test_summary_does_not_depend_on_chunks_or_workers() -> None:
    experiment = Experiment(TASK, make_learner("q-learning"), n_trials=30)
    one = simulate(experiment, 17, seed=5, workers=1, chunk_size=17, record=False)
    many = simulate(experiment, 17, seed=5, workers=2, chunk_size=3, record=False)
    for name in ("steps", "values_learned", "steps_to_convergence", "counts"):
        np.testing.assert_array_equal(getattr(one, name), getattr(many, name))


def test_a_run_alone_is_the_same_run() -> None:
    experiment = Experiment(TASK, make_learner("svfb"), n_trials=20)
    record = simulate(experiment, 6, seed=2)
    for run in (0, 5):
        alone = simulate(experiment, run + 1, seed=2, chunk_size=1)
        lo, hi = record.run_offsets[run], record.run_offsets[run + 1]
        np.testing.assert_array_equal(alone.action[alone.run_offsets[run] :], record.action[lo:hi])


def test_svfb_run_writes_its_steps_to_parquet(tmp_path) -> None:
    from svfb.cli import main
    from svfb.dataframes import read_parquet

    steps = tmp_path / "steps.parquet"
    assert (
        main(
            ["run", "--task", "sorting:small", "--runs", "9", "--trials", "15"]
            + ["--out", str(tmp_path / "out"), "--steps", str(steps)]
        )
        == 0
    )
    written = read_parquet(steps)
    experiment = Experiment(make_sorting_task(condition="small"), make_learner("svfb"), n_trials=15)
    record = simulate(experiment, 9, seed=0)
    np.testing.assert_array_equal(written.run_offsets, record.run_offsets)
    np.testing.assert_array_equal(written.action, record.action)


def test_a_block_of_runs_is_those_runs_of_the_whole() -> None:
    experiment = Experiment(TASK, make_learner("coach"), n_trials=20)
    whole = simulate(experiment, 10, seed=4, record=False)
    block = simulate(experiment, 4, seed=4, record=False, first_run=6)
    np.testing.assert_array_equal(block.counts, whole.counts[6:])
    np.testing.assert_array_equal(block.steps_to_convergence, whole.steps_to_convergence[6:])


@pytest.mark.parametrize(
    ("steps", "message"),
    [("steps.csv", "must name a .parquet file"), ("missing/steps.parquet", "no such folder")],
)
def test_svfb_run_refuses_a_bad_steps_file_before_writing_anything(
    tmp_path, capsys, steps: str, message: str
) -> None:
    from svfb.cli import main

    out = tmp_path / "out"
    flags = ["--task", "sorting:small", "--runs", "2", "--trials", "2", "--out", str(out)]
    assert main(["run", *flags, "--steps", str(tmp_path / steps)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_svfb_run_writes_steps_into_the_output_folder_it_creates(tmp_path) -> None:
    from svfb.cli import main
    from svfb.dataframes import read_parquet

    out = tmp_path / "new-folder"
    flags = ["--task", "sorting:small", "--runs", "2", "--trials", "3", "--out", str(out)]
    assert main(["run", *flags, "--steps", str(out / "steps.parquet")]) == 0
    assert read_parquet(out / "steps.parquet").n_runs == 2


def test_compile_ahead_fills_the_cache_once_per_learner(tmp_path, monkeypatch) -> None:
    import multiprocessing

    import numba

    from svfb.compiled import compile_ahead

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    experiments = [Experiment(TASK, make_learner(name), n_trials=5) for name in ("fb", "svfb")]
    compile_ahead(experiments * 2)
    markers = sorted(path.name for path in tmp_path.glob("svfb-engine-*.compiled"))
    assert markers == [
        "svfb-engine-FeedbackConfig._params.compiled",
        "svfb-engine-SVFBConfig._params.compiled",
    ]

    def no_processes(*args, **kwargs):
        raise AssertionError("compiled before: no process should start")

    monkeypatch.setattr(multiprocessing, "get_context", no_processes)
    compile_ahead(experiments)
    assert simulate(experiments[0], 2, record=False).n_runs == 2
