"""The teacher time model: its least-squares fit to Table I and each step's modelled clock."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.record import StepRecord
from svfb.teacher_time import (
    PAPER_TIME_MODEL,
    TeacherTimeModel,
    cumulative_by_minute,
    fit_teacher_time,
    minutes_to_convergence,
    paper_time_fit,
)
from svfb.world import Outcome


def test_fit_recovers_an_exact_model():
    # 10 s a step and 5 s more a guidance signal, with no noise.
    steps, guidance = np.array([10.0, 20.0, 30.0]), np.array([2.0, 0.0, 6.0])
    minutes = (10 * steps + 5 * guidance) / 60
    fit = fit_teacher_time(minutes, steps, guidance)
    assert fit.model.seconds_per_step == pytest.approx(10)
    assert fit.model.seconds_per_guidance == pytest.approx(5)
    # Least squares on exact data: the residuals are rounding only, a small multiple of
    # eps * cond(X) * |minutes| (a backward-stable solve, then X @ beta - minutes).
    design = np.column_stack([steps, guidance])
    bound = 100 * np.finfo(float).eps * np.linalg.cond(design) * np.abs(minutes).max()
    np.testing.assert_allclose(fit.residual_minutes, 0, atol=bound)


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


def two_runs() -> StepRecord:
    """Run 0: three steps, the first guided; run 1: two steps, the second guided."""
    return StepRecord(
        run_offsets=np.array([0, 3, 5], np.int64),
        trial=np.zeros(5, np.int32),
        state=np.zeros(5, np.int32),
        guidance=np.array([4, -1, -1, -1, 2], np.int16),
        recalled=np.full(5, -1, np.int16),
        action=np.zeros(5, np.int8),
        intended=np.zeros(5, np.int8),
        feedback=np.ones(5, np.int8),
        reward=np.zeros(5, np.float32),
        outcome=np.array(
            [
                Outcome.CONTINUES,
                Outcome.CONTINUES,
                Outcome.SUCCEEDED,
                Outcome.CONTINUES,
                Outcome.SUCCEEDED,
            ],
            np.int8,
        ),
        q_values_learned=np.zeros(2, np.int32),
        n_trials=1,
    )


def test_step_clock_restarts_every_run():
    record = two_runs()
    model = TeacherTimeModel(seconds_per_step=10, seconds_per_guidance=5)
    np.testing.assert_allclose(model.step_seconds(record), [15, 10, 10, 10, 15])
    np.testing.assert_allclose(model.step_clock(record), [15, 25, 35, 10, 25])
    np.testing.assert_allclose(model.training_minutes(record), [35 / 60, 25 / 60])


def test_mismatched_data_is_refused():
    with pytest.raises(ValueError, match="one length"):
        fit_teacher_time([1.0, 2.0], [1.0], [0.0, 0.0])


def test_minutes_to_convergence_end_with_the_convergence_step():
    model = TeacherTimeModel(seconds_per_step=10, seconds_per_guidance=5)
    # Run 0 converged after 2 steps (15 + 10 s); run 1 after none; NaN stays NaN.
    minutes = minutes_to_convergence(model, two_runs(), np.array([2.0, 0.0]))
    np.testing.assert_allclose(minutes, [25 / 60, 0.0])
    minutes = minutes_to_convergence(model, two_runs(), np.array([np.nan, 2.0]))
    assert np.isnan(minutes[0]) and minutes[1] == pytest.approx(25 / 60)


def test_cumulative_by_minute_counts_a_step_from_its_end():
    model = TeacherTimeModel(seconds_per_step=60, seconds_per_guidance=60)
    record = two_runs()  # clocks: run 0 ends its steps at 2, 3, 4 min; run 1 at 1, 3 min
    guided = record.guidance >= 0
    grid = np.array([0.0, 1.0, 2.0, 2.5, 3.0, 10.0])
    # Run 0's guidance counts from minute 2, run 1's from minute 3; the mean of the two.
    np.testing.assert_allclose(
        cumulative_by_minute(model, record, guided, grid), [0, 0, 0.5, 0.5, 1, 1]
    )
