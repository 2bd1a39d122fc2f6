"""COACH, tabular (MacGlashan, Ho, Loftin, Peng, Wang, Roberts, Taylor & Littman 2017).

COACH ("Convergent Actor-Critic by Humans") reads human feedback as the advantage of
the action taken and follows the policy gradient with it: a softmax actor
``π(a|s) ∝ exp θ[s,a]`` and, for feedback ``f`` on ``a`` in ``s``,
``θ[s,b] += α f (1[b = a] - π(b|s))``, the gradient of ``log π(a|s)``. Actions are
sampled from ``π``. Real-time COACH sums gradients in an eligibility trace to reach
feedback that arrives late; with feedback on the step it is given (λ = 0 in the
paper's terms) the trace is the current gradient, which is what runs here.

COACH learns no Q-values: its "values learned" are the preferences ``θ[s,a]`` that
feedback has moved from their initial 0, the state-action pairs whose policy it shaped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners.base import (
    LearnerConfig,
    LearnerParams,
    LearnerSpec,
    check_learning_rate,
    count_moved,
    state_builder,
    value_table,
)
from svfb.seeding import uniform


@dataclass(frozen=True)
class CoachConfig(LearnerConfig):
    """Tabular COACH (MacGlashan et al. 2017)."""

    name: ClassVar[str] = "coach"
    uses_feedback: ClassVar[bool] = True

    alpha: float = 1.0
    """Learning rate of the actor (tabular, so large: each update moves one state's row)."""
    initial_value: float = 0.0
    """Every preference starts at 0: a uniform policy."""

    def check(self) -> None:
        check_learning_rate(self)


class CoachState(NamedTuple):
    """The actor of one run.

    preferences: ``[S, A]`` the actor's θ; the policy is their softmax per state.
    weights, totals: ``[S, A]`` exp(θ[s,a] - max θ[s]) and ``[S]`` their sums, the
        policy's terms kept up to date as θ changes, so choosing needs no exp.
    """

    preferences: np.ndarray
    weights: np.ndarray
    totals: np.ndarray


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> CoachState:
    preferences = value_table(n_states, n_actions, params.initial_value)
    weights = np.empty((n_states, n_actions))
    totals = np.empty(n_states)
    for s in range(n_states):
        totals[s] = softmax_terms(preferences[s], weights[s])
    return CoachState(preferences, weights, totals)


@step_function
def softmax_terms(preferences: np.ndarray, weights: np.ndarray) -> float:
    """``weights[i] = exp(p[i] - max p)`` in place; returns their sum, the softmax's denominator.

    Call it for a state's row whenever its preferences change (``learn`` does).
    """
    top = preferences[0]
    for i in range(1, preferences.shape[0]):
        top = max(top, preferences[i])
    total = 0.0
    for i in range(preferences.shape[0]):
        weights[i] = math.exp(preferences[i] - top)
        total += weights[i]
    return total


@step_function
def perceive(params: LearnerParams, state: CoachState, s: int, guidance: int) -> int:
    return -1


@step_function
def choose(params: LearnerParams, state: CoachState, s: int, stream: np.ndarray) -> int:
    """An action drawn from the softmax policy."""
    weights = state.weights[s]
    u = uniform(stream) * state.totals[s]
    cumulative = 0.0
    for a in range(weights.shape[0] - 1):
        cumulative += weights[a]
        if u < cumulative:
            return a
    return weights.shape[0] - 1


@step_function
def learn(
    params: LearnerParams,
    state: CoachState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    """θ(s,·) += α f (1[a] - π(·|s)), the feedback f standing in for the advantage."""
    if has_reward:
        row = state.preferences[s]
        weights = state.weights[s]
        total = state.totals[s]
        step = params.alpha * r
        top = -math.inf
        for b in range(row.shape[0]):
            # π(b|s) from the preferences before this update: row[b] changes only after.
            probability = weights[b] / total
            indicator = 1.0 if b == a else 0.0
            row[b] += step * (indicator - probability)
            top = max(top, row[b])
        # softmax_terms of the new row, its maximum taken on the way (the same maximum).
        total = 0.0
        for b in range(row.shape[0]):
            weights[b] = math.exp(row[b] - top)
            total += weights[b]
        state.totals[s] = total


@step_function
def values_learned(params: LearnerParams, state: CoachState) -> int:
    return count_moved(state.preferences, params.initial_value)


SPEC = LearnerSpec(
    config=CoachConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=values_learned,
    value_meaning="preferences θ[s,a] moved from their initial value (COACH learns no Q-values)",
)
