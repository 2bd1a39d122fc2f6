"""The benchmarks' plain C loop reproduces the engine's runs, so timing it against the engine is fair."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks" / "c_loop"))

from c_loop import CLoop, build, compiler  # noqa: E402

from svfb.engine import Experiment, simulate  # noqa: E402
from svfb.learners import make_learner  # noqa: E402
from svfb.metrics import run_metrics  # noqa: E402
from svfb.record import STEP_FIELDS  # noqa: E402
from svfb.teacher import TeacherConfig  # noqa: E402

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on this machine")


@pytest.fixture(scope="module")
def loop(tmp_path_factory) -> CLoop:
    return build(tmp_path_factory.mktemp("c_loop"))


@pytest.mark.parametrize("n_trials", [3, 60])
def test_the_c_loop_gives_the_engines_runs(loop, large_task, small_picture_task, n_trials):
    for task in (large_task, small_picture_task):
        experiment = Experiment(task, make_learner("svfb"), n_trials=n_trials)
        record = simulate(experiment, 40, seed=11)
        metrics = run_metrics(record, task.undesired)
        prepared = CLoop.prepare(experiment, 40, seed=11)
        np.testing.assert_array_equal(loop.bare(prepared), np.diff(record.run_offsets))
        steps, stc, signals = loop.summary(prepared)
        np.testing.assert_array_equal(stc, metrics.steps_to_convergence)
        np.testing.assert_array_equal(signals, metrics.teaching_signals)
        c_record = loop.record(prepared, record.n_steps)
        np.testing.assert_array_equal(c_record.run_offsets, record.run_offsets)
        np.testing.assert_array_equal(c_record.q_values_learned, record.q_values_learned)
        for name in STEP_FIELDS:
            np.testing.assert_array_equal(getattr(c_record, name), getattr(record, name), name)


def test_the_c_loop_says_when_its_record_does_not_fit(loop, large_task):
    prepared = CLoop.prepare(Experiment(large_task, make_learner("svfb"), n_trials=5), 3, 0)
    with pytest.raises(RuntimeError, match="too small"):
        loop.record(prepared, capacity=4)


def test_the_c_loop_takes_only_what_it_implements(large_task):
    with pytest.raises(ValueError, match="SVFB only"):
        CLoop.prepare(Experiment(large_task, make_learner("q-learning")), 2, 0)
    with pytest.raises(ValueError, match="perfect teacher"):
        CLoop.prepare(
            Experiment(large_task, make_learner("svfb"), TeacherConfig(wrong_feedback=0.1)), 2, 0
        )
