"""The teacher time model: its least-squares fit to Table I and each step's modelled clock."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import CONTINUES, SUCCEEDED, StepRecord
from svfb.teacher_time import (
    PAPER_TIME_MODEL,
    TeacherTimeModel,
    fit_teacher_time,
    paper_time_fit,
)


def test_fit_recovers_an_exact_model():
    # 10 s a step and 5 s more a guidance signal, with no noise.
    steps, guidance = np.array([10.0, 20.0, 30.0]), np.array([2.0, 0.0, 6.0])
    minutes = (10 * steps + 5 * guidance) / 60
    fit = fit_teacher_time(minutes, steps, guidance)
    assert fit.model.seconds_per_step == pytest.approx(10)
    assert fit.model.seconds_per_guidance == pytest.approx(5)
    np.testing.assert_allclose(fit.residual_minutes, 0, atol=1e-9)


def test_paper_fit_solves_the_normal_equations():
    fit = paper_time_fit()
    x = np.array([[135, 29], [235, 0], [166, 50], [470, 0]], float)
    y = 60 * np.array([25, 33, 31, 67], float)
    expected = np.linalg.solve(x.T @ x, x.T @ y)
    assert (fit.model.seconds_per_step, fit.model.seconds_per_guidance) == pytest.approx(expected)
    # About 8.5 s a step and 9.6 s more a guidance signal; within 1.2 min of every cell.
    assert fit.model.seconds_per_step == pytest.approx(8.537, abs=1e-3)
    assert fit.model.seconds_per_guidance == pytest.approx(9.643, abs=1e-3)
    assert np.max(np.abs(fit.residual_minutes)) < 1.2
    assert PAPER_TIME_MODEL == fit.model


def test_step_clock_restarts_every_run():
    record = StepRecord(
        run_offsets=np.array([0, 3, 5], np.int64),
        trial=np.zeros(5, np.int32),
        state=np.zeros(5, np.int32),
        guidance=np.array([4, -1, -1, -1, 2], np.int16),
        recalled=np.full(5, -1, np.int16),
        action=np.zeros(5, np.int8),
        intended=np.zeros(5, np.int8),
        feedback=np.ones(5, np.int8),
        reward=np.zeros(5, np.float32),
        outcome=np.array([CONTINUES, CONTINUES, SUCCEEDED, CONTINUES, SUCCEEDED], np.int8),
        q_values_learned=np.zeros(2, np.int32),
        n_trials=1,
    )
    model = TeacherTimeModel(seconds_per_step=10, seconds_per_guidance=5)
    np.testing.assert_allclose(model.step_seconds(record), [15, 10, 10, 10, 15])
    np.testing.assert_allclose(model.step_clock(record), [15, 25, 35, 10, 25])
    np.testing.assert_allclose(model.training_minutes(record), [35 / 60, 25 / 60])


def test_mismatched_data_is_refused():
    with pytest.raises(ValueError, match="one length"):
        fit_teacher_time([1.0, 2.0], [1.0], [0.0, 0.0])
