"""The orderings the paper claims, checked with enough runs and honest margins.

Runs are paired (same seed: same objects and signal meanings for every learner). A claim
"A needs fewer steps than B" is tested on medians: the upper end of A's 95% bootstrap
interval must lie below the lower end of B's, and A must win in most paired runs.
"""

from __future__ import annotations

import numpy as np
import pytest

from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import run_metrics
from svfb.stats import summarize
from svfb.studies.paper import RobotConfig, RobotProtocolStudy

RUNS = 60


@pytest.fixture(scope="module")
def simulation(large_task):
    return {
        name: run_metrics(
            simulate(Experiment(large_task, make_learner(name)), RUNS, seed=2024),
            large_task.undesired,
        )
        for name in ("svfb", "fb", "svrl", "q-learning")
    }


def clearly_fewer(a: np.ndarray, b: np.ndarray) -> None:
    sa, sb = summarize(a), summarize(b)
    assert sa.median_ci[1] < sb.median_ci[0], (
        f"median {sa.median} {sa.median_ci} vs {sb.median} {sb.median_ci}"
    )
    a_inf, b_inf = np.nan_to_num(a, nan=np.inf), np.nan_to_num(b, nan=np.inf)
    assert np.mean(a_inf < b_inf) > 0.8


@pytest.mark.parametrize("better,worse", [("svfb", "fb"), ("fb", "svrl"), ("svrl", "q-learning")])
def test_fewer_steps_to_convergence(simulation, better, worse):
    clearly_fewer(simulation[better].steps_to_convergence, simulation[worse].steps_to_convergence)


def test_svfb_needs_fewer_teaching_signals_than_fb(simulation):
    clearly_fewer(simulation["svfb"].teaching_signals, simulation["fb"].teaching_signals)
    assert (
        np.nanmax(simulation["svfb"].teaching_signals)
        < np.nanmin(simulation["fb"].teaching_signals) * 1.5
    )


def test_feedback_learners_converge_in_every_run(simulation):
    for name in ("svfb", "fb", "svrl"):
        assert simulation[name].converged.all(), name


@pytest.fixture(scope="module")
def robot():
    return RobotProtocolStudy(RobotConfig(replicates=50, seed=5)).run()


def test_robot_protocol_svfb_meets_fewer_states_and_undesired_states(robot):
    result = robot
    for condition in ("small", "large"):
        svfb, fb = result.metrics[condition]["svfb"], result.metrics[condition]["fb"]
        # Paired over 200 runs (same orders, same seeds): the mean difference must exceed
        # three standard errors of itself.
        for field in ("states", "undesired_states", "total_steps", "total_negative_feedback"):
            diff = (getattr(fb, field) - getattr(svfb, field)).astype(float)
            standard_error = diff.std(ddof=1) / np.sqrt(len(diff))
            assert diff.mean() > 3 * standard_error, (
                f"{condition} {field}: {diff.mean():.2f} vs se {standard_error:.2f}"
            )


@pytest.mark.parametrize("row", ["states", "q_values", "training_time_minutes", "guidance"])
def test_robot_protocol_default_readings_keep_the_papers_direction(robot, row):
    # Paired over 200 runs: SVFB - FB has the sign of the paper's, by three standard errors.
    from svfb.studies.paper import PAPER_TABLE_ONE

    for condition in ("small", "large"):
        cells = robot.table_runs[condition]
        diff = (cells["svfb"].rows[row] - cells["fb"].rows[row]).astype(float)
        paper = PAPER_TABLE_ONE[condition]["svfb"][row] - PAPER_TABLE_ONE[condition]["fb"][row]
        standard_error = diff.std(ddof=1) / np.sqrt(len(diff))
        assert np.sign(paper) * diff.mean() > 3 * standard_error, (
            f"{condition} {row}: {diff.mean():.2f} vs se {standard_error:.2f}"
        )


def test_robot_protocol_values_per_state_come_out_seven_and_three(robot):
    # The paper: "7 actions per state" with guidance and 3 without, in both conditions.
    for condition in ("small", "large"):
        row = robot.table()[condition]
        svfb = row["svfb"]["q_values"] / row["svfb"]["states"]
        fb = row["fb"]["q_values"] / row["fb"]["states"]
        assert 6.5 < svfb < 8.5 and 2.5 < fb < 4.5, (condition, svfb, fb)
