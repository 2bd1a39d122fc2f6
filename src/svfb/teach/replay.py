"""Rebuilding a teaching session from its stored events: the learner, its steps, its step record.

The learner is deterministic given its seed and the signals it received, so replaying
the log through a fresh :class:`~svfb.session.InteractiveRun` gives back exactly the
learner the session had; every replayed action is checked against the logged one.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.errors import ConfigError, StoreError
from svfb.record import STEP_COLUMNS, StepRecord
from svfb.session import ActResult, InteractiveRun, SessionError
from svfb.tasks.finite import FiniteTask
from svfb.teach.settings import SessionSettings
from svfb.teach.store import ACT, CLOSE, FEEDBACK, OBJECT, OPEN, PACE, SETTINGS, UNDO, Event
from svfb.world import Outcome


class ReplayError(StoreError):
    """A stored session that does not replay to what was logged."""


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
    reward: float  # the task's goal-based reward of the step (ActResult.reward)
    feedback: int
    acted_at: float
    feedback_at: float

    @classmethod
    def of(cls, act: Event, result: ActResult, feedback: Event) -> LoggedStep:
        """The one place a logged step is built: its act, what the act did, its feedback."""
        return cls(
            int(act.payload["trial"]),
            result.state,
            result.guidance,
            result.recalled,
            result.action,
            result.world_before,
            result.world_after,
            result.outcome,
            result.reward,
            int(feedback.payload["value"]),
            act.time,
            feedback.time,
        )


def act_payload(trial: int, result: ActResult) -> dict[str, Any]:
    """What an ``act`` event stores: enough to check a replay against it."""
    return {
        "trial": trial,
        "state": result.state,
        "guidance": result.guidance,
        "recalled": result.recalled,
        "action": result.action,
        "world_before": result.world_before,
        "world_after": result.world_after,
        "outcome": result.outcome,
    }


UNDOABLE = (ACT, FEEDBACK)


def effective_events(events: list[Event]) -> list[Event]:
    """The events with every undone one left out (the undo events too).

    An undo takes back the latest act or feedback still in force, and nothing before
    the step it belongs to: an object placed ends what can be taken back.
    """
    kept: list[Event] = []
    for event in events:
        if event.kind != UNDO:
            kept.append(event)
            continue
        target = undo_target(kept)
        if target is None or target.seq != event.payload.get("undoes"):
            raise ReplayError(
                f"event {event.seq} undoes event {event.payload.get('undoes')!r}, which is not the latest signal"
            )
        kept.remove(target)
    return kept


def undo_target(events: list[Event]) -> Event | None:
    """The signal an undo would take back now, or None."""
    for event in reversed(events):
        if event.kind in UNDOABLE:
            return event
        if event.kind in (OBJECT, SETTINGS, CLOSE):
            return None
    return None


@dataclass
class Replayed:
    """A session rebuilt from its log."""

    settings: SessionSettings
    run: InteractiveRun
    steps: list[LoggedStep]
    pending_act: Event | None  # an act still waiting for feedback
    pending_result: ActResult | None  # what that act did
    events: list[Event]  # every stored event, undone ones included
    trial_objects: list[int]  # the object placed in each trial
    closed: bool  # the teacher ended the session


def replay(events: list[Event]) -> Replayed:
    """Feed a session's logged signals to a fresh learner; check each action against the log.

    Undone signals are left out, so the learner is exactly the one that never got them.
    """
    if not events or events[0].kind != SETTINGS:
        raise ReplayError("the session's log does not start with its settings")
    try:
        settings = SessionSettings.from_dict(events[0].payload)
        settings.validate(pictures=False)
    except (ConfigError, TypeError) as error:
        raise ReplayError(f"the session's stored settings are unusable: {error}") from None
    run = settings.make_run()
    # A signal mode's own events (a drawn stroke's points) are its session's to read.
    passive = (OPEN, PACE, *settings.signal_mode().event_kinds)
    steps: list[LoggedStep] = []
    trial_objects: list[int] = []
    pending: Event | None = None
    result: ActResult | None = None
    closed = False
    for event in effective_events(events)[1:]:
        p = event.payload
        try:
            if closed and event.kind != OPEN:
                raise ReplayError(f"event {event.seq} ({event.kind}) comes after the session ended")
            if event.kind == OBJECT:
                if "draw_seed" in p and drawn_start(run.task, int(p["draw_seed"])) != p["world"]:
                    raise ReplayError(
                        f"event {event.seq}: the start drawn from seed {p['draw_seed']} is not world {p['world']}"
                    )
                run.start_trial(int(p["world"]))
                trial_objects.append(int(p["object"]))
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
                assert pending is not None and result is not None
                steps.append(LoggedStep.of(pending, result, event))
                pending, result = None, None
            elif event.kind == CLOSE:
                closed = True
            elif event.kind not in passive:
                raise ReplayError(f"event {event.seq} has unknown kind {event.kind!r}")
        except (KeyError, TypeError, ValueError) as error:
            if isinstance(error, ReplayError):
                raise
            if isinstance(error, SessionError):
                raise ReplayError(
                    f"event {event.seq} ({event.kind}) does not fit the session: {error}"
                ) from None
            raise ReplayError(f"event {event.seq} ({event.kind}) is malformed: {error}") from None
    return Replayed(settings, run, steps, pending, result, events, trial_objects, closed)


def drawn_start(task: FiniteTask, draw_seed: int) -> int:
    """The world a trial starts in when the task's start distribution draws it with this seed."""
    uniform = np.random.default_rng(draw_seed).random(1)
    return int(task.starts_from_uniforms(uniform)[0])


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


@dataclass(frozen=True)
class TrialCount:
    """A session's trials, as every count of them says it (``svfb sessions``, ``svfb
    report``, the end-of-session summary): those ended, and one still under way."""

    finished: int
    unfinished: int  # 0 or 1: the trial started last, if its last step has not ended it

    @property
    def started(self) -> int:
        return self.finished + self.unfinished

    def __str__(self) -> str:
        words = f"{self.finished} trial{'' if self.finished == 1 else 's'}"
        return f"{words} and 1 unfinished" if self.unfinished else words


def trial_count(events: list[Event]) -> TrialCount:
    """Count a stored session's trials: a trial ends with the feedback on the step that
    ended it (goal, failure or time limit); undone signals are left out."""
    started, under_way = 0, False
    outcome: int = Outcome.CONTINUES
    for event in effective_events(events):
        if event.kind == OBJECT:
            started, under_way = started + 1, True
        elif event.kind == ACT:
            outcome = int(event.payload["outcome"])
        elif event.kind == FEEDBACK and outcome != Outcome.CONTINUES:
            under_way, outcome = False, Outcome.CONTINUES
    return TrialCount(started - under_way, int(under_way))


def step_record(
    steps: list[LoggedStep], task: FiniteTask, intended: np.ndarray, q_values_learned: int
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
        "reward": [s.reward for s in steps],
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
