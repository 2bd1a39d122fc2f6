"""The compiled kernel: a chunk of runs simulated step by step, GIL-free.

Each step is Algorithm 1's order: the teacher may guide, the learner recalls and
transfers (lines 1-8), acts (line 9), the world moves, the teacher gives feedback or the
task its reward (line 10), and the learner learns (lines 11-14). :mod:`svfb.engine` deals
the runs and hands chunks of them to this kernel on every core.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numba import njit

from svfb.compiled import step_function
from svfb.learners import dispatch
from svfb.learners.base import LearnerParams
from svfb.run_counter import count_step, no_counts, store_counts
from svfb.seeding import counter_uniform, uniform
from svfb.teacher import (
    feedback_signal,
    guidance_signal,
    new_teacher_state,
    restart_teacher_state,
)
from svfb.world import world_step

if TYPE_CHECKING:
    from svfb.record import RunOutputs
    from svfb.teacher import TeacherParams
    from svfb.world import TaskTables


class RunPlan(NamedTuple):
    """Everything the compiled engine needs of a chunk of runs besides the task and the learner."""

    streams: np.ndarray  # uint64 [R]: the chunk's runs, from its first
    start_keys: np.ndarray  # uint64 [R]: each run's key of its trials' start draws
    schedule: np.ndarray  # int32 [R, T] start states given, or [0, T]: drawn
    start_cumulative: np.ndarray  # float64 [W]: running sums of the start probabilities
    start_guide: np.ndarray  # int64 [W]: where a start's search begins (start_guide)
    last_start: int  # the last world state a trial can start in
    n_trials: int
    signal_tables: np.ndarray  # int32 [R, A, synonyms]
    n_signals: int  # guidance signals the learner tells apart (0 without guidance)
    observation: np.ndarray  # int32 [W]
    intended: np.ndarray  # [phases, S] the teacher's intended action
    switch_trial: int  # the first trial of the second phase
    time_limit: int
    told_meanings: bool  # the learner is told what each signal means
    uses_feedback: bool  # the learner's reward is the teacher's feedback
    undesired: np.ndarray  # bool [S]: the task's undesired states, for the run summary
    policy_states: np.ndarray  # int64 [K]: the intended paths' states whose final greedy
    # action is checked (svfb.policy.off_policy_states); none: no greedy policy to check


@step_function
def _drawn_start(
    start_cumulative: np.ndarray,
    start_guide: np.ndarray,
    last_start: int,
    key: np.uint64,
    trial: int,
) -> int:
    """The start world state of ``trial`` drawn from the run's key, as ``deal_runs`` draws it.

    ``task.starts_from_uniforms`` of the draw: ``searchsorted(cumulative, u, "right")``,
    the first world state whose running sum exceeds ``u``. The guide table (see
    :func:`start_guide`) says where to start looking; the two scans make the answer
    exact whatever the rounding of ``u * len(guide)``.
    """
    u = counter_uniform(key, trial)
    n_guides = start_guide.shape[0]
    lo = start_guide[min(int(u * n_guides), n_guides - 1)]
    while lo > 0 and start_cumulative[lo - 1] > u:
        lo -= 1
    while lo < start_cumulative.shape[0] and start_cumulative[lo] <= u:
        lo += 1
    return min(lo, last_start)


def start_guide(start_cumulative: np.ndarray) -> np.ndarray:
    """``int64 [W]``: where the search for a uniform in ``[j / W, (j + 1) / W)`` begins.

    Entry ``j`` is ``searchsorted(cumulative, j / W, "right")``, so a draw is found a step
    or two from its bucket's entry instead of by a binary search at every trial.
    """
    n = start_cumulative.shape[0]
    return np.searchsorted(start_cumulative, np.arange(n) / n, side="right").astype(np.int64)


@step_function
def _tell_meanings(meanings: np.ndarray, signal_table: np.ndarray) -> None:
    """Fill ``meanings[signal] = action`` from a run's ``[A, synonyms]`` signal table."""
    for a in range(signal_table.shape[0]):
        for k in range(signal_table.shape[1]):
            meanings[signal_table[a, k]] = a


def _simulate_runs(
    plan: RunPlan,
    tables: TaskTables,
    learner: LearnerParams,
    teacher_params: TeacherParams,
    recording: bool,
    out: Any,  # StepBuffers, a namedtuple built at import from STEP_COLUMNS (mypy cannot see it)
    runs: RunOutputs,
) -> int:
    """Simulate the runs of ``plan`` (row ``i`` of its tables is the chunk's run ``i``).

    With ``recording``, run ``i``'s steps go end to end into the 1-D step buffers ``out``
    from their start; otherwise ``out`` is not touched. Either way ``runs`` gets each
    run's steps, values learned, summary and, where the plan has states to check, final
    greedy policy's states off the intended one (see RunSummary). Returns how many runs were
    completed: fewer where ``out`` has no room for the next run's steps, whose row of
    ``runs`` is then left as it was.
    """
    # Arrays come out of their tuples once, not at every step.
    schedule = plan.schedule
    scheduled = schedule.shape[0] > 0
    observation = plan.observation
    intended = plan.intended
    undesired = plan.undesired
    policy_states = plan.policy_states
    checks_policy = policy_states.shape[0] > 0
    time_limit = plan.time_limit
    n_states = intended.shape[1]
    n_actions = tables.next_world.shape[2]
    n_outcomes = tables.next_world.shape[3]
    n_trials = plan.n_trials
    out_trial = out.trial
    out_state = out.state
    out_guidance = out.guidance
    out_recalled = out.recalled
    out_action = out.action
    out_intended = out.intended
    out_feedback = out.feedback
    out_reward = out.reward
    out_outcome = out.outcome
    capacity = out_state.shape[0] if recording else 0
    met_in_run = np.empty(max(n_states, undesired.shape[0]), np.int64)
    met_in_run[:] = -1
    position = 0
    if plan.streams.shape[0] == 0:
        return 0
    # The kernel's own per-run arrays are made once and restarted for each run (not the
    # meanings: a learner may keep those).
    stream = np.empty(1, np.uint64)
    teacher = new_teacher_state(plan.signal_tables[0], n_states)
    guided_for = teacher.guided_for
    punished = teacher.punished
    pending = teacher.pending
    clock = teacher.clock
    for run in range(plan.streams.shape[0]):
        stream[0] = plan.streams[run]
        meanings = np.empty(max(plan.n_signals, 1), np.int32)
        meanings[:] = -1
        if plan.told_meanings:
            _tell_meanings(meanings, plan.signal_tables[run])
        state = dispatch.new_state(learner, n_states, n_actions, plan.n_signals, meanings)
        restart_teacher_state(teacher)
        signal_of = plan.signal_tables[run]
        counts = no_counts()
        before = counts  # the counts at the end of the last incorrect trial so far
        bad_steps = 0  # steps through the end of the last incorrect trial so far
        last_bad = -1
        n_correct = 0
        t = 0
        for trial in range(n_trials):
            phase = 1 if trial >= plan.switch_trial else 0
            if scheduled:
                w = schedule[run, trial]
            else:
                w = _drawn_start(
                    plan.start_cumulative,
                    plan.start_guide,
                    plan.last_start,
                    plan.start_keys[run],
                    trial,
                )
            wrong = False
            for step in range(time_limit):
                if recording and position + t >= capacity:
                    return run
                s = observation[w]
                wanted = intended[phase, s]
                given = guidance_signal(
                    teacher_params,
                    signal_of,
                    guided_for,
                    s,
                    dispatch.recalled_signal(state, s),
                    wanted,
                    stream,
                )
                g = dispatch.perceive(learner, state, s, given)
                a = dispatch.choose(learner, state, s, stream)
                u = uniform(stream) if n_outcomes > 1 else 0.0
                moved = world_step(tables, phase, w, a, u, step, time_limit)
                fb_given, fb_value = feedback_signal(
                    teacher_params,
                    punished,
                    pending,
                    clock,
                    s,
                    a,
                    wanted,
                    trial,
                    stream,
                )
                r = fb_value if plan.uses_feedback else moved.reward
                has_reward = fb_given if plan.uses_feedback else True
                dispatch.learn(
                    learner,
                    state,
                    s,
                    g,
                    a,
                    r,
                    has_reward,
                    observation[moved.next_world],
                    moved.ends,
                )
                f = int(fb_value) if fb_given else 0
                if recording:
                    i = position + t
                    out_trial[i] = trial
                    out_state[i] = s
                    out_guidance[i] = given
                    out_recalled[i] = g
                    out_action[i] = a
                    out_intended[i] = wanted
                    out_feedback[i] = f
                    out_reward[i] = moved.reward
                    out_outcome[i] = moved.outcome
                if a != wanted:
                    wrong = True
                counts = count_step(counts, met_in_run, run, s, undesired, f, given)
                t += 1
                w = moved.next_world
                if moved.ends:
                    break
            if wrong:
                last_bad = trial
                bad_steps = t
                before = counts
            else:
                n_correct += 1
        # Not converged (its last trial incorrect): every step counts "before", and the
        # metrics discard those counts as NaN.
        converged = last_bad != n_trials - 1
        runs.steps_to_convergence[run] = float(bad_steps) if converged else np.nan
        store_counts(runs.counts[run], counts, before, n_correct)
        runs.steps[run] = t
        runs.values_learned[run] = dispatch.values_learned(learner, state)
        if checks_policy:
            runs.off_policy[run] = dispatch.off_intended_states(state, policy_states, intended[0])
        position += t
    return plan.streams.shape[0]


_simulate_runs_cached = njit(cache=True, nogil=True)(_simulate_runs)
# A learner registered from outside the package (register_learner) is not compiled into
# the cache: numba keeps one index of every cached signature, and a process that cannot
# import that learner's module could not read the index any more.
_simulate_runs_uncached = njit(cache=False, nogil=True)(_simulate_runs)


def kernel_for(learner_params: LearnerParams) -> Callable[..., int]:
    """The compiled kernel for a learner's params: cached for the package's own learners."""
    packaged = type(learner_params).__module__.startswith("svfb.")
    return _simulate_runs_cached if packaged else _simulate_runs_uncached
