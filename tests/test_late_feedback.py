"""The late-feedback study: where a late nod lands, in steps and in seconds, and its targets."""

from __future__ import annotations

import pytest

from svfb.cli.teach import TeachFlags
from svfb.studies import STUDIES, StudySettings
from svfb.studies.late_feedback import (
    FEEDBACK_WINDOW,
    GUIDANCE_WINDOW,
    delays,
    steps_late_under_time_model,
    timed_pace_landings,
)
from svfb.teacher_time import PAPER_TIME_MODEL


def test_a_nod_within_the_feedback_window_is_on_time():
    assert timed_pace_landings(3.9, 4.0, 4.0, n_actions=10) == {0: 10}


def test_a_nod_while_the_robot_waits_for_guidance_is_refused():
    assert timed_pace_landings(5.0, 4.0, 4.0, n_actions=10) == {-1: 10}


def test_a_nod_ten_seconds_late_lands_on_the_next_action_every_other_time():
    # Worked by hand, windows 4 s + 4 s. Actions at 0, 8, 14, 22: nod 0 (at 10) lands in
    # action 1's window [8, 12) and closes it at 10; action 2 acts at 14, its window
    # [14, 18) closes before nod 1 (at 18); nod 1 then comes while the robot waits for
    # guidance (refused at action 3, at 22); nod 2 (at 24) lands in action 3's window;
    # nod 3 (at 32) is still on its way when the four actions end.
    assert timed_pace_landings(10.0, 4.0, 4.0, n_actions=4) == {1: 2, -1: 2}


def test_bad_delays_are_refused():
    with pytest.raises(ValueError, match="non-negative"):
        timed_pace_landings(float("nan"), 4.0, 4.0)


def test_seconds_become_steps_at_the_time_models_pace():
    per_step = PAPER_TIME_MODEL.seconds_per_step  # about 8.5 s
    assert [steps_late_under_time_model(x, per_step) for x in (0, 5, 10, 20, 30)] == [0, 0, 1, 2, 3]
    assert steps_late_under_time_model(2 * per_step, per_step) == 2


def test_the_pace_is_the_consoles():
    flags = TeachFlags()
    assert (GUIDANCE_WINDOW, FEEDBACK_WINDOW) == (flags.guidance_window, flags.feedback_window)


def test_the_timed_pace_teacher_has_the_most_common_delay_and_misses_the_rest():
    by_value = {d.value: d for d in delays() if d.unit == "seconds (timed pace)"}
    assert (by_value[10.0].late_steps, by_value[10.0].missing) == (1, 0.5)
    assert by_value[5.0].missing == 1.0
    assert by_value[2.0].teacher().late_feedback == 0


def test_the_study_measures_every_learner_and_credit_and_reports_its_targets():
    result = STUDIES["late-feedback"](StudySettings(runs=4, trials=30, seed=1)).run()
    data = result.to_json()
    assert {(r["learner"], r["credit"]) for r in data["rows"]} == {
        (n, c) for n in ("svfb", "fb", "tamer") for c in ("none", "auto")
    }
    targets = data["targets"]
    # On time and consistent, auto credit is the paper's rule, run for run.
    assert targets["on_time_identical_to_none"] is True
    assert 0 <= targets["svfb_auto_converged_1_late"] <= 4
    tamer = result.row("steps", 0, "tamer", "none").summary
    fb = result.row("steps", 0, "fb", "none").summary
    assert tamer.steps.median == fb.steps.median  # TAMER without its window is FB
