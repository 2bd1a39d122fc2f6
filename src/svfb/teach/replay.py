"""Rebuilding a teaching session from its stored events: the learner, its steps, its step record.

The learner is deterministic given its seed and the signals it received, so replaying
the log through a fresh :class:`~svfb.session.InteractiveRun` gives back exactly the
learner the session had; every replayed action is checked against the logged one.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Literal

import numpy as np

from svfb.engine import CONTINUES, STEP_COLUMNS, StepRecord
from svfb.errors import ConfigError, StoreError, TaskError
from svfb.learners import LEARNERS, make_learner
from svfb.session import ActResult, InteractiveRun, SessionError
from svfb.tasks.finite import FiniteTask
from svfb.tasks.sorting import make_sorting_task
from svfb.tasks.specs import load_task_spec
from svfb.tasks.views import TaskView, task_view
from svfb.teach.store import ACT, CLOSE, FEEDBACK, OBJECT, OPEN, PACE, SETTINGS, STROKE, UNDO, Event

Pace = Literal["teacher", "timed"]

MAX_GESTURES = 24
"""The page draws 24 distinct gesture symbols, so a session offers at most that many."""


class ReplayError(StoreError):
    """A stored session that does not replay to what was logged."""


def teachable_learners() -> tuple[str, ...]:
    """The learners a person can teach in the console (learner metadata decides)."""
    return tuple(name for name in LEARNERS if make_learner(name).teachable_by_person())


@dataclass(frozen=True)
class SessionSettings:
    """Everything that fixes a session's learner and task; stored as its first event.

    ``task`` is a task spec (:mod:`svfb.tasks.specs`) with its ``task_kwargs``; empty, the
    task is the sorting task of ``condition`` and ``picture``.
    """

    learner: str = "svfb"
    condition: str = "large"
    picture: bool = True
    gestures: int = 10
    seed: int = 0
    pace: Pace = "teacher"
    guidance_window: float = 3.0
    feedback_window: float = 3.0
    task: str = ""
    task_kwargs: dict[str, Any] = field(default_factory=dict)
    # --- drawn guidance (issue 11, svfb.teach.strokes) ---
    signals: Literal["palette", "strokes"] = "palette"
    grounding: Literal["feedback", "clustering"] = "feedback"
    # --- end drawn guidance ---

    def validate(self, pictures: bool = True) -> None:
        """Check every setting; with ``pictures``, draw the task on every state a trial can
        reach too (a new session's check; a stored one replays without it, for a picture
        that fails later falls back to the generic panel and never breaks a session)."""
        teachable = teachable_learners()
        if self.learner not in teachable:
            raise ConfigError(
                f"learner must be one a person can teach ({', '.join(teachable)}), got {self.learner!r}"
            )
        if self.condition not in ("small", "large"):
            raise ConfigError(f"condition must be 'small' or 'large', got {self.condition!r}")
        if (
            not isinstance(self.gestures, int)
            or isinstance(self.gestures, bool)
            or not 1 <= self.gestures <= MAX_GESTURES
        ):
            raise ConfigError(
                f"gestures must be between 1 and {MAX_GESTURES} (the page's symbols), got {self.gestures!r}"
            )
        check_pace(self.pace, self.guidance_window, self.feedback_window)
        # --- drawn guidance (issue 11, svfb.teach.strokes) ---
        if self.signals not in ("palette", "strokes"):
            raise ConfigError(f"signals must be 'palette' or 'strokes', got {self.signals!r}")
        if self.grounding not in ("feedback", "clustering"):
            raise ConfigError(
                f"grounding must be 'feedback' or 'clustering', got {self.grounding!r}"
            )
        # --- end drawn guidance ---
        if not isinstance(self.task, str) or not isinstance(self.task_kwargs, dict):
            raise ConfigError("task must be a task spec and task_kwargs a mapping")
        try:
            view = self.make_view()
            if pictures:
                view.check()
        except TaskError as error:
            raise ConfigError(str(error)) from None

    @property
    def is_sorting(self) -> bool:
        """Whether the session teaches the sorting task (the paper's; it has a paper column)."""
        return not self.task or self.task.startswith("sorting:")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SessionSettings:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})

    def make_task(self) -> FiniteTask:
        return self.make_view().task

    def make_view(self) -> TaskView:
        """The session's task and what the page draws of it (built once per settings)."""
        key = (self.task, self.condition, self.picture, tuple(sorted(self.task_kwargs.items())))
        view = _VIEWS.get(key)
        if view is None:
            if self.task:
                task = load_task_spec(self.task, self.task_kwargs)
            else:
                task = make_sorting_task(condition=self.condition, take_picture=self.picture)
            view = _VIEWS[key] = task_view(task, self.task, self.task_kwargs)
        return view

    def describe(self) -> str:
        """The session's task and learner in words, for the command line and reports."""
        if self.task:
            kwargs = " ".join(f"{k}={v}" for k, v in sorted(self.task_kwargs.items()))
            task = f"task {self.task}" + (f" ({kwargs})" if kwargs else "")
        else:
            task = (
                f"{self.condition} condition, {'with' if self.picture else 'without'} TakePicture"
            )
        signals = f"{self.gestures} gestures"
        # --- drawn guidance (issue 11, svfb.teach.strokes) ---
        if self.signals == "strokes":
            signals = f"drawn strokes, {self.grounding} grounding"
        # --- end drawn guidance ---
        return f"learner {self.learner}, {task}, {signals}, seed {self.seed}"

    def make_run(self, task: FiniteTask | None = None) -> InteractiveRun:
        task = self.make_task() if task is None else task
        return InteractiveRun(task, make_learner(self.learner), self.gestures, self.seed)


_VIEWS: dict[tuple, TaskView] = {}
"""Task views by the settings that fix them: a task spec is loaded once per process."""


def check_pace(pace: object, guidance_window: object, feedback_window: object) -> None:
    """The step rhythm's settings, checked once for the flags, the store and the page."""
    if pace not in ("teacher", "timed"):
        raise ConfigError(f"pace must be 'teacher' or 'timed', got {pace!r}")
    for name, value in (("guidance window", guidance_window), ("feedback window", feedback_window)):
        if (
            not isinstance(value, int | float)
            or isinstance(value, bool)
            or not 0.2 <= float(value) <= 60
        ):
            raise ConfigError(f"the {name} must be between 0.2 and 60 seconds, got {value!r}")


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
            elif event.kind not in (OPEN, PACE, STROKE):  # a stroke: svfb.teach.strokes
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
    outcome = CONTINUES
    for event in effective_events(events):
        if event.kind == OBJECT:
            started, under_way = started + 1, True
        elif event.kind == ACT:
            outcome = int(event.payload["outcome"])
        elif event.kind == FEEDBACK and outcome != CONTINUES:
            under_way, outcome = False, CONTINUES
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
