"""Gymnasium on both sides: finite tasks built from a Gymnasium environment's model, and
the sorting task as a Gymnasium environment (registered as ``svfb/Sorting-v0``).

A toy-text environment publishes its transition model as ``env.unwrapped.P``:
``P[state][action]`` is a list of ``(probability, next_state, reward, terminated)``.
:func:`finite_task_from_gymnasium` copies that model, outcome for outcome, into a
:class:`FiniteTask`.
"""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from svfb.tasks.finite import FiniteTask, TaskError
from svfb.tasks.sorting import SortingTask, make_sorting_task
from svfb.world import Outcome, task_tables, world_step

DEFAULT_TIME_LIMIT = 200
"""Steps per trial for an environment registered without ``max_episode_steps`` (CliffWalking)."""

# Options that change an environment's dynamics outside ``P``: a task built from ``P``
# would silently be another task, so they are refused.
_DYNAMICS_OUTSIDE_MODEL = {
    "fickle_passenger": "Taxi's fickle passenger changes destination outside P"
}


def finite_task_from_gymnasium(
    env_id: str, time_limit: int | None = None, **env_kwargs: Any
) -> FiniteTask:
    """The finite task of a Gymnasium environment that publishes its model as ``unwrapped.P``.

    Every outcome of ``P[s][a]`` becomes one outcome ``k`` of the task, in ``P``'s order
    (``K`` is the largest number of outcomes; shorter lists are padded with probability-0
    outcomes that stay in place). Observations are the environment's states (the robot
    perceives them exactly). Trials start from ``unwrapped.initial_state_distrib``.

    An outcome is a *success* when it ends the episode with the largest reward any
    episode-ending outcome of a reachable state gives: reaching the goal in FrozenLake
    (+1, against 0 for a hole), the drop-off in Taxi (+20) and the goal in CliffWalking
    (-1 is its only episode-ending reward; the cliff sends the agent back to the start
    without ending the episode). No state is marked undesired.

    Args:
        env_id: a registered id, e.g. ``"Taxi-v4"``, ``"FrozenLake-v1"``.
        time_limit: steps per trial; default the environment's ``max_episode_steps``,
            or :data:`DEFAULT_TIME_LIMIT` if it has none.
        env_kwargs: passed to ``gymnasium.make``, e.g. ``is_slippery=False``.

    Raises:
        TaskError: the id is unknown, the environment cannot be made with these
            arguments, its spaces are not discrete, or it has no ``P``.
    """
    for name, why in _DYNAMICS_OUTSIDE_MODEL.items():
        if env_kwargs.get(name):
            raise TaskError(f"{env_id}: {name}=True is not supported ({why})")
    env = _make(env_id, env_kwargs)
    try:
        unwrapped = env.unwrapped
        if not isinstance(env.observation_space, spaces.Discrete):
            raise TaskError(
                f"{env_id}: its observation space {env.observation_space} is not finite (Discrete);"
                " only tabular environments can be taught"
            )
        if not isinstance(env.action_space, spaces.Discrete):
            raise TaskError(f"{env_id}: its action space {env.action_space} is not Discrete")
        model = getattr(unwrapped, "P", None)
        if not isinstance(model, dict) or not model:
            raise TaskError(
                f"{env_id}: the environment publishes no transition model (unwrapped.P)"
            )
        n_states, n_actions = int(env.observation_space.n), int(env.action_space.n)
        start = _start_distribution(env_id, unwrapped, n_states)
        limit = (
            time_limit or (env.spec.max_episode_steps if env.spec else None) or DEFAULT_TIME_LIMIT
        )
        action_names = _action_names(unwrapped, n_actions)
    finally:
        env.close()

    n_outcomes = max(len(model[s][a]) for s in model for a in model[s])
    next_world = np.tile(
        np.arange(n_states, dtype=np.int32)[:, None, None], (1, n_actions, n_outcomes)
    )
    probability = np.zeros((n_states, n_actions, n_outcomes))
    reward = np.zeros_like(probability)
    terminal = np.zeros(probability.shape, bool)
    for s in range(n_states):
        for a in range(n_actions):
            try:
                outcomes = model[s][a]
            except (KeyError, IndexError):
                raise TaskError(f"{env_id}: P has no entry for state {s}, action {a}") from None
            for k, (p, s_next, r, done) in enumerate(outcomes):
                next_world[s, a, k] = s_next
                probability[s, a, k] = p
                reward[s, a, k] = r
                terminal[s, a, k] = done
    success = _success_outcomes(next_world, probability, reward, terminal, start)
    registered = gymnasium.spec(env_id).kwargs
    suffix = ",".join(f"{k}={v}" for k, v in sorted(env_kwargs.items()) if registered.get(k) != v)
    return FiniteTask(
        name=env_id + (f"({suffix})" if suffix else ""),
        state_names=tuple(str(s) for s in range(n_states)),
        action_names=action_names,
        next_world=next_world,
        probability=probability,
        reward=reward,
        terminal=terminal,
        success=success,
        observation=np.arange(n_states, dtype=np.int32),
        start_probability=start,
        undesired=np.zeros(n_states, bool),
        time_limit=int(limit),
    )


def _make(env_id: str, env_kwargs: dict[str, Any]) -> gymnasium.Env:
    defaults = _default_kwargs(env_id)
    for key, value in env_kwargs.items():
        # A flag given text would be truthy and silently switch the option on.
        if isinstance(defaults.get(key), bool) and not isinstance(value, bool):
            raise TaskError(f"{env_id}: {key} must be true or false, got {value!r}")
    try:
        return gymnasium.make(env_id, **env_kwargs)
    except gymnasium.error.Error as error:
        # Gymnasium's message for a typo lists close matches; keep its first line.
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise TaskError(f"unknown or unusable Gymnasium environment {env_id!r}: {detail}") from None
    except (TypeError, KeyError, ValueError) as error:
        raise TaskError(f"{env_id}: bad environment arguments {env_kwargs}: {error!r}") from None
    except ImportError as error:
        raise TaskError(f"{env_id}: needs a package that is not installed ({error})") from None


def _default_kwargs(env_id: str) -> dict[str, Any]:
    """The keyword arguments an environment takes by default: its constructor's and its spec's."""
    try:
        spec = gymnasium.spec(env_id)
        entry = spec.entry_point
        if entry is None:
            return {}
        # An entry point is a "module:Class" string or the creator itself.
        creator = (
            gymnasium.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
        )
        signature = inspect.signature(creator)
    except (gymnasium.error.Error, ImportError, AttributeError, TypeError, ValueError):
        return {}
    defaults = {
        name: p.default
        for name, p in signature.parameters.items()
        if p.default is not inspect.Parameter.empty
    }
    return {**defaults, **spec.kwargs}


def _start_distribution(env_id: str, unwrapped: Any, n_states: int) -> np.ndarray:
    start = getattr(unwrapped, "initial_state_distrib", None)
    if start is None and hasattr(unwrapped, "start_state_index"):
        start = np.eye(n_states)[int(unwrapped.start_state_index)]
    if start is None:
        raise TaskError(
            f"{env_id}: the environment publishes no start distribution (initial_state_distrib)"
        )
    start = np.asarray(start, np.float64).reshape(-1)
    if start.shape != (n_states,):
        raise TaskError(f"{env_id}: its start distribution does not cover its {n_states} states")
    return start / start.sum()


def _action_names(unwrapped: Any, n_actions: int) -> tuple[str, ...]:
    # The toy-text environments name their actions only in their docstrings.
    known = {
        "TaxiEnv": ("South", "North", "East", "West", "Pickup", "Dropoff"),
        "FrozenLakeEnv": ("Left", "Down", "Right", "Up"),
        "CliffWalkingEnv": ("Up", "Right", "Down", "Left"),
    }.get(type(unwrapped).__name__)
    if known and len(known) == n_actions:
        return known
    return tuple(f"action {a}" for a in range(n_actions))


def _success_outcomes(
    next_world: np.ndarray,
    probability: np.ndarray,
    reward: np.ndarray,
    terminal: np.ndarray,
    start: np.ndarray,
) -> np.ndarray:
    """Episode-ending outcomes, from states a trial can be in, with the largest such reward.

    Only reachable states count: the toy-text environments give their absorbing goal and
    hole states self-loops that end the episode with reward 0, which a trial never takes.
    """
    n_worlds = next_world.shape[0]
    reachable = start > 0
    frontier = reachable.copy()
    possible = (probability > 0) & ~terminal
    while frontier.any():
        reached = np.zeros(n_worlds, bool)
        reached[next_world[frontier][possible[frontier]]] = True
        frontier = reached & ~reachable
        reachable |= reached
    ending = terminal & (probability > 0) & reachable[:, None, None]
    if not ending.any():
        return np.zeros_like(terminal)
    return ending & (reward == reward[ending].max())


# --- the sorting task as a Gymnasium environment ----------------------------------------


class SortingEnv(gymnasium.Env):
    """The paper's object-sorting task: put each object in the zone its type belongs to.

    ## Description
    Three zones lie in a row on a table: ``z3`` (left), ``z2`` (middle) and ``z1``
    (right). The teacher puts one object on ``z2``. Plain objects belong in ``z1``,
    which only the right hand reaches; Pattern objects belong in ``z3``, which only the
    left hand reaches. The left hand hovers over ``z2`` or ``z3``, the right hand over
    ``z1`` or ``z2``; an episode starts with the left hand over ``z3`` and the right
    hand over ``z1``.

    ## Action Space
    ``Discrete(8)``, or ``Discrete(9)`` with ``take_picture=True`` (TakePicture first):
    TakePicture, LeftHandMoveLeft, LeftHandMoveRight, LeftHandPick, LeftHandPlace,
    RightHandMoveLeft, RightHandMoveRight, RightHandPick, RightHandPlace.
    An action that cannot be done (picking where no object lies) changes nothing.

    ## Observation Space
    ``Discrete(72)`` (``condition="small"``: the robot perceives the object's type) or
    ``Discrete(864)`` (``"large"``: type, colour and size). The observation is the index
    of the perceived state (left hand, right hand, object location, descriptor);
    ``env.unwrapped.task.state_names`` names each. With ``take_picture=True`` the
    object's location and descriptor are unknown until the robot takes a picture.

    ## Starting State
    One of the six objects, drawn uniformly from ``self.np_random``, or chosen with
    ``reset(options={"object": i})``.

    ## Rewards
    +1 for placing the object in its zone, -1 for placing it in the other outer zone,
    0 otherwise.

    ## Episode End
    Terminated when the object is placed on ``z1`` or ``z3``; truncated after
    ``time_limit`` steps (100 by default).

    ## Information
    ``info["world"]`` is the world state's index, ``info["object"]`` the object's, and
    ``info["success"]`` whether the step placed the object correctly.

    ## Arguments
    ``condition``: "small" or "large"; ``take_picture``: include TakePicture;
    ``time_limit``: steps per episode; ``render_mode``: None or "ansi".
    """

    # Gymnasium declares ``metadata`` an instance attribute (its wrappers make it a property),
    # so it cannot be a ClassVar here; nothing writes to it.
    metadata: dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        condition: str = "large",
        take_picture: bool = False,
        time_limit: int = 100,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.task: SortingTask = make_sorting_task(
            condition=condition, take_picture=take_picture, time_limit=time_limit
        )
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(self.task.n_states)
        self.action_space = spaces.Discrete(self.task.n_actions)
        self._tables = task_tables([self.task])
        self._world = int(self.task.start_world(0))
        self._steps = 0
        self._last_action: int | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        super().reset(seed=seed)
        n_objects = len(self.task.config.objects)
        if options and "object" in options:
            chosen = int(options["object"])
            if not 0 <= chosen < n_objects:
                raise ValueError(f"options['object'] must be in 0..{n_objects - 1}, got {chosen}")
        else:
            chosen = int(self.np_random.integers(n_objects))
        self._world = int(self.task.start_world(chosen))
        self._steps = 0
        self._last_action = None
        return self._observation(), self._info(success=False)

    def step(self, action: int) -> tuple[np.int64, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in 0..{self.task.n_actions - 1}, got {action!r}")
        a, w = int(action), self._world
        # One uniform draw picks the outcome (the sorting task has one; the draw keeps
        # the environment right for any stochastic variant).
        moved = world_step(
            self._tables, 0, w, a, self.np_random.random(), self._steps, self.task.time_limit
        )
        self._world = int(moved.next_world)
        self._steps += 1
        self._last_action = a
        terminated = bool(moved.ends)
        truncated = int(moved.outcome) == Outcome.TRUNCATED
        return (
            self._observation(),
            float(moved.reward),
            terminated,
            truncated,
            self._info(int(moved.outcome) == Outcome.SUCCEEDED),
        )

    def render(self) -> str | None:
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; use render_mode='ansi'")
            return None
        return self._render_text()

    def _observation(self) -> np.int64:
        return np.int64(self.task.observation[self._world])

    def _info(self, success: bool) -> dict[str, Any]:
        decoded = self.task.decode_world(self._world)
        return {"world": self._world, "object": decoded.object_index, "success": success}

    def _render_text(self) -> str:
        """The table as three zones, which hand hovers where, and the object's place."""
        decoded = self.task.decode_world(self._world)
        obj = self.task.config.objects[decoded.object_index]
        shown = obj.label if decoded.photographed else "unseen object"
        # A held object is drawn under the hand that holds it.
        held_over = {"lh": decoded.left_hand, "rh": decoded.right_hand}.get(decoded.location)
        lies_on = "z2" if decoded.location == "unknown" else decoded.location
        rows = []
        for zone in ("z3", "z2", "z1"):
            hovering = "L" * (decoded.left_hand == zone) + "R" * (decoded.right_hand == zone)
            if held_over == zone:
                content = f"{shown}, held by {'L' if decoded.location == 'lh' else 'R'}"
            else:
                content = shown if lies_on == zone else ""
            rows.append(f"{zone} [{hovering:^2}] {content}".rstrip())
        if self._last_action is not None:
            rows.append(f"({self.task.action_names[self._last_action]})")
        return "\n".join(rows) + "\n"
