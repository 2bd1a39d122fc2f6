"""What every learner shares: its settings, its tables, and greedy choice with random ties.

All learners keep their state in one :class:`LearnerState` so that a single compiled
engine can drive any of them, and so can the interactive session, one step at a time.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar, NamedTuple

import numpy as np
from numba import njit

from svfb.compiled import step_function
from svfb.seeding import below, uniform


class LearnerState(NamedTuple):
    """The tables one run of a learner keeps. Each learner uses the ones it needs.

    task_values: ``[S, A]`` the Task Model, ``Q^S`` (or a peer's per-state table).
    teaching_values: ``[G, A]`` the Teaching Model, ``Q^G``.
    signal_counts: ``[S, G]`` the Contingency Model's counts of signal ``g`` in state ``s``.
    recalled_signal: ``[S]`` the Contingency Model's most likely signal per state, -1 if none.
    auxiliary: ``[S, A]`` a second per-state table for peers that need one.
    signal_meaning: ``[G]`` the action each signal means, for learners that are told; else -1.
    scalars: ``[4]`` per-run scalars; ``[0]`` is the current exploration rate.
    """

    task_values: np.ndarray
    teaching_values: np.ndarray
    signal_counts: np.ndarray
    recalled_signal: np.ndarray
    auxiliary: np.ndarray
    signal_meaning: np.ndarray
    scalars: np.ndarray


EPSILON = 0  # index into LearnerState.scalars


@njit(cache=True, nogil=True)
def new_learner_state(
    n_states: int, n_actions: int, n_signals: int, initial_value: float, epsilon: float
) -> LearnerState:
    """Fresh tables: every value at ``initial_value``, no signal counted, exploration at ``epsilon``."""
    # np.empty and a fill rather than np.full: the same tables, about 10% cheaper to
    # compile (this is compiled on the first simulation of every fresh install).
    n_signals = max(n_signals, 1)
    task_values = np.empty((n_states, n_actions))
    task_values[:] = initial_value
    teaching_values = np.empty((n_signals, n_actions))
    teaching_values[:] = initial_value
    recalled = np.empty(n_states, np.int32)
    recalled[:] = -1
    meaning = np.empty(n_signals, np.int32)
    meaning[:] = -1
    scalars = np.zeros(4)
    scalars[EPSILON] = epsilon
    return LearnerState(
        task_values,
        teaching_values,
        np.zeros((n_states, n_signals), np.int32),
        recalled,
        np.zeros((n_states, n_actions)),
        meaning,
        scalars,
    )


@step_function
def argmax_random_ties(values: np.ndarray, stream: np.ndarray) -> int:
    """Index of the largest value; ties are broken uniformly at random (one draw, only on ties)."""
    best = values[0]
    count = 1
    choice = 0
    for i in range(1, values.shape[0]):
        v = values[i]
        if v > best:
            best = v
            count = 1
            choice = i
        elif v == best:
            count += 1
    if count > 1:
        k = below(stream, count)
        for i in range(values.shape[0]):
            if values[i] == best:
                if k == 0:
                    choice = i
                k -= 1
    return choice


@step_function
def epsilon_greedy(
    values: np.ndarray, state: LearnerState, decay: float, stream: np.ndarray
) -> int:
    """ε-greedy choice, then ε is lowered by ``decay`` (never below 0)."""
    scalars = state.scalars
    epsilon = scalars[EPSILON]
    if epsilon > 0.0 and uniform(stream) < epsilon:
        action = below(stream, values.shape[0])
    else:
        action = argmax_random_ties(values, stream)
    scalars[EPSILON] = max(0.0, epsilon - decay)
    return action


@step_function
def max_value(values: np.ndarray) -> float:
    best = values[0]
    for i in range(1, values.shape[0]):
        if values[i] > best:
            best = values[i]
    return best


@dataclass(frozen=True)
class LearnerConfig:
    """Settings every learner has. Subclasses set the class attributes below."""

    name: ClassVar[str]
    uses_feedback: ClassVar[bool] = False
    """The teacher gives evaluative feedback (the learner's reward is the feedback)."""
    uses_guidance: ClassVar[bool] = False
    """The teacher gives guidance signals."""
    told_signal_meanings: ClassVar[bool] = False
    """The learner is told which action each signal means (preprogrammed guidance)."""

    initial_value: ClassVar[float]
    """Every learner has a field of this name: the value its tables start at."""
    params_type: ClassVar[type]
    """The learner's NamedTuple of settings; its type selects the learner's compiled code."""

    @classmethod
    def teachable_by_person(cls) -> bool:
        """A person can teach it in the console: it learns from feedback and is never told
        what a signal means (a person's gestures mean nothing the software knows)."""
        return cls.uses_feedback and not cls.told_signal_meanings

    def params(self) -> tuple:
        """The settings as ``params_type``, the form the compiled functions take."""
        return self.params_type(**{f.name: float(getattr(self, f.name)) for f in fields(self)})

    @property
    def initial_epsilon(self) -> float:
        return float(getattr(self, "epsilon", 0.0))

    def validate(self) -> None:
        """Raise ValueError naming the first setting out of range."""
        for f in fields(self):
            value = getattr(self, f.name)
            if not np.isfinite(float(value)):
                raise ValueError(f"{self.name}: {f.name} must be a finite number, got {value}")
        checks = {
            "alpha": lambda v: 0.0 < v <= 1.0,
            "gamma": lambda v: 0.0 <= v <= 1.0,
            "epsilon": lambda v: 0.0 <= v <= 1.0,
            "epsilon_decay": lambda v: v >= 0.0,
            "temperature": lambda v: v > 0.0,
            "consistency": lambda v: 0.0 <= v <= 1.0,
        }
        for f in fields(self):
            check = checks.get(f.name)
            if check is not None and not check(float(getattr(self, f.name))):
                raise ValueError(f"{self.name}: {f.name}={getattr(self, f.name)} is out of range")
