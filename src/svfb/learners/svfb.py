"""SVFB (Social Value and Feedback), Algorithm 1 of Najar, Sigaud & Chetouani (2016).

Task Model ``Q^S`` over task states, Teaching Model ``Q^G`` over guidance signals, and a
Contingency Model linking them. Feedback is the reward of both; γ = 0; greedy choice.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from svfb.compiled import step_function
from svfb.learners.base import LearnerConfig, argmax_random_ties
from svfb.learners.contingency import get_contingency, update_contingency


class SVFBParams(NamedTuple):
    alpha: float
    initial_value: float


@dataclass(frozen=True)
class SVFBConfig(LearnerConfig):
    """SVFB with the paper's settings."""

    name: ClassVar[str] = "svfb"
    params_type: ClassVar[type] = SVFBParams
    uses_feedback: ClassVar[bool] = True
    uses_guidance: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate of the Task and Teaching Models."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""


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
