"""The simulated teacher: its intended actions, and when it gives which signal.

Everything about the teacher's policy lives here: whether a state gets guidance, which
signal stands for which action, when feedback is given, and how an imperfect teacher
errs. Imperfections are data (a :class:`TeacherConfig`), so a study can sweep any of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit

from svfb.compiled import step_function
from svfb.errors import ConfigError
from svfb.seeding import below, uniform
from svfb.tasks.finite import FiniteTask


class GuidanceProtocol(IntEnum):
    """When the teacher gives a guidance signal."""

    NONE = 0
    """Never."""
    NEW_STATES = 1
    """The first time each state is met (the paper's simulation)."""
    NEW_OR_WRONG = 2
    """When the robot recalls no signal for the state, or the wrong one (the robot protocol)."""


@dataclass(frozen=True)
class TeacherConfig:
    """The simulated teacher. Every field defaults to the perfect teacher of the paper."""

    guidance: GuidanceProtocol = GuidanceProtocol.NEW_STATES
    """When guidance is given (to learners that use it)."""
    wrong_feedback: float = 0.0
    """Probability that a feedback's sign is flipped."""
    missing_feedback: float = 0.0
    """Probability that a step gets no feedback."""
    feedback_decay: float = 1.0
    """A tiring teacher: the chance of giving feedback is multiplied by this after every trial."""
    wrong_guidance: float = 0.0
    """Probability that a guidance signal is one meant for another action."""
    missing_guidance: float = 0.0
    """Probability that a state due for guidance is left unguided."""
    synonyms: int = 1
    """Signals per action; the teacher picks one of them at random each time."""
    shared_signal: int = 0
    """Signals each used for two actions (pairs of actions drawn per run); ``True`` means 1."""
    late_feedback: int = 0
    """Steps by which feedback lands late: 1 puts it on the robot's next action; ``True`` means 1."""
    punish_first_correct: bool = False
    """The first time the intended action is taken in each state, its feedback is -1 (wrong-feedback study)."""
    planning_discount: float = 0.99
    """Discount the teacher plans its intended actions with (shortest paths for goal tasks)."""

    def validate(self) -> None:
        """Raise ConfigError naming the first setting out of range."""
        for name in ("wrong_feedback", "missing_feedback", "wrong_guidance", "missing_guidance"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"teacher: {name} must be a probability in [0, 1], got {value}")
        if not 0.0 <= self.feedback_decay <= 1.0:
            raise ConfigError(
                f"teacher: feedback_decay must be in [0, 1], got {self.feedback_decay}"
            )
        if self.synonyms < 1:
            raise ConfigError(f"teacher: synonyms must be at least 1, got {self.synonyms}")
        if self.shared_signal < 0:
            raise ConfigError(
                f"teacher: shared_signal must be a count of signals, got {self.shared_signal}"
            )
        if self.shared_signal and self.synonyms != 1:
            raise ConfigError("teacher: shared_signal and synonyms > 1 cannot be combined")
        if not 0 <= self.late_feedback <= MAX_FEEDBACK_DELAY:
            raise ConfigError(
                f"teacher: late_feedback must be a delay of 0 to {MAX_FEEDBACK_DELAY} steps, got {self.late_feedback}"
            )
        if not 0.0 < self.planning_discount < 1.0:
            raise ConfigError("teacher: planning_discount must be in (0, 1)")
        try:
            GuidanceProtocol(self.guidance)
        except ValueError:
            raise ConfigError(f"teacher: unknown guidance protocol {self.guidance!r}") from None

    def n_signals(self, n_actions: int) -> int:
        """How many distinct guidance signals this teacher uses."""
        if self.shared_signal:
            return n_actions - int(self.shared_signal)
        return n_actions * self.synonyms

    def params(self, gives_feedback: bool, gives_guidance: bool) -> TeacherParams:
        return TeacherParams(
            guidance=int(self.guidance) if gives_guidance else int(GuidanceProtocol.NONE),
            gives_feedback=gives_feedback,
            wrong_feedback=self.wrong_feedback,
            missing_feedback=self.missing_feedback,
            feedback_decay=self.feedback_decay,
            wrong_guidance=self.wrong_guidance,
            missing_guidance=self.missing_guidance,
            late_feedback=int(self.late_feedback),
            punish_first_correct=bool(self.punish_first_correct),
        )

    def signal_tables(
        self, n_actions: int, permutations: np.ndarray, action_orders: np.ndarray
    ) -> np.ndarray:
        """``[R, A, synonyms]`` the signals the teacher uses for each action, in each run.

        The robot sees only signal numbers; a random permutation per run is their meaning.

        Args:
            n_actions: the task's number of actions.
            permutations: ``[R, n_signals]`` a random permutation of the signals per run.
            action_orders: ``[R, A]`` a random permutation of the actions per run; with
                shared signals, its first pairs of actions share one signal each.
        """
        n_runs = len(permutations)
        shared = int(self.shared_signal)
        if not shared:
            return permutations.astype(np.int32).reshape(n_runs, n_actions, self.synonyms)
        if 2 * shared > n_actions:
            raise ConfigError(
                f"teacher: {shared} shared signals need {2 * shared} actions, the task has {n_actions}"
            )
        tables = np.empty((n_runs, n_actions, 1), np.int32)
        for r in range(n_runs):
            firsts, seconds = action_orders[r, :shared], action_orders[r, shared : 2 * shared]
            own = [a for a in range(n_actions) if a not in set(seconds.tolist())]
            tables[r, own, 0] = permutations[r, : len(own)]
            # The second action of each pair borrows its partner's signal.
            tables[r, seconds, 0] = tables[r, firsts, 0]
        return tables


class TeacherParams(NamedTuple):
    """A teacher's policy in the flat form the compiled engine takes."""

    guidance: int
    gives_feedback: bool
    wrong_feedback: float
    missing_feedback: float
    feedback_decay: float
    wrong_guidance: float
    missing_guidance: float
    late_feedback: int
    punish_first_correct: bool


MAX_FEEDBACK_DELAY = 8
"""The longest feedback delay, in steps, the teacher's queue holds."""


class TeacherState(NamedTuple):
    """What one run's teacher remembers."""

    signal_of: np.ndarray  # [A, synonyms] int32: the signals that mean each action
    guided_for: (
        np.ndarray
    )  # [S] int32: the intended action when the state was last met, -1 if never
    punished: (
        np.ndarray
    )  # [S] bool: the intended action has been taken (and punished) in this state
    pending: (
        np.ndarray
    )  # [MAX_FEEDBACK_DELAY, 2] float64: late feedback waiting to land (given, value)
    clock: np.ndarray  # [1] int64: feedback steps so far, which indexes the queue


@step_function
def restart_teacher_state(teacher: TeacherState) -> None:
    """Put ``teacher``'s memory back as :func:`new_teacher_state` makes it.

    The engine makes one teacher state per chunk of runs and restarts it for each run,
    rather than allocating its arrays at every run; ``signal_of`` is the caller's to
    change.
    """
    teacher.guided_for[:] = -1
    teacher.punished[:] = False
    teacher.pending[:] = 0.0
    teacher.clock[:] = 0


@njit(cache=True, nogil=True)
def new_teacher_state(signal_of: np.ndarray, n_states: int) -> TeacherState:
    guided_for = np.empty(n_states, np.int32)  # not np.full: cheaper to compile
    guided_for[:] = -1
    return TeacherState(
        signal_of,
        guided_for,
        np.zeros(n_states, np.bool_),
        np.zeros((MAX_FEEDBACK_DELAY, 2)),
        np.zeros(1, np.int64),
    )


@step_function
def _means(signal_of: np.ndarray, signal: int, action: int) -> bool:
    found = False
    for k in range(signal_of.shape[1]):
        found = found or signal_of[action, k] == signal
    return found


@step_function
def guidance_signal(
    params: TeacherParams,
    signal_of: np.ndarray,
    guided_for: np.ndarray,
    s: int,
    recalled: int,
    intended: int,
    stream: np.ndarray,
) -> int:
    """The guidance signal for state ``s`` (-1 for none), given what the robot recalls for it.

    Under NEW_STATES a state is due the first time it is met, and again when the teacher's
    intended action for it has changed since (the task changed): the teacher re-guides
    only what it knows the robot must relearn.
    """
    # The teacher's arrays come as separate arguments, TeacherState's fields, which the
    # engine takes out of the tuple once per run rather than at every step.
    n_actions = signal_of.shape[0]
    synonyms = signal_of.shape[1]
    new_to_teacher = guided_for[s] != intended
    guided_for[s] = intended
    if params.guidance == 1:
        due = new_to_teacher
    elif params.guidance == 2:
        due = recalled < 0 or not _means(signal_of, recalled, intended)
    else:
        due = False
    if due and params.missing_guidance > 0.0 and uniform(stream) < params.missing_guidance:
        due = False
    action = intended
    k = 0
    if due:
        if params.wrong_guidance > 0.0 and uniform(stream) < params.wrong_guidance:
            action = below(stream, n_actions - 1)
            if action >= intended:
                action += 1
        if synonyms > 1:
            k = below(stream, synonyms)
    signal = signal_of[action, k]
    return signal if due else -1


@step_function
def feedback_signal(
    params: TeacherParams,
    punished: np.ndarray,
    pending: np.ndarray,
    clock: np.ndarray,
    s: int,
    action: int,
    intended: int,
    trial: int,
    stream: np.ndarray,
) -> tuple[bool, float]:
    """The feedback on ``action`` in state ``s``: (given, +1 or -1).

    A late teacher returns the feedback it meant for the action ``late_feedback`` steps ago.
    """
    given = params.gives_feedback
    value = 1.0 if action == intended else -1.0
    give_rate = 1.0 - params.missing_feedback
    if params.feedback_decay < 1.0:
        give_rate *= params.feedback_decay**trial
    if given and give_rate < 1.0 and uniform(stream) >= give_rate:
        given = False
    # Each imperfection's state is touched only when the teacher has it: these run at
    # every step, and the perfect teacher's feedback is then a comparison.
    if params.punish_first_correct:
        first_correct = action == intended and not punished[s]
        punished[s] = punished[s] or first_correct
        if first_correct and given:
            value = -1.0
    if given and params.wrong_feedback > 0.0 and uniform(stream) < params.wrong_feedback:
        value = -value
    if not params.gives_feedback:
        value = 0.0
    delay = params.late_feedback
    if delay == 0:  # the queue is not used
        return given, value
    slot = clock[0] % delay
    clock[0] += 1
    landed = pending[slot, 0] > 0.5
    landed_value = pending[slot, 1]
    pending[slot, 0] = 1.0 if given else 0.0
    pending[slot, 1] = value
    return landed, landed_value


def plan_intended_actions(
    task: FiniteTask, discount: float = 0.99, tolerance: float = 1e-9
) -> np.ndarray:
    """The teacher's intended action for every perceived state, ``int32 [S]``.

    Value iteration on the task's goal-based reward, planned on perceived states only:
    the world states behind a perceived state are taken as equally likely, so the
    teacher never uses what the robot cannot perceive. With a discount below 1 the
    optimal actions start shortest paths to success. Among actions whose values agree
    within ``tolerance``, the first in action order is intended. States with no world
    state behind them (never met) get action 0.
    """
    observation = task.observation
    n_states = task.n_states
    behind = np.bincount(observation, minlength=n_states).astype(np.float64)
    weight = np.where(behind[observation] > 0, 1.0 / behind[observation], 0.0)
    continues = ~task.terminal
    values = np.zeros(n_states)
    action_values = np.zeros((n_states, task.n_actions))
    for _ in range(100_000):
        next_values = values[observation[task.next_world]]  # [W, A, K]
        world_q = (task.probability * (task.reward + discount * continues * next_values)).sum(
            axis=2
        )
        action_values = np.zeros((n_states, task.n_actions))
        np.add.at(action_values, observation, world_q * weight[:, None])
        new_values = action_values.max(axis=1)
        if np.max(np.abs(new_values - values)) < 1e-12:
            values = new_values
            break
        values = new_values
    best = action_values.max(axis=1, keepdims=True)
    near_best = action_values >= best - tolerance
    return np.argmax(near_best, axis=1).astype(np.int32)
