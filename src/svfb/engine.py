"""The simulation engine: many runs x trials of (task, teacher, learner) from one seed.

Each step is Algorithm 1's order: the teacher may guide, the learner recalls and
transfers (lines 1-8), acts (line 9), the world moves, the teacher gives feedback or the
task its reward (line 10), and the learner learns (lines 11-14). Everything that
happened goes into a :class:`StepRecord`, from which every metric is computed.

Runs are independent, so they are split into chunks that compiled, GIL-free code runs on
all cores. A run's random streams depend only on the seed and its index.
"""

from __future__ import annotations

import os
import queue
from collections import namedtuple
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np
from numba import njit

from svfb.errors import ConfigError
from svfb.learners import dispatch
from svfb.learners.base import LearnerConfig
from svfb.seeding import counter_words, mix64, run_keys, to_unit, uniform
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
) -> RunSetup:
    """Draw every run's start states, signal meanings and stream from ``seed``.

    Args:
        starts: an optional ``[R, T]`` (or ``[T]``, shared by all runs) schedule of start
            world states that replaces the task's start distribution.
    """
    # Counter-based draws: every table below is a function of (seed, run index) only.
    stream_keys, start_keys, signal_keys, action_keys = run_keys(seed, n_runs, _SETUP_DRAWS)
    streams = mix64(stream_keys)
    n_signals = teacher.n_signals(task.n_actions)
    permutations = np.argsort(counter_words(signal_keys, n_signals), axis=1, kind="stable")
    action_orders = np.argsort(counter_words(action_keys, task.n_actions), axis=1, kind="stable")
    tables = teacher.signal_tables(task.n_actions, permutations, action_orders)
    if starts is None:
        drawn = task.starts_from_uniforms(to_unit(counter_words(start_keys, n_trials)))
    else:
        starts = np.asarray(starts, np.int32)
        drawn = np.broadcast_to(starts, (n_runs, n_trials)).copy()
        if drawn.size and (drawn.min() < 0 or drawn.max() >= task.n_worlds):
            raise ConfigError("start schedule holds a world state out of range")
    return RunSetup(streams, drawn, tables)


class RunPlan(NamedTuple):
    """Everything the compiled engine needs of the runs besides the task and the learner."""

    streams: np.ndarray  # uint64 [R]
    starts: np.ndarray  # int32 [R, T]
    signal_tables: np.ndarray  # int32 [R, A, synonyms]
    n_signals: int  # guidance signals the learner tells apart (0 without guidance)
    observation: np.ndarray  # int32 [W]
    intended: np.ndarray  # [phases, S] the teacher's intended action
    switch_trial: int  # the first trial of the second phase
    time_limit: int
    told_meanings: bool  # the learner is told what each signal means
    uses_feedback: bool  # the learner's reward is the teacher's feedback


class RunTotals(NamedTuple):
    """Per-run results besides the steps: ``[R]`` step counts and values learned."""

    steps: np.ndarray  # int64
    values_learned: np.ndarray  # int32


def _simulate_runs(first, last, plan, tables, learner, teacher_params, out, totals):
    """Runs ``first``.. laid end to end in the 1-D step buffers ``out``, until one does not fit.

    Returns how many runs were completed; the steps of run ``first + i`` are
    ``totals.steps[i]`` long and follow those of the runs before it.
    """
    # Arrays come out of their tuples once, not at every step.
    starts = plan.starts
    signal_tables = plan.signal_tables
    observation = plan.observation
    intended = plan.intended
    time_limit = plan.time_limit
    n_states = intended.shape[1]
    n_actions = tables.next_world.shape[2]
    n_outcomes = tables.next_world.shape[3]
    n_trials = starts.shape[1]
    out_trial = out.trial
    out_state = out.state
    out_guidance = out.guidance
    out_recalled = out.recalled
    out_action = out.action
    out_intended = out.intended
    out_feedback = out.feedback
    out_reward = out.reward
    out_outcome = out.outcome
    position = 0
    for run in range(first, last):
        row = run - first
        capacity = out_state.shape[0] - position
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
        t = 0
        overflow = False
        for trial in range(n_trials):
            phase = 1 if trial >= plan.switch_trial else 0
            w = starts[run, trial]
            for step in range(time_limit):
                if t >= capacity:
                    overflow = True
                    break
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
                out_trial[position + t] = trial
                out_state[position + t] = s
                out_guidance[position + t] = given
                out_recalled[position + t] = g
                out_action[position + t] = a
                out_intended[position + t] = wanted
                out_feedback[position + t] = int(fb_value) if fb_given else 0
                out_reward[position + t] = moved.reward
                out_outcome[position + t] = moved.outcome
                t += 1
                w = moved.next_world
                if moved.ends:
                    break
            if overflow:
                break
        if overflow:
            return row
        totals.steps[row] = t
        totals.values_learned[row] = dispatch.values_learned(learner, state)
        position += t
    return last - first


_simulate_runs_cached = njit(cache=True, nogil=True)(_simulate_runs)
# A learner registered from outside the package (register_learner) is not compiled into
# the cache: numba keeps one index of every cached signature, and a process that cannot
# import that learner's module could not read the index any more.
_simulate_runs_uncached = njit(cache=False, nogil=True)(_simulate_runs)


def _kernel_for(learner_params: tuple):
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


def simulate(
    experiment: Experiment,
    n_runs: int,
    seed: int = 0,
    starts: np.ndarray | None = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> StepRecord:
    """Simulate ``n_runs`` independent runs and return their step record.

    Args:
        experiment: the setting.
        n_runs: number of runs.
        seed: the one seed every run's randomness comes from.
        starts: an optional start-state schedule (see :func:`deal_runs`).
        workers: threads to use (default: every core).
        chunk_size: runs per unit of parallel work (default: chosen from ``n_runs``).
        progress: called with the number of runs just finished.
    """
    if n_runs < 1:
        raise ConfigError(f"the number of runs must be at least 1, got {n_runs}")
    experiment.validate()
    task = experiment.task
    learner = experiment.learner
    setup = deal_runs(task, experiment.teacher, n_runs, experiment.n_trials, seed, starts)
    plan = RunPlan(
        streams=setup.streams,
        starts=setup.starts,
        signal_tables=setup.signal_tables,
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
    )
    chunker = _Chunker(
        plan=plan,
        tables=task_tables(experiment.phases),
        learner=learner.params(),
        teacher=experiment.teacher.params(learner.uses_feedback, learner.uses_guidance),
        max_steps=experiment.n_trials * task.time_limit,
        first_guess=experiment.n_trials * 8 + 64,
    )
    n_workers = workers or os.cpu_count() or 1
    if chunk_size is None:
        # Large enough to amortise the per-call overhead, small enough to keep every
        # worker busy and the progress display moving.
        chunk_size = max(8, min(256, -(-n_runs // (4 * n_workers))))
    bounds = [(lo, min(lo + chunk_size, n_runs)) for lo in range(0, n_runs, chunk_size)]
    n_workers = min(n_workers, len(bounds))
    # Each worker takes chunks from the queue in turn and keeps its own guess of the
    # steps a run needs; the queue is all the workers share.
    todo: queue.SimpleQueue[int] = queue.SimpleQueue()
    for index in range(len(bounds)):
        todo.put(index)

    def work() -> list[tuple[int, _Chunk]]:
        done: list[tuple[int, _Chunk]] = []
        steps_per_run = chunker.first_guess
        while True:
            try:
                index = todo.get_nowait()
            except queue.Empty:
                return done
            chunk = chunker.run(*bounds[index], steps_per_run)
            steps_per_run = chunk.steps_per_run
            if progress is not None:
                progress(len(chunk.steps))
            done.append((index, chunk))

    if n_workers == 1:
        finished = work()
    else:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            futures = [pool.submit(work) for _ in range(n_workers)]
            finished = [item for future in futures for item in future.result()]
    chunks = [chunk for _, chunk in sorted(finished, key=lambda item: item[0])]
    return _assemble(chunks, experiment.n_trials)


@dataclass(frozen=True)
class _Chunk:
    steps: np.ndarray
    learned: np.ndarray
    columns: dict[str, np.ndarray]
    steps_per_run: int  # a guess for the next chunk's buffers


@dataclass(frozen=True)
class _Chunker:
    """Runs one chunk of runs through the compiled engine (read-only: threads share it)."""

    plan: RunPlan
    tables: TaskTables
    learner: tuple
    teacher: TeacherParams
    max_steps: int
    first_guess: int

    def run(self, first: int, last: int, steps_per_run: int) -> _Chunk:
        # A chunk's steps go end to end into flat buffers sized from what runs so far
        # needed. When a run does not fit, the chunk goes on from that run in fresh
        # buffers: runs are seeded by their index, so running one again gives the same steps.
        steps_per_run = min(self.max_steps, steps_per_run)
        pieces: list[tuple] = []
        totals = RunTotals(np.zeros(last - first, np.int64), np.zeros(last - first, np.int32))
        lo = first
        size = steps_per_run * (last - first)
        while lo < last:
            buffers = new_step_buffers(size)
            rest = RunTotals(totals.steps[lo - first :], totals.values_learned[lo - first :])
            done = _kernel_for(self.learner)(
                lo, last, self.plan, self.tables, self.learner, self.teacher, buffers, rest
            )
            used = int(rest.steps[:done].sum())
            pieces.append(tuple(column[:used] for column in buffers))
            lo += done
            remaining = last - lo
            # The rest at the rate guessed; if not even one run fitted, four times
            # the room, up to what the longest possible runs need.
            size = size * 4 if done == 0 else steps_per_run * remaining
            size = min(size, self.max_steps * remaining)
        columns = {
            name: np.concatenate([p[i] for p in pieces]) if len(pieces) > 1 else pieces[0][i]
            for i, name in enumerate(STEP_FIELDS)
        }
        guess = min(self.max_steps, int(totals.steps.max(initial=0) * 1.25) + 64)
        return _Chunk(totals.steps, totals.values_learned, columns, guess)


def _assemble(chunks: Sequence[_Chunk], n_trials: int) -> StepRecord:
    lengths = np.concatenate([c.steps for c in chunks]) if chunks else np.zeros(0, np.int64)
    offsets = np.zeros(len(lengths) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    columns = {f: np.concatenate([c.columns[f] for c in chunks]) for f in STEP_FIELDS}
    learned = np.concatenate([c.learned for c in chunks]).astype(np.int32)
    return StepRecord(run_offsets=offsets, q_values_learned=learned, n_trials=n_trials, **columns)
