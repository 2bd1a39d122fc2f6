"""The simulation engine: many runs x trials of (task, teacher, learner) from one seed.

Each step is Algorithm 1's order: the teacher may guide, the learner recalls and
transfers (lines 1-8), acts (line 9), the world moves, the teacher gives feedback or the
task its reward (line 10), and the learner learns (lines 11-14). Everything that
happened goes into a :class:`StepRecord`, from which every metric is computed, or, with
``record=False``, only a :class:`RunSummary` per run that the same metrics come from.

Runs are independent, so they are split into chunks that compiled, GIL-free code runs on
all cores, each chunk dealing its own runs. A run's random streams depend only on the
seed and its index.
"""

from __future__ import annotations

import contextlib
import os
import queue
from collections import namedtuple
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Literal, NamedTuple, overload

import numpy as np
from numba import njit

from svfb.errors import ConfigError
from svfb.learners import dispatch
from svfb.learners.base import LearnerConfig
from svfb.seeding import counter_uniform, counter_words, mix64, run_keys, to_unit, uniform
from svfb.tasks.finite import FiniteTask
from svfb.teacher import (
    TeacherConfig,
    TeacherParams,
    feedback_signal,
    guidance_signal,
    new_teacher_state,
    plan_intended_actions,
)
from svfb.world import Outcome, TaskTables, task_tables, world_step

# How a step ended its trial (StepRecord.outcome): the names predate Outcome and stay.
CONTINUES: int = Outcome.CONTINUES
SUCCEEDED: int = Outcome.SUCCEEDED
FAILED: int = Outcome.FAILED
TRUNCATED: int = Outcome.TRUNCATED

STEP_COLUMNS: dict[str, type[np.generic]] = {
    "trial": np.int32,  # the trial's index within its run
    "state": np.int32,  # perceived state
    "guidance": np.int16,  # signal given by the teacher this step, -1 for none
    "recalled": np.int16,  # signal the learner recalled (Algorithm 1, line 5), -1 for none
    "action": np.int8,
    "intended": np.int8,  # the teacher's intended action
    "feedback": np.int8,  # +1, -1, or 0 where none was given
    "reward": np.float32,  # the task's goal-based reward, whatever the learner used
    "outcome": np.int8,  # an Outcome
}
"""Every column of a step record and its dtype: the one declaration the record, the
engine's buffers, the metrics, a session's replay and the tests derive theirs from."""

STEP_FIELDS = tuple(STEP_COLUMNS)

StepBuffers = namedtuple("StepBuffers", STEP_FIELDS)  # type: ignore[misc]
"""One array per step column: what the compiled engine writes steps into."""


def new_step_buffers(size: int) -> tuple:
    """Uninitialised buffers for ``size`` steps: the engine writes every step it records."""
    return StepBuffers(*(np.empty(size, dtype) for dtype in STEP_COLUMNS.values()))


SUMMARY_COUNTS = (
    "feedback",  # feedback given, whole run
    "negative_feedback",
    "guidance",
    "feedback_before",  # the same three up to convergence
    "negative_feedback_before",
    "guidance_before",
    "states",  # distinct perceived states met
    "undesired_states",  # distinct undesired states met
    "undesired_steps",  # steps in undesired states
    "correct_trials",  # trials whose every action was the intended one
)
"""The per-run counts the engine keeps when it does not record steps (``RunSummary.counts``)."""

(
    _FEEDBACK,
    _NEGATIVE,
    _GUIDANCE,
    _FEEDBACK_BEFORE,
    _NEGATIVE_BEFORE,
    _GUIDANCE_BEFORE,
    _STATES,
    _UNDESIRED_STATES,
    _UNDESIRED_STEPS,
    _CORRECT_TRIALS,
) = range(len(SUMMARY_COUNTS))


@dataclass(frozen=True)
class RunSummary:
    """What :func:`simulate` keeps of each run without its steps: everything metrics need.

    ``steps_to_convergence`` counts steps through the end of the run's last incorrect
    trial (0 if none, NaN if its last trial is incorrect); ``counts[:, i]`` is the
    count ``SUMMARY_COUNTS[i]``, "before" ones up to convergence (the whole run where it
    did not converge). :func:`svfb.metrics.summary_metrics` turns it into ``RunMetrics``.
    """

    steps: np.ndarray  # int64 [R]: steps of each run
    values_learned: np.ndarray  # int32 [R]
    steps_to_convergence: np.ndarray  # float64 [R]
    counts: np.ndarray  # int64 [R, len(SUMMARY_COUNTS)]
    n_trials: int

    @property
    def n_runs(self) -> int:
        return len(self.steps)

    @classmethod
    def empty(cls, n_runs: int, n_trials: int) -> RunSummary:
        return cls(
            np.zeros(n_runs, np.int64),
            np.zeros(n_runs, np.int32),
            np.zeros(n_runs),
            np.zeros((n_runs, len(SUMMARY_COUNTS)), np.int64),
            n_trials,
        )

    def rows(self, first: int, last: int) -> RunOutputs:
        """Views of runs ``first..last-1``, for the compiled engine to fill."""
        return RunOutputs(
            self.steps[first:last],
            self.values_learned[first:last],
            self.steps_to_convergence[first:last],
            self.counts[first:last],
        )


class RunOutputs(NamedTuple):
    """The per-run arrays of a chunk of runs the compiled engine writes (views of a RunSummary)."""

    steps: np.ndarray
    values_learned: np.ndarray
    steps_to_convergence: np.ndarray
    counts: np.ndarray


@dataclass(frozen=True)
class StepRecord:
    """What happened at every step of every run, runs laid end to end.

    Steps of run ``i`` are ``run_offsets[i]:run_offsets[i+1]``. The step columns are
    those of :data:`STEP_COLUMNS` (see there for their meaning and dtype).
    ``q_values_learned`` counts, per run, the learner's values that moved from their
    initial value; what a "value" is, each learner's spec says (``value_meaning``):
    Q-values for most, COACH's preferences, Advise's label counts.
    """

    run_offsets: np.ndarray  # int64 [R+1]
    trial: np.ndarray
    state: np.ndarray
    guidance: np.ndarray
    recalled: np.ndarray
    action: np.ndarray
    intended: np.ndarray
    feedback: np.ndarray
    reward: np.ndarray
    outcome: np.ndarray
    q_values_learned: np.ndarray  # int32 [R]
    n_trials: int

    @property
    def n_runs(self) -> int:
        return len(self.run_offsets) - 1

    @property
    def n_steps(self) -> int:
        return int(self.run_offsets[-1])

    def run(self, i: int) -> dict[str, np.ndarray]:
        """The steps of run ``i`` as a dict of arrays."""
        lo, hi = self.run_offsets[i], self.run_offsets[i + 1]
        return {name: getattr(self, name)[lo:hi] for name in STEP_FIELDS}

    def columns(self) -> dict[str, np.ndarray]:
        """Every step column, by name."""
        return {name: getattr(self, name) for name in STEP_FIELDS}


assert {f.name for f in fields(StepRecord)} >= set(STEP_COLUMNS), "a step column has no field"


@dataclass(frozen=True)
class RunSetup:
    """What each run is dealt before it starts, all drawn from the seed."""

    streams: np.ndarray  # uint64 [R]: the in-engine random stream of each run
    starts: np.ndarray  # int32 [R, T]: the start world state of each trial
    signal_tables: np.ndarray  # int32 [R, A, synonyms]: the teacher's signals for each action


_SETUP_DRAWS = 4  # streams, start states, signal permutations, action orders


def run_stream(seed: int, run: int = 0) -> np.ndarray:
    """The in-engine random stream (``uint64[1]``) of run ``run`` of ``seed``."""
    keys = run_keys(seed, run + 1, _SETUP_DRAWS)[0]
    return mix64(keys[run : run + 1]).copy()


def deal_runs(
    task: FiniteTask,
    teacher: TeacherConfig,
    n_runs: int,
    n_trials: int,
    seed: int,
    starts: np.ndarray | None = None,
    first: int = 0,
) -> RunSetup:
    """Draw the start states, signal meanings and stream of runs ``first..first+n_runs-1``.

    Args:
        starts: an optional ``[R, T]`` (or ``[T]``, shared by all runs) schedule of start
            world states that replaces the task's start distribution; ``R`` rows are
            those of the runs dealt.
        first: the index of the first run dealt (a chunk of runs is dealt on its own).
    """
    dealt = _deal(task, teacher, n_runs, n_trials, seed, starts, first)
    drawn = dealt.schedule
    if starts is None:
        drawn = task.starts_from_uniforms(to_unit(counter_words(dealt.start_keys, n_trials)))
    return RunSetup(dealt.streams, drawn, dealt.signal_tables)


class _Dealt(NamedTuple):
    streams: np.ndarray  # uint64 [R]
    start_keys: np.ndarray  # uint64 [R]: the key of each run's table of start draws
    signal_tables: np.ndarray  # int32 [R, A, synonyms]
    schedule: np.ndarray  # int32 [R, T] the start schedule given, or [0, T]


def _deal(
    task: FiniteTask,
    teacher: TeacherConfig,
    n_runs: int,
    n_trials: int,
    seed: int,
    starts: np.ndarray | None,
    first: int,
) -> _Dealt:
    """What :func:`deal_runs` deals, but the start states only as their keys.

    The compiled engine draws each trial's start from its key as the trial begins
    (``counter_uniform``), the same state ``deal_runs`` draws for it.
    """
    # Counter-based draws: every table below is a function of (seed, run index) only.
    keys = run_keys(seed, n_runs, _SETUP_DRAWS, first)
    stream_keys, start_keys, signal_keys, action_keys = keys
    streams = mix64(stream_keys)
    n_signals = teacher.n_signals(task.n_actions)
    permutations = np.argsort(counter_words(signal_keys, n_signals), axis=1, kind="stable")
    action_orders = np.argsort(counter_words(action_keys, task.n_actions), axis=1, kind="stable")
    tables = teacher.signal_tables(task.n_actions, permutations, action_orders)
    if starts is None:
        schedule = np.zeros((0, n_trials), np.int32)
    else:
        starts = np.asarray(starts, np.int32)
        schedule = np.broadcast_to(starts, (n_runs, n_trials)).copy()
        if schedule.size and (schedule.min() < 0 or schedule.max() >= task.n_worlds):
            raise ConfigError("start schedule holds a world state out of range")
    return _Dealt(streams, start_keys, tables, schedule)


class RunPlan(NamedTuple):
    """Everything the compiled engine needs of a chunk of runs besides the task and the learner."""

    streams: np.ndarray  # uint64 [R]: the chunk's runs, from its first
    start_keys: np.ndarray  # uint64 [R]: each run's key of its trials' start draws
    schedule: np.ndarray  # int32 [R, T] start states given, or [0, T]: drawn
    start_cumulative: np.ndarray  # float64 [W]: running sums of the start probabilities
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


def _simulate_runs(  # noqa: C901
    plan: RunPlan,
    tables: TaskTables,
    learner: tuple,
    teacher_params: TeacherParams,
    recording: bool,
    out: Any,  # StepBuffers, a namedtuple built at import from STEP_COLUMNS (mypy cannot see it)
    runs: RunOutputs,
) -> int:
    """Simulate the runs of ``plan`` (row ``i`` of its tables is the chunk's run ``i``).

    With ``recording``, run ``i``'s steps go end to end into the 1-D step buffers ``out``,
    which must hold exactly the chunk's steps; otherwise ``out`` is not touched. Either
    way ``runs`` gets each run's steps, values learned and summary (see RunSummary).
    Returns how many runs were completed (fewer only if ``out`` is too short).
    """
    # Arrays come out of their tuples once, not at every step.
    schedule = plan.schedule
    scheduled = schedule.shape[0] > 0
    start_keys = plan.start_keys
    start_cumulative = plan.start_cumulative
    signal_tables = plan.signal_tables
    observation = plan.observation
    intended = plan.intended
    undesired = plan.undesired
    time_limit = plan.time_limit
    n_states = intended.shape[1]
    n_actions = tables.next_world.shape[2]
    n_outcomes = tables.next_world.shape[3]
    n_runs = plan.streams.shape[0]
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
    # The run that last met each state: no table to clear between runs.
    met_in_run = np.empty(max(n_states, undesired.shape[0]), np.int64)
    met_in_run[:] = -1
    position = 0
    for run in range(n_runs):
        stream = np.empty(1, np.uint64)
        stream[0] = plan.streams[run]
        meanings = np.empty(max(plan.n_signals, 1), np.int32)
        meanings[:] = -1
        if plan.told_meanings:
            for a in range(n_actions):
                for k in range(signal_tables.shape[2]):
                    meanings[signal_tables[run, a, k]] = a
        state = dispatch.new_state(learner, n_states, n_actions, plan.n_signals, meanings)
        teacher = new_teacher_state(signal_tables[run], n_states)
        signal_of = teacher.signal_of
        guided_for = teacher.guided_for
        punished = teacher.punished
        pending = teacher.pending
        clock = teacher.clock
        n_feedback = 0
        n_negative = 0
        n_guidance = 0
        # The counts at the end of the last incorrect trial so far: up to convergence.
        bad_steps = 0
        bad_feedback = 0
        bad_negative = 0
        bad_guidance = 0
        last_bad = -1
        n_undesired_steps = 0
        n_states_met = 0
        n_undesired_met = 0
        n_correct = 0
        t = 0
        for trial in range(n_trials):
            phase = 1 if trial >= plan.switch_trial else 0
            if scheduled:
                w = schedule[run, trial]
            else:
                # task.starts_from_uniforms of the draw: searchsorted(cumulative, u, "right").
                u = counter_uniform(start_keys[run], trial)
                lo = 0
                hi = start_cumulative.shape[0]
                while lo < hi:
                    middle = (lo + hi) // 2
                    if start_cumulative[middle] <= u:
                        lo = middle + 1
                    else:
                        hi = middle
                w = min(lo, plan.last_start)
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
                    teacher_params, punished, pending, clock, s, a, wanted, trial, stream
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
                if f != 0:
                    n_feedback += 1
                if f < 0:
                    n_negative += 1
                if given >= 0:
                    n_guidance += 1
                if undesired[s]:
                    n_undesired_steps += 1
                if met_in_run[s] != run:
                    met_in_run[s] = run
                    n_states_met += 1
                    if undesired[s]:
                        n_undesired_met += 1
                t += 1
                w = moved.next_world
                if moved.ends:
                    break
            if wrong:
                last_bad = trial
                bad_steps = t
                bad_feedback = n_feedback
                bad_negative = n_negative
                bad_guidance = n_guidance
            else:
                n_correct += 1
        counts = runs.counts[run]
        counts[_STATES] = n_states_met
        counts[_UNDESIRED_STATES] = n_undesired_met
        counts[_UNDESIRED_STEPS] = n_undesired_steps
        counts[_CORRECT_TRIALS] = n_correct
        counts[_FEEDBACK] = n_feedback
        counts[_NEGATIVE] = n_negative
        counts[_GUIDANCE] = n_guidance
        if last_bad == n_trials - 1:
            # Not converged: every step counts "before" (the metrics discard them as NaN).
            runs.steps_to_convergence[run] = np.nan
            counts[_FEEDBACK_BEFORE] = n_feedback
            counts[_NEGATIVE_BEFORE] = n_negative
            counts[_GUIDANCE_BEFORE] = n_guidance
        else:
            runs.steps_to_convergence[run] = float(bad_steps)
            counts[_FEEDBACK_BEFORE] = bad_feedback
            counts[_NEGATIVE_BEFORE] = bad_negative
            counts[_GUIDANCE_BEFORE] = bad_guidance
        runs.steps[run] = t
        runs.values_learned[run] = dispatch.values_learned(learner, state)
        position += t
    return n_runs


_simulate_runs_cached = njit(cache=True, nogil=True)(_simulate_runs)
# A learner registered from outside the package (register_learner) is not compiled into
# the cache: numba keeps one index of every cached signature, and a process that cannot
# import that learner's module could not read the index any more.
_simulate_runs_uncached = njit(cache=False, nogil=True)(_simulate_runs)


def compile_ahead(experiments: Iterable[Experiment]) -> None:
    """Compile the engine for every distinct learner of ``experiments`` at once, in
    processes side by side, into numba's cache, so that the first run of many learners
    does not compile them one after another.

    A learner compiled this way before (a marker beside the cache says so), one from
    outside the package (never cached) and a single learner (as fast here) are skipped,
    and so is a process running other threads that are not daemons (a server's), which
    cannot fork safely (a progress display's refresh thread is a daemon and does no harm).
    """
    import multiprocessing
    import threading

    import numba

    folder = numba.config.CACHE_DIR  # type: ignore[attr-defined]
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if not folder or any(not t.daemon for t in others):
        return
    todo: dict[str, tuple[Experiment, Path]] = {}
    for experiment in experiments:
        params_type = type(experiment.learner.params())
        if not params_type.__module__.startswith("svfb."):
            continue
        marker = Path(folder) / f"svfb-engine-{params_type.__qualname__}.compiled"
        if params_type.__qualname__ not in todo and not marker.exists():
            todo[params_type.__qualname__] = (experiment, marker)
    if len(todo) < 2:
        return
    _AHEAD.clear()
    _AHEAD.extend(
        replace(experiment, n_trials=1, switch_trial=None if experiment.changed_task is None else 1)
        for experiment, _ in todo.values()
    )
    # Forked children share the imported modules, so each starts compiling at once.
    context = multiprocessing.get_context("fork")
    try:
        with context.Pool(min(len(todo), os.cpu_count() or 1)) as pool:
            pool.map(_compile_one, range(len(_AHEAD)))
    finally:
        _AHEAD.clear()
    for _, marker in todo.values():
        with contextlib.suppress(OSError):
            marker.touch()


_AHEAD: list[Experiment] = []
"""The experiments :func:`compile_ahead` hands its forked children, by index."""


def _compile_one(index: int) -> None:
    simulate(_AHEAD[index], 1, workers=1, record=False)


def _kernel_for(learner_params: tuple) -> Callable[..., int]:
    packaged = type(learner_params).__module__.startswith("svfb.")
    return _simulate_runs_cached if packaged else _simulate_runs_uncached


@dataclass(frozen=True)
class Experiment:
    """One (task, learner, teacher) setting to simulate.

    Args:
        task: the task learned.
        learner: the learner's config.
        teacher: the simulated teacher.
        n_trials: trials per run.
        changed_task: an optional second task, same states and actions, that replaces
            ``task`` from trial ``switch_trial`` on (the relearning study).
        switch_trial: the first trial of ``changed_task``.
    """

    task: FiniteTask
    learner: LearnerConfig
    teacher: TeacherConfig = TeacherConfig()
    n_trials: int = 200
    changed_task: FiniteTask | None = None
    switch_trial: int | None = None

    def validate(self) -> None:
        if self.n_trials < 1:
            raise ConfigError(f"n_trials must be at least 1, got {self.n_trials}")
        self.learner.validate()
        self.teacher.validate()
        if self.changed_task is not None:
            other = self.changed_task
            if (other.n_states, other.n_actions, other.n_worlds) != (
                self.task.n_states,
                self.task.n_actions,
                self.task.n_worlds,
            ):
                raise ConfigError(
                    "changed_task must have the same states, actions and world states"
                )
            if self.switch_trial is None or not 0 <= self.switch_trial <= self.n_trials:
                raise ConfigError("switch_trial must be a trial index when changed_task is given")

    @property
    def phases(self) -> list[FiniteTask]:
        return [self.task] if self.changed_task is None else [self.task, self.changed_task]

    def intended_actions(self) -> np.ndarray:
        """``[phases, S]`` the teacher's intended action in each phase."""
        return np.stack(
            [plan_intended_actions(t, self.teacher.planning_discount) for t in self.phases]
        )

    @property
    def n_signals(self) -> int:
        return self.teacher.n_signals(self.task.n_actions) if self.learner.uses_guidance else 0


@overload
def simulate(
    experiment: Experiment,
    n_runs: int,
    seed: int = ...,
    starts: np.ndarray | None = ...,
    workers: int | None = ...,
    chunk_size: int | None = ...,
    progress: Callable[[int], None] | None = ...,
    record: Literal[True] = ...,
    first_run: int = ...,
) -> StepRecord: ...


@overload
def simulate(
    experiment: Experiment,
    n_runs: int,
    seed: int = ...,
    starts: np.ndarray | None = ...,
    workers: int | None = ...,
    chunk_size: int | None = ...,
    progress: Callable[[int], None] | None = ...,
    *,
    record: Literal[False],
    first_run: int = ...,
) -> RunSummary: ...


def simulate(
    experiment: Experiment,
    n_runs: int,
    seed: int = 0,
    starts: np.ndarray | None = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: Callable[[int], None] | None = None,
    record: bool = True,
    first_run: int = 0,
) -> StepRecord | RunSummary:
    """Simulate ``n_runs`` independent runs: their step record, or only their summary.

    Args:
        experiment: the setting.
        n_runs: number of runs.
        seed: the one seed every run's randomness comes from.
        starts: an optional start-state schedule (see :func:`deal_runs`).
        workers: threads to use (default: every core).
        chunk_size: runs per unit of parallel work (default: chosen from ``n_runs``).
        progress: called with the number of runs just finished.
        record: return the :class:`StepRecord`; with ``False``, a :class:`RunSummary`
            computed as the runs go, in memory that grows with the runs, not the steps
            (``svfb.metrics.summary_metrics`` gives the same metrics as ``run_metrics``).
        first_run: the index of the first run: runs ``first_run..first_run+n_runs-1``
            are simulated, the same runs as in one call for all of them (for a big
            simulation taken a block of runs at a time).
    """
    if n_runs < 1:
        raise ConfigError(f"the number of runs must be at least 1, got {n_runs}")
    if first_run < 0:
        raise ConfigError(f"the first run's index must be non-negative, got {first_run}")
    experiment.validate()
    if starts is not None:
        starts = np.asarray(starts, np.int32)
        if starts.ndim == 2 and starts.shape[0] != n_runs:
            raise ConfigError(f"start schedule has {starts.shape[0]} rows for {n_runs} runs")
        if starts.size and (starts.min() < 0 or starts.max() >= experiment.task.n_worlds):
            raise ConfigError("start schedule holds a world state out of range")
    job = _Job.of(experiment, seed, starts, first_run)
    n_workers = workers or os.cpu_count() or 1
    if chunk_size is None:
        # Large enough to amortise the per-call overhead, small enough to keep every
        # worker busy and the progress display moving.
        chunk_size = max(8, min(256, -(-n_runs // (4 * n_workers))))
    bounds = [(lo, min(lo + chunk_size, n_runs)) for lo in range(0, n_runs, chunk_size)]
    summary = RunSummary.empty(n_runs, experiment.n_trials)
    if not record:
        _each_chunk(
            bounds, n_workers, lambda lo, hi: job.run(lo, hi, summary.rows(lo, hi)), progress
        )
        return summary
    # Twice through the runs: first their lengths, then their steps, each run's written
    # once where it belongs in a record allocated to its exact size. A run is a
    # function of the seed and its index, so the second pass repeats the first exactly.
    half = None if progress is None else _halves(progress, first=True)
    _each_chunk(bounds, n_workers, lambda lo, hi: job.run(lo, hi, summary.rows(lo, hi)), half)
    offsets = np.zeros(n_runs + 1, np.int64)
    np.cumsum(summary.steps, out=offsets[1:])
    columns = new_step_buffers(int(offsets[-1]))

    def record_chunk(lo: int, hi: int) -> None:
        buffers = StepBuffers(*(column[offsets[lo] : offsets[hi]] for column in columns))
        job.run(lo, hi, RunSummary.empty(hi - lo, experiment.n_trials).rows(0, hi - lo), buffers)

    rest = None if progress is None else _halves(progress, first=False)
    _each_chunk(bounds, n_workers, record_chunk, rest)
    return StepRecord(
        run_offsets=offsets,
        q_values_learned=summary.values_learned,
        n_trials=experiment.n_trials,
        **dict(zip(STEP_FIELDS, columns, strict=True)),
    )


def _halves(progress: Callable[[int], None], first: bool) -> Callable[[int], None]:
    """Half of each chunk's runs to ``progress`` (the first half or the rest): two passes count once."""
    if first:
        return lambda n: progress(n // 2)
    return lambda n: progress(n - n // 2)


def _each_chunk(
    bounds: Sequence[tuple[int, int]],
    n_workers: int,
    run_chunk: Callable[[int, int], None],
    progress: Callable[[int], None] | None,
) -> None:
    """``run_chunk(lo, hi)`` for every chunk, on ``n_workers`` threads taking chunks in turn."""
    todo: queue.SimpleQueue[tuple[int, int]] = queue.SimpleQueue()
    for bound in bounds:
        todo.put(bound)

    def work() -> None:
        while True:
            try:
                lo, hi = todo.get_nowait()
            except queue.Empty:
                return
            run_chunk(lo, hi)
            if progress is not None:
                progress(hi - lo)

    n_workers = min(n_workers, len(bounds))
    if n_workers <= 1:
        work()
        return
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        for future in [pool.submit(work) for _ in range(n_workers)]:
            future.result()


@dataclass(frozen=True)
class _Job:
    """One experiment's runs, any chunk of which the compiled engine runs (threads share it)."""

    experiment: Experiment
    seed: int
    starts: np.ndarray | None
    first_run: int  # the index of the job's run 0
    plan: RunPlan  # the setup fields hold no runs: each chunk deals its own
    tables: TaskTables
    learner: tuple
    teacher: TeacherParams

    @classmethod
    def of(
        cls, experiment: Experiment, seed: int, starts: np.ndarray | None, first_run: int
    ) -> _Job:
        task = experiment.task
        learner = experiment.learner
        plan = RunPlan(
            streams=np.zeros(0, np.uint64),
            start_keys=np.zeros(0, np.uint64),
            schedule=np.zeros((0, experiment.n_trials), np.int32),
            start_cumulative=np.cumsum(task.start_probability),
            last_start=int(np.flatnonzero(task.start_probability > 0)[-1]),
            n_trials=experiment.n_trials,
            signal_tables=np.zeros((0, task.n_actions, 1), np.int32),
            n_signals=experiment.n_signals,
            observation=task.observation,
            intended=experiment.intended_actions(),
            switch_trial=(
                experiment.switch_trial
                if experiment.changed_task is not None and experiment.switch_trial is not None
                else experiment.n_trials
            ),
            time_limit=task.time_limit,
            told_meanings=learner.told_signal_meanings,
            uses_feedback=learner.uses_feedback,
            undesired=task.undesired,
        )
        return cls(
            experiment,
            seed,
            starts,
            first_run,
            plan,
            task_tables(experiment.phases),
            learner.params(),
            experiment.teacher.params(learner.uses_feedback, learner.uses_guidance),
        )

    def run(self, first: int, last: int, runs: RunOutputs, out: tuple | None = None) -> None:
        """Runs ``first..last-1`` into ``runs`` (and their steps into ``out``, if given)."""
        ex = self.experiment
        starts = self.starts
        if starts is not None and starts.ndim == 2:
            starts = starts[first:last]
        dealt = _deal(
            ex.task,
            ex.teacher,
            last - first,
            ex.n_trials,
            self.seed,
            starts,
            self.first_run + first,
        )
        plan = self.plan._replace(
            streams=dealt.streams,
            start_keys=dealt.start_keys,
            schedule=dealt.schedule,
            signal_tables=dealt.signal_tables,
        )
        recording = out is not None
        buffers = out if out is not None else _NO_STEPS
        done = _kernel_for(self.learner)(
            plan, self.tables, self.learner, self.teacher, recording, buffers, runs
        )
        if done != last - first:
            raise RuntimeError("the step record's room for a chunk did not match its runs")


_NO_STEPS = new_step_buffers(0)
