"""COACH, tabular (MacGlashan, Ho, Loftin, Peng, Wang, Roberts, Taylor & Littman 2017).

COACH ("Convergent Actor-Critic by Humans") reads human feedback as the advantage of
the action taken and follows the policy gradient with it: a softmax actor
``π(a|s) ∝ exp θ[s,a]`` and, for feedback ``f`` on ``a`` in ``s``,
``θ[s,b] += α f (1[b = a] - π(b|s))``, the gradient of ``log π(a|s)``. Actions are
sampled from ``π``. Real-time COACH sums gradients in an eligibility trace to reach
feedback that arrives late; with feedback on the step it is given (λ = 0 in the
paper's terms) the trace is the current gradient, which is what runs here.
``task_values`` holds ``θ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from numba import njit

from svfb.learners.base import LearnerConfig, LearnerState
from svfb.seeding import uniform


class CoachParams(NamedTuple):
    alpha: float
    initial_value: float


@dataclass(frozen=True)
class CoachConfig(LearnerConfig):
    """Tabular COACH (MacGlashan et al. 2017)."""

    name: ClassVar[str] = "coach"
    params_type: ClassVar[type] = CoachParams
    uses_feedback: ClassVar[bool] = True

    alpha: float = 1.0
    """Learning rate of the actor (tabular, so large: each update moves one state's row)."""
    initial_value: float = 0.0
    """Every preference starts at 0: a uniform policy."""


@njit(cache=True, nogil=True)
def policy(preferences, out):
    """Softmax of ``preferences`` into ``out``."""
    top = preferences[0]
    for i in range(1, preferences.shape[0]):
        top = max(top, preferences[i])
    total = 0.0
    for i in range(preferences.shape[0]):
        out[i] = math.exp(preferences[i] - top)
        total += out[i]
    for i in range(preferences.shape[0]):
        out[i] /= total


@njit(cache=True, nogil=True)
def perceive(params, state, s, guidance):
    return -1


@njit(cache=True, nogil=True)
def choose(params, state, s, stream):
    probabilities = state.task_values[s].copy()
    policy(state.task_values[s], probabilities)
    u = uniform(stream)
    cumulative = 0.0
    for a in range(probabilities.shape[0] - 1):
        cumulative += probabilities[a]
        if u < cumulative:
            return a
    return probabilities.shape[0] - 1


@njit(cache=True, nogil=True)
def learn(params, state, s, g, a, r, has_reward, s_next, terminal):
    if not has_reward:
        return
    row = state.task_values[s]
    probabilities = row.copy()
    policy(row, probabilities)
    for b in range(row.shape[0]):
        indicator = 1.0 if b == a else 0.0
        row[b] += params.alpha * r * (indicator - probabilities[b])
