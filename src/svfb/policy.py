"""Where each run ends: its final learned values, and whether their greedy policy is the intended one.

A run can converge (every later trial done right) and still end with values whose greedy
policy would, from some start, take an action the teacher does not intend; or, like many
Q-learning runs, end on a path one step longer than the intended one. This module says,
per run, in how many of the states on the intended paths from every start the greedy
policy of the run's final values is not the intended action (0: the run ends on the
intended policy).

The engine counts this itself at the end of each run, from the learner's own final
values (``StepRecord.off_policy_states``, ``RunSummary.off_policy``), with the same
function (``svfb.learners.dispatch.off_intended_states``). Here a step record alone is
counted again, its final values rebuilt from it: a learner's learning is a function of
what the record holds (the state, the guidance given, the action taken, the feedback or
reward, the next state), so the very learner functions the engine calls
(``svfb.learners.dispatch``) are replayed over the recorded steps; only the choice of
action, the one thing that draws randomness, is taken from the record instead. The
replay is checked against the engine's own count of values learned, run by run.
"""

from __future__ import annotations

import contextlib
import typing
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from svfb.errors import ConfigError
from svfb.learners import dispatch
from svfb.learners.base import LearnerParams
from svfb.record import StepRecord
from svfb.tasks.finite import FiniteTask
from svfb.world import Outcome

if TYPE_CHECKING:
    from svfb.engine import Experiment

UNKNOWN = -1
"""The count of a run whose final values cannot be rebuilt from its record."""

_PERCEIVED: Any = np.int32
"""The engine's type of a perceived state (its observation table's), which the replay
hands the learner too: one compiled specialisation of the learner serves both."""


def has_greedy_policy(experiment: Experiment) -> bool:
    """Whether the learner's greedy choice is the highest of its Task Model values
    (``task_values``) and its learning can be replayed from a step record (it is not told
    the signals' meanings, which the record does not hold). An experiment whose task
    changes during the run has no one intended policy, and is not checked."""
    learner = experiment.learner
    if learner.told_signal_meanings or experiment.changed_task is not None:
        return False
    return "task_values" in _state_fields(learner.params(), experiment.task.n_actions)


def _state_fields(params: LearnerParams, n_actions: int) -> tuple[str, ...]:
    """The fields of the learner's state NamedTuple: from the return type its ``new_state``
    declares, or else from a state built (which compiles ``new_state`` to be called from
    Python, a second or so on a fresh cache, for this question alone)."""
    builder = dispatch.spec_of(type(params)).new_state
    with contextlib.suppress(NameError, TypeError):
        # A numba dispatcher's Python function, or the function itself where numba's
        # compiling is switched off (NUMBA_DISABLE_JIT).
        declared = typing.get_type_hints(getattr(builder, "py_func", builder)).get("return")
        if isinstance(getattr(declared, "_fields", None), tuple):
            return declared._fields  # type: ignore[union-attr]
    meanings = np.full(1, -1, np.int32)
    state = dispatch.new_state(params, 1, n_actions, 1, meanings)
    return getattr(type(state), "_fields", ())  # a NamedTuple of its own


def intended_path_states(task: FiniteTask, intended: np.ndarray) -> np.ndarray:
    """``bool [S]``: the perceived states met when the intended actions are taken from every start.

    Every outcome of positive probability is followed, so in a stochastic task this is
    every state the intended policy can meet.
    """
    on_path = np.zeros(task.n_states, bool)
    seen = np.zeros(task.n_worlds, bool)
    frontier = [int(w) for w in np.flatnonzero(task.start_probability > 0)]
    seen[frontier] = True
    while frontier:
        w = frontier.pop()
        s = int(task.observation[w])
        on_path[s] = True
        a = int(intended[s])
        for k in np.flatnonzero(task.probability[w, a] > 0):
            following = int(task.next_world[w, a, k])
            if not task.terminal[w, a, k] and not seen[following]:
                seen[following] = True
                frontier.append(following)
    return on_path


def off_policy_states(
    record: StepRecord,
    experiment: Experiment,
    trial_starts: np.ndarray | None = None,
    intended: np.ndarray | None = None,
) -> np.ndarray:
    """``int [R]``: per run, the states on the intended paths from every start (see
    :func:`intended_path_states`) where the intended action is not the only one of highest
    final value; 0 where the run ends on the intended greedy policy.

    A tie counts as off the policy: the learner may break it either way. :data:`UNKNOWN`
    (-1) marks a run whose record cannot rebuild its values: without ``trial_starts``, a
    trial cut short by the time limit where the world states consistent with the record
    lead to different next states (e.g. a picture of an object the robot never saw).

    Args:
        record: the runs' step record, simulated from ``experiment``.
        experiment: the setting the record was simulated from.
        trial_starts: ``[R, T]`` the world state each trial started in, as the engine
            dealt them (``svfb.engine.deal_runs(...).starts``): with them every next
            state is known; without, the world states behind each trial's first state
            are followed.
        intended: the intended action per perceived state (default: the teacher's).

    Raises:
        ConfigError: the learner has no greedy policy to check (:func:`has_greedy_policy`).
    """
    if not has_greedy_policy(experiment):
        raise ConfigError(
            f"the {experiment.learner.name} learner has no Task Model greedy policy to check"
            " in this experiment"
        )
    task = experiment.task
    if intended is None:
        intended = experiment.intended_actions()[0]
    on_path = intended_path_states(task, intended)
    order = np.argsort(task.observation, kind="stable")
    worlds_from = np.searchsorted(task.observation[order], np.arange(task.n_states + 1))
    r = record
    if trial_starts is None:
        trial_starts = np.zeros((0, 0), np.int64)
    elif trial_starts.shape != (r.n_runs, r.n_trials):
        raise ConfigError(
            f"trial_starts must be [runs, trials] = [{r.n_runs}, {r.n_trials}],"
            f" got {list(trial_starts.shape)}"
        )
    return _off_policy_states(
        experiment.learner.params(),
        experiment.n_signals,
        experiment.learner.uses_feedback,
        (r.run_offsets, r.trial, r.state, r.guidance, r.recalled, r.action, r.feedback),
        (r.reward, r.outcome, r.q_values_learned),
        (task.observation, task.next_world, task.probability > 0, task.terminal),
        (order.astype(np.int64), worlds_from.astype(np.int64), trial_starts.astype(np.int64)),
        np.flatnonzero(on_path).astype(np.int64),
        np.asarray(intended, np.int64),
    )


@njit(cache=True, nogil=True)
def _next_state(
    belief: np.ndarray,
    size: int,
    a: int,
    ends: bool,
    truncated: bool,
    s_next: int,
    world: tuple[np.ndarray, ...],
) -> tuple[int, int]:
    """Follow action ``a`` from the ``size`` world states of ``belief`` into those consistent
    with what the record shows next: a continuing step's next state ``s_next``, or a trial's
    end (terminal, or cut short). Returns the next perceived state (-1 if it differs between
    them) and the new belief's size; the belief is rewritten in place."""
    observation, next_world, possible, terminal = world
    n_outcomes = next_world.shape[2]
    found = -1
    agreed = True
    new_size = 0
    for j in range(size):
        w = belief[j]
        for k in range(n_outcomes):
            if not possible[w, a, k] or terminal[w, a, k] != (ends and not truncated):
                continue
            following = next_world[w, a, k]
            seen = observation[following]
            if not ends and seen != s_next:
                continue
            if found < 0:
                found = seen
            elif seen != found:
                agreed = False
            duplicate = False
            for m in range(new_size):
                if belief[size + m] == following:
                    duplicate = True
            if not duplicate and size + new_size < belief.shape[0]:
                belief[size + new_size] = following
                new_size += 1
    for m in range(new_size):
        belief[m] = belief[size + m]
    return (found if agreed else -1), new_size


@njit(cache=True, nogil=True)
def _off_policy_states(
    params: LearnerParams,
    n_signals: int,
    uses_feedback: bool,
    steps: tuple[np.ndarray, ...],
    results: tuple[np.ndarray, ...],
    world: tuple[np.ndarray, ...],
    worlds_of: tuple[np.ndarray, ...],
    path_states: np.ndarray,
    intended: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled; tests/test_policy.py checks it against the oracle
    run_offsets, trial, state, guidance, recalled, action, feedback = steps
    reward, outcome, values_learned = results
    _observation, next_world, _possible, _terminal = world
    order, worlds_from, trial_starts = worlds_of
    dealt = trial_starts.shape[0] > 0
    n_states = worlds_from.shape[0] - 1
    n_actions = next_world.shape[1]
    n_runs = run_offsets.shape[0] - 1
    result = np.zeros(n_runs, np.int64)
    meanings = np.empty(max(n_signals, 1), np.int32)
    meanings[:] = -1
    belief = np.empty(2 * next_world.shape[0] * next_world.shape[2], np.int64)
    for run in range(n_runs):
        learner = dispatch.new_state(params, n_states, n_actions, n_signals, meanings)
        known = True
        size = 0
        first, last = run_offsets[run], run_offsets[run + 1] - 1
        for i in range(first, last + 1):
            s = state[i]
            if i == first or trial[i] != trial[i - 1]:  # a trial starts
                if dealt:
                    size = 1
                    belief[0] = trial_starts[run, trial[i]]
                else:  # any world state behind its first state
                    size = worlds_from[s + 1] - worlds_from[s]
                    # A loop, not a slice assignment: numba compiles a slice's shape
                    # check with its formatted error message, seconds of a first run.
                    for j in range(size):
                        belief[j] = order[worlds_from[s] + j]
            ends = i == last
            if not ends:
                ends = trial[i + 1] != trial[i]
            truncated = ends and outcome[i] == Outcome.TRUNCATED
            following = -1 if ends else state[i + 1]
            s_next, size = _next_state(belief, size, action[i], ends, truncated, following, world)
            if s_next < 0:
                known = False
                s_next = s
            # The learner's functions get the engine's argument types (the record keeps
            # narrower ones), so the engine's compiled specialisations serve here too.
            g = dispatch.perceive(params, learner, s, int(guidance[i]))
            if g != recalled[i]:
                known = False
            if uses_feedback:
                r = float(feedback[i])
                has_reward = feedback[i] != 0
            else:
                r = float(reward[i])
                has_reward = True
            dispatch.learn(
                params,
                learner,
                s,
                g,
                int(action[i]),
                r,
                has_reward,
                _PERCEIVED(s_next),
                ends and not truncated,
            )
        if dispatch.values_learned(params, learner) != values_learned[run]:
            known = False
        if not known:
            result[run] = UNKNOWN
            continue
        result[run] = dispatch.off_intended_states(learner, path_states, intended)
    return result
