"""Preprogrammed guidance: FB plus guidance signals whose meaning the robot is told.

This is the setting of the paper's refs [16] (Suay & Chernova 2011) and [18] (Thomaz &
Breazeal 2006): guidance restricts exploration to the action it names, and feedback
does the rest. The robot recalls a state's signal as SVFB does (the Contingency Model);
it takes the signal's action unless feedback has already valued some other action
above it, so a wrong signal is overruled by the teacher's own negative feedback.
Learning is FB's (γ = 0, α = 0.3). It is the upper bound SVFB should approach: SVFB
must learn what its signals mean, this learner is told.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners.base import (
    LearnerConfig,
    LearnerParams,
    LearnerSpec,
    argmax_random_ties,
    check_learning_rate,
    max_value,
    no_signal_recalled,
    state_builder,
    task_values_learned,
    value_table,
)
from svfb.learners.contingency import get_contingency, new_signal_counts, update_contingency


@dataclass(frozen=True)
class PreprogrammedConfig(LearnerConfig):
    """Feedback with preprogrammed guidance (Suay & Chernova 2011; Thomaz & Breazeal 2006)."""

    name: ClassVar[str] = "preprogrammed"
    uses_feedback: ClassVar[bool] = True
    uses_guidance: ClassVar[bool] = True
    told_signal_meanings: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""

    def check(self) -> None:
        check_learning_rate(self)


class PreprogrammedState(NamedTuple):
    """task_values: ``[S, A]`` FB's Q-function; the Contingency Model; signal_meaning:
    ``[G]`` the action each signal means, as the learner is told."""

    task_values: np.ndarray
    signal_counts: np.ndarray
    recalled_signal: np.ndarray
    signal_meaning: np.ndarray


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> PreprogrammedState:
    return PreprogrammedState(
        value_table(n_states, n_actions, params.initial_value),
        new_signal_counts(n_states, n_signals),
        no_signal_recalled(n_states),
        meanings.copy(),
    )


@step_function
def perceive(params: LearnerParams, state: PreprogrammedState, s: int, guidance: int) -> int:
    if guidance >= 0:
        update_contingency(state, s, guidance)
    return get_contingency(state, s)


@step_function
def choose(params: LearnerParams, state: PreprogrammedState, s: int, stream: np.ndarray) -> int:
    """The guided action while no other action is valued above it; else greedy."""
    values = state.task_values[s]
    g = state.recalled_signal[s]
    if g >= 0:
        guided = state.signal_meaning[g]
        if guided >= 0 and values[guided] >= max_value(values):
            return guided
    return argmax_random_ties(values, stream)


@step_function
def learn(
    params: LearnerParams,
    state: PreprogrammedState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    if has_reward:
        state.task_values[s, a] += params.alpha * (r - state.task_values[s, a])


SPEC = LearnerSpec(
    config=PreprogrammedConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=task_values_learned,
    value_meaning="Q-values moved from their initial value",
)
