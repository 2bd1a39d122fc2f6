"""The compiled engine against the plain reference loop of tests/oracle.py, step by step."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from oracle import reference_run

from svfb.engine import Experiment, deal_runs, simulate
from svfb.learners import LEARNERS as REGISTERED
from svfb.learners import make_learner
from svfb.record import STEP_FIELDS
from svfb.teacher import GuidanceProtocol, TeacherConfig

LEARNERS = tuple(REGISTERED)  # the oracle writes every registered learner again
TEACHERS = {
    "perfect": TeacherConfig(),
    "robot protocol": TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG),
    "imperfect": TeacherConfig(
        wrong_feedback=0.1, missing_feedback=0.2, wrong_guidance=0.2, missing_guidance=0.1
    ),
    "synonyms": TeacherConfig(synonyms=2, wrong_feedback=0.05),
    "late and tiring": TeacherConfig(late_feedback=2, feedback_decay=0.97),
    "punishing, shared signal": TeacherConfig(punish_first_correct=True, shared_signal=1),
}


def compare_with_oracle(task, learner_name, teacher, n_runs=3, n_trials=30, seed=7, **settings):
    learner = make_learner(learner_name, **settings)
    experiment = Experiment(task, learner, teacher, n_trials=n_trials)
    record = simulate(experiment, n_runs, seed=seed, workers=2, chunk_size=1)
    setup = deal_runs(task, teacher, n_runs, n_trials, seed)
    intended = experiment.intended_actions()[0]
    settings = dataclasses.asdict(learner)
    for run in range(n_runs):
        expected, learned = reference_run(
            task, learner_name, settings, teacher, setup, run, intended, n_trials
        )
        got = record.run(run)
        assert len(got["state"]) == len(expected), f"run {run}: step counts differ"
        for i, step in enumerate(expected):
            actual = tuple(
                float(got[f][i]) if f == "reward" else int(got[f][i]) for f in STEP_FIELDS
            )
            assert actual == step, f"run {run}, step {i}: engine {actual} != oracle {step}"
        assert record.q_values_learned[run] == learned


@pytest.mark.parametrize("learner_name", LEARNERS)
@pytest.mark.parametrize("teacher_name", list(TEACHERS))
def test_engine_matches_oracle_large(large_task, learner_name, teacher_name):
    compare_with_oracle(large_task, learner_name, TEACHERS[teacher_name])


CREDIT_TEACHERS = {
    "on time": TeacherConfig(),
    "one step late": TeacherConfig(late_feedback=1),
    "two steps late, erring": TeacherConfig(
        late_feedback=2, wrong_feedback=0.1, missing_feedback=0.2, wrong_guidance=0.1
    ),
    "beyond the window": TeacherConfig(late_feedback=5, synonyms=2),
}


@pytest.mark.parametrize("learner_name", ["svfb", "fb"])
@pytest.mark.parametrize("teacher_name", list(CREDIT_TEACHERS))
def test_engine_matches_oracle_with_feedback_credit(large_task, learner_name, teacher_name):
    compare_with_oracle(
        large_task, learner_name, CREDIT_TEACHERS[teacher_name], n_trials=40, feedback_credit="auto"
    )


@pytest.mark.parametrize("learner_name", LEARNERS)
def test_engine_matches_oracle_with_picture(small_picture_task, learner_name):
    compare_with_oracle(small_picture_task, learner_name, TEACHERS["robot protocol"], n_trials=12)


@pytest.mark.parametrize("learner_name", LEARNERS)
def test_engine_matches_oracle_on_a_stochastic_task(learner_name):
    from svfb.tasks.gym import finite_task_from_gymnasium

    slippery = finite_task_from_gymnasium("FrozenLake-v1", is_slippery=True)
    assert slippery.next_world.shape[2] > 1
    compare_with_oracle(slippery, learner_name, TEACHERS["imperfect"], n_trials=20)


def test_same_seed_same_record(large_task):
    experiment = Experiment(large_task, make_learner("svfb"), n_trials=50)
    a = simulate(experiment, 20, seed=3)
    b = simulate(experiment, 20, seed=3, workers=1, chunk_size=7)
    for name in (*STEP_FIELDS, "run_offsets", "q_values_learned"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_other_seed_other_record(large_task):
    experiment = Experiment(large_task, make_learner("svfb"), n_trials=50)
    a = simulate(experiment, 5, seed=3)
    b = simulate(experiment, 5, seed=4)
    assert a.n_steps != b.n_steps or not np.array_equal(a.action, b.action)


def test_run_does_not_depend_on_how_many_runs(large_task):
    experiment = Experiment(large_task, make_learner("fb"), n_trials=40)
    few = simulate(experiment, 2, seed=11)
    many = simulate(experiment, 9, seed=11)
    for name in STEP_FIELDS:
        np.testing.assert_array_equal(few.run(1)[name], many.run(1)[name])


@pytest.mark.parametrize("workers", [1, 2])
def test_record_of_runs_longer_than_the_first_chunks_is_put_together_in_order(large_task, workers):
    # World 187 ends a trial within a few steps, world 0 never (every trial is cut at the
    # time limit): the first chunk's runs predict far fewer steps than the others take,
    # so the record grows while chunks are written in: on one worker each chunk after
    # the first straight into the record until it is full, then into scratch columns.
    experiment = Experiment(large_task, make_learner("svfb"), n_trials=10)
    starts = np.zeros((12, 10), np.int32)
    starts[:3] = 187
    record = simulate(experiment, 12, seed=4, starts=starts, workers=workers, chunk_size=3)
    lengths = np.diff(record.run_offsets)
    assert lengths[:3].max() < 50 and lengths[3:].min() == 10 * large_task.time_limit
    for run in range(12):
        alone = simulate(experiment, 1, seed=4, starts=starts[run : run + 1], first_run=run)
        for name in STEP_FIELDS:
            np.testing.assert_array_equal(record.run(run)[name], alone.run(0)[name])
        assert record.q_values_learned[run] == alone.q_values_learned[0]


def test_run_longer_than_first_buffer_is_rerun_identically(large_task):
    # Q-learning runs need thousands of steps: more than the engine's first buffer.
    experiment = Experiment(large_task, make_learner("q-learning"), n_trials=200)
    record = simulate(experiment, 2, seed=0)
    assert np.diff(record.run_offsets).max() > 200 * 8 + 512
    setup = deal_runs(large_task, experiment.teacher, 2, 200, 0)
    expected, _ = reference_run(
        large_task,
        "q-learning",
        dataclasses.asdict(experiment.learner),
        experiment.teacher,
        setup,
        0,
        experiment.intended_actions()[0],
        200,
    )
    assert len(expected) == record.run_offsets[1]
    assert [s[4] for s in expected] == record.run(0)["action"].tolist()


def test_compiled_and_uncompiled_engine_agree(tmp_path):
    """The same engine code run by the Python interpreter (NUMBA_DISABLE_JIT) gives the same steps."""
    script = textwrap.dedent(
        """
        import warnings, numpy as np, sys
        warnings.simplefilter("ignore")
        np.seterr(over="ignore")
        from svfb.engine import Experiment, simulate
        from svfb.learners import make_learner
        from svfb.tasks.sorting import make_sorting_task
        task = make_sorting_task(condition="small", take_picture=True)
        for name in ("svfb", "fb", "q-learning", "svrl"):
            record = simulate(Experiment(task, make_learner(name), n_trials=12), 2, seed=5, workers=1)
            np.save(sys.argv[1] + "/" + name + ".npy", np.stack([record.state, record.action, record.feedback]))
        """
    )
    for mode in ("0", "1"):
        out = tmp_path / mode
        out.mkdir()
        env = {**os.environ, "NUMBA_DISABLE_JIT": mode}
        subprocess.run([sys.executable, "-c", script, str(out)], check=True, env=env, timeout=300)
    for name in ("svfb", "fb", "q-learning", "svrl"):
        np.testing.assert_array_equal(
            np.load(tmp_path / "0" / f"{name}.npy"), np.load(tmp_path / "1" / f"{name}.npy")
        )


def test_bad_experiment_settings_are_refused(large_task):
    with pytest.raises(ValueError, match="runs"):
        simulate(Experiment(large_task, make_learner("svfb")), 0)
    with pytest.raises(ValueError, match="n_trials"):
        simulate(Experiment(large_task, make_learner("svfb"), n_trials=0), 1)
    with pytest.raises(ValueError, match="unknown learner"):
        make_learner("sarsa")
    with pytest.raises(ValueError, match="alpha"):
        make_learner("svfb", alpha=1.5)


def test_outcomes_are_an_int_enum_stored_as_its_values():
    from svfb.world import Outcome

    assert [o.name for o in Outcome] == ["CONTINUES", "SUCCEEDED", "FAILED", "TRUNCATED"]
    assert list(Outcome) == [0, 1, 2, 3]


def test_step_columns_are_declared_once(large_task):
    from svfb.record import STEP_COLUMNS

    record = simulate(Experiment(large_task, make_learner("svfb"), n_trials=3), 2, seed=1)
    assert tuple(STEP_COLUMNS) == STEP_FIELDS
    for name, dtype in STEP_COLUMNS.items():
        assert getattr(record, name).dtype == dtype, name


def test_settings_out_of_range_are_config_errors(large_task):
    from svfb.errors import ConfigError

    with pytest.raises(ConfigError, match="n_trials"):
        Experiment(large_task, make_learner("svfb"), n_trials=0).validate()
    with pytest.raises(ConfigError, match="wrong_feedback"):
        TeacherConfig(wrong_feedback=2.0).validate()
    for name, settings in {
        "q-learning": {"epsilon": 1.5},
        "svrl": {"gamma": -1.0},
        "coach": {"alpha": 0.0},
        "advise": {"advice_consistency": 1.5},
        "tamer": {"initial_value": float("nan")},
    }.items():
        with pytest.raises(ConfigError, match=next(iter(settings))):
            make_learner(name, **settings)
