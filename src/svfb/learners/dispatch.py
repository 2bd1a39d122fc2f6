"""One compiled entry point per step phase, switching on the learner's kind.

The engine and the interactive session both call these three functions, so every
learner has exactly one implementation, reached the same way from both.
A new learner adds its module's functions here and its config to ``svfb.learners``.
"""

from __future__ import annotations

from numba import njit

from svfb.learners import feedback, qlearning, svfb, svrl
from svfb.learners.base import LearnerParams, LearnerState

SVFB, FB, QLEARNING, SVRL = svfb.KIND, feedback.KIND, qlearning.KIND, svrl.KIND


@njit(cache=True, nogil=True)
def perceive(kind: int, params: LearnerParams, state: LearnerState, s: int, guidance: int) -> int:
    """Before acting: take the guidance signal (-1 for none); return the recalled signal."""
    if kind == SVFB or kind == SVRL:
        return svfb.perceive(params, state, s, guidance)
    return -1


@njit(cache=True, nogil=True)
def choose(kind: int, params: LearnerParams, state: LearnerState, s: int, stream) -> int:
    """Pick the action for perceived state ``s``."""
    if kind == SVFB:
        return svfb.choose(params, state, s, stream)
    if kind == FB:
        return feedback.choose(params, state, s, stream)
    if kind == QLEARNING:
        return qlearning.choose(params, state, s, stream)
    return svrl.choose(params, state, s, stream)


@njit(cache=True, nogil=True)
def learn(
    kind: int,
    params: LearnerParams,
    state: LearnerState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    """After acting: learn from the reward (feedback or goal-based) of action ``a`` in ``s``."""
    if kind == SVFB:
        svfb.learn(params, state, s, g, a, r, has_reward)
    elif kind == FB:
        feedback.learn(params, state, s, a, r, has_reward)
    elif kind == QLEARNING:
        qlearning.learn(params, state, s, a, r, s_next, terminal)
    else:
        svrl.learn(params, state, s, g, a, r, s_next, terminal)
