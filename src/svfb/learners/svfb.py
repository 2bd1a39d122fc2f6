"""SVFB (Social Value and Feedback), Algorithm 1 of Najar, Sigaud & Chetouani (2016).

Task Model ``Q^S`` over task states, Teaching Model ``Q^G`` over guidance signals, and a
Contingency Model linking them. Feedback is the reward of both; γ = 0; greedy choice.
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
    no_signal_recalled,
    state_builder,
    task_values_learned,
    value_table,
)
from svfb.learners.contingency import get_contingency, new_signal_counts, update_contingency


@dataclass(frozen=True)
class SVFBConfig(LearnerConfig):
    """SVFB with the paper's settings."""

    name: ClassVar[str] = "svfb"
    uses_feedback: ClassVar[bool] = True
    uses_guidance: ClassVar[bool] = True
    transfers_recalled_values: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate of the Task and Teaching Models."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""

    def check(self) -> None:
        check_learning_rate(self)


class SVFBState(NamedTuple):
    """The three models of one run.

    task_values: ``[S, A]`` the Task Model, ``Q^S``.
    teaching_values: ``[G, A]`` the Teaching Model, ``Q^G``.
    signal_counts: ``[S, G]`` the Contingency Model's counts of signal ``g`` in state ``s``.
    recalled_signal: ``[S]`` the Contingency Model's most likely signal per state, -1 if none.
    """

    task_values: np.ndarray
    teaching_values: np.ndarray
    signal_counts: np.ndarray
    recalled_signal: np.ndarray


@state_builder
def new_state(params, n_states, n_actions, n_signals, meanings):
    return SVFBState(
        value_table(n_states, n_actions, params.initial_value),
        value_table(max(n_signals, 1), n_actions, params.initial_value),
        new_signal_counts(n_states, n_signals),
        no_signal_recalled(n_states),
    )


@step_function
def perceive(params, state, s, guidance):
    """Lines 2-8: take the signal (if any), recall the state's signal, transfer its values."""
    task = state.task_values
    teaching = state.teaching_values
    alpha = params.alpha
    if guidance >= 0:
        update_contingency(state, s, guidance)
    g = get_contingency(state, s)
    if g >= 0:
        for a in range(task.shape[1]):
            task[s, a] += alpha * (teaching[g, a] - task[s, a])
    return g


@step_function
def choose(params, state, s, stream):
    """Line 9: greedy on the Task Model."""
    return argmax_random_ties(state.task_values[s], stream)


@step_function
def learn(params, state, s, g, a, r, has_reward, s_next, terminal):
    """Lines 10-14: the feedback updates the Task Model and, with a signal, the Teaching Model."""
    task = state.task_values
    teaching = state.teaching_values
    alpha = params.alpha
    if has_reward:
        task[s, a] += alpha * (r - task[s, a])
        if g >= 0:
            teaching[g, a] += alpha * (r - teaching[g, a])


SPEC = LearnerSpec(
    config=SVFBConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=task_values_learned,
    value_meaning="Task Model Q-values moved from their initial value",
)
