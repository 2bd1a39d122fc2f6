"""FB: learning from evaluative feedback alone (the paper's baseline, after Suay & Chernova).

A tabular Q-function with γ = 0, so ``Q[s,a] += α (r - Q[s,a])`` with the feedback as
``r``, and greedy choice: exploration is left to the teacher's rewards. The feedback is
about the action just taken (``feedback_credit="none"``, the paper's rule) or about the
one the teacher's delay says (``"auto"``, :mod:`svfb.learners.credit`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal, NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.learners.base import (
    LearnerConfig,
    LearnerParams,
    LearnerSpec,
    argmax_random_ties,
    check_learning_rate,
    state_builder,
    task_values_learned,
    value_table,
)
from svfb.learners.credit import (
    AUTO,
    FEEDBACK_CREDITS,
    candidate_delays,
    candidate_tables,
    check_credit,
    learn_with_credit,
    new_conflicts,
    new_counter,
    new_signs,
    recent_steps,
    remember_step,
)


@dataclass(frozen=True)
class FeedbackConfig(LearnerConfig):
    """FB with the paper's settings."""

    name: ClassVar[str] = "fb"
    uses_feedback: ClassVar[bool] = True
    choices: ClassVar[dict[str, tuple[str, ...]]] = {"feedback_credit": FEEDBACK_CREDITS}

    alpha: float = 0.3
    """Learning rate."""
    initial_value: float = 0.5
    """Value every Q-value starts at."""
    feedback_credit: Literal["none", "auto"] = "none"
    """Which action a feedback is about: none: the one just taken (the paper); auto: the one
    the teacher's delay says, worked out from the feedback (svfb.learners.credit)."""
    credit_window: int = 4
    """With feedback_credit auto: the delays weighed, 0 to this many steps less one."""

    def check(self) -> None:
        check_learning_rate(self)
        check_credit(self)


class FeedbackState(NamedTuple):
    """task_values: ``[S, A]`` the Q-function learned from feedback (acted on).

    The ``credit_`` fields are :mod:`svfb.learners.credit`'s (no rows with ``"none"``);
    ``credit_task`` ``[W, S, A]`` holds one Q-function per candidate delay.
    """

    task_values: np.ndarray
    credit_steps: np.ndarray
    credit_clock: np.ndarray
    credit_signs: np.ndarray
    credit_conflicts: np.ndarray
    credit_best: np.ndarray
    credit_task: np.ndarray


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> FeedbackState:
    window = candidate_delays(params)
    return FeedbackState(
        value_table(n_states, n_actions, params.initial_value),
        recent_steps(window),
        new_counter(),
        new_signs(window, n_states, n_actions),
        new_conflicts(window),
        new_counter(),
        candidate_tables(window, n_states, n_actions, params.initial_value),
    )


@step_function
def perceive(params: LearnerParams, state: FeedbackState, s: int, guidance: int) -> int:
    return -1


@step_function
def choose(params: LearnerParams, state: FeedbackState, s: int, stream: np.ndarray) -> int:
    return argmax_random_ties(state.task_values[s], stream)


@step_function
def learn(
    params: LearnerParams,
    state: FeedbackState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    task = state.task_values
    if params.feedback_credit == AUTO:
        remember_step(state.credit_steps, state.credit_clock, s, -1, a)
        if has_reward:
            learn_with_credit(
                state.credit_steps,
                state.credit_clock,
                state.credit_signs,
                state.credit_conflicts,
                state.credit_best,
                state.credit_task,
                task,
                0,
                params.alpha,
                r,
            )
    elif has_reward:
        task[s, a] += params.alpha * (r - task[s, a])


SPEC = LearnerSpec(
    config=FeedbackConfig,
    new_state=new_state,
    perceive=perceive,
    choose=choose,
    learn=learn,
    values_learned=task_values_learned,
    value_meaning="Q-values moved from their initial value",
)
