"""The simulated teacher: its intended actions, and when it gives which signal.

Everything about the teacher's policy lives here: whether a state gets guidance, which
signal stands for which action, when feedback is given, and how an imperfect teacher
errs. Imperfections are data (a :class:`TeacherConfig`), so a study can sweep any of them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit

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
    shared_signal: bool = False
    """Two actions (drawn per run) share one signal."""
    late_feedback: bool = False
    """Feedback lands one step late, on the robot's next action."""
    planning_discount: float = 0.99
    """Discount the teacher plans its intended actions with (shortest paths for goal tasks)."""

    def validate(self) -> None:
        """Raise ValueError naming the first setting out of range."""
        for name in ("wrong_feedback", "missing_feedback", "wrong_guidance", "missing_guidance"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"teacher: {name} must be a probability in [0, 1], got {value}")
        if not 0.0 <= self.feedback_decay <= 1.0:
            raise ValueError(f"teacher: feedback_decay must be in [0, 1], got {self.feedback_decay}")
        if self.synonyms < 1:
            raise ValueError(f"teacher: synonyms must be at least 1, got {self.synonyms}")
        if self.shared_signal and self.synonyms != 1:
            raise ValueError("teacher: shared_signal and synonyms > 1 cannot be combined")
        if not 0.0 < self.planning_discount < 1.0:
            raise ValueError("teacher: planning_discount must be in (0, 1)")
        try:
            GuidanceProtocol(self.guidance)
        except ValueError:
            raise ValueError(f"teacher: unknown guidance protocol {self.guidance!r}") from None

    def n_signals(self, n_actions: int) -> int:
        """How many distinct guidance signals this teacher uses."""
        if self.shared_signal:
            return n_actions - 1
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
            late_feedback=self.late_feedback,
        )

    def signal_table(self, n_actions: int, rng: np.random.Generator) -> np.ndarray:
        """``[A, synonyms]`` the signals the teacher uses for each action, drawn for one run.

        The robot sees only signal numbers; this random permutation is their meaning.
        """
        n_signals = self.n_signals(n_actions)
        permutation = rng.permutation(n_signals).astype(np.int32)
        if self.shared_signal:
            first, second = rng.choice(n_actions, size=2, replace=False)
            order = [a for a in range(n_actions) if a != second]
            table = np.empty((n_actions, 1), np.int32)
            for i, a in enumerate(order):
                table[a, 0] = permutation[i]
            table[second, 0] = table[first, 0]
            return table
        return permutation.reshape(n_actions, self.synonyms)

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


class TeacherParams(NamedTuple):
    """A teacher's policy in the flat form the compiled engine takes."""

    guidance: int
    gives_feedback: bool
    wrong_feedback: float
    missing_feedback: float
    feedback_decay: float
    wrong_guidance: float
    missing_guidance: float
    late_feedback: bool


class TeacherState(NamedTuple):
    """What one run's teacher remembers."""

    signal_of: np.ndarray  # [A, synonyms] int32: the signals that mean each action
    visited: np.ndarray  # [S] bool: states met before
    pending: np.ndarray  # [2] float64: a late feedback waiting to land (given flag, value)


@njit(cache=True, nogil=True)
def new_teacher_state(signal_of: np.ndarray, n_states: int) -> TeacherState:
    return TeacherState(signal_of, np.zeros(n_states, np.bool_), np.zeros(2))


@njit(cache=True, nogil=True)
def _means(teacher: TeacherState, signal: int, action: int) -> bool:
    for k in range(teacher.signal_of.shape[1]):
        if teacher.signal_of[action, k] == signal:
            return True
    return False


@njit(cache=True, nogil=True)
def guidance_signal(
    params: TeacherParams, teacher: TeacherState, s: int, recalled: int, intended: int, stream
) -> int:
    """The guidance signal for state ``s`` (-1 for none), given what the robot recalls for it."""
    first_visit = not teacher.visited[s]
    teacher.visited[s] = True
    if params.guidance == 1:
        due = first_visit
    elif params.guidance == 2:
        due = recalled < 0 or not _means(teacher, recalled, intended)
    else:
        due = False
    if not due:
        return -1
    if params.missing_guidance > 0.0 and uniform(stream) < params.missing_guidance:
        return -1
    action = intended
    n_actions = teacher.signal_of.shape[0]
    if params.wrong_guidance > 0.0 and uniform(stream) < params.wrong_guidance:
        action = below(stream, n_actions - 1)
        if action >= intended:
            action += 1
    synonyms = teacher.signal_of.shape[1]
    k = below(stream, synonyms) if synonyms > 1 else 0
    return teacher.signal_of[action, k]


@njit(cache=True, nogil=True)
def feedback_signal(
    params: TeacherParams, teacher: TeacherState, action: int, intended: int, trial: int, stream
) -> tuple[bool, float]:
    """The feedback on ``action``: (given, +1 or -1). A late teacher returns the previous one."""
    if not params.gives_feedback:
        return False, 0.0
    given = True
    value = 1.0 if action == intended else -1.0
    give_rate = 1.0 - params.missing_feedback
    if params.feedback_decay < 1.0:
        give_rate *= params.feedback_decay**trial
    if give_rate < 1.0 and uniform(stream) >= give_rate:
        given = False
    if given and params.wrong_feedback > 0.0 and uniform(stream) < params.wrong_feedback:
        value = -value
    if params.late_feedback:
        landed, landed_value = teacher.pending[0] > 0.5, teacher.pending[1]
        teacher.pending[0] = 1.0 if given else 0.0
        teacher.pending[1] = value
        return landed, landed_value
    return given, value


def plan_intended_actions(task: FiniteTask, discount: float = 0.99, tolerance: float = 1e-9) -> np.ndarray:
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
        world_q = (task.probability * (task.reward + discount * continues * next_values)).sum(axis=2)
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
