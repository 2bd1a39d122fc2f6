"""The simulation engine: many runs x trials of (task, teacher, learner) from one seed.

:class:`Experiment` is one setting; :func:`simulate` deals its runs (:func:`deal_runs`),
splits them into chunks that the compiled kernel (:mod:`svfb.kernel`) runs GIL-free on
all cores, each chunk dealing its own runs, and returns what happened: a
:class:`~svfb.record.StepRecord` of every step, from which every metric is computed, or,
with ``record=False``, only a :class:`~svfb.record.RunSummary` per run that the same
metrics come from. A run's random streams depend only on the seed and its index.
"""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Literal, NamedTuple, overload

import numpy as np

from svfb.errors import ConfigError
from svfb.kernel import RunPlan, kernel_for, start_guide
from svfb.learners.base import LearnerConfig, LearnerParams
from svfb.policy import has_greedy_policy, intended_path_states
from svfb.record import (
    STEP_FIELDS,
    RunOutputs,
    RunSummary,
    StepBuffers,
    StepRecord,
    new_step_buffers,
)
from svfb.seeding import SETUP_DRAWS, counter_words, mix64, run_keys, to_unit
from svfb.tasks.finite import FiniteTask
from svfb.teacher import TeacherConfig, TeacherParams, plan_intended_actions
from svfb.world import TaskTables, task_tables


@dataclass(frozen=True)
class RunSetup:
    """What each run is dealt before it starts, all drawn from the seed."""

    streams: np.ndarray  # uint64 [R]: the in-engine random stream of each run
    starts: np.ndarray  # int32 [R, T]: the start world state of each trial
    signal_tables: np.ndarray  # int32 [R, A, synonyms]: the teacher's signals for each action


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
    keys = run_keys(seed, n_runs, SETUP_DRAWS, first)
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
    # One pass: a chunk whose predecessors are all in when it starts is written straight
    # into the record; any other is simulated into scratch columns of its worker's own,
    # reused from chunk to chunk, and copied in once the chunks before it have their
    # lengths (_RecordAssembly). No run is simulated twice.
    assembly = _RecordAssembly(len(bounds), n_runs)
    scratch = threading.local()

    def record_chunk(lo: int, hi: int) -> None:
        chunk = lo // chunk_size
        rows = summary.rows(lo, hi)
        try:
            plan = job.plan_of(lo, hi)
            done = placed = 0
            room = assembly.claim(chunk)
            if room is not None:
                try:
                    done, placed = job.record_into(plan, rows, room, 0, 0)
                finally:
                    assembly.release()
            n_steps = job.record_rest(plan, rows, done, scratch)
            assembly.add(chunk, hi, placed, n_steps, scratch.columns)
        except BaseException:
            assembly.abandon()
            raise

    _each_chunk(bounds, n_workers, record_chunk, progress)
    offsets = np.zeros(n_runs + 1, np.int64)
    np.cumsum(summary.steps, out=offsets[1:])
    return StepRecord(
        run_offsets=offsets,
        q_values_learned=summary.values_learned,
        n_trials=experiment.n_trials,
        off_policy_states=summary.off_policy if job.plan.policy_states.shape[0] else None,
        **dict(zip(STEP_FIELDS, assembly.columns(int(offsets[-1])), strict=True)),
    )


class _RecordAssembly:
    """The step record put together from chunks of runs as they finish, in run order.

    Chunk ``k`` goes where chunk ``k - 1`` ends, so :meth:`add` waits until every chunk
    before it has been added; chunks are taken in order, so those are being simulated
    by other workers already. The columns are allocated for the steps the first chunk
    predicts and grown if the runs prove longer: pages beyond the steps written are
    never touched, so what is allocated but unused takes address space, not memory.
    """

    _MARGIN = 1.1
    """Room for runs longer than the first chunk's, before the columns must grow."""

    def __init__(self, n_chunks: int, n_runs: int) -> None:
        self._n_runs = n_runs
        self._ends = [-1] * n_chunks  # each added chunk's end in the record's steps
        self._changed = threading.Condition()
        self._copying = 0  # chunks being copied in now: the columns must not move
        self._abandoned = False
        self._columns: tuple = new_step_buffers(0)

    def claim(self, chunk: int) -> tuple | None:
        """Views of the record where chunk ``chunk`` begins, to write it straight in, if
        every chunk before it is in; None otherwise. :meth:`release` them once written."""
        with self._changed:
            if self._abandoned:
                raise RuntimeError("another chunk of the step record failed")
            start = self._start(chunk)
            if start < 0 or start >= self._columns[0].shape[0]:
                return None
            self._copying += 1
            return tuple(column[start:] for column in self._columns)

    def release(self) -> None:
        """The claimed views are written: the columns may move again."""
        with self._changed:
            self._copying -= 1
            self._changed.notify_all()

    def add(self, chunk: int, runs_done: int, placed: int, n_steps: int, steps: tuple) -> None:
        """Chunk ``chunk`` is done (its runs end at run ``runs_done``): its first
        ``placed`` steps are in the record already (:meth:`claim`), and the next
        ``n_steps`` are copied in from the front of the columns ``steps``."""
        with self._changed:
            self._changed.wait_for(lambda: self._abandoned or self._start(chunk) >= 0)
            if self._abandoned:
                raise RuntimeError("another chunk of the step record failed")
            start = self._start(chunk) + placed
            end = start + n_steps
            if end > self._columns[0].shape[0]:
                self._changed.wait_for(lambda: self._copying == 0)
                self._grow(max(end, int(end / runs_done * self._n_runs * self._MARGIN)), start)
            self._ends[chunk] = end
            self._copying += 1
            columns = self._columns
            self._changed.notify_all()
        try:
            for into, column in zip(columns, steps, strict=True):
                into[start:end] = column[:n_steps]
        finally:
            with self._changed:
                self._copying -= 1
                self._changed.notify_all()

    def abandon(self) -> None:
        """A chunk failed: wake every chunk waiting for it, to fail too."""
        with self._changed:
            self._abandoned = True
            self._changed.notify_all()

    def columns(self, n_steps: int) -> tuple:
        """The record's columns, once every chunk is in: views of their first ``n_steps``."""
        return tuple(column[:n_steps] for column in self._columns)

    def _start(self, chunk: int) -> int:
        return 0 if chunk == 0 else self._ends[chunk - 1]

    def _grow(self, capacity: int, kept: int) -> None:
        grown = new_step_buffers(capacity)
        for into, column in zip(grown, self._columns, strict=True):
            into[:kept] = column[:kept]
        self._columns = grown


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
    learner: LearnerParams
    teacher: TeacherParams

    @classmethod
    def of(
        cls, experiment: Experiment, seed: int, starts: np.ndarray | None, first_run: int
    ) -> _Job:
        task = experiment.task
        learner = experiment.learner
        start_cumulative = np.cumsum(task.start_probability)
        intended = experiment.intended_actions()
        policy_states = np.zeros(0, np.int64)
        if has_greedy_policy(experiment):
            policy_states = np.flatnonzero(intended_path_states(task, intended[0]))
        plan = RunPlan(
            streams=np.zeros(0, np.uint64),
            start_keys=np.zeros(0, np.uint64),
            schedule=np.zeros((0, experiment.n_trials), np.int32),
            start_cumulative=start_cumulative,
            start_guide=start_guide(start_cumulative),
            last_start=int(np.flatnonzero(task.start_probability > 0)[-1]),
            n_trials=experiment.n_trials,
            signal_tables=np.zeros((0, task.n_actions, 1), np.int32),
            n_signals=experiment.n_signals,
            observation=task.observation,
            intended=intended,
            switch_trial=(
                experiment.switch_trial
                if experiment.changed_task is not None and experiment.switch_trial is not None
                else experiment.n_trials
            ),
            time_limit=task.time_limit,
            told_meanings=learner.told_signal_meanings,
            uses_feedback=learner.uses_feedback,
            undesired=task.undesired,
            policy_states=policy_states.astype(np.int64),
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

    def run(self, first: int, last: int, runs: RunOutputs) -> None:
        """Runs ``first..last-1`` into ``runs``, without their steps."""
        self._kernel(self.plan_of(first, last), False, _NO_STEPS, runs)

    def record_into(
        self, plan: RunPlan, runs: RunOutputs, columns: tuple, done: int, position: int
    ) -> tuple[int, int]:
        """``plan``'s runs from its run ``done`` on, as many as fit, into ``runs`` and their
        steps into ``columns`` from step ``position``: the runs done and the steps then."""
        rest = StepBuffers(*(column[position:] for column in columns))
        more = self._kernel(_runs_from(plan, done), True, rest, _rows_from(runs, done))
        return done + more, position + int(runs.steps[done : done + more].sum())

    def record_rest(
        self, plan: RunPlan, runs: RunOutputs, done: int, scratch: threading.local
    ) -> int:
        """``plan``'s runs from its run ``done`` on into ``runs`` and their steps, end to
        end, into the front of ``scratch.columns`` (made or grown to fit); returns their
        steps."""
        n_runs = plan.streams.shape[0]
        columns = getattr(scratch, "columns", None)
        if columns is None:
            columns = new_step_buffers((n_runs - done) * self.experiment.n_trials * 2)
        position = 0
        while done < n_runs:
            done, position = self.record_into(plan, runs, columns, done, position)
            if done < n_runs:
                # A run did not fit: the runs that did are kept, the rest go on in more room
                # (the columns kept from a chunk that was all written straight in hold none).
                room = (n_runs - done) * self.experiment.n_trials * 2
                grown = new_step_buffers(max(2 * columns[0].shape[0], position + room))
                for into, column in zip(grown, columns, strict=True):
                    into[:position] = column[:position]
                columns = grown
        scratch.columns = columns
        return position

    def plan_of(self, first: int, last: int) -> RunPlan:
        """The plan of runs ``first..last-1``, each dealt its setup."""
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
        return self.plan._replace(
            streams=dealt.streams,
            start_keys=dealt.start_keys,
            schedule=dealt.schedule,
            signal_tables=dealt.signal_tables,
        )

    def _kernel(self, plan: RunPlan, recording: bool, out: tuple, runs: RunOutputs) -> int:
        """The compiled kernel on ``plan``'s runs: how many it completed (see the kernel)."""
        done = kernel_for(self.learner)(
            plan, self.tables, self.learner, self.teacher, recording, out, runs
        )
        if not recording and done != plan.streams.shape[0]:
            raise RuntimeError("the compiled engine stopped before the chunk's last run")
        return int(done)


def _runs_from(plan: RunPlan, first: int) -> RunPlan:
    """``plan`` without its first ``first`` runs."""
    if first == 0:
        return plan
    scheduled = plan.schedule.shape[0] > 0
    return plan._replace(
        streams=plan.streams[first:],
        start_keys=plan.start_keys[first:],
        schedule=plan.schedule[first:] if scheduled else plan.schedule,
        signal_tables=plan.signal_tables[first:],
    )


def _rows_from(runs: RunOutputs, first: int) -> RunOutputs:
    """``runs`` without its first ``first`` rows."""
    return RunOutputs(*(column[first:] for column in runs))


_NO_STEPS = new_step_buffers(0)
