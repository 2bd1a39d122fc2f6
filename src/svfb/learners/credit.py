"""Credit for late feedback: which of the robot's recent actions a nod or a shake is about.

The paper credits feedback to the action just taken (``feedback_credit="none"``). A
person's nod often comes late, and then lands on a later action. TAMER (Knox & Stone
2009) spreads each feedback over a *credit window* of recent steps; here the window's
steps are the candidate delays ``d = 0 .. credit_window-1``, and the learner works out
which one the teacher has from the feedback itself (``feedback_credit="auto"``), never
being told:

- Every candidate delay keeps its own copy of the learner's tables, learned as if the
  teacher's delay were ``d``: feedback landing now is credited to the step ``d`` back.
  (Grizou et al. keep one model per hypothesis in the same way.)
- A consistent teacher judges the same action in the same state the same way. Each
  candidate counts its *conflicts*: feedback it credits to a (state, action) whose last
  credited feedback had the other sign. The candidate with the fewest conflicts is the
  teacher's delay (ties: the shortest), and the learner acts on its tables.

Under an on-time, consistent teacher delay 0 never conflicts, so the learner acts on
exactly the tables the paper's rule learns, step for step. A teacher who errs makes
every candidate conflict; the wrong delays conflict more.

The functions below work on arrays a learner's state holds (see ``feedback`` and
``svfb``): ``steps`` int64 ``[W, 3]`` the (state, signal, action) of the last ``W``
steps, a ring; ``clock`` int64 ``[1]`` steps remembered; ``signs`` int8 ``[W, S, A]`` the
last sign each candidate credited to each pair; ``conflicts`` int64 ``[W]``; ``best``
int64 ``[1]`` the candidate acted on. With ``"none"`` every one has ``W = 0`` rows.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba import njit

from svfb.compiled import step_function
from svfb.learners.base import LearnerParams

FEEDBACK_CREDITS: tuple[str, ...] = ("none", "auto")
"""The values of a learner's ``feedback_credit`` setting, in the order the compiled code numbers them."""

AUTO = 1.0
"""``params.feedback_credit`` of ``"auto"`` (its index in :data:`FEEDBACK_CREDITS`)."""

_STATE, _SIGNAL, _ACTION = 0, 1, 2  # columns of ``steps``


class CreditConfig(Protocol):
    """A learner's config with a ``credit_window`` setting (FB's, SVFB's)."""

    @property
    def credit_window(self) -> float: ...
    def require(self, setting: str, ok: bool, expected: str) -> None: ...


def check_credit(config: CreditConfig) -> None:
    """The range of ``credit_window`` (``feedback_credit`` is checked as a choice)."""
    window = config.credit_window
    config.require(
        "credit_window", window == int(window) and 1 <= window <= 16, "a whole 1 to 16 steps"
    )


@njit(cache=True, nogil=True)
def candidate_delays(params: LearnerParams) -> int:
    """How many delays the learner weighs: ``credit_window`` with ``"auto"``, none otherwise."""
    return int(params.credit_window) if params.feedback_credit == AUTO else 0


@njit(cache=True, nogil=True)
def recent_steps(window: int) -> np.ndarray:
    """``[W, 3]`` room for the last ``W`` steps; ``clock`` says which rows hold one."""
    return np.zeros((window, 3), np.int64)


@njit(cache=True, nogil=True)
def new_counter() -> np.ndarray:
    """``int64 [1]`` at 0."""
    return np.zeros(1, np.int64)


@njit(cache=True, nogil=True)
def new_conflicts(window: int) -> np.ndarray:
    """``int64 [W]`` at 0: no candidate delay has conflicted yet."""
    return np.zeros(window, np.int64)


@njit(cache=True, nogil=True)
def new_signs(window: int, n_states: int, n_actions: int) -> np.ndarray:
    """``int8 [W, S, A]`` at 0: no feedback credited yet."""
    return np.zeros((window, n_states, n_actions), np.int8)


@njit(cache=True, nogil=True)
def candidate_tables(window: int, n_rows: int, n_columns: int, value: float) -> np.ndarray:
    """``[W, rows, columns]`` at ``value``: one copy of a learner's table per candidate delay."""
    tables = np.empty((window, n_rows, n_columns))
    tables[:] = value
    return tables


@step_function
def remember_step(steps: np.ndarray, clock: np.ndarray, s: int, g: int, a: int) -> None:
    """Keep the step just taken (state, recalled signal, action) as the newest of the ring."""
    slot = clock[0] % steps.shape[0]
    steps[slot, _STATE] = s
    steps[slot, _SIGNAL] = g
    steps[slot, _ACTION] = a
    clock[0] += 1


@step_function
def step_back(steps: np.ndarray, clock: np.ndarray, d: int) -> int:
    """The ring's row of the step ``d`` before the newest; -1 if the run has no such step."""
    if d >= clock[0]:
        return -1
    return (clock[0] - 1 - d) % steps.shape[0]


@step_function
def credit_candidates(
    steps: np.ndarray, clock: np.ndarray, tables: np.ndarray, row: int, alpha: float, r: float
) -> None:
    """Each candidate ``d``'s table learns ``r`` for the step ``d`` back.

    The table's row is that step's state (``row`` 0) or recalled signal (``row`` 1; a
    step without one is left out); its column is the step's action. The update is
    Algorithm 1's, ``Q += alpha (r - Q)``.
    """
    for d in range(tables.shape[0]):
        slot = step_back(steps, clock, d)
        if slot < 0:
            continue
        i = steps[slot, row]
        if i < 0:
            continue
        a = steps[slot, _ACTION]
        tables[d, i, a] += alpha * (r - tables[d, i, a])


@step_function
def weigh_delays(
    steps: np.ndarray,
    clock: np.ndarray,
    signs: np.ndarray,
    conflicts: np.ndarray,
    best: np.ndarray,
    r: float,
) -> bool:
    """Count each candidate's conflict with feedback ``r``; return whether the best one changed."""
    sign = 1 if r > 0.0 else -1
    for d in range(signs.shape[0]):
        slot = step_back(steps, clock, d)
        if slot < 0:
            continue
        s = steps[slot, _STATE]
        a = steps[slot, _ACTION]
        if signs[d, s, a] == -sign:
            conflicts[d] += 1
        signs[d, s, a] = sign
    chosen = 0
    for d in range(1, conflicts.shape[0]):
        if conflicts[d] < conflicts[chosen]:
            chosen = d
    changed = chosen != best[0]
    best[0] = chosen
    return changed


@step_function
def follow_best(
    steps: np.ndarray,
    clock: np.ndarray,
    tables: np.ndarray,
    acting: np.ndarray,
    row: int,
    best: int,
    changed: bool,
) -> None:
    """Make ``acting`` the best candidate's table: whole after a change, else the entry it just learned."""
    if changed:
        # Loops, not a slice: per-step code runs without reference counting (no views).
        for i in range(acting.shape[0]):
            for a in range(acting.shape[1]):
                acting[i, a] = tables[best, i, a]
        return
    slot = step_back(steps, clock, best)
    if slot < 0:
        return
    i = steps[slot, row]
    if i >= 0:
        a = steps[slot, _ACTION]
        acting[i, a] = tables[best, i, a]


@step_function
def learn_with_credit(
    steps: np.ndarray,
    clock: np.ndarray,
    signs: np.ndarray,
    conflicts: np.ndarray,
    best: np.ndarray,
    tables: np.ndarray,
    acting: np.ndarray,
    row: int,
    alpha: float,
    r: float,
) -> bool:
    """Remembering is the caller's; credit ``r`` to every candidate, weigh them, follow the best.

    Returns whether the best candidate changed (a learner with a second table follows
    it with :func:`follow_best` too).
    """
    credit_candidates(steps, clock, tables, row, alpha, r)
    changed = weigh_delays(steps, clock, signs, conflicts, best, r)
    follow_best(steps, clock, tables, acting, row, best[0], changed)
    return changed
