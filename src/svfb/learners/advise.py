"""Advise, policy shaping (Griffith, Subramanian, Scholz, Isbell & Thomaz 2013).

Advise treats each feedback as a label on the action taken: with ``Δ(s,a)`` the number
of positive minus negative labels and ``C`` the teacher's consistency (the probability
that a label is right), the probability that ``a`` is optimal in ``s`` is
``C^Δ / (C^Δ + (1 - C)^Δ)``. Independent sources of evidence multiply.

Two readings share this code:

* ``advise``: feedback alone. Griffith et al. multiply this policy with Bayesian
  Q-learning's on the environment reward; with feedback as the only signal that factor
  is uniform and drops out.
* ``advise-guided``: the learner is told what each guidance signal means, and a
  signal given in ``s`` is advice, one positive label on its action with its own
  consistency ``C_g``.

The action is the one most likely optimal (ties at random). Sampling it in proportion
instead, as Griffith et al. do with BQL's sharp factor alongside, leaves the
probability of eight near-equal actions too flat to ever converge on feedback alone.

Advise learns no Q-values: its "values learned" are the label counts ``Δ(s,a)`` from
feedback that are no longer 0, the state-action pairs the teacher's feedback labelled
on balance. Advice labels are not counted (the teacher's guidance, not the learner's
learning).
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
    count_moved,
    no_signal_recalled,
    state_builder,
    value_table,
)
from svfb.learners.contingency import get_contingency, new_signal_counts, update_contingency
from svfb.seeding import below


@dataclass(frozen=True)
class AdviseConfig(LearnerConfig):
    """Advise on feedback alone (Griffith et al. 2013)."""

    name: ClassVar[str] = "advise"
    uses_feedback: ClassVar[bool] = True

    consistency: float = 0.8
    """C: the probability that a feedback label is right (Griffith et al. study 0.55-1.0)."""
    advice_consistency: float = 0.8
    """C_g: the probability that a guidance signal names the optimal action (advise-guided only)."""
    initial_value: float = 0.0
    """Every label count starts at 0."""

    def check(self) -> None:
        self.require("consistency", 0.0 <= self.consistency <= 1.0, "0 <= consistency <= 1")
        self.require(
            "advice_consistency",
            0.0 <= self.advice_consistency <= 1.0,
            "0 <= advice_consistency <= 1",
        )


@dataclass(frozen=True)
class AdviseGuidedConfig(AdviseConfig):
    """Advise with guidance as advice whose meaning the learner is told (Griffith et al. 2013)."""

    name: ClassVar[str] = "advise-guided"
    uses_guidance: ClassVar[bool] = True
    told_signal_meanings: ClassVar[bool] = True


class AdviseState(NamedTuple):
    """The labels of one run.

    feedback_labels: ``[S, A]`` Δ from feedback, positive minus negative labels.
    advice_labels: ``[S, A]`` Δ from advice, one per guidance signal of known meaning.
    signal_counts, recalled_signal: the Contingency Model (see ``contingency``).
    signal_meaning: ``[G]`` the action each signal means, -1 where not told.
    probability_table: ``[2, 2 * TABLE_REACH + 1]`` the run's constants: the probability
        of being optimal at Δ = -TABLE_REACH..TABLE_REACH, for feedback (row 0) and
        advice (row 1), computed once so a step needs no log or exp.
    table_consistency: ``[2]`` the (C, C_g) the table was computed for.
    probabilities: ``[A]`` scratch for one step's action probabilities.
    """

    feedback_labels: np.ndarray
    advice_labels: np.ndarray
    signal_counts: np.ndarray
    recalled_signal: np.ndarray
    signal_meaning: np.ndarray
    probability_table: np.ndarray
    table_consistency: np.ndarray
    probabilities: np.ndarray


TABLE_REACH = 127
"""Label counts Δ within ±TABLE_REACH have their probability tabulated; beyond, it is computed."""


@step_function
def optimal_probability(consistency: float, delta: float) -> float:
    """``C^Δ / (C^Δ + (1-C)^Δ)`` in logistic form, finite for C = 1 and large |Δ|."""
    c = min(max(consistency, 1e-12), 1.0 - 1e-12)
    return 1.0 / (1.0 + math.exp(-delta * math.log(c / (1.0 - c))))


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> AdviseState:
    table = np.empty((2, 2 * TABLE_REACH + 1))
    table_consistency = np.empty(2)
    fill_probability_table(params, table, table_consistency)
    return AdviseState(
        value_table(n_states, n_actions, params.initial_value),
        np.zeros((n_states, n_actions)),
        new_signal_counts(n_states, n_signals),
        no_signal_recalled(n_states),
        meanings.copy(),
        table,
        table_consistency,
        np.zeros(n_actions),
    )


@step_function
def fill_probability_table(
    params: LearnerParams, table: np.ndarray, table_consistency: np.ndarray
) -> None:
    """The run's constants: ``table[row, i]`` is the probability of being optimal at
    Δ = i - TABLE_REACH, under C (row 0) and C_g (row 1)."""
    for i in range(table.shape[1]):
        delta = float(i - TABLE_REACH)
        table[0, i] = optimal_probability(params.consistency, delta)
        table[1, i] = optimal_probability(params.advice_consistency, delta)
    table_consistency[0] = params.consistency
    table_consistency[1] = params.advice_consistency


@step_function
def tabulated_probability(table: np.ndarray, row: int, consistency: float, delta: float) -> float:
    """``optimal_probability(consistency, delta)`` from the run's table where Δ is in it."""
    if -TABLE_REACH <= delta <= TABLE_REACH:
        return table[row, int(delta) + TABLE_REACH]
    return optimal_probability(consistency, delta)


@step_function
def perceive(params: LearnerParams, state: AdviseState, s: int, guidance: int) -> int:
    """A guidance signal with a known meaning is one advice label on its action in ``s``."""
    if guidance >= 0:
        update_contingency(state, s, guidance)
        meaning = state.signal_meaning[guidance]
        if meaning >= 0:
            state.advice_labels[s, meaning] += 1.0
    return get_contingency(state, s)


@step_function
def action_probability(params: LearnerParams, state: AdviseState, s: int, a: int) -> float:
    """The probability that action ``a`` is optimal in ``s``, feedback and advice combined."""
    return optimal_probability(
        params.consistency, state.feedback_labels[s, a]
    ) * optimal_probability(params.advice_consistency, state.advice_labels[s, a])


@step_function
def choose(params: LearnerParams, state: AdviseState, s: int, stream: np.ndarray) -> int:
    """The most probably optimal action, ties broken at random as ``argmax_random_ties`` does.

    The probabilities are those of :func:`action_probability`, read from the run's table
    into the state's scratch row: per-step code must not allocate (see svfb.compiled).
    """
    n_actions = state.feedback_labels.shape[1]
    table = state.probability_table
    known = state.table_consistency
    if known[0] != params.consistency or known[1] != params.advice_consistency:
        fill_probability_table(params, table, known)  # settings other than the run's own
    probabilities = state.probabilities
    best = -1.0
    count = 0
    for a in range(n_actions):
        p = tabulated_probability(
            table, 0, params.consistency, state.feedback_labels[s, a]
        ) * tabulated_probability(table, 1, params.advice_consistency, state.advice_labels[s, a])
        probabilities[a] = p
        if p > best:
            best = p
            count = 1
        elif p == best:
            count += 1
    k = below(stream, count) if count > 1 else 0
    choice = 0
    for a in range(n_actions):
        if probabilities[a] == best:
            if k == 0:
                choice = a
            k -= 1
    return choice


@step_function
def learn(
    params: LearnerParams,
    state: AdviseState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    """A feedback is a label: +1 to ``Δ(s,a)`` if positive, -1 if negative."""
    if has_reward:
        state.feedback_labels[s, a] += 1.0 if r > 0 else -1.0


@step_function
def values_learned(params: LearnerParams, state: AdviseState) -> int:
    return count_moved(state.feedback_labels, params.initial_value)


SPEC = LearnerSpec(
    config=AdviseConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=values_learned,
    value_meaning="feedback label counts Δ(s,a) no longer at 0 (Advise learns no Q-values)",
)
GUIDED_SPEC = LearnerSpec(
    config=AdviseGuidedConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=values_learned,
    value_meaning=SPEC.value_meaning,
)
