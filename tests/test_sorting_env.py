"""The sorting task as the Gymnasium environment svfb/Sorting-v0."""

import pickle

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

import svfb  # noqa: F401  (registers svfb/Sorting-v0)
from svfb.tasks.sorting import Action

VARIANTS = [
    {"condition": "small", "take_picture": False},
    {"condition": "small", "take_picture": True},
    {"condition": "large", "take_picture": False},
    {"condition": "large", "take_picture": True},
]


@pytest.mark.parametrize("kwargs", VARIANTS)
def test_passes_gymnasiums_checker(kwargs):
    env = gymnasium.make("svfb/Sorting-v0", **kwargs)
    check_env(env.unwrapped)
    check_env(gymnasium.make("svfb/Sorting-v0", render_mode="ansi", **kwargs).unwrapped)
    expected_states = 72 if kwargs["condition"] == "small" else 864
    assert env.observation_space.n == expected_states
    assert env.action_space.n == 9 if kwargs["take_picture"] else 8


def _rollout(env, seed, n_steps=60):
    observation, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [int(observation)]
    for _ in range(n_steps):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append((int(observation), reward, terminated, truncated, info["world"]))
        if terminated or truncated:
            observation, _ = env.reset()
            trace.append(int(observation))
    return trace


def test_same_seed_same_rollout():
    env = gymnasium.make("svfb/Sorting-v0", condition="large", take_picture=True)
    assert _rollout(env, seed=7) == _rollout(env, seed=7)
    objects = {env.reset(seed=s)[1]["object"] for s in range(40)}
    assert objects == set(range(6)), "the object is drawn from np_random"


def test_placing_a_plain_object_in_z1_succeeds():
    env = gymnasium.make("svfb/Sorting-v0", condition="small").unwrapped
    objects = env.task.config.objects
    plain = next(i for i, o in enumerate(objects) if o.type == "Plain")
    env.reset(seed=0, options={"object": plain})
    # Actions are the enum minus TakePicture; the right hand moves to z2, picks, moves back, places.
    for action in (Action.RightHandMoveLeft, Action.RightHandPick, Action.RightHandMoveRight):
        _, reward, terminated, _, _ = env.step(int(action) - 1)
        assert (reward, terminated) == (0.0, False)
    _, reward, terminated, truncated, info = env.step(int(Action.RightHandPlace) - 1)
    assert (reward, terminated, truncated, info["success"]) == (1.0, True, False, True)


def test_picture_after_the_pick_leaves_the_descriptor_unknown():
    env = gymnasium.make("svfb/Sorting-v0", condition="small", take_picture=True).unwrapped
    names = env.task.state_names
    env.reset(seed=0, options={"object": 0})  # Plain
    trace = [
        names[env.step(int(a))[0]]
        for a in (
            Action.TakePicture,
            Action.RightHandMoveLeft,
            Action.RightHandPick,
            Action.TakePicture,
        )
    ]
    assert trace == [
        "lh=z3 rh=z1 object=z2 D=Plain",
        "lh=z3 rh=z2 object=z2 D=Plain",
        "lh=z3 rh=z2 object=rh D=Plain",
        "lh=z3 rh=z2 object=rh D=Unknown",
    ]


def test_truncates_at_the_time_limit():
    env = gymnasium.make("svfb/Sorting-v0", time_limit=5).unwrapped
    env.reset(seed=0)
    flags = [env.step(0)[2:4] for _ in range(5)]  # LeftHandMoveLeft: never places
    assert flags == [(False, False)] * 4 + [(False, True)]


def test_pickles_and_keeps_its_state():
    env = gymnasium.make("svfb/Sorting-v0", condition="small", take_picture=True).unwrapped
    env.reset(seed=3)
    env.step(0)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.step(3)[0] == env.step(3)[0]


def test_ansi_render_draws_the_table():
    env = gymnasium.make("svfb/Sorting-v0", take_picture=True, render_mode="ansi")
    env.reset(seed=0, options={"object": 0})
    picture = env.render()
    assert picture.splitlines() == ["z3 [L ]", "z2 [  ] unseen object", "z1 [R ]"]
    env.step(int(Action.TakePicture))
    assert "z2 [  ] Large Red Plain" in env.render()


def test_bad_options_are_refused():
    env = gymnasium.make("svfb/Sorting-v0").unwrapped
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"object": 6})
    with pytest.raises(ValueError, match="render_mode"), pytest.warns(UserWarning):
        gymnasium.make("svfb/Sorting-v0", render_mode="human")
