"""FB: learning from evaluative feedback alone (the paper's baseline, after Suay & Chernova).

A tabular Q-function with γ = 0, so ``Q[s,a] += α (r - Q[s,a])`` with the feedback as
``r``, and greedy choice: exploration is left to the teacher's rewards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from svfb.learners.base import LearnerConfig, LearnerParams, LearnerState, argmax_random_ties

KIND = 1


@dataclass(frozen=True)
class FeedbackConfig(LearnerConfig):
    """FB with the paper's settings."""

    kind: ClassVar[int] = KIND
    name: ClassVar[str] = "fb"
    uses_feedback: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""


@njit(cache=True, nogil=True)
def choose(params: LearnerParams, state: LearnerState, s: int, stream) -> int:
    return argmax_random_ties(state.task_values[s], stream)


@njit(cache=True, nogil=True)
def learn(params: LearnerParams, state: LearnerState, s: int, a: int, r: float, has_reward: bool) -> None:
    if has_reward:
        state.task_values[s, a] += params.alpha * (r - state.task_values[s, a])
