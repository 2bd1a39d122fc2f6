"""Table I's #states and #Q-values readings, and the convergence readings, on hand-worked traces."""

from __future__ import annotations

import numpy as np
import pytest

from svfb import readings
from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import steps_to_convergence as engine_steps_to_convergence
from svfb.record import StepRecord
from svfb.tasks.sorting import Action, make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig
from svfb.world import Outcome


def record_of(runs: list[list[dict]], n_trials: int, learned: list[int] | None = None):
    """A step record from per-run lists of steps (dicts of the step columns)."""
    steps = [step for run in runs for step in run]
    offsets = np.cumsum([0] + [len(run) for run in runs])

    def column(name, default, dtype):
        return np.array([s.get(name, default) for s in steps], dtype)

    return StepRecord(
        run_offsets=offsets.astype(np.int64),
        trial=column("trial", 0, np.int32),
        state=column("state", 0, np.int32),
        guidance=column("guidance", -1, np.int16),
        recalled=column("recalled", -1, np.int16),
        action=column("action", 0, np.int8),
        intended=column("intended", 0, np.int8),
        feedback=column("feedback", 0, np.int8),
        reward=column("reward", 0.0, np.float32),
        outcome=column("outcome", Outcome.CONTINUES, np.int8),
        q_values_learned=np.array(learned or [0] * len(runs), np.int32),
        n_trials=n_trials,
    )


@pytest.fixture(scope="module")
def small_picture():
    return make_sorting_task(condition="small", take_picture=True)


def named(task, name):
    return task.state_names.index(name)


def sorting_trace(task):
    """Two trials sorting the same Plain object, by an SVFB learner under the robot protocol.

    Trial 0: guided in the first two states, one wrong pick, one step without feedback.
    Trial 1: the recalled signals come back, every action is intended.
    """
    start = named(task, "lh=z3 rh=z1 object=unknown D=Unknown")
    seen = named(task, "lh=z3 rh=z1 object=z2 D=Plain")
    reached = named(task, "lh=z3 rh=z2 object=z2 D=Plain")
    picked = named(task, "lh=z3 rh=z2 object=rh D=Plain")
    back = named(task, "lh=z3 rh=z1 object=rh D=Plain")
    A = Action
    trial0 = [
        dict(state=start, guidance=5, recalled=5, action=A.TakePicture, feedback=1),
        dict(state=seen, guidance=2, recalled=2, action=A.RightHandMoveLeft, feedback=1),
        dict(state=reached, action=A.LeftHandPick, intended=A.RightHandPick, feedback=-1),
        dict(state=reached, action=A.RightHandPick, feedback=1),
        dict(state=picked, action=A.RightHandMoveRight, feedback=0),  # no feedback given
        dict(state=back, action=A.RightHandPlace, feedback=1, outcome=Outcome.SUCCEEDED),
    ]
    trial1 = [
        dict(state=start, recalled=5, action=A.TakePicture, feedback=1),
        dict(state=seen, recalled=2, action=A.RightHandMoveLeft, feedback=1),
        dict(state=reached, action=A.RightHandPick, feedback=1),
        dict(state=picked, action=A.RightHandMoveRight, feedback=1),
        dict(state=back, action=A.RightHandPlace, feedback=1, outcome=Outcome.SUCCEEDED),
    ]
    steps = [dict(s, trial=0) for s in trial0] + [dict(s, trial=1) for s in trial1]
    for s in steps:
        s["action"] = int(s["action"])
        s["intended"] = int(s.get("intended", s["action"]))
    return record_of([steps], n_trials=2)


def test_states_acted_in_and_perceived(small_picture):
    record = sorting_trace(small_picture)
    assert readings.states_acted_in(record).tolist() == [5]
    # The placement into z1 leads to one more perceived state, never acted in.
    ended = readings.ending_states(record, small_picture)
    placed_in = named(small_picture, "lh=z3 rh=z1 object=z1 D=Plain")
    assert ended.tolist() == [-1] * 5 + [placed_in] + [-1] * 4 + [placed_in]
    assert readings.states_perceived(record, small_picture).tolist() == [6]
    assert readings.state_reading("perceived", record, small_picture).tolist() == [6]


def test_q_values_written(small_picture):
    record = sorting_trace(small_picture)
    # svfb: the two guided states take the transfer into all 9 actions (18 entries);
    # feedback writes 2 actions in `reached` (the wrong pick and the right one) and one
    # each in `picked` (its first visit had no feedback) and `back`: 18 + 2 + 1 + 1.
    assert readings.q_values_written(record, "svfb", 9).tolist() == [22]
    # fb: only the actions that got feedback, one per state but two in `reached`.
    assert readings.q_values_written(record, "fb", 9).tolist() == [6]
    # The goal-based learners are rewarded every step: the step without feedback counts.
    assert readings.q_values_written(record, "q-learning", 9).tolist() == [6]


@pytest.mark.parametrize("condition", ["small", "large"])
def test_q_value_readings_against_the_engine(condition):
    task = make_sorting_task(condition=condition, take_picture=True)
    teacher = TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG)
    for name in ("svfb", "fb"):
        record = simulate(Experiment(task, make_learner(name), teacher, n_trials=12), 8, seed=3)
        moved = readings.q_values_moved(record)
        written = readings.q_values_written(record, name, task.n_actions)
        assert np.array_equal(moved, record.q_values_learned)
        if name == "fb":
            # α (r - 0.5) is never 0 for r = ±1: every written entry has moved.
            assert np.array_equal(moved, written)
        else:
            assert np.all(moved <= written) and np.any(moved < written)


def test_state_after_a_placement_is_one_perceived_state(small_picture):
    after = readings.state_after(small_picture)
    held = named(small_picture, "lh=z3 rh=z1 object=rh D=Unknown")
    place = small_picture.action_names.index("RightHandPlace")
    assert small_picture.state_names[after[held, place]] == "lh=z3 rh=z1 object=z1 D=Unknown"
    # A picture of the object on z2 reveals Plain or Pattern: no single next state.
    start = named(small_picture, "lh=z3 rh=z1 object=unknown D=Unknown")
    assert after[start, small_picture.action_names.index("TakePicture")] == -1


def convergence_trace(task):
    """Run 0: five trials from the start state, lengths 7, 6, 5, 6, 6.

    Trial 0 places wrongly; trials 1, 3 and 4 place correctly after one detour; trial 2
    is the intended 5-step path. Run 1 places wrongly in every trial.
    """
    start = named(task, "lh=z3 rh=z1 object=unknown D=Unknown")

    def trial(index, length, wrong, outcome):
        steps = [dict(trial=index, state=start) for _ in range(length)]
        for s in steps[:wrong]:
            s["action"] = 1
        steps[-1]["outcome"] = outcome
        return steps

    run0 = (
        trial(0, 7, 1, Outcome.FAILED)
        + trial(1, 6, 1, Outcome.SUCCEEDED)
        + trial(2, 5, 0, Outcome.SUCCEEDED)
        + trial(3, 6, 1, Outcome.SUCCEEDED)
        + trial(4, 6, 1, Outcome.SUCCEEDED)
    )
    run1 = [s for i in range(5) for s in trial(i, 5, 1, Outcome.FAILED)]
    return record_of([run0, run1], n_trials=5)


@pytest.mark.parametrize(
    "reading,expected",
    [
        ("every-action-intended", np.nan),  # the last trial has a detour
        ("correct-placement", 7),  # through trial 0, the wrong placement
        ("shortest-placement", np.nan),  # only trial 2 is 5 steps long
        ("first-intended-trial", 13),  # trials 0 and 1 come before the first right one
        ("settled-path", 18),  # the run settles on 6 steps; trial 2 (5 steps) is not it
    ],
)
def test_convergence_readings(small_picture, reading, expected):
    assert readings.shortest_steps(small_picture)[
        named(small_picture, "lh=z3 rh=z1 object=unknown D=Unknown")
    ] == pytest.approx(5)
    record = convergence_trace(small_picture)
    result = readings.steps_to_convergence(record, reading, small_picture)
    np.testing.assert_array_equal(result, [expected, np.nan])  # run 1 never converges


def test_every_action_intended_is_the_engines_reading(small_picture):
    record = simulate(
        Experiment(small_picture, make_learner("fb"), TeacherConfig(), n_trials=30), 10, seed=2
    )
    np.testing.assert_array_equal(
        readings.steps_to_convergence(record, "every-action-intended"),
        engine_steps_to_convergence(record),
    )


def test_unknown_readings_are_refused(small_picture):
    record = sorting_trace(small_picture)
    with pytest.raises(ValueError, match="convergence reading"):
        readings.steps_to_convergence(record, "soon")
    with pytest.raises(ValueError, match="needs the task"):
        readings.steps_to_convergence(record, "shortest-placement")
    with pytest.raises(ValueError, match="#states"):
        readings.state_reading("seen", record, small_picture)
    with pytest.raises(ValueError, match="#Q-values"):
        readings.q_value_reading("all", record, "svfb", 9)


def test_defaults_are_readings():
    assert readings.DEFAULT_STATE_READING in readings.STATE_READINGS
    assert readings.DEFAULT_Q_VALUE_READING in readings.Q_VALUE_READINGS
    assert readings.DEFAULT_CONVERGENCE_READING in readings.CONVERGENCE_READINGS


def test_the_default_convergence_is_the_engines_and_the_simulation_studys():
    """One convergence for every figure and table: the engine's summary (the studies and
    svfb run), the readings' default (Fig. 5, Table I's minutes) and the simulation study's."""
    from svfb.metrics import run_metrics, summary_metrics
    from svfb.studies.paper import SimulationConfig

    assert readings.DEFAULT_CONVERGENCE_READING == "every-action-intended"
    assert SimulationConfig().convergence == readings.DEFAULT_CONVERGENCE_READING
    task = make_sorting_task(condition="large", take_picture=False)
    experiment = Experiment(task, make_learner("q-learning"), n_trials=60)
    record = simulate(experiment, 12, seed=4)
    ours = readings.steps_to_convergence(record, readings.DEFAULT_CONVERGENCE_READING, task)
    assert np.isnan(ours).any() and (~np.isnan(ours)).any()  # both kinds of run occur
    np.testing.assert_array_equal(ours, run_metrics(record).steps_to_convergence)
    summary = simulate(experiment, 12, seed=4, record=False)
    np.testing.assert_array_equal(ours, summary_metrics(summary).steps_to_convergence)


def test_table_one_rows_on_the_sorting_trace(small_picture):
    from svfb.studies.paper import table_one_runs
    from svfb.teacher_time import PAPER_TIME_MODEL

    record = sorting_trace(small_picture)
    record = StepRecord(**{**record.__dict__, "q_values_learned": np.array([9], np.int32)})
    runs = table_one_runs(record, small_picture, "svfb")
    # 11 steps, 2 of them guided; 10 got feedback (one step had none), 1 of them -1.
    seconds = 11 * PAPER_TIME_MODEL.seconds_per_step + 2 * PAPER_TIME_MODEL.seconds_per_guidance
    assert runs.rows["training_time_minutes"].tolist() == pytest.approx([seconds / 60])
    assert runs.rows["steps"].tolist() == [11]
    assert runs.rows["feedback"].tolist() == [10]
    assert runs.rows["negative_feedback"].tolist() == [1]
    assert runs.rows["guidance"].tolist() == [2]
    # The object was identified before the pick: no undesired state was met.
    assert runs.rows["undesired_states"].tolist() == [0]
    assert runs.rows["steps_in_undesired_states"].tolist() == [0]
    # The default readings: 5 states acted in and the one after the placement; 22 entries
    # written (test_q_values_written); the engine's own count is the `moved` reading.
    assert runs.rows["states"].tolist() == [6]
    assert runs.rows["q_values"].tolist() == [22]
    assert {k: v.tolist() for k, v in runs.states.items()} == {"acted-in": [5], "perceived": [6]}
    assert {k: v.tolist() for k, v in runs.q_values.items()} == {"moved": [9], "written": [22]}
    # Trial 0 has the wrong pick; trial 1 is the intended path: converged after step 6
    # under every reading but correct-placement (both trials placed correctly: 0) and
    # first-intended-trial (the steps before trial 1: 6).
    expected = {
        "every-action-intended": 6,
        "correct-placement": 0,
        "shortest-placement": 6,
        "first-intended-trial": 6,
        "settled-path": 6,
    }
    assert {k: v.tolist() for k, v in runs.steps_to_convergence.items()} == {
        k: [v] for k, v in expected.items()
    }
    six_steps = 6 * PAPER_TIME_MODEL.seconds_per_step + 2 * PAPER_TIME_MODEL.seconds_per_guidance
    assert runs.minutes_to_convergence["every-action-intended"].tolist() == pytest.approx(
        [six_steps / 60]
    )
    assert runs.minutes_to_convergence["correct-placement"].tolist() == [0.0]


@pytest.mark.parametrize(
    "reading,steps,feedback,negative,guidance",
    [
        # Through the end of trial 0: steps 1-6, one without feedback, the wrong pick's -1.
        ("every-action-intended", 6, 5, 1, 2),
        ("correct-placement", 0, 0, 0, 0),
    ],
)
def test_signals_up_to_convergence_follow_the_reading(
    small_picture, reading, steps, feedback, negative, guidance
):
    metrics = readings.metrics_under_reading(sorting_trace(small_picture), small_picture, reading)
    assert metrics.steps_to_convergence.tolist() == [steps]
    assert metrics.feedback.tolist() == [feedback]
    assert metrics.negative_feedback.tolist() == [negative]
    assert metrics.guidance.tolist() == [guidance]
    assert metrics.teaching_signals.tolist() == [feedback + guidance]
    assert metrics.total_steps.tolist() == [11]  # whole-run totals do not depend on it


def test_a_run_that_never_converges_stays_null_under_every_reading(small_picture):
    record = convergence_trace(small_picture)
    for reading in readings.CONVERGENCE_READINGS:
        metrics = readings.metrics_under_reading(record, small_picture, reading)
        assert np.isnan(metrics.steps_to_convergence[1]), reading
        assert np.isnan(metrics.feedback[1]) and not metrics.converged[1], reading


def test_table_one_undesired_rows_on_a_trace_holding_an_unidentified_object(small_picture):
    from svfb.studies.paper import table_one_runs
    from svfb.teacher_time import PAPER_TIME_MODEL

    # An FB learner picks the object before photographing it, carries it to z1 still
    # unidentified and places it there: two undesired states (held, D unknown), each met
    # once, and every step gets feedback -1.
    A = Action
    steps = [
        dict(state=named(small_picture, "lh=z3 rh=z1 object=unknown D=Unknown"),
             action=A.RightHandMoveLeft, intended=A.TakePicture),
        dict(state=named(small_picture, "lh=z3 rh=z2 object=unknown D=Unknown"),
             action=A.RightHandPick, intended=A.TakePicture),
        dict(state=named(small_picture, "lh=z3 rh=z2 object=rh D=Unknown"),
             action=A.RightHandMoveRight, intended=A.RightHandPlace),
        dict(state=named(small_picture, "lh=z3 rh=z1 object=rh D=Unknown"),
             action=A.RightHandPlace, intended=A.RightHandMoveLeft, outcome=Outcome.FAILED),
    ]  # fmt: skip
    for s in steps:
        s.update(action=int(s["action"]), intended=int(s["intended"]), feedback=-1)
    runs = table_one_runs(record_of([steps], n_trials=1, learned=[4]), small_picture, "fb")
    expected = {
        "training_time_minutes": 4 * PAPER_TIME_MODEL.seconds_per_step / 60,
        "steps": 4,
        "feedback": 4,
        "negative_feedback": 4,
        "guidance": 0,
        "states": 5,  # 4 acted in, and the unidentified object lying in z1
        "undesired_states": 2,
        "steps_in_undesired_states": 2,
        "q_values": 4,  # one entry per state, each written by its feedback
    }
    assert set(runs.rows) == set(expected)
    for row, value in expected.items():
        assert runs.rows[row].tolist() == [pytest.approx(value)], row
    assert runs.states["acted-in"].tolist() == [4]
    # The only trial placed wrongly: no reading counts the run converged.
    for reading, values in runs.steps_to_convergence.items():
        assert np.isnan(values).all(), reading
        assert np.isnan(runs.minutes_to_convergence[reading]).all(), reading
