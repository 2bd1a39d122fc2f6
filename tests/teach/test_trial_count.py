"""One count of a session's trials, worked by hand on event logs: trials ended, and the
one still under way named as such."""

from __future__ import annotations

from svfb.teach.replay import TrialCount, trial_count
from svfb.teach.store import ACT, FEEDBACK, OBJECT, SETTINGS, UNDO, Event
from svfb.world import Outcome


def log(*kinds: tuple[str, dict]) -> list[Event]:
    return [Event(1, seq, float(seq), kind, payload) for seq, (kind, payload) in enumerate(kinds)]


def step(outcome: int) -> list[tuple[str, dict]]:
    return [(ACT, {"outcome": outcome, "guidance": -1}), (FEEDBACK, {"value": 1})]


SETTINGS_EVENT = (SETTINGS, {})
START = (OBJECT, {"object": 0})


def test_trials_end_with_the_feedback_on_their_last_step():
    events = log(
        SETTINGS_EVENT,
        START,
        *step(Outcome.CONTINUES),
        *step(Outcome.SUCCEEDED),  # trial 1: ended
        START,
        *step(Outcome.TRUNCATED),  # trial 2: cut short, ended
        START,
        *step(Outcome.CONTINUES),  # trial 3: under way
    )
    count = trial_count(events)
    assert count == TrialCount(finished=2, unfinished=1) and count.started == 3
    assert str(count) == "2 trials and 1 unfinished"


def test_a_trial_waiting_for_its_last_feedback_is_unfinished_and_an_undo_counts():
    ending_act = (ACT, {"outcome": Outcome.SUCCEEDED, "guidance": -1})
    waiting = log(SETTINGS_EVENT, START, ending_act)
    assert trial_count(waiting) == TrialCount(0, 1)
    done = log(SETTINGS_EVENT, START, ending_act, (FEEDBACK, {"value": 1}))
    assert str(trial_count(done)) == "1 trial"
    undone = log(SETTINGS_EVENT, START, ending_act, (FEEDBACK, {"value": 1}), (UNDO, {"undoes": 3}))
    assert trial_count(undone) == TrialCount(0, 1)
    # A trial started with no step yet is under way too.
    assert str(trial_count(log(SETTINGS_EVENT, START))) == "0 trials and 1 unfinished"
    assert str(trial_count(log(SETTINGS_EVENT))) == "0 trials"
