"""The strokes mode: drawn guidance, stored raw, grounded into gestures, given to the learner.

A ``stroke`` message is checked (:meth:`svfb.signals.Stroke.parse`), read by the session's
grounding, appended to the store as a ``stroke`` event with its raw points, and then
given to the learner as that gesture's guidance (the ``act`` event right after it). The
feedback on every action in a state where a stroke was drawn also goes to the grounding.

The grounding, like the learner, is rebuilt from the log: a stroke counts exactly when
the event after it is its ``act`` and that act is still in force, so an undone stroke,
or one whose act a killed server never wrote, leaves no trace in the grounding.

For the keyboard, the palette stays: in a stroke session its buttons and keys draw
built-in *stamps* (shapes of :mod:`svfb.signals.shapes`), read like any drawing. The page
module ``stroke_pad.js`` draws the pad and the robot's gestures.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from svfb.errors import SignalError
from svfb.signals.shapes import SHAPES
from svfb.signals.strokes import Stroke, StrokeKind, resample
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.modes import palette
from svfb.teach.modes.grounded import (
    SignalGrounder,
    check_can_guide,
    gestures_and_reading,
    grounding_digest,
)
from svfb.teach.modes.mode import SignalMode
from svfb.teach.settings import MAX_GESTURES, SessionSettings
from svfb.teach.store import Event

STROKE = "stroke"
"""The event of a drawn stroke: its raw points, stored before the act it guides."""

STAMPS: tuple[str, ...] = (
    "line-right",
    "line-down",
    "hook",
    "caret",
    "pigtail",
    "star",
    "spiral",
    "s-curve",
    "arrow-right",
    "x-cross",
    "left-bracket",
    "heart",
)
"""The shapes the palette draws in a stroke session, one per key (keyboard guidance)."""

POINTER_TYPES = ("mouse", "pen", "touch", "stamp")


def stamp_stroke(index: int) -> Stroke:
    """Stamp ``index`` as a stroke on a 300-pixel pad (y down, as the page's pad)."""
    path = resample(SHAPES[STAMPS[index]], 48)
    points = np.column_stack((30.0 + 240.0 * path[:, 0], 270.0 - 240.0 * path[:, 1]))
    return Stroke(np.round(points, 1), np.arange(len(points)) / 60.0)


class StrokeGrounder(SignalGrounder):
    """The session's grounding of strokes, rebuilt from its ``stroke`` events."""

    event_kind = STROKE

    @staticmethod
    def make_kind() -> StrokeKind:
        return StrokeKind()

    @staticmethod
    def parse(payload: dict[str, Any]) -> Stroke:
        return Stroke.parse(payload["points"], payload["times"])


class StrokeSession(LiveSession):
    """A live session whose guidance is drawn: strokes from the pad, or the palette's stamps."""

    def _load(self, events: list[Event]) -> None:
        super()._load(events)
        self.grounder = StrokeGrounder.rebuilt(self.settings, self.task.n_actions, events)

    def guide_stroke(self, points: Any, times: Any = None, pointer: Any = "mouse") -> Event:
        """Read a drawn stroke as a gesture, store it raw, and let the robot act on it."""
        self._check_open()
        if pointer not in POINTER_TYPES:
            raise CommandError(
                f"a stroke's pointer must be one of {', '.join(POINTER_TYPES)}, got {pointer!r}"
            )
        check_can_guide(self)
        try:
            stroke = Stroke.parse(points, times)
        except SignalError as error:
            raise CommandError(str(error)) from None
        state = self.run.state
        reading = self.grounder.read(stroke, state)
        stroke_event = self._log(
            STROKE,
            {
                "points": stroke.points.tolist(),
                "times": stroke.times.tolist(),
                "pointer": pointer,
                "state": state,
                "gesture": reading.gesture,
                "signal": reading.signal_index,
                "new": reading.new_gesture,
            },
        )
        self.grounder.noted(stroke_event.seq, state, reading)
        try:
            event = super().act(reading.gesture)
        except CommandError:
            self._load(self._events)  # the stroke stays stored, without its act: not in force
            raise
        self.grounder.acted(event.payload)
        return event

    def act(self, gesture: Any, window_closed: bool = False) -> Event:
        """Unguided (``None``), or stamp ``gesture`` of the palette drawn as a stroke."""
        if gesture is None:
            event = super().act(None, window_closed)
            self.grounder.acted(event.payload)
            return event
        if (
            isinstance(gesture, bool)
            or not isinstance(gesture, int)
            or not 0 <= gesture < len(STAMPS)
        ):
            raise CommandError(f"a stamp is a number 0..{len(STAMPS) - 1}, got {gesture!r}")
        stamp = stamp_stroke(gesture)
        return self.guide_stroke(stamp.points.tolist(), stamp.times.tolist(), "stamp")

    def give_feedback(self, value: Any, window_closed: bool = False) -> Event:
        event = super().give_feedback(value, window_closed)
        self.grounder.fed_back(int(event.payload["value"]))
        return event

    # --- what the page shows ----------------------------------------------------------

    def digest(self) -> str:
        return f"{super().digest()}-{grounding_digest(self.grounder.grounding)}"

    def _thumbnail(self, signal_index: int) -> list[list[float]]:
        n = self.grounder.grounding.kind.n_points  # type: ignore[attr-defined]
        path = self.grounder.grounding.features[signal_index, : 2 * n].reshape(n, 2) * np.sqrt(n)
        return np.round(path, 3).tolist()

    def view(self) -> dict[str, Any]:
        view = super().view()
        grounding = self.grounder.grounding
        gestures, reading = gestures_and_reading(
            view, self.grounder, "strokes", "thumbnail", self._thumbnail
        )
        view["gestures"] = len(STAMPS)  # the palette: one key per stamp
        view["strokes"] = {
            "grounding": grounding.name,
            "gestures": gestures,
            "last_reading": reading,
            "stamps": [
                {"index": i, "name": name, "points": stamp_stroke(i).points.tolist()}
                for i, name in enumerate(STAMPS)
            ],
            "strokes_read": grounding.n_signals,
        }
        return view


def stroke(live: StrokeSession, message: dict[str, Any]) -> Event:
    """A ``stroke`` message: its points and times (seconds), read as a gesture; the robot acts."""
    return live.guide_stroke(
        message.get("points"), message.get("times"), message.get("pointer", "mouse")
    )


def describe(settings: SessionSettings) -> str:
    return f"drawn strokes, {settings.grounding} grounding"


MODE = SignalMode(
    name="strokes",
    summary=(
        "the teacher draws gestures on a pad and the robot grounds what they mean "
        "(the palette then draws built-in shapes, for the keyboard)"
    ),
    session=StrokeSession,
    handlers={"guide": palette.guide, "stroke": stroke},  # a palette key draws its stamp
    page="stroke_pad.js",
    describe=describe,
    event_kinds=(STROKE,),
    # Gesture ids come from the grounding: the learner's tables hold as many as the page shows.
    gestures=MAX_GESTURES,
)
