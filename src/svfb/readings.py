"""Plausible readings of what the paper leaves undefined, each a function of a step record.

Table I counts "discovered states" and "learned Q-values", and Section IV says when a
model "converges", without defining any of them. Each reading here is one stated
definition; ``docs/decisions.md`` says which one is the default for each row, and why.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal, get_args

import numpy as np

from svfb.errors import ConfigError
from svfb.learners import LEARNERS
from svfb.metrics import RunMetrics, run_metrics, trial_correctness
from svfb.record import StepRecord
from svfb.tasks.finite import FiniteTask
from svfb.teacher import plan_intended_actions
from svfb.world import Outcome

# --- #states ---------------------------------------------------------------------------

STATE_READINGS = ("acted-in", "perceived")
"""acted-in: distinct states the robot chose an action in.
perceived: those, and the state each trial ends in after its final placement."""
DEFAULT_STATE_READING = "perceived"
"""Table I's #states (docs/decisions.md: its values per state come out 7 vs 3)."""
STATE_DEFINITIONS = {
    "acted-in": "distinct perceived states the robot chose an action in",
    "perceived": (
        "distinct perceived states, counting the state each trial ends in after its final placement"
    ),
}


def states_acted_in(record: StepRecord) -> np.ndarray:
    """``int [R]``: distinct perceived states each run chose an action in."""
    pairs = _distinct_pairs(record, record.state)
    return np.bincount(pairs // _n_codes(record.state), minlength=record.n_runs)


def state_after(task: FiniteTask) -> np.ndarray:
    """``int32 [S, A]``: the perceived state an action leads to, -1 where it depends on the world.

    The sorting task's perceived dynamics are deterministic except for a picture, which
    reveals what was not perceived; a placement always leads to one perceived state.
    """
    n_states, n_actions = task.n_states, task.n_actions
    result = np.full((n_states, n_actions), -2, np.int64)  # -2: no world seen yet
    for w in range(task.n_worlds):
        s = task.observation[w]
        for a in range(n_actions):
            outcomes = task.next_world[w, a][task.probability[w, a] > 0]
            for following in task.observation[outcomes]:
                if result[s, a] == -2:
                    result[s, a] = following
                elif result[s, a] != following:
                    result[s, a] = -1
    return np.where(result == -2, -1, result).astype(np.int32)


def ending_states(record: StepRecord, task: FiniteTask) -> np.ndarray:
    """``int32 [n_steps]``: the state each placement that ended a trial led to, -1 elsewhere."""
    after = state_after(task)
    placed = (record.outcome == Outcome.SUCCEEDED) | (record.outcome == Outcome.FAILED)
    result = np.full(record.n_steps, -1, np.int32)
    result[placed] = after[record.state[placed], record.action[placed]]
    return result


def states_perceived(record: StepRecord, task: FiniteTask) -> np.ndarray:
    """``int [R]``: distinct perceived states, counting the state after each trial's final placement."""
    ended = ending_states(record, task)
    run_of_step = _run_of_step(record)
    placed = ended >= 0
    runs = np.concatenate([run_of_step, run_of_step[placed]])
    states = np.concatenate([record.state, ended[placed]]).astype(np.int64)
    n_codes = task.n_states
    pairs = np.unique(runs * n_codes + states)
    return np.bincount(pairs // n_codes, minlength=record.n_runs)


def state_reading(name: str, record: StepRecord, task: FiniteTask) -> np.ndarray:
    """The #states row under reading ``name`` (one of :data:`STATE_READINGS`)."""
    if name == "acted-in":
        return states_acted_in(record)
    if name == "perceived":
        return states_perceived(record, task)
    raise ConfigError(f"unknown #states reading {name!r}; known: {', '.join(STATE_READINGS)}")


# --- #Q-values -------------------------------------------------------------------------

Q_VALUE_READINGS = ("moved", "written")
"""moved: Task Model entries whose value differs from the initial one at the end of the run.
written: Task Model entries any update wrote, Algorithm 1's line-8 transfer included."""
DEFAULT_Q_VALUE_READING = "written"
"""Table I's #Q-values (docs/decisions.md: the only reading with SVFB above FB in both conditions)."""
Q_VALUE_DEFINITIONS = {
    "moved": "Task Model entries whose value differs from the initial 0.5 at the end of the run",
    "written": (
        "Task Model entries any update wrote, Algorithm 1's line-8 transfer (all actions of a"
        " state with a recalled signal) included"
    ),
}


def q_values_moved(record: StepRecord) -> np.ndarray:
    """``int [R]``: Task Model entries moved from their initial value, as the engine counts them.

    A transfer from a Teaching Model row still at its initial values writes entries
    without moving them, so this is at most :func:`q_values_written`.
    """
    return record.q_values_learned.astype(np.int64)


def q_values_written(record: StepRecord, learner: str, n_actions: int) -> np.ndarray:
    """``int [R]``: Task Model entries some update wrote during the run.

    Semantics of the learners, by their flags (``svfb.learners``): a step writes
    ``Q^S[s, a]`` for the action taken when it has a reward (feedback given, for a learner
    that uses feedback; always, for one that learns from the goal-based reward), and, for
    a learner that ``transfers_recalled_values`` (svfb, svrl), ``Q^S[s, ·]`` for every
    action when the state has a recalled signal (line 8 of Algorithm 1).

    Args:
        record: the step record.
        learner: the learner's registered name (``"svfb"``, ``"fb"``, ...).
        n_actions: the task's number of actions.
    """
    config = LEARNERS[learner]
    run_of_step = _run_of_step(record).astype(np.int64)
    # A goal-based reward is given on every step, whatever the teacher does.
    rewarded = record.feedback != 0 if config.uses_feedback else np.ones(record.n_steps, bool)
    cells = [(run_of_step[rewarded], record.state[rewarded], record.action[rewarded])]
    if config.transfers_recalled_values:
        transferred = record.recalled >= 0
        runs, states = run_of_step[transferred], record.state[transferred]
        for a in range(n_actions):
            cells.append((runs, states, np.full(len(states), a)))
    runs = np.concatenate([c[0] for c in cells])
    states = np.concatenate([c[1] for c in cells]).astype(np.int64)
    actions = np.concatenate([c[2] for c in cells]).astype(np.int64)
    n_states = int(record.state.max()) + 1 if record.n_steps else 1
    codes = np.unique((runs * n_states + states) * n_actions + actions)
    return np.bincount(codes // (n_states * n_actions), minlength=record.n_runs)


def q_value_reading(name: str, record: StepRecord, learner: str, n_actions: int) -> np.ndarray:
    """The #Q-values row under reading ``name`` (one of :data:`Q_VALUE_READINGS`)."""
    if name == "moved":
        return q_values_moved(record)
    if name == "written":
        return q_values_written(record, learner, n_actions)
    raise ConfigError(f"unknown #Q-values reading {name!r}; known: {', '.join(Q_VALUE_READINGS)}")


# --- convergence -----------------------------------------------------------------------

ConvergenceReading = Literal[
    "every-action-intended",
    "correct-placement",
    "shortest-placement",
    "first-intended-trial",
    "settled-path",
]
CONVERGENCE_READINGS: tuple[ConvergenceReading, ...] = get_args(ConvergenceReading)
"""When a trial counts as done right, and so when a run has converged:
every-action-intended: every action was the teacher's intended one (docs/sorting-task.md);
correct-placement: the trial ended with a correct placement, however long it took;
shortest-placement: a correct placement within the shortest path's length;
first-intended-trial: the steps before the run's first trial of intended actions only
(learning "converges" once it has done the task right once);
settled-path: a correct placement in as many steps as the run's last trial from the same
first state takes (behaviour has stopped changing, on whatever path it settled)."""
DEFAULT_CONVERGENCE_READING: ConvergenceReading = "every-action-intended"
"""The one reading of every study, figure and table (docs/decisions.md, "What converged
means"): decided from the paper's words and the task specification, not from the fit. A
run that still makes a wrong action in a later trial cannot pass it."""
CONVERGENCE_DEFINITIONS: dict[str, str] = {
    "every-action-intended": "every action of the trial was the teacher's intended one",
    "correct-placement": "the trial ended with a correct placement, however long it took",
    "shortest-placement": "a correct placement within the teacher's shortest path's length",
    "first-intended-trial": "converged at the run's first trial of intended actions only",
    "settled-path": (
        "a correct placement in as many steps as the run's last trial from the same first state"
    ),
}
"""One line per convergence reading: when a trial counts as done right."""


def shortest_steps(task: FiniteTask, intended: np.ndarray | None = None) -> np.ndarray:
    """``float [S]``: the length of the teacher's shortest path to a correct placement.

    The path is the teacher's intended one (``docs/sorting-task.md``): it never places an
    object it has not identified, so with TakePicture it is 5 steps from a trial start,
    not the 4 a lucky unseen placement would take. A perceived state stands for every
    world state behind it; its length is the longest of theirs. Inf where the intended
    path does not reach a correct placement within the task's time limit.

    Args:
        task: the task.
        intended: the teacher's intended action per state (default: planned from the task).
    """
    if intended is None:
        intended = plan_intended_actions(task)
    likeliest = np.argmax(task.probability, axis=2)  # [W, A]: the sorting task has one outcome
    worlds = np.arange(task.n_worlds)
    length = np.full(task.n_worlds, np.inf)
    current = worlds.copy()
    going = np.ones(task.n_worlds, bool)
    for steps in range(1, task.time_limit + 1):
        a = intended[task.observation[current]]
        k = likeliest[current, a]
        ends = task.terminal[current, a, k]
        right = ends & task.success[current, a, k]
        length[going & right] = steps
        going &= ~ends
        current = task.next_world[current, a, k]
        if not going.any():
            break
    result = np.full(task.n_states, -np.inf)
    np.maximum.at(result, task.observation, length)
    return np.where(np.isneginf(result), np.inf, result)


def trial_outcomes(record: StepRecord) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``[R, T]`` arrays: each trial's first state, its length, and whether it ended correctly.

    A trial with no recorded step has first state -1, length 0 and no success.
    """
    n_runs, n_trials = record.n_runs, record.n_trials
    key = _run_of_step(record).astype(np.int64) * n_trials + record.trial
    length = np.bincount(key, minlength=n_runs * n_trials)
    first = np.full(n_runs * n_trials, -1, np.int64)
    starts = (
        np.flatnonzero(np.r_[True, key[1:] != key[:-1]]) if record.n_steps else np.zeros(0, int)
    )
    first[key[starts]] = record.state[starts]
    succeeded = np.zeros(n_runs * n_trials, bool)
    succeeded[key[record.outcome == Outcome.SUCCEEDED]] = True
    shape = (n_runs, n_trials)
    return first.reshape(shape), length.reshape(shape), succeeded.reshape(shape)


def trials_done_right(record: StepRecord, reading: str, task: FiniteTask | None = None):
    """``bool [R, T]``: whether each trial counts as done right under ``reading``.

    ``task`` is needed for ``shortest-placement`` only.
    """
    if reading in ("every-action-intended", "first-intended-trial"):
        return trial_correctness(record)
    first, length, succeeded = trial_outcomes(record)
    if reading == "correct-placement":
        return succeeded
    if reading == "settled-path":
        settled = np.zeros_like(succeeded)
        for run in range(len(first)):
            final_length: dict[int, int] = {}
            for trial in range(first.shape[1] - 1, -1, -1):
                start = int(first[run, trial])
                final_length.setdefault(start, int(length[run, trial]))
                settled[run, trial] = length[run, trial] == final_length[start]
        return succeeded & settled & (first >= 0)
    if reading == "shortest-placement":
        if task is None:
            raise ValueError("the shortest-placement reading needs the task")
        shortest = shortest_steps(task)
        return succeeded & (length <= shortest[np.maximum(first, 0)]) & (first >= 0)
    raise ConfigError(
        f"unknown convergence reading {reading!r}; known: {', '.join(CONVERGENCE_READINGS)}"
    )


def steps_to_convergence(
    record: StepRecord, reading: str = "every-action-intended", task: FiniteTask | None = None
) -> np.ndarray:
    """``float [R]``: each run's steps to convergence under ``reading``; NaN where it never converged.

    For the readings but ``first-intended-trial``: the steps up to and including the
    run's last trial not done right (0 if none), NaN where the last trial is not done
    right. For ``first-intended-trial``: the steps before the first trial done right,
    NaN where there is none.
    """
    done_right = trials_done_right(record, reading, task)
    n_runs, n_trials = done_right.shape
    ends = _trial_ends(record)  # [R, T] steps from the run's start to the end of each trial
    result = np.zeros(n_runs)
    if reading == "first-intended-trial":
        any_right = done_right.any(axis=1)
        first_right = np.argmax(done_right, axis=1)
        before = np.where(first_right > 0, ends[np.arange(n_runs), first_right - 1], 0)
        result = before.astype(float)
        result[~any_right] = np.nan
        return result
    wrong = ~done_right
    has_wrong = wrong.any(axis=1)
    last_wrong = n_trials - 1 - np.argmax(wrong[:, ::-1], axis=1)
    result[has_wrong] = ends[np.flatnonzero(has_wrong), last_wrong[has_wrong]]
    result[has_wrong & (last_wrong == n_trials - 1)] = np.nan
    return result


# --- shared ----------------------------------------------------------------------------


def _trial_ends(record: StepRecord) -> np.ndarray:
    """``int [R, T]``: steps from the run's start through the end of each trial (cumulative)."""
    _, length, _ = trial_outcomes(record)
    return np.cumsum(length, axis=1)


def _run_of_step(record: StepRecord) -> np.ndarray:
    return np.repeat(np.arange(record.n_runs), np.diff(record.run_offsets))


def _n_codes(values: np.ndarray) -> int:
    return int(values.max()) + 1 if values.size else 1


def _distinct_pairs(record: StepRecord, values: np.ndarray) -> np.ndarray:
    n_codes = _n_codes(values)
    return np.unique(_run_of_step(record).astype(np.int64) * n_codes + values.astype(np.int64))


# --- a whole run's metrics under a convergence reading ---------------------------------


def metrics_under_reading(
    record: StepRecord,
    task: FiniteTask,
    reading: str = DEFAULT_CONVERGENCE_READING,
    converged_steps: np.ndarray | None = None,
) -> RunMetrics:
    """:func:`svfb.metrics.run_metrics`, with its "up to convergence" counts under ``reading``.

    Whole-run totals are the same under every reading; steps to convergence and the
    feedback, negative feedback and guidance counted up to it follow the reading, and
    stay NaN for a run that never converged under it. ``converged_steps``, if given, is
    :func:`steps_to_convergence` under ``reading``, already computed.
    """
    base = run_metrics(record, task.undesired)
    if converged_steps is None:
        converged_steps = steps_to_convergence(record, reading, task)
    converged = ~np.isnan(converged_steps)
    run_of_step = _run_of_step(record)
    position = np.arange(record.n_steps) - record.run_offsets[run_of_step]
    before = position < np.where(converged, converged_steps, np.inf)[run_of_step]

    def up_to(flags: np.ndarray) -> np.ndarray:
        values = np.bincount(run_of_step, weights=flags & before, minlength=record.n_runs)
        values[~converged] = np.nan
        return values

    feedback, guidance = up_to(record.feedback != 0), up_to(record.guidance >= 0)
    return replace(
        base,
        converged=converged,
        steps_to_convergence=converged_steps,
        teaching_signals=feedback + guidance,
        feedback=feedback,
        negative_feedback=up_to(record.feedback < 0),
        guidance=guidance,
    )
