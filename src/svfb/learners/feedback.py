"""FB: learning from evaluative feedback alone (the paper's baseline, after Suay & Chernova).

A tabular Q-function with γ = 0, so ``Q[s,a] += α (r - Q[s,a])`` with the feedback as
``r``, and greedy choice: exploration is left to the teacher's rewards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners.base import (
    LearnerConfig,
    LearnerSpec,
    argmax_random_ties,
    check_learning_rate,
    state_builder,
    task_values_learned,
    value_table,
)


@dataclass(frozen=True)
class FeedbackConfig(LearnerConfig):
    """FB with the paper's settings."""

    name: ClassVar[str] = "fb"
    uses_feedback: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""

    def check(self) -> None:
        check_learning_rate(self)


class FeedbackState(NamedTuple):
    """task_values: ``[S, A]`` the Q-function learned from feedback."""

    task_values: np.ndarray


@state_builder
def new_state(params, n_states, n_actions, n_signals, meanings):
    return FeedbackState(value_table(n_states, n_actions, params.initial_value))


@step_function
def perceive(params, state, s, guidance):
    return -1


@step_function
def choose(params, state, s, stream):
    return argmax_random_ties(state.task_values[s], stream)


@step_function
def learn(params, state, s, g, a, r, has_reward, s_next, terminal):
    task = state.task_values
    if has_reward:
        task[s, a] += params.alpha * (r - task[s, a])


SPEC = LearnerSpec(
    config=FeedbackConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=task_values_learned,
    value_meaning="Q-values moved from their initial value",
)
