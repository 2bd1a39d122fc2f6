"""svfb.policy: the final greedy policy of every run against the teacher's intended actions."""

from __future__ import annotations

import dataclasses

import numpy as np
import oracle
import pytest

from svfb.engine import Experiment, deal_runs, simulate
from svfb.errors import ConfigError
from svfb.learners import LEARNERS, make_learner
from svfb.policy import UNKNOWN, has_greedy_policy, intended_path_states, off_policy_states
from svfb.record import STEP_COLUMNS, StepRecord
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig, plan_intended_actions
from svfb.world import Outcome


@pytest.fixture(scope="module")
def task():
    return make_sorting_task(condition="large", take_picture=False)


def test_the_intended_paths_are_four_states_an_object(task):
    # Without TakePicture every object is known from the start: move the hand that reaches
    # the object's zone over z2, pick, move back, place. 6 objects x 4 states, all distinct.
    on_path = intended_path_states(task, plan_intended_actions(task))
    assert on_path.sum() == 24
    for obj in range(6):
        assert on_path[task.observation[task.start_world(obj)]]


def intended_trials(task, objects, wrong_first: dict[int, int] | None = None) -> StepRecord:
    """One FB run by hand: a trial per object of ``objects``, each on the intended path with
    feedback +1; ``wrong_first[i]``: trial i first takes that (wrong) action, punished -1,
    in its first state (which it does not leave: the action does nothing there)."""
    intended = plan_intended_actions(task)
    rows: list[tuple[int, int, int, int, int]] = []  # trial, state, action, feedback, outcome
    for trial, obj in enumerate(objects):
        w = task.start_world(obj)
        wrong = (wrong_first or {}).get(trial)
        if wrong is not None:
            assert task.next_world[w, wrong, 0] == w  # does nothing, as the docstring says
            rows.append((trial, int(task.observation[w]), wrong, -1, Outcome.CONTINUES))
        while True:
            s = int(task.observation[w])
            a = int(intended[s])
            ends = bool(task.terminal[w, a, 0])
            rows.append((trial, s, a, 1, Outcome.SUCCEEDED if ends else Outcome.CONTINUES))
            w = int(task.next_world[w, a, 0])
            if ends:
                break
    n = len(rows)
    column = {name: np.zeros(n, dtype) for name, dtype in STEP_COLUMNS.items()}
    for i, (trial, s, a, f, outcome) in enumerate(rows):
        column["trial"][i], column["state"][i], column["action"][i] = trial, s, a
        column["feedback"][i], column["outcome"][i] = f, outcome
        column["intended"][i] = intended[s]
    column["guidance"][:] = -1
    column["recalled"][:] = -1
    moved = len({(s, a) for _, s, a, _, _ in rows})  # every update moves a value off 0.5
    return StepRecord(
        run_offsets=np.array([0, n], np.int64),
        q_values_learned=np.array([moved], np.int32),
        n_trials=len(objects),
        **column,
    )


def fb_experiment(task, n_trials):
    return Experiment(task, make_learner("fb"), TeacherConfig(), n_trials=n_trials)


def test_a_run_taught_every_object_ends_on_the_intended_policy(task):
    # Each intended value moved to 0.5 + 0.3 (1 - 0.5) = 0.65, every other one is still 0.5.
    record = intended_trials(task, range(6))
    assert off_policy_states(record, fb_experiment(task, 6)).tolist() == [0]


def test_a_punished_wrong_action_leaves_the_policy_intended(task):
    # The wrong action drops to 0.5 + 0.3 (-1 - 0.5) = 0.05: still below the intended 0.65.
    record = intended_trials(task, range(6), wrong_first={2: 7})
    assert off_policy_states(record, fb_experiment(task, 6)).tolist() == [0]


def test_an_object_never_taught_leaves_its_four_states_tied(task):
    # Object 5 never came: its path's four states keep every value at 0.5, a tie, which
    # the learner may break either way, so it counts as off the policy.
    record = intended_trials(task, range(5))
    assert off_policy_states(record, fb_experiment(task, 5)).tolist() == [4]


def test_a_record_the_replay_does_not_match_is_unknown(task):
    record = intended_trials(task, range(6))
    wrong = dataclasses.replace(record, q_values_learned=record.q_values_learned + 1)
    assert off_policy_states(wrong, fb_experiment(task, 6)).tolist() == [UNKNOWN]


def test_learners_without_a_task_model_greedy_policy_are_refused(task):
    assert not has_greedy_policy(Experiment(task, make_learner("coach")))
    assert not has_greedy_policy(Experiment(task, make_learner("preprogrammed")))
    with pytest.raises(ConfigError, match="coach"):
        off_policy_states(intended_trials(task, range(6)), Experiment(task, make_learner("coach")))


TEACHERS = {
    "simulation": TeacherConfig(guidance=GuidanceProtocol.NEW_STATES),
    "imperfect, late": TeacherConfig(
        wrong_feedback=0.1, missing_feedback=0.2, wrong_guidance=0.2, late_feedback=2
    ),
}


@pytest.mark.parametrize("learner", ["q-learning", "svrl", "fb", "svfb", "tamer"])
@pytest.mark.parametrize("teacher", list(TEACHERS))
@pytest.mark.parametrize("picture", [False, True])
def test_the_replayed_values_are_the_oracles(monkeypatch, learner, teacher, picture):
    """The final values rebuilt from the record give the same policy as the oracle's own
    final tables (the same arithmetic in the same order: compared exactly)."""
    task = make_sorting_task(condition="small", take_picture=picture)
    config = make_learner(learner)
    experiment = Experiment(task, config, TEACHERS[teacher], n_trials=40)
    n_runs = 4
    record = simulate(experiment, n_runs, seed=5, workers=1)
    robots = []
    robot_class = oracle.ROBOTS[learner]

    class Kept(robot_class):  # type: ignore[valid-type, misc]
        def __init__(self, *args):
            super().__init__(*args)
            robots.append(self)

    monkeypatch.setitem(oracle.ROBOTS, learner, Kept)
    setup = deal_runs(task, experiment.teacher, n_runs, 40, 5)
    intended = experiment.intended_actions()[0]
    path = np.flatnonzero(intended_path_states(task, intended))
    expected = []
    for run in range(n_runs):
        oracle.reference_run(
            task, learner, dataclasses.asdict(config), experiment.teacher, setup, run, intended, 40
        )
        q = robots[-1].q
        expected.append(
            sum(
                any(q[s][a] >= q[s][intended[s]] for a in range(task.n_actions) if a != intended[s])
                for s in path
            )
        )
    assert off_policy_states(record, experiment, setup.starts).tolist() == expected
    # The engine's own count, from the learner's final values, on both of its paths.
    assert record.off_policy_states is not None
    assert record.off_policy_states.tolist() == expected
    summary = simulate(experiment, n_runs, seed=5, workers=1, record=False)
    assert summary.off_policy.tolist() == expected
    # Without the starts, a trial cut short (the robot photographing an object it never
    # identified, at its 100th step) leaves the next state unknown; every other run agrees.
    without = off_policy_states(record, experiment)
    assert all(got in (want, UNKNOWN) for got, want in zip(without, expected, strict=True))


@pytest.mark.parametrize("name", list(LEARNERS))
def test_the_engine_counts_only_where_there_is_a_greedy_policy_to_check(name):
    task = make_sorting_task(condition="small", take_picture=True)
    experiment = Experiment(task, make_learner(name), n_trials=5)
    record = simulate(experiment, 3, seed=2, workers=1)
    summary = simulate(experiment, 3, seed=2, workers=1, record=False)
    if has_greedy_policy(experiment):
        assert record.off_policy_states is not None
        assert record.off_policy_states.tolist() == summary.off_policy.tolist()
        assert (
            record.off_policy_states.tolist()
            == off_policy_states(
                record, experiment, deal_runs(task, experiment.teacher, 3, 5, 2).starts
            ).tolist()
        )
    else:
        assert record.off_policy_states is None
        assert summary.off_policy.tolist() == [UNKNOWN] * 3


def test_a_changed_task_gets_no_count():
    task = make_sorting_task(condition="small", take_picture=True)
    experiment = Experiment(
        task, make_learner("svfb"), n_trials=6, changed_task=task, switch_trial=3
    )
    assert simulate(experiment, 2, seed=1, workers=1).off_policy_states is None


def test_the_papers_studies_take_the_engines_count_without_a_replay(monkeypatch):
    import svfb.policy
    from svfb.studies.paper import (
        RobotConfig,
        RobotProtocolStudy,
        SimulationConfig,
        SimulationStudy,
    )

    def no_replay(*args):
        raise AssertionError("the engine's count should have served")

    monkeypatch.setattr(svfb.policy, "off_policy_states", no_replay)
    simulation = SimulationStudy(SimulationConfig(runs=2, trials=5)).run()
    assert set(simulation.off_policy) == set(simulation.config.models)
    robot = RobotProtocolStudy(RobotConfig(replicates=1)).run()
    assert all(set(counts) == set(robot.config.models) for counts in robot.off_policy.values())


@pytest.mark.parametrize("name", list(LEARNERS))
def test_the_state_fields_read_from_new_states_declared_type_are_those_of_a_built_state(
    name, task, monkeypatch
):
    import svfb.policy
    from svfb.learners import dispatch

    params = make_learner(name).params()
    meanings = np.full(1, -1, np.int32)
    built = dispatch.new_state(params, 1, task.n_actions, 1, meanings)

    def no_building(*args):
        raise AssertionError("the declared return type should have answered")

    monkeypatch.setattr(svfb.policy.dispatch, "new_state", no_building)
    assert svfb.policy._state_fields(params, task.n_actions) == type(built)._fields
