"""The world's side of a step: how a trial ends, and the one compiled world step.

The engine, the interactive session and the Gymnasium environment all move the world
with :func:`world_step`, so an outcome, a trial's end and its reward mean the same in
all three.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np

from svfb.compiled import step_function
from svfb.tasks.finite import FiniteTask


class Outcome(IntEnum):
    """How a step ended its trial (``StepRecord.outcome``)."""

    CONTINUES = 0
    SUCCEEDED = 1
    FAILED = 2
    TRUNCATED = 3


# Plain ints for compiled code, which stores them in an int8 column.
_CONTINUES, _SUCCEEDED, _FAILED, _TRUNCATED = (int(o) for o in Outcome)


class TaskTables(NamedTuple):
    """A task's transition tables by phase (``P`` phases: the relearning study has 2).

    next_world: int32 ``[P, W, A, K]``; cumulative: float64 ``[P, W, A, K]``, running
    sums of the outcome probabilities; reward: float64; terminal, success: bool.
    """

    next_world: np.ndarray
    cumulative: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    success: np.ndarray


def task_tables(phases: list[FiniteTask]) -> TaskTables:
    """The tables of ``phases`` (tasks with the same states, actions and worlds), stacked."""
    return TaskTables(
        next_world=np.stack([p.next_world for p in phases]),
        cumulative=np.stack([p.cumulative_probability for p in phases]),
        reward=np.stack([p.reward for p in phases]),
        terminal=np.stack([p.terminal for p in phases]),
        success=np.stack([p.success for p in phases]),
    )


class WorldStep(NamedTuple):
    """What one action did to the world."""

    outcome_index: int  # which of the task's outcomes k of (world, action) happened
    next_world: int
    ends: bool  # the outcome ends the trial (terminal)
    reward: float  # the task's goal-based reward
    outcome: int  # an Outcome


@step_function
def world_step(
    tables: TaskTables,
    phase: int,
    world: int,
    action: int,
    u: float,
    step_in_trial: int,
    time_limit: int,
) -> WorldStep:
    """Action ``action`` in world state ``world``, outcome drawn by the uniform ``u``.

    ``step_in_trial`` counts from 0; a step at ``time_limit - 1`` or later that does not
    end the trial truncates it.
    """
    row = tables.cumulative[phase, world, action]
    k = 0
    while k < row.shape[0] - 1 and u >= row[k]:
        k += 1
    ends = tables.terminal[phase, world, action, k]
    if ends:
        outcome = _SUCCEEDED if tables.success[phase, world, action, k] else _FAILED
    elif step_in_trial >= time_limit - 1:
        outcome = _TRUNCATED
    else:
        outcome = _CONTINUES
    return WorldStep(
        k,
        tables.next_world[phase, world, action, k],
        ends,
        tables.reward[phase, world, action, k],
        outcome,
    )
