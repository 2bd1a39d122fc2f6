"""SVFB (Social Value and Feedback), Algorithm 1 of Najar, Sigaud & Chetouani (2016).

Task Model ``Q^S`` over task states, Teaching Model ``Q^G`` over guidance signals, and a
Contingency Model linking them. Feedback is the reward of both; γ = 0; greedy choice.
The feedback is about the action just taken (``feedback_credit="none"``, the paper's
rule) or about the one the teacher's delay says (``"auto"``, :mod:`svfb.learners.credit`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal, NamedTuple, Protocol

import numpy as np

from svfb.compiled import step_function
from svfb.learners.base import (
    LearnerConfig,
    LearnerParams,
    LearnerSpec,
    argmax_random_ties,
    check_learning_rate,
    no_signal_recalled,
    state_builder,
    task_values_learned,
    value_table,
)
from svfb.learners.contingency import (
    HasContingency,
    get_contingency,
    new_signal_counts,
    update_contingency,
)
from svfb.learners.credit import (
    AUTO,
    FEEDBACK_CREDITS,
    candidate_delays,
    candidate_tables,
    check_credit,
    credit_candidates,
    follow_best,
    learn_with_credit,
    new_conflicts,
    new_counter,
    new_signs,
    recent_steps,
    remember_step,
)


@dataclass(frozen=True)
class SVFBConfig(LearnerConfig):
    """SVFB with the paper's settings."""

    name: ClassVar[str] = "svfb"
    uses_feedback: ClassVar[bool] = True
    uses_guidance: ClassVar[bool] = True
    choices: ClassVar[dict[str, tuple[str, ...]]] = {"feedback_credit": FEEDBACK_CREDITS}
    transfers_recalled_values: ClassVar[bool] = True

    alpha: float = 0.3
    """Learning rate of the Task and Teaching Models."""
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


class SVFBState(NamedTuple):
    """The three models of one run.

    task_values: ``[S, A]`` the Task Model, ``Q^S``.
    teaching_values: ``[G, A]`` the Teaching Model, ``Q^G``.
    signal_counts: ``[S, G]`` the Contingency Model's counts of signal ``g`` in state ``s``.
    recalled_signal: ``[S]`` the Contingency Model's most likely signal per state, -1 if none.

    The ``credit_`` fields are :mod:`svfb.learners.credit`'s (no rows with ``"none"``):
    ``credit_task`` ``[W, S, A]`` and ``credit_teaching`` ``[W, G, A]`` hold one Task and
    one Teaching Model per candidate delay; the two above are the best candidate's.
    """

    task_values: np.ndarray
    teaching_values: np.ndarray
    signal_counts: np.ndarray
    recalled_signal: np.ndarray
    credit_steps: np.ndarray
    credit_clock: np.ndarray
    credit_signs: np.ndarray
    credit_conflicts: np.ndarray
    credit_best: np.ndarray
    credit_task: np.ndarray
    credit_teaching: np.ndarray


class ThreeModels(HasContingency, Protocol):
    """A state with SVFB's Task, Teaching and Contingency Models (SVFB's and SVRL's)."""

    @property
    def task_values(self) -> np.ndarray: ...
    @property
    def teaching_values(self) -> np.ndarray: ...


@state_builder
def new_state(
    params: LearnerParams, n_states: int, n_actions: int, n_signals: int, meanings: np.ndarray
) -> SVFBState:
    window = candidate_delays(params)
    return SVFBState(
        value_table(n_states, n_actions, params.initial_value),
        value_table(max(n_signals, 1), n_actions, params.initial_value),
        new_signal_counts(n_states, n_signals),
        no_signal_recalled(n_states),
        recent_steps(window),
        new_counter(),
        new_signs(window, n_states, n_actions),
        new_conflicts(window),
        new_counter(),
        candidate_tables(window, n_states, n_actions, params.initial_value),
        candidate_tables(window, max(n_signals, 1), n_actions, params.initial_value),
    )


@step_function
def recall_and_transfer(params: LearnerParams, state: ThreeModels, s: int, guidance: int) -> int:
    """Lines 2-8 on one Task and Teaching Model (SVRL's perceive too): take the signal (if
    any), recall the state's signal, transfer its values."""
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
def perceive(params: LearnerParams, state: SVFBState, s: int, guidance: int) -> int:
    """Lines 2-8; with ``"auto"`` credit, every candidate delay's models transfer alike."""
    if params.feedback_credit != AUTO:
        return recall_and_transfer(params, state, s, guidance)
    if guidance >= 0:
        update_contingency(state, s, guidance)
    g = get_contingency(state, s)
    if g >= 0:
        # Every candidate delay's Task Model takes its own Teaching Model's values; the
        # robot acts on the best candidate's.
        task = state.task_values
        alpha = params.alpha
        candidates = state.credit_task
        candidate_teaching = state.credit_teaching
        best = state.credit_best[0]
        for d in range(candidates.shape[0]):
            for a in range(task.shape[1]):
                candidates[d, s, a] += alpha * (candidate_teaching[d, g, a] - candidates[d, s, a])
        for a in range(task.shape[1]):
            task[s, a] = candidates[best, s, a]
    return g


@step_function
def choose(params: LearnerParams, state: SVFBState, s: int, stream: np.ndarray) -> int:
    """Line 9: greedy on the Task Model."""
    return argmax_random_ties(state.task_values[s], stream)


@step_function
def learn(
    params: LearnerParams,
    state: SVFBState,
    s: int,
    g: int,
    a: int,
    r: float,
    has_reward: bool,
    s_next: int,
    terminal: bool,
) -> None:
    """Lines 10-14: the feedback updates the Task Model and, with a signal, the Teaching Model."""
    task = state.task_values
    teaching = state.teaching_values
    alpha = params.alpha
    if params.feedback_credit == AUTO:
        steps, clock = state.credit_steps, state.credit_clock
        remember_step(steps, clock, s, g, a)
        if has_reward:
            # The Teaching Models first: weighing the delays (in learn_with_credit) may
            # change the best candidate, whose two models are then followed whole.
            credit_candidates(steps, clock, state.credit_teaching, 1, alpha, r)
            changed = learn_with_credit(
                steps,
                clock,
                state.credit_signs,
                state.credit_conflicts,
                state.credit_best,
                state.credit_task,
                task,
                0,
                alpha,
                r,
            )
            follow_best(
                steps, clock, state.credit_teaching, teaching, 1, state.credit_best[0], changed
            )
    elif has_reward:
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
