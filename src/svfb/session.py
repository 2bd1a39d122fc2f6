"""One run driven one step at a time, its signals coming from outside (a person, a page).

It calls the very learner functions the engine calls (``svfb.learners.dispatch``), in
Algorithm 1's order, and draws its randomness from the same kind of seeded stream, so
replaying a logged session rebuilds the learner's state exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from svfb.errors import SessionError
from svfb.learners import dispatch
from svfb.learners.base import LearnerConfig
from svfb.seeding import run_stream, uniform
from svfb.tasks.finite import FiniteTask
from svfb.world import Outcome, task_tables, world_step


class Phase(StrEnum):
    """What the run waits for."""

    OBJECT = "object"  # a trial start: the teacher places an object
    GUIDANCE = "guidance"  # the robot is about to act: a guidance signal or none
    FEEDBACK = "feedback"  # the robot has acted: feedback or none


@dataclass(frozen=True)
class ActResult:
    """What one ``act`` did."""

    state: int
    guidance: int  # -1 for none
    recalled: int  # -1 for none
    action: int
    world_before: int
    world_after: int
    outcome: Outcome
    outcome_index: int  # which of the task's outcomes of (world_before, action) happened
    reward: float  # the task's goal-based reward of the step


class InteractiveRun:
    """A single run of a learner on a task, stepped by calls.

    Args:
        task: the task.
        learner: the learner's config.
        n_signals: how many distinct guidance signals the teacher can give.
        seed: seeds the learner's tie-breaking and the task's stochastic transitions.
    """

    def __init__(
        self, task: FiniteTask, learner: LearnerConfig, n_signals: int, seed: int = 0
    ) -> None:
        learner.validate()
        if learner.told_signal_meanings:
            # Such a learner is told what each signal means; a person's gestures mean
            # nothing the software knows, so there is nothing to tell it.
            raise SessionError(
                f"the {learner.name} learner must be told the signals' meanings; use svfb or fb"
            )
        if n_signals < 0:
            raise SessionError("n_signals must be non-negative")
        self.task = task
        self.learner = learner
        self.n_signals = n_signals
        self.params = learner.params()
        self.stream = run_stream(seed)  # the stream run 0 of this seed has in the engine
        # Not told what any signal means (see above): every meaning is unknown, -1.
        meanings = np.full(max(n_signals, 1), -1, np.int32)
        self.learner_state: Any = dispatch.new_state(
            self.params, task.n_states, task.n_actions, n_signals, meanings
        )
        self._tables = task_tables([task])
        self.phase = Phase.OBJECT
        self.world = -1
        self.trial = -1
        self.step_in_trial = 0
        self._last: ActResult | None = None

    @property
    def state(self) -> int:
        """The perceived state (-1 before the first object)."""
        return int(self.task.observation[self.world]) if self.world >= 0 else -1

    def recalled_signal(self, s: int | None = None) -> int:
        """The signal the Contingency Model recalls for ``s`` (default: the current state)."""
        s = self.state if s is None else s
        return dispatch.recalled_signal(self.learner_state, s) if s >= 0 else -1

    def start_trial(self, world: int) -> None:
        """The teacher places an object: a trial starts in world state ``world``."""
        if self.phase is not Phase.OBJECT:
            raise SessionError(f"a trial is under way; the robot waits for {self.phase.value}")
        if not 0 <= world < self.task.n_worlds:
            raise SessionError(f"world state {world} is out of range")
        self.world = int(world)
        self.trial += 1
        self.step_in_trial = 0
        self.phase = Phase.GUIDANCE

    def act(self, guidance: int | None) -> ActResult:
        """Algorithm 1, lines 1-9, then the world moves. ``guidance`` None is a null signal."""
        if self.phase is not Phase.GUIDANCE:
            raise SessionError(f"the robot is not about to act; it waits for {self.phase.value}")
        g_in = -1 if guidance is None else int(guidance)
        if g_in >= 0 and not self.learner.uses_guidance:
            raise SessionError(f"the {self.learner.name} learner takes no guidance")
        if g_in < -1 or g_in >= self.n_signals:
            raise SessionError(f"guidance signal {g_in} is out of range (0..{self.n_signals - 1})")
        s = self.state
        recalled = dispatch.perceive(self.params, self.learner_state, s, g_in)
        action = dispatch.choose(self.params, self.learner_state, s, self.stream)
        u = uniform(self.stream) if self.task.next_world.shape[2] > 1 else 0.0
        before = self.world
        moved = world_step(
            self._tables, 0, before, action, u, self.step_in_trial, self.task.time_limit
        )
        k = int(moved.outcome_index)
        after = int(moved.next_world)
        outcome = Outcome(int(moved.outcome))
        reward = float(moved.reward)
        self._last = ActResult(
            s, g_in, int(recalled), int(action), before, after, outcome, k, reward
        )
        self.phase = Phase.FEEDBACK
        return self._last

    def give_feedback(self, feedback: float | None) -> None:
        """Algorithm 1, lines 10-14. ``None`` is a null signal (no update from feedback)."""
        if self.phase is not Phase.FEEDBACK or self._last is None:
            raise SessionError("no action is waiting for feedback; the robot has not acted yet")
        if feedback is not None and feedback not in (-1, 1, -1.0, 1.0):
            raise SessionError(f"feedback must be +1, -1 or none, got {feedback!r}")
        last = self._last
        k = last.outcome_index
        ends = bool(self.task.terminal[last.world_before, last.action, k])
        s_next = int(self.task.observation[last.world_after])
        if self.learner.uses_feedback:
            reward, has_reward = (0.0, False) if feedback is None else (float(feedback), True)
        else:
            reward, has_reward = last.reward, True
        dispatch.learn(
            self.params,
            self.learner_state,
            last.state,
            last.recalled,
            last.action,
            reward,
            has_reward,
            s_next,
            ends,
        )
        self.step_in_trial += 1
        self.world = last.world_after
        self.phase = Phase.OBJECT if last.outcome != Outcome.CONTINUES else Phase.GUIDANCE

    def teaching_values(self) -> np.ndarray:
        """``[G, A]`` the learner's Teaching Model; all at the initial value if it has none."""
        values = getattr(self.learner_state, "teaching_values", None)
        if values is None:
            n_signals = max(self.n_signals, 1)
            return np.full((n_signals, self.task.n_actions), self.learner.initial_value)
        return values

    def values_learned(self) -> int:
        """The learner's values moved from their initial value (the engine's count)."""
        return int(dispatch.values_learned(self.params, self.learner_state))

    def snapshot(self) -> dict[str, np.ndarray]:
        """Copies of the learner's tables and random stream, to compare or to store."""
        state = self.learner_state
        tables = {name: np.array(getattr(state, name)) for name in type(state)._fields}
        tables["stream"] = self.stream.copy()
        return tables
