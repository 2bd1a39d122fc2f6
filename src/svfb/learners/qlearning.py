"""Q-learning (Watkins) on the goal-based reward, with decaying ε-greedy exploration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from svfb.compiled import step_function
from svfb.learners.base import LearnerConfig, epsilon_greedy, max_value


class QLearningParams(NamedTuple):
    alpha: float
    gamma: float
    epsilon: float
    epsilon_decay: float
    initial_value: float


@dataclass(frozen=True)
class QLearningConfig(LearnerConfig):
    """Q-learning with the paper's settings."""

    name: ClassVar[str] = "q-learning"
    params_type: ClassVar[type] = QLearningParams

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


@step_function
def perceive(params, state, s, guidance):
    return -1


@step_function
def choose(params, state, s, stream):
    return epsilon_greedy(state.task_values[s], state, params.epsilon_decay, stream)


@step_function
def learn(params, state, s, g, a, r, has_reward, s_next, terminal):
    task = state.task_values
    future = 0.0 if terminal else max_value(task[s_next])
    task[s, a] += params.alpha * (r + params.gamma * future - task[s, a])
