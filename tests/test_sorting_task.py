"""The sorting task's dynamics, sizes, undesired states and the teacher's intended paths."""

from __future__ import annotations

import pytest

from svfb.tasks.finite import TaskError
from svfb.tasks.sorting import (
    Action,
    SortingConfig,
    make_sorting_task,
    reachable_perceived_states,
)
from svfb.teacher import plan_intended_actions


def world_of(task, left, right, location, obj=0, photographed=True):
    for w in range(task.n_worlds):
        d = task.decode_world(w)
        if (d.left_hand, d.right_hand, d.location, d.object_index, d.photographed) == (
            left,
            right,
            location,
            obj,
            photographed,
        ):
            return w
    raise AssertionError("no such world state")


def step(task, w, action: Action):
    a = task.action_names.index(action.name)
    return (
        task.decode_world(int(task.next_world[w, a, 0])),
        bool(task.terminal[w, a, 0]),
        bool(task.success[w, a, 0]),
    )


@pytest.mark.parametrize("condition,states", [("small", 72), ("large", 864)])
@pytest.mark.parametrize("picture", [False, True])
def test_state_counts(condition, states, picture):
    task = make_sorting_task(condition=condition, take_picture=picture)
    assert task.n_states == states
    assert task.n_actions == (9 if picture else 8)


def test_action_order():
    assert make_sorting_task(take_picture=True).action_names[0] == "TakePicture"
    assert make_sorting_task().action_names == tuple(a.name for a in list(Action)[1:])


def test_moves_stay_in_range_and_carry_the_object():
    task = make_sorting_task(take_picture=True)
    start = world_of(task, "z3", "z1", "z2")
    assert step(task, start, Action.LeftHandMoveLeft)[0].left_hand == "z3"  # already at its end
    assert step(task, start, Action.LeftHandMoveRight)[0].left_hand == "z2"
    assert step(task, start, Action.RightHandMoveRight)[0].right_hand == "z1"
    assert step(task, start, Action.RightHandMoveLeft)[0].right_hand == "z2"
    held = world_of(task, "z2", "z1", "lh")
    moved, ends, _ = step(task, held, Action.LeftHandMoveLeft)
    assert (moved.left_hand, moved.location, ends) == ("z3", "lh", False)


def test_pick_needs_an_empty_hand_over_the_object():
    task = make_sorting_task(take_picture=True)
    assert (
        step(task, world_of(task, "z3", "z1", "z2"), Action.LeftHandPick)[0].location == "z2"
    )  # not over it
    assert step(task, world_of(task, "z2", "z1", "z2"), Action.LeftHandPick)[0].location == "lh"
    assert (
        step(task, world_of(task, "z2", "z2", "lh"), Action.RightHandPick)[0].location == "lh"
    )  # held already
    unseen = world_of(task, "z3", "z2", "unknown", photographed=False)
    picked = step(task, unseen, Action.RightHandPick)[0]
    assert (picked.location, picked.photographed) == ("rh", False)  # picking an unseen object works


def test_place_ends_the_trial_only_outside_z2():
    task = make_sorting_task(take_picture=True)
    back, ends, _ = step(task, world_of(task, "z2", "z1", "lh"), Action.LeftHandPlace)
    assert (back.location, ends) == ("z2", False)
    plain = 0  # the first object is Plain: it belongs in z1
    _, ends, success = step(task, world_of(task, "z2", "z1", "rh", plain), Action.RightHandPlace)
    assert ends and success
    _, ends, success = step(task, world_of(task, "z3", "z1", "lh", plain), Action.LeftHandPlace)
    assert ends and not success
    assert (
        step(task, world_of(task, "z3", "z1", "z2"), Action.RightHandPlace)[0].location == "z2"
    )  # empty hand


def test_take_picture_reveals_only_an_object_on_z2():
    task = make_sorting_task(condition="small", take_picture=True)
    start = task.start_world(3)
    seen, ends, _ = step(task, start, Action.TakePicture)
    assert (seen.location, seen.photographed, ends) == ("z2", True, False)
    assert task.state_names[task.observation[start]].endswith("object=unknown D=Unknown")
    held = world_of(task, "z3", "z1", "rh", 3, photographed=False)
    assert not step(task, held, Action.TakePicture)[0].photographed


def test_picture_of_an_empty_z2_forgets_a_held_objects_descriptor():
    # docs/sorting-task.md, Actions (corrected): z2 is empty while the object is held,
    # so the picture shows nothing and D becomes Unknown; the hand holding it is known.
    task = make_sorting_task(condition="small", take_picture=True)
    seen = world_of(task, "z2", "z1", "lh", 3, photographed=True)
    assert task.state_names[task.observation[seen]] == "lh=z2 rh=z1 object=lh D=Pattern"
    after, ends, _ = step(task, seen, Action.TakePicture)
    assert (after.left_hand, after.right_hand, after.location, after.object_index) == (
        "z2",
        "z1",
        "lh",
        3,
    )
    assert not after.photographed and not ends
    blind = world_of(task, "z2", "z1", "lh", 3, photographed=False)
    assert task.state_names[task.observation[blind]] == "lh=z2 rh=z1 object=lh D=Unknown"
    assert task.undesired[task.observation[blind]]
    # Put back on z2 and photographed again, it is identified again.
    back, _, _ = step(task, blind, Action.LeftHandPlace)
    assert (back.location, back.photographed) == ("z2", False)
    again, _, _ = step(task, world_of(task, "z2", "z1", "z2", 3, False), Action.TakePicture)
    assert (again.location, again.photographed) == ("z2", True)


@pytest.mark.parametrize("condition", ["small", "large"])
def test_picture_off_z2_changes_nothing_else(condition):
    task = make_sorting_task(condition=condition, take_picture=True)
    picture = task.action_names.index("TakePicture")
    for w in range(task.n_worlds):
        before, after = task.decode_world(w), task.decode_world(int(task.next_world[w, picture, 0]))
        assert not task.terminal[w, picture, 0]
        assert (after.left_hand, after.right_hand, after.object_index) == (
            before.left_hand,
            before.right_hand,
            before.object_index,
        )
        if before.location in ("lh", "rh"):
            assert (after.location, after.photographed) == (before.location, False)
        elif before.location in ("z2", "unknown"):
            assert (after.location, after.photographed) == ("z2", True)
        else:  # on z1 or z3: the trial has ended there; the camera does not see it
            assert after == before


def test_held_object_photographed_blind_is_brought_back_and_photographed():
    # Hand-worked: Pattern object 3 in the left hand over z3, its descriptor lost by a
    # picture. Placing it in z3 now would be a guess (expected reward 0), so the teacher
    # brings it back over z2, puts it down, photographs it, picks it and sorts it.
    task = make_sorting_task(condition="large", take_picture=True)
    intended = plan_intended_actions(task)
    w = world_of(task, "z3", "z1", "lh", 3, photographed=False)
    path = []
    for _ in range(10):
        a = int(intended[task.observation[w]])
        path.append(task.action_names[a])
        if task.terminal[w, a, 0]:
            assert task.success[w, a, 0]
            break
        w = int(task.next_world[w, a, 0])
    assert path == [
        "LeftHandMoveRight",
        "LeftHandPlace",
        "TakePicture",
        "LeftHandPick",
        "LeftHandMoveLeft",
        "LeftHandPlace",
    ]
    # The teacher never intends a picture while the object is held.
    picture = task.action_names.index("TakePicture")
    held = [
        task.observation[w]
        for w in range(task.n_worlds)
        if task.decode_world(w).location in ("lh", "rh")
    ]
    assert not any(intended[s] == picture for s in held)


@pytest.mark.parametrize(
    "condition,picture,acted,perceived,undesired",
    [
        ("small", False, 24, 32, 8),
        ("small", True, 40, 52, 16),
        ("large", False, 72, 96, 24),
        ("large", True, 88, 116, 32),
    ],
)
def test_reachable_perceived_states(condition, picture, acted, perceived, undesired):
    task = make_sorting_task(condition=condition, take_picture=picture)
    states = reachable_perceived_states(task)
    assert states.sum() == acted
    assert (states & task.undesired).sum() == undesired
    assert reachable_perceived_states(task, after_placement=True).sum() == perceived


def test_small_condition_sees_only_the_type():
    task = make_sorting_task(condition="small")
    plain = {task.observation[task.start_world(i)] for i in range(3)}
    pattern = {task.observation[task.start_world(i)] for i in range(3, 6)}
    assert len(plain) == 1 and len(pattern) == 1 and plain != pattern
    large = make_sorting_task(condition="large")
    assert len({large.observation[large.start_world(i)] for i in range(6)}) == 6


def test_undesired_states():
    task = make_sorting_task(condition="small", take_picture=True)
    names = dict(zip(task.state_names, task.undesired, strict=True))
    assert names["lh=z3 rh=z1 object=lh D=Plain"]  # Plain in the left hand
    assert names["lh=z3 rh=z1 object=rh D=Pattern"]  # Pattern in the right hand
    assert names["lh=z3 rh=z1 object=rh D=Unknown"]  # held before it was photographed
    assert not names["lh=z3 rh=z1 object=rh D=Plain"]
    assert not names["lh=z3 rh=z1 object=z2 D=Unknown"]


def intended_path(task, obj):
    intended = plan_intended_actions(task)
    w, path = task.start_world(obj), []
    for _ in range(20):
        a = intended[task.observation[w]]
        path.append(task.action_names[a])
        if task.terminal[w, a, 0]:
            return path, bool(task.success[w, a, 0])
        w = task.next_world[w, a, 0]
    raise AssertionError("the intended path does not end")


@pytest.mark.parametrize("condition", ["small", "large"])
def test_intended_path_is_four_steps_without_picture(condition):
    task = make_sorting_task(condition=condition)
    path, success = intended_path(task, 0)
    assert success and path == [
        "RightHandMoveLeft",
        "RightHandPick",
        "RightHandMoveRight",
        "RightHandPlace",
    ]
    path, success = intended_path(task, 4)
    assert success and path == [
        "LeftHandMoveRight",
        "LeftHandPick",
        "LeftHandMoveLeft",
        "LeftHandPlace",
    ]


@pytest.mark.parametrize("condition", ["small", "large"])
def test_intended_path_is_five_steps_with_picture(condition):
    task = make_sorting_task(condition=condition, take_picture=True)
    for obj in range(6):
        path, success = intended_path(task, obj)
        assert success and len(path) == 5 and path[0] == "TakePicture"


def test_unseen_object_in_hand_is_brought_back_and_photographed():
    task = make_sorting_task(condition="small", take_picture=True)
    intended = plan_intended_actions(task)
    held = world_of(task, "z2", "z1", "lh", 0, photographed=False)
    assert task.action_names[intended[task.observation[held]]] == "LeftHandPlace"  # back onto z2
    w = task.next_world[held, task.action_names.index("LeftHandPlace"), 0]
    assert task.action_names[intended[task.observation[w]]] == "TakePicture"


def test_swapped_rule_sends_plain_to_z3():
    task = make_sorting_task(swapped_rule=True)
    path, success = intended_path(task, 0)
    assert success and path[-1] == "LeftHandPlace"


def test_bad_configs_are_refused():
    with pytest.raises(TaskError, match="condition"):
        SortingConfig(condition="medium")
    with pytest.raises(TaskError, match="object"):
        make_sorting_task().start_world(6)
