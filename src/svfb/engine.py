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
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numba import njit

from svfb.learners import dispatch
from svfb.learners.base import LearnerConfig, new_learner_state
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

# How a step ended its trial (StepRecord.outcome).
CONTINUES, SUCCEEDED, FAILED, TRUNCATED = 0, 1, 2, 3


@dataclass(frozen=True)
class StepRecord:
    """What happened at every step of every run, runs laid end to end.

    Steps of run ``i`` are ``run_offsets[i]:run_offsets[i+1]``. Signals are -1 where none
    was given or recalled; ``feedback`` is +1, -1, or 0 where none was given; ``reward``
    is the task's goal-based reward of the step whatever the learner used.
    """

    run_offsets: np.ndarray  # int64 [R+1]
    trial: np.ndarray  # int32, the trial's index within its run
    state: np.ndarray  # int32, perceived state
    guidance: np.ndarray  # int16, signal given by the teacher this step
    recalled: np.ndarray  # int16, signal the learner recalled (Algorithm 1, line 5)
    action: np.ndarray  # int8
    intended: np.ndarray  # int8, the teacher's intended action
    feedback: np.ndarray  # int8
    reward: np.ndarray  # float32
    outcome: np.ndarray  # int8, CONTINUES / SUCCEEDED / FAILED / TRUNCATED
    q_values_learned: np.ndarray  # int32 [R], Task Model entries moved from their initial value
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


STEP_FIELDS = (
    "trial",
    "state",
    "guidance",
    "recalled",
    "action",
    "intended",
    "feedback",
    "reward",
    "outcome",
)
_FIELD_DTYPES = dict(
    trial=np.int32,
    state=np.int32,
    guidance=np.int16,
    recalled=np.int16,
    action=np.int8,
    intended=np.int8,
    feedback=np.int8,
    reward=np.float32,
    outcome=np.int8,
)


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
            raise ValueError("start schedule holds a world state out of range")
    return RunSetup(streams, drawn, tables)


@njit(cache=True, nogil=True)
def _simulate_runs(
    first: int,
    last: int,
    streams: np.ndarray,
    starts: np.ndarray,
    signal_tables: np.ndarray,
    n_signals: int,
    next_world: np.ndarray,
    cumulative: np.ndarray,
    reward: np.ndarray,
    terminal: np.ndarray,
    success: np.ndarray,
    observation: np.ndarray,
    intended: np.ndarray,
    switch_trial: int,
    time_limit: int,
    learner: tuple,
    initial_value: float,
    initial_epsilon: float,
    told_meanings: bool,
    uses_feedback: bool,
    teacher_params: TeacherParams,
    out_trial: np.ndarray,
    out_state: np.ndarray,
    out_guidance: np.ndarray,
    out_recalled: np.ndarray,
    out_action: np.ndarray,
    out_intended: np.ndarray,
    out_feedback: np.ndarray,
    out_reward: np.ndarray,
    out_outcome: np.ndarray,
    out_steps: np.ndarray,
    out_q_learned: np.ndarray,
) -> int:
    """Runs ``first``.. laid end to end in the 1-D output buffers, until one does not fit.

    Returns how many runs were completed; the steps of run ``first + i`` are
    ``out_steps[i]`` long and follow those of the runs before it.
    """
    position = 0
    for run in range(first, last):
        row = run - first
        n_states = intended.shape[1]
        n_actions = next_world.shape[2]
        n_outcomes = next_world.shape[3]
        n_trials = starts.shape[1]
        capacity = out_state.shape[0] - position
        stream = np.empty(1, np.uint64)
        stream[0] = streams[run]
        state = new_learner_state(n_states, n_actions, n_signals, initial_value, initial_epsilon)
        teacher = new_teacher_state(signal_tables[run], n_states)
        signal_of = teacher.signal_of
        guided_for = teacher.guided_for
        punished = teacher.punished
        pending = teacher.pending
        clock = teacher.clock
        recalled_signal = state.recalled_signal
        if told_meanings:
            for a in range(n_actions):
                for k in range(signal_tables.shape[2]):
                    state.signal_meaning[signal_tables[run, a, k]] = a
        t = 0
        overflow = False
        for trial in range(n_trials):
            phase = 1 if trial >= switch_trial else 0
            w = starts[run, trial]
            for step in range(time_limit):
                if t >= capacity:
                    overflow = True
                    break
                s = observation[w]
                wanted = intended[phase, s]
                given = guidance_signal(
                    teacher_params, signal_of, guided_for, s, recalled_signal[s], wanted, stream
                )
                g = dispatch.perceive(learner, state, s, given)
                a = dispatch.choose(learner, state, s, stream)
                k = 0
                if n_outcomes > 1:
                    u = uniform(stream)
                    while k < n_outcomes - 1 and u >= cumulative[phase, w, a, k]:
                        k += 1
                w_next = next_world[phase, w, a, k]
                ends = terminal[phase, w, a, k]
                goal_reward = reward[phase, w, a, k]
                fb_given, fb_value = feedback_signal(
                    teacher_params, punished, pending, clock, s, a, wanted, trial, stream
                )
                r = fb_value if uses_feedback else goal_reward
                has_reward = fb_given if uses_feedback else True
                dispatch.learn(learner, state, s, g, a, r, has_reward, observation[w_next], ends)
                out_trial[position + t] = trial
                out_state[position + t] = s
                out_guidance[position + t] = given
                out_recalled[position + t] = g
                out_action[position + t] = a
                out_intended[position + t] = wanted
                out_feedback[position + t] = int(fb_value) if fb_given else 0
                out_reward[position + t] = goal_reward
                if ends:
                    out_outcome[position + t] = SUCCEEDED if success[phase, w, a, k] else FAILED
                elif step == time_limit - 1:
                    out_outcome[position + t] = TRUNCATED
                else:
                    out_outcome[position + t] = CONTINUES
                t += 1
                w = w_next
                if ends:
                    break
            if overflow:
                break
        learned = 0
        task_values = state.task_values
        for s in range(n_states):
            for a in range(n_actions):
                if task_values[s, a] != initial_value:
                    learned += 1
        if overflow:
            return row
        out_steps[row] = t
        out_q_learned[row] = learned
        position += t
    return last - first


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
            raise ValueError(f"n_trials must be at least 1, got {self.n_trials}")
        self.learner.validate()
        self.teacher.validate()
        if self.changed_task is not None:
            other = self.changed_task
            if (other.n_states, other.n_actions, other.n_worlds) != (
                self.task.n_states,
                self.task.n_actions,
                self.task.n_worlds,
            ):
                raise ValueError("changed_task must have the same states, actions and world states")
            if self.switch_trial is None or not 0 <= self.switch_trial <= self.n_trials:
                raise ValueError("switch_trial must be a trial index when changed_task is given")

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
        raise ValueError(f"the number of runs must be at least 1, got {n_runs}")
    experiment.validate()
    task = experiment.task
    setup = deal_runs(task, experiment.teacher, n_runs, experiment.n_trials, seed, starts)
    phases = experiment.phases
    tables = dict(
        next_world=np.stack([p.next_world for p in phases]),
        cumulative=np.stack([p.cumulative_probability for p in phases]),
        reward=np.stack([p.reward for p in phases]),
        terminal=np.stack([p.terminal for p in phases]),
        success=np.stack([p.success for p in phases]),
    )
    intended = experiment.intended_actions()
    learner = experiment.learner
    switch = experiment.switch_trial if experiment.changed_task is not None else experiment.n_trials
    teacher_params = experiment.teacher.params(learner.uses_feedback, learner.uses_guidance)
    max_steps = experiment.n_trials * task.time_limit

    # Each chunk's steps go end to end into flat buffers sized from what runs so far
    # needed. When a run does not fit, the chunk goes on from that run in fresh buffers:
    # runs are seeded by their index, so running one again gives the same steps.
    steps_per_run = [min(max_steps, experiment.n_trials * 8 + 64)]

    def run_chunk(first: int, last: int) -> _Chunk:
        pieces: list[dict[str, np.ndarray]] = []
        steps = np.zeros(last - first, np.int64)
        learned = np.zeros(last - first, np.int32)
        lo = first
        size = steps_per_run[0] * (last - first)
        while lo < last:
            # Uninitialised: the engine writes every step it records, and only those are read.
            buffers = {f: np.empty(size, _FIELD_DTYPES[f]) for f in STEP_FIELDS}
            done = _simulate_runs(
                lo,
                last,
                setup.streams,
                setup.starts,
                setup.signal_tables,
                experiment.n_signals,
                tables["next_world"],
                tables["cumulative"],
                tables["reward"],
                tables["terminal"],
                tables["success"],
                task.observation,
                intended,
                switch,
                task.time_limit,
                learner.params(),
                learner.initial_value,
                learner.initial_epsilon,
                learner.told_signal_meanings,
                learner.uses_feedback,
                teacher_params,
                buffers["trial"],
                buffers["state"],
                buffers["guidance"],
                buffers["recalled"],
                buffers["action"],
                buffers["intended"],
                buffers["feedback"],
                buffers["reward"],
                buffers["outcome"],
                steps[lo - first :],
                learned[lo - first :],
            )
            used = int(steps[lo - first : lo - first + done].sum())
            pieces.append({f: buffers[f][:used] for f in STEP_FIELDS})
            lo += done
            remaining = last - lo
            # The rest at the rate seen so far; if not even one run fitted, four times
            # the room, up to what the longest possible runs need.
            size = size * 4 if done == 0 else steps_per_run[0] * remaining
            size = min(size, max_steps * remaining)
        steps_per_run[0] = min(max_steps, int(steps.max(initial=0) * 1.25) + 64)
        fields = {
            f: np.concatenate([p[f] for p in pieces]) if len(pieces) > 1 else pieces[0][f]
            for f in STEP_FIELDS
        }
        if progress is not None:
            progress(last - first)
        return _Chunk(steps, learned, fields)

    n_workers = workers or os.cpu_count() or 1
    if chunk_size is None:
        # Large enough to amortise the per-call overhead, small enough to keep every
        # worker busy and the progress display moving.
        chunk_size = max(8, min(256, -(-n_runs // (4 * n_workers))))
    bounds = [(lo, min(lo + chunk_size, n_runs)) for lo in range(0, n_runs, chunk_size)]
    if n_workers == 1 or len(bounds) == 1:
        chunks = [run_chunk(lo, hi) for lo, hi in bounds]
    else:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            chunks = list(pool.map(lambda b: run_chunk(*b), bounds))
    return _assemble(chunks, experiment.n_trials)


@dataclass(frozen=True)
class _Chunk:
    steps: np.ndarray
    learned: np.ndarray
    fields: dict[str, np.ndarray]


def _assemble(chunks: Sequence[_Chunk], n_trials: int) -> StepRecord:
    lengths = np.concatenate([c.steps for c in chunks]) if chunks else np.zeros(0, np.int64)
    offsets = np.zeros(len(lengths) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    fields = {f: np.concatenate([c.fields[f] for c in chunks]) for f in STEP_FIELDS}
    learned = np.concatenate([c.learned for c in chunks]).astype(np.int32)
    return StepRecord(run_offsets=offsets, q_values_learned=learned, n_trials=n_trials, **fields)
