"""Rebuilding a teaching session from its stored events: the learner, its steps, its step record.

The learner is deterministic given its seed and the signals it received, so replaying
the log through a fresh :class:`~svfb.session.InteractiveRun` gives back exactly the
learner the session had; every replayed action is checked against the logged one.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import numpy as np

from svfb.engine import STEP_COLUMNS, StepRecord
from svfb.learners import make_learner
from svfb.session import InteractiveRun, SessionError
from svfb.tasks.sorting import SortingTask, make_sorting_task
from svfb.teach.store import ACT, FEEDBACK, OBJECT, OPEN, PACE, SETTINGS, Event

Pace = Literal["teacher", "timed"]


class ReplayError(ValueError):
    """A stored session that does not replay to what was logged."""


@dataclass(frozen=True)
class SessionSettings:
    """Everything that fixes a session's learner and task; stored as its first event."""

    learner: str = "svfb"
    condition: str = "large"
    picture: bool = True
    gestures: int = 10
    seed: int = 0
    pace: Pace = "teacher"
    guidance_window: float = 3.0
    feedback_window: float = 3.0

    def validate(self) -> None:
        if self.learner not in ("svfb", "fb"):
            raise ValueError(f"learner must be 'svfb' or 'fb', got {self.learner!r}")
        if self.condition not in ("small", "large"):
            raise ValueError(f"condition must be 'small' or 'large', got {self.condition!r}")
        if not 1 <= self.gestures <= 36:
            raise ValueError(f"gestures must be between 1 and 36, got {self.gestures}")
        check_pace(self.pace, self.guidance_window, self.feedback_window)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SessionSettings:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})

    def make_task(self) -> SortingTask:
        return make_sorting_task(condition=self.condition, take_picture=self.picture)

    def make_run(self, task: SortingTask | None = None) -> InteractiveRun:
        task = self.make_task() if task is None else task
        return InteractiveRun(task, make_learner(self.learner), self.gestures, self.seed)


def check_pace(pace: str, guidance_window: float, feedback_window: float) -> None:
    if pace not in ("teacher", "timed"):
        raise ValueError(f"pace must be 'teacher' or 'timed', got {pace!r}")
    for name, value in (("guidance window", guidance_window), ("feedback window", feedback_window)):
        if not isinstance(value, int | float) or isinstance(value, bool) or not 0.2 <= value <= 60:
            raise ValueError(f"the {name} must be between 0.2 and 60 seconds, got {value!r}")


@dataclass(frozen=True)
class LoggedStep:
    """One completed step: the robot's act and the feedback it got (0: none)."""

    trial: int
    state: int
    guidance: int
    recalled: int
    action: int
    world_before: int
    world_after: int
    outcome: int
    feedback: int
    acted_at: float
    feedback_at: float


@dataclass
class Replayed:
    """A session rebuilt from its log."""

    settings: SessionSettings
    run: InteractiveRun
    steps: list[LoggedStep]
    pending_act: Event | None  # an act still waiting for feedback
    events: list[Event]


def replay(events: list[Event]) -> Replayed:
    """Feed a session's logged signals to a fresh learner; check each action against the log."""
    if not events or events[0].kind != SETTINGS:
        raise ReplayError("the session's log does not start with its settings")
    settings = SessionSettings.from_dict(events[0].payload)
    settings.validate()
    run = settings.make_run()
    steps: list[LoggedStep] = []
    pending: Event | None = None
    for event in events[1:]:
        p = event.payload
        try:
            if event.kind == OBJECT:
                run.start_trial(int(p["world"]))
            elif event.kind == ACT:
                guidance = int(p["guidance"])
                result = run.act(None if guidance < 0 else guidance)
                logged = (
                    int(p["state"]),
                    int(p["recalled"]),
                    int(p["action"]),
                    int(p["world_after"]),
                )
                replayed = (result.state, result.recalled, result.action, result.world_after)
                if logged != replayed:
                    raise ReplayError(
                        f"event {event.seq}: replay gives state/recalled/action/next {replayed}, the log says {logged}"
                    )
                pending = event
            elif event.kind == FEEDBACK:
                value = int(p["value"])
                run.give_feedback(None if value == 0 else value)
                assert pending is not None
                a = pending.payload
                steps.append(
                    LoggedStep(
                        int(a["trial"]),
                        int(a["state"]),
                        int(a["guidance"]),
                        int(a["recalled"]),
                        int(a["action"]),
                        int(a["world_before"]),
                        int(a["world_after"]),
                        int(a["outcome"]),
                        value,
                        pending.time,
                        event.time,
                    )
                )
                pending = None
            elif event.kind not in (OPEN, PACE):
                raise ReplayError(f"event {event.seq} has unknown kind {event.kind!r}")
        except (KeyError, TypeError) as error:
            raise ReplayError(f"event {event.seq} ({event.kind}) is malformed: {error}") from None
        except SessionError as error:
            raise ReplayError(
                f"event {event.seq} ({event.kind}) does not fit the session: {error}"
            ) from None
    return Replayed(settings, run, steps, pending, events)


def learner_digest(run: InteractiveRun) -> str:
    """A short fingerprint of the learner's tables and random stream."""
    digest = hashlib.sha256()
    for name, table in sorted(run.snapshot().items()):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(table).tobytes())
    return digest.hexdigest()[:16]


def training_minutes(events: list[Event]) -> float:
    """Teaching time: the time between events, leaving out the gaps while no server ran.

    A gap that ends in an ``open`` event is the session resumed after a stop, not teaching.
    """
    total = 0.0
    for before, after in zip(events, events[1:], strict=False):
        if after.kind != OPEN:
            total += max(0.0, after.time - before.time)
    return total / 60.0


def step_record(
    steps: list[LoggedStep], task: SortingTask, intended: np.ndarray, q_values_learned: int
) -> StepRecord:
    """The session as a one-run :class:`StepRecord`, for the simulation's metrics code.

    ``intended`` is the reference teacher's intended action per state: a person's
    intentions are not logged, so convergence is measured against the simulated teacher.
    """
    n = len(steps)
    values = {
        "trial": [s.trial for s in steps],
        "state": [s.state for s in steps],
        "guidance": [s.guidance for s in steps],
        "recalled": [s.recalled for s in steps],
        "action": [s.action for s in steps],
        "intended": [intended[s.state] for s in steps],
        "feedback": [s.feedback for s in steps],
        "reward": [_goal_reward(task, s) for s in steps],
        "outcome": [s.outcome for s in steps],
    }
    columns = {name: np.array(values[name], dtype) for name, dtype in STEP_COLUMNS.items()}
    n_trials = (max(s.trial for s in steps) + 1) if steps else 0
    return StepRecord(
        run_offsets=np.array([0, n], np.int64),
        q_values_learned=np.array([q_values_learned], np.int32),
        n_trials=n_trials,
        **columns,
    )


def q_values_learned(run: InteractiveRun) -> int:
    """Task Model entries moved from their initial value (the engine's count)."""
    return run.values_learned()


def _goal_reward(task: SortingTask, step: LoggedStep) -> float:
    outcomes = np.flatnonzero(task.next_world[step.world_before, step.action] == step.world_after)
    k = int(outcomes[0]) if len(outcomes) else 0
    return float(task.reward[step.world_before, step.action, k])
