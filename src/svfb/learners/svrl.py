"""SVRL, the authors' earlier model (Najar et al. 2015), as docs/sorting-task.md reads it.

Algorithm 1 with the goal-based reward in place of feedback and bootstrapped updates
(γ = 0.75): the Task Model bootstraps on ``max Q^S[s']``; the Teaching Model on
``max Q^G[g(s')]`` when ``s'`` has a recalled signal and on ``max Q^S[s']`` otherwise;
terminal outcomes bootstrap on 0. Exploration is ε-greedy, as for Q-learning.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners import svfb
from svfb.learners.base import (
    LearnerConfig,
    LearnerParams,
    LearnerSpec,
    check_exploration,
    check_learning_rate,
    epsilon_greedy,
    exploration_rate,
    max_value,
    no_signal_recalled,
    state_builder,
    task_values_learned,
    value_table,
)
from svfb.learners.contingency import get_contingency, new_signal_counts


@dataclass(frozen=True)
class SVRLConfig(LearnerConfig):
    """SVRL with the paper's settings."""

    name: ClassVar[str] = "svrl"
    uses_guidance: ClassVar[bool] = True
    transfers_recalled_values: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate of the Task and Teaching Models."""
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


class SVRLState(NamedTuple):
    """SVFB's three models (see :class:`svfb.learners.svfb.SVFBState`) and ``[1]`` the current ε."""

    task_values: np.ndarray
    teaching_values: np.ndarray
    signal_counts: np.ndarray
    recalled_signal: np.ndarray
    exploration: np.ndarray


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> SVRLState:
    return SVRLState(
        value_table(n_states, n_actions, params.initial_value),
        value_table(max(n_signals, 1), n_actions, params.initial_value),
        new_signal_counts(n_states, n_signals),
        no_signal_recalled(n_states),
        exploration_rate(params.epsilon),
    )


# Lines 2-8 of Algorithm 1 are exactly SVFB's.
perceive = svfb.recall_and_transfer


@step_function
def choose(params: LearnerParams, state: SVRLState, s: int, stream: np.ndarray) -> int:
    return epsilon_greedy(state.task_values[s], state.exploration, params.epsilon_decay, stream)


@step_function
def learn(
    params: LearnerParams,
    state: SVRLState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    alpha = params.alpha
    gamma = params.gamma
    task = state.task_values
    teaching = state.teaching_values
    future = 0.0 if terminal else max_value(task[s_next])
    task[s, a] += alpha * (r + gamma * future - task[s, a])
    if g >= 0:
        if terminal:
            signal_future = 0.0
        else:
            g_next = get_contingency(state, s_next)
            signal_future = max_value(teaching[g_next]) if g_next >= 0 else max_value(task[s_next])
        teaching[g, a] += alpha * (r + gamma * signal_future - teaching[g, a])


SPEC = LearnerSpec(
    config=SVRLConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=task_values_learned,
    value_meaning="Task Model Q-values moved from their initial value",
)
