"""The teach layer asks the task and the learners, never their names or their strings."""

from __future__ import annotations

import pytest

from svfb.errors import ConfigError
from svfb.learners import LEARNERS, make_learner
from svfb.tasks.sorting import make_sorting_task
from svfb.teach.live import LiveSession
from svfb.teach.replay import replay
from svfb.teach.settings import MAX_GESTURES, SessionSettings, teachable_learners


@pytest.mark.parametrize("condition", ["small", "large"])
def test_the_sorting_task_describes_every_state_it_names(condition):
    task = make_sorting_task(condition=condition, take_picture=True)
    for s, name in enumerate(task.state_names):
        d = task.describe_state(s)
        parts = dict(item.split("=", 1) for item in name.split(" "))
        assert (d.index, d.left_hand, d.right_hand, d.location) == (
            s,
            parts["lh"],
            parts["rh"],
            parts["object"],
        )
        described = [d.type] + ([d.colour, d.size] if condition == "large" else [])
        assert "/".join(described) == parts["D"]
        if condition == "small":
            assert d.colour is None and d.size is None


def test_who_can_be_taught_is_the_learners_metadata():
    expected = tuple(n for n in LEARNERS if make_learner(n).teachable_by_person())
    assert teachable_learners() == expected and {"svfb", "fb"} <= set(expected)
    for name in LEARNERS:
        settings = SessionSettings(learner=name)
        if name in expected:
            settings.validate()
        else:
            with pytest.raises(ConfigError, match="a person can teach"):
                settings.validate()
    with pytest.raises(ConfigError, match=f"between 1 and {MAX_GESTURES}"):
        SessionSettings(gestures=MAX_GESTURES + 1).validate()


@pytest.mark.parametrize("learner", [n for n in teachable_learners() if n not in ("svfb", "fb")])
def test_other_teachable_learners_are_taught_and_replayed(store, learner):
    live = LiveSession.start(store, SessionSettings(learner=learner, seed=9, condition="small"))
    for i in range(30):
        if live.phase.value == "object":
            live.place_object(i % 6)
        elif live.phase.value == "guidance":
            live.act(None)
        else:
            live.give_feedback(1 if i % 3 else -1)
    view = live.view()
    assert view["perceived"]["index"] >= 0 and view["learner"] == learner
    rebuilt = replay(store.events(live.session))
    assert [s.reward for s in rebuilt.steps] == [s.reward for s in live.steps]
