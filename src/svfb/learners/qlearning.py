"""Q-learning (Watkins) on the goal-based reward, with decaying ε-greedy exploration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners.base import (
    LearnerConfig,
    LearnerParams,
    LearnerSpec,
    check_exploration,
    check_learning_rate,
    epsilon_greedy,
    exploration_rate,
    max_value,
    state_builder,
    task_values_learned,
    value_table,
)


@dataclass(frozen=True)
class QLearningConfig(LearnerConfig):
    """Q-learning with the paper's settings."""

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

    def check(self) -> None:
        check_learning_rate(self)
        check_exploration(self)


class QLearningState(NamedTuple):
    """task_values: ``[S, A]`` the Q-function; exploration: ``[1]`` the current ε."""

    task_values: np.ndarray
    exploration: np.ndarray


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> QLearningState:
    return QLearningState(
        value_table(n_states, n_actions, params.initial_value), exploration_rate(params.epsilon)
    )


@step_function
def perceive(params: LearnerParams, state: QLearningState, s: int, guidance: int) -> int:
    return -1


@step_function
def choose(params: LearnerParams, state: QLearningState, s: int, stream: np.ndarray) -> int:
    return epsilon_greedy(state.task_values[s], state.exploration, params.epsilon_decay, stream)


@step_function
def learn(
    params: LearnerParams,
    state: QLearningState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    task = state.task_values
    future = 0.0 if terminal else max_value(task[s_next])
    task[s, a] += params.alpha * (r + params.gamma * future - task[s, a])


SPEC = LearnerSpec(
    config=QLearningConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=task_values_learned,
    value_meaning="Q-values moved from their initial value",
)
