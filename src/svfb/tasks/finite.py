"""The finite task every teacher and learner is written against.

A task is a finite world model seen through a deterministic observation. The robot
learns over *perceived states*; the world may hold more than it perceives (in the
sorting task, the identity of an object it has not photographed yet).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from svfb.errors import TaskError


@dataclass(frozen=True, eq=False, repr=False)
class FiniteTask:
    """A finite, episodic task.

    Every transition of world state ``w`` under action ``a`` has ``K`` outcomes
    (``K = 1`` for deterministic tasks); unused outcomes carry probability 0.

    Attributes:
        name: short identifier, e.g. ``"sorting-large"``.
        state_names: a readable name for every perceived state.
        action_names: a readable name for every action.
        next_world: int32 ``[W, A, K]``, the world state each outcome leads to.
        probability: float64 ``[W, A, K]``, each outcome's probability; rows sum to 1.
        reward: float64 ``[W, A, K]``, the goal-based reward of each outcome.
        terminal: bool ``[W, A, K]``, whether the outcome ends the trial.
        success: bool ``[W, A, K]``, whether the outcome is a correct completion.
        observation: int32 ``[W]``, the perceived state of each world state.
        start_probability: float64 ``[W]``, the distribution of trial starts.
        undesired: bool ``[S]``, perceived states a teacher would rather avoid.
        time_limit: steps after which a trial is cut short (truncated).
        world_names: a readable name for every world state (defaults to the
            perceived state's name when the world is fully observed).
        render_hook: how the teaching console draws a world state, ``hook(world)``: an
            SVG string, or a mapping with ``"state"`` and ``"actions"`` names
            (:mod:`svfb.tasks.views`); None for the task's default view.
    """

    name: str
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    next_world: np.ndarray
    probability: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    success: np.ndarray
    observation: np.ndarray
    start_probability: np.ndarray
    undesired: np.ndarray
    time_limit: int = 100
    world_names: tuple[str, ...] = field(default=())
    render_hook: Callable[[int], Any] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "next_world", np.ascontiguousarray(self.next_world, np.int32))
        for name in ("probability", "reward"):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name), np.float64))
        for name in ("terminal", "success"):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name), np.bool_))
        object.__setattr__(self, "observation", np.ascontiguousarray(self.observation, np.int32))
        object.__setattr__(
            self, "start_probability", np.ascontiguousarray(self.start_probability, np.float64)
        )
        object.__setattr__(self, "undesired", np.ascontiguousarray(self.undesired, np.bool_))
        if not self.world_names:
            object.__setattr__(
                self, "world_names", tuple(self.state_names[s] for s in self.observation)
            )
        self.validate()

    def __repr__(self) -> str:
        # Short: a task's tables run to thousands of numbers, which a repr would dump.
        return (
            f"{type(self).__name__}(name={self.name!r}, states={self.n_states},"
            f" actions={self.n_actions}, worlds={self.n_worlds}, time_limit={self.time_limit})"
        )

    @property
    def n_states(self) -> int:
        """Number of perceived states (the size of the learners' tables)."""
        return len(self.state_names)

    @property
    def n_actions(self) -> int:
        return len(self.action_names)

    @property
    def n_worlds(self) -> int:
        return int(self.next_world.shape[0])

    @property
    def cumulative_probability(self) -> np.ndarray:
        """``[W, A, K]`` running sums of ``probability``, for sampling with one uniform draw."""
        cumulative = np.cumsum(self.probability, axis=2)
        cumulative[:, :, -1] = 1.0  # guards a draw of 1 - 1e-17 against rounding
        return cumulative

    def validate(self) -> None:
        """Raise :class:`TaskError` naming the first inconsistency found."""
        w, a = len(self.observation), self.n_actions
        if self.n_states == 0 or a == 0 or w == 0:
            raise TaskError(f"task {self.name!r} has no states or no actions")
        if self.next_world.ndim != 3 or self.next_world.shape[:2] != (w, a):
            raise TaskError(
                f"task {self.name!r}: next_world must have shape [worlds={w}, actions={a}, K],"
                f" got {self.next_world.shape}"
            )
        shape = self.next_world.shape
        for name in ("probability", "reward", "terminal", "success"):
            if getattr(self, name).shape != shape:
                raise TaskError(f"task {self.name!r}: {name} must have shape {shape}")
        if self.next_world.min() < 0 or self.next_world.max() >= w:
            raise TaskError(f"task {self.name!r}: next_world holds a world state out of range")
        if self.observation.min() < 0 or self.observation.max() >= self.n_states:
            raise TaskError(f"task {self.name!r}: observation holds a state out of range")
        if np.any(self.probability < 0) or not np.allclose(self.probability.sum(axis=2), 1.0):
            raise TaskError(f"task {self.name!r}: outcome probabilities must be >= 0 and sum to 1")
        if self.start_probability.shape != (w,) or not np.isclose(self.start_probability.sum(), 1):
            raise TaskError(
                f"task {self.name!r}: start_probability must be a distribution over worlds"
            )
        if self.undesired.shape != (self.n_states,):
            raise TaskError(f"task {self.name!r}: undesired must have one flag per perceived state")
        if np.any(self.success & ~self.terminal):
            raise TaskError(f"task {self.name!r}: a successful outcome must end the trial")
        if self.time_limit < 1:
            raise TaskError(f"task {self.name!r}: time_limit must be at least 1")
        if len(self.world_names) != w:
            raise TaskError(f"task {self.name!r}: world_names must name every world state")

    def reachable_worlds(self) -> np.ndarray:
        """The world states a trial can be in or end in (int, sorted): its starts, and every
        world an outcome of positive probability leads to from a world the trial goes on in."""
        possible = self.probability > 0
        acted_in = self.start_probability > 0  # worlds a trial goes on in
        seen = acted_in.copy()
        frontier = np.flatnonzero(acted_in)
        while frontier.size:
            shown = possible[frontier]
            seen[self.next_world[frontier][shown]] = True
            going_on = np.unique(self.next_world[frontier][shown & ~self.terminal[frontier]])
            frontier = going_on[~acted_in[going_on]]
            acted_in[frontier] = True
        return np.flatnonzero(seen)

    def worlds_that_can_succeed(self) -> np.ndarray:
        """bool ``[W]``: from which world states some sequence of actions can end a trial in
        success (an outcome of positive probability at every step, the time limit aside)."""
        possible = self.probability > 0
        can = np.any(possible & self.success, axis=(1, 2))
        moves = possible & ~self.terminal
        # Walk backwards from the worlds known to succeed: their predecessors can too.
        sources, _, _ = np.nonzero(moves)
        targets = self.next_world[moves]
        order = np.argsort(targets, kind="stable")
        sources, targets = sources[order], targets[order]
        bounds = np.searchsorted(targets, np.arange(self.n_worlds + 1))
        frontier = np.flatnonzero(can)
        while frontier.size:
            before = np.concatenate([sources[bounds[w] : bounds[w + 1]] for w in frontier])
            before = np.unique(before)
            frontier = before[~can[before]]
            can[frontier] = True
        return can

    def check_goal_reachable(self) -> None:
        """Refuse a task in which some start cannot reach a goal: the teacher would have
        nothing to teach from it, and a run could never learn it.

        Raises:
            TaskError: naming the first such start.
        """
        if not self.success.any():
            raise TaskError(f"task {self.name!r}: no outcome reaches a goal (is any state a goal?)")
        can = self.worlds_that_can_succeed()
        for world in np.flatnonzero(self.start_probability > 0):
            if not can[world]:
                raise TaskError(
                    f"task {self.name!r}: no goal can be reached from the start"
                    f" {self.world_names[world]!r}"
                )

    def starts_from_uniforms(self, uniforms: np.ndarray) -> np.ndarray:
        """Trial start world states (int32, same shape) from uniform draws in [0, 1)."""
        cumulative = np.cumsum(self.start_probability)
        starts = np.searchsorted(cumulative, uniforms, side="right")
        # Rounding can leave the last cumulative value a hair below 1; never pick a
        # world state of probability 0 because of it.
        last = int(np.flatnonzero(self.start_probability > 0)[-1])
        return np.minimum(starts, last).astype(np.int32)

    def describe(self) -> str:
        return (
            f"{self.name}: {self.n_states} perceived states, {self.n_actions} actions,"
            f" {self.n_worlds} world states, trials of at most {self.time_limit} steps"
        )
