"""A teaching session's settings: what fixes its learner, its task and its signal mode.

They are stored as a session's first event, so every stored session replays with the
settings it was taught with; fields added later take their defaults for older sessions
(a session stored before drawn strokes is a palette session).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any, Literal

from svfb.errors import ConfigError, TaskError
from svfb.learners import LEARNERS, make_learner
from svfb.session import InteractiveRun
from svfb.tasks.finite import FiniteTask
from svfb.tasks.sorting import make_sorting_task
from svfb.tasks.specs import load_task_spec
from svfb.tasks.views import TaskView, task_view

if TYPE_CHECKING:
    from svfb.teach.modes import SignalMode

Pace = Literal["teacher", "timed"]
Grounding = Literal["feedback", "clustering"]

MAX_GESTURES = 24
"""The page draws 24 distinct gesture symbols, so a session offers at most that many."""

GROUNDINGS: tuple[Grounding, ...] = ("feedback", "clustering")
"""How a mode's raw signals become gestures (:mod:`svfb.signals.grounding`)."""


def teachable_learners() -> tuple[str, ...]:
    """The learners a person can teach in the console (learner metadata decides)."""
    return tuple(name for name in LEARNERS if make_learner(name).teachable_by_person())


@dataclass(frozen=True)
class SessionSettings:
    """Everything that fixes a session's learner and task; stored as its first event.

    ``task`` is a task spec (:mod:`svfb.tasks.specs`) with its ``task_kwargs``; empty, the
    task is the sorting task of ``condition`` and ``picture``. ``signals`` names the
    session's signal mode (:data:`svfb.teach.modes.MODES`); ``grounding`` is how a mode
    with raw signals (drawn strokes) reads them as gestures.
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
    signals: str = "palette"
    grounding: Grounding = "feedback"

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
        self.signal_mode()  # refuses a mode no entry of the registry names
        if self.grounding not in GROUNDINGS:
            raise ConfigError(
                f"grounding must be 'feedback' or 'clustering', got {self.grounding!r}"
            )
        if not isinstance(self.task, str) or not isinstance(self.task_kwargs, dict):
            raise ConfigError("task must be a task spec and task_kwargs a mapping")
        try:
            view = self.make_view()
            if pictures:
                view.check()
        except TaskError as error:
            raise ConfigError(str(error)) from None

    def signal_mode(self) -> SignalMode[Any]:
        """The session's signal mode: its session class, messages, stored events and page."""
        # Imported here, not above: every mode's session class is built on these settings.
        from svfb.teach.modes import mode_named

        return mode_named(self.signals)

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
        signals = self.signal_mode().describe(self)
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
