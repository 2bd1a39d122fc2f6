"""The compiled per-run metrics against the numpy formulas they replaced, number for number."""

from __future__ import annotations

import dataclasses

import metrics_reference as reference
import numpy as np
import pytest

from svfb.engine import Experiment, simulate
from svfb.learners import LEARNERS, make_learner
from svfb.metrics import run_metrics, steps_to_convergence, trial_correctness
from svfb.record import STEP_COLUMNS, StepRecord, trials_between
from svfb.stats import Resamples, summarize, summarize_many
from svfb.teacher import GuidanceProtocol, TeacherConfig

TEACHERS = {
    "perfect": TeacherConfig(),
    "robot-protocol": TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG),
    "wrong-feedback": TeacherConfig(wrong_feedback=0.3),
    "missing-and-wrong": TeacherConfig(
        wrong_feedback=0.1, missing_feedback=0.3, wrong_guidance=0.2, missing_guidance=0.2
    ),
    "synonyms-late-tiring": TeacherConfig(synonyms=2, late_feedback=2, feedback_decay=0.97),
    "shared-punishing": TeacherConfig(shared_signal=1, punish_first_correct=True),
}


def assert_same_metrics(actual, expected) -> None:
    for field in dataclasses.fields(expected):
        got, want = getattr(actual, field.name), getattr(expected, field.name)
        assert got.dtype == want.dtype, field.name
        assert got.shape == want.shape, field.name
        np.testing.assert_array_equal(got, want, err_msg=field.name, strict=True)


def check_record(record: StepRecord, undesired) -> None:
    assert_same_metrics(run_metrics(record, undesired), reference.run_metrics(record, undesired))
    assert_same_metrics(run_metrics(record), reference.run_metrics(record))
    np.testing.assert_array_equal(
        steps_to_convergence(record), reference.steps_to_convergence(record), strict=True
    )
    np.testing.assert_array_equal(
        trial_correctness(record), reference.trial_correctness(record), strict=True
    )


@pytest.mark.parametrize("learner_name", list(LEARNERS))
@pytest.mark.parametrize("teacher_name", list(TEACHERS))
def test_compiled_metrics_equal_the_numpy_formulas(
    large_task, small_picture_task, learner_name, teacher_name
):
    for task, n_trials in ((large_task, 40), (small_picture_task, 25)):
        experiment = Experiment(
            task, make_learner(learner_name), TEACHERS[teacher_name], n_trials=n_trials
        )
        record = simulate(experiment, 12, seed=3)
        check_record(record, task.undesired)
        # A slice of trials, as the relearning study takes, renumbers them from 0.
        check_record(trials_between(record, 5, n_trials - 3), task.undesired)


def test_compiled_metrics_on_records_with_gaps_and_empty_runs(large_task):
    record = simulate(Experiment(large_task, make_learner("svfb"), n_trials=10), 4, seed=1)
    # Drop every step of run 1 and of trial 3 elsewhere: missing trials count as incorrect.
    runs = np.repeat(np.arange(record.n_runs), np.diff(record.run_offsets))
    keep = (runs != 1) & (record.trial != 3)
    lengths = np.bincount(runs[keep], minlength=record.n_runs)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    fields = {name: getattr(record, name)[keep] for name in STEP_COLUMNS}
    gapped = StepRecord(
        run_offsets=offsets, q_values_learned=record.q_values_learned, n_trials=10, **fields
    )
    check_record(gapped, large_task.undesired)


def test_compiled_metrics_of_an_empty_record():
    fields = {name: np.zeros(0, dtype) for name, dtype in STEP_COLUMNS.items()}
    empty = StepRecord(
        run_offsets=np.zeros(3, np.int64),
        q_values_learned=np.zeros(2, np.int32),
        n_trials=4,
        **fields,
    )
    check_record(empty, None)


def samples(n: int, seed: int, unconverged: float, ties: bool) -> np.ndarray:
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 30, n).astype(float) if ties else rng.gamma(2.0, 50.0, n)
    values[rng.random(n) < unconverged] = np.nan
    return values


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 10, 33, 100, 257, 1000])
@pytest.mark.parametrize("unconverged", [0.0, 0.2, 0.6, 1.0])
@pytest.mark.parametrize("ties", [False, True])
def test_summaries_equal_the_sorting_bootstrap(n, unconverged, ties):
    values = samples(n, n + int(unconverged * 10), unconverged, ties)
    for seed, n_resamples in ((0, 2000), (5, 300), (9, 1)):
        # as_dict: NaN (no value) compares equal to NaN there; every number is exact.
        expected = reference.summarize(values, seed, n_resamples).as_dict()
        assert summarize(values, seed, n_resamples).as_dict() == expected


def test_summaries_of_many_columns_share_indices_and_equal_one_by_one():
    columns = {
        "steps": samples(200, 1, 0.1, False),
        "signals": samples(200, 2, 0.3, True),
        "short": samples(50, 3, 0.0, False),
        "none": np.zeros(0),
    }
    many = summarize_many(columns, seed=4)
    for name, values in columns.items():
        assert many[name].as_dict() == reference.summarize(values, 4).as_dict()
    shared = Resamples.draw(200, seed=4)
    assert summarize(columns["steps"], resamples=shared) == many["steps"]
    with pytest.raises(ValueError, match="resamples are for 200 values"):
        summarize(columns["short"], resamples=shared)
