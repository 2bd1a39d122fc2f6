"""Q-learning (Watkins) on the goal-based reward, with decaying ε-greedy exploration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from svfb.learners.base import LearnerConfig, LearnerParams, LearnerState, epsilon_greedy, max_value

KIND = 2


@dataclass(frozen=True)
class QLearningConfig(LearnerConfig):
    """Q-learning with the paper's settings."""

    kind: ClassVar[int] = KIND
    name: ClassVar[str] = "q-learning"

    alpha: float = 0.3
    """Learning rate."""
    gamma: float = 0.75
    """Discount factor."""
    epsilon: float = 0.1
    """Initial exploration rate."""
    epsilon_decay: float = 0.001
    """Subtracted from ε after every step, down to 0."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""


@njit(cache=True, nogil=True)
def choose(params: LearnerParams, state: LearnerState, s: int, stream) -> int:
    return epsilon_greedy(state.task_values[s], state, params.epsilon_decay, stream)


@njit(cache=True, nogil=True)
def learn(params: LearnerParams, state: LearnerState, s: int, a: int, r: float, s_next: int, terminal: bool) -> None:
    future = 0.0 if terminal else max_value(state.task_values[s_next])
    state.task_values[s, a] += params.alpha * (r + params.gamma * future - state.task_values[s, a])
