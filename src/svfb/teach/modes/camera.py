"""The camera mode: nods and shakes as feedback, hand poses held still as guidance.

Everything the camera sees is read in the page (``static/camera/page.js``): the vendored
MediaPipe FaceMesh and Hands, the head recogniser ``camera/head_gestures.js`` and the
hold segmenter ``camera/hand_poses.js``. Video never leaves the browser; the page sends
two messages, and the session stores them raw enough to replay the session exactly:

- ``head``: a recognised nod (``value`` 1) or shake (-1), with when it began and was
  recognised (seconds on the page's clock). It is stored as a ``head`` event, then given
  as that feedback (the ``feedback`` event right after it). Undo takes the feedback back
  as for any signal; the ``head`` event stays, as a record of what was recognised.
- ``pose``: one hand pose held still (:class:`svfb.signals.hand_poses.HandPose`: one or
  two hands of 21 landmarks). It is read by the session's grounding of
  :class:`~svfb.signals.hand_poses.HandPoseKind`, stored as a ``hand_pose`` event, then
  given to the learner as that gesture's guidance, exactly as the strokes mode does for
  strokes (:mod:`svfb.teach.modes.grounded` holds the shared rule).

The keyboard keeps working beside the camera: nod, shake, act unguided, undo. There is no
palette: a gesture is only what the grounding makes of the poses.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from svfb.errors import SignalError
from svfb.session import Phase
from svfb.signals.hand_poses import HAND_FEATURES, N_LANDMARKS, HandPose, HandPoseKind
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.modes.grounded import (
    SignalGrounder,
    check_can_guide,
    gestures_and_reading,
    grounding_digest,
)
from svfb.teach.modes.mode import SignalMode
from svfb.teach.settings import MAX_GESTURES, SessionSettings
from svfb.teach.store import Event

HEAD = "head"
"""The event of a recognised nod or shake, stored before the feedback it gives."""
HAND_POSE = "hand_pose"
"""The event of a hand pose held still: its landmarks, stored before the act it guides."""

HEAD_VALUES = {1: "nod", -1: "shake"}
MAX_SECONDS = 1e9
"""Largest page-clock time accepted: a page's clock counts seconds since it loaded."""


class PoseGrounder(SignalGrounder):
    """The session's grounding of hand poses, rebuilt from its ``hand_pose`` events."""

    event_kind = HAND_POSE

    @staticmethod
    def make_kind() -> HandPoseKind:
        return HandPoseKind()

    @staticmethod
    def parse(payload: dict[str, Any]) -> HandPose:
        return HandPose.parse(payload["hands"])


def _seconds(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CommandError(f"a head message's {name!r} must be a number of seconds, got {value!r}")
    if not math.isfinite(value) or abs(value) > MAX_SECONDS:
        raise CommandError(f"a head message's {name!r} must be finite seconds, got {value!r}")
    return float(value)


class CameraSession(LiveSession):
    """A live session taught by camera: head gestures as feedback, hand poses as guidance."""

    def _load(self, events: list[Event]) -> None:
        super()._load(events)
        self.grounder = PoseGrounder.rebuilt(self.settings, self.task.n_actions, events)
        self.last_head: dict[str, Any] | None = None
        for event in events:
            if event.kind == HEAD:
                self.last_head = {"seq": event.seq, **event.payload}

    def guide_pose(self, hands: Any) -> Event:
        """Read a held hand pose as a gesture, store its landmarks, and let the robot act."""
        self._check_open()
        check_can_guide(self)
        try:
            pose = HandPose.parse(hands)
        except SignalError as error:
            raise CommandError(str(error)) from None
        state = self.run.state
        reading = self.grounder.read(pose, state)
        pose_event = self._log(
            HAND_POSE,
            {
                "hands": pose.to_json()["hands"],
                "state": state,
                "gesture": reading.gesture,
                "signal": reading.signal_index,
                "new": reading.new_gesture,
            },
        )
        self.grounder.noted(pose_event.seq, state, reading)
        try:
            event = super().act(reading.gesture)
        except CommandError:
            self._load(self._events)  # the pose stays stored, without its act: not in force
            raise
        self.grounder.acted(event.payload)
        return event

    def head_gesture(self, value: Any, start: Any, time: Any) -> Event:
        """A recognised nod (1) or shake (-1): stored as seen, then given as feedback."""
        self._check_open()
        if isinstance(value, bool) or value not in HEAD_VALUES:
            raise CommandError(f"a head gesture's value is 1 (nod) or -1 (shake), got {value!r}")
        began, seen = _seconds(start, "start"), _seconds(time, "time")
        if began > seen:
            raise CommandError(
                f"a head gesture cannot begin ({began:g}) after it was seen ({seen:g})"
            )
        if self.run.phase is not Phase.FEEDBACK:
            raise CommandError(f"a {HEAD_VALUES[value]} was seen, but the robot has not acted")
        payload = {"value": int(value), "gesture": HEAD_VALUES[value], "start": began, "time": seen}
        head = self._log(HEAD, payload)
        self.last_head = {"seq": head.seq, **payload}
        try:
            return self.give_feedback(int(value))
        except CommandError:
            self._load(self._events)  # the head event stays stored, without its feedback
            raise

    def act(self, gesture: Any, window_closed: bool = False) -> Event:
        """Unguided only (``None``): in a camera session guidance is a hand pose."""
        if gesture is not None:
            raise CommandError(
                "a camera session's guidance is a hand pose held still, not a gesture number"
            )
        event = super().act(None, window_closed)
        self.grounder.acted(event.payload)
        return event

    def give_feedback(self, value: Any, window_closed: bool = False) -> Event:
        event = super().give_feedback(value, window_closed)
        self.grounder.fed_back(int(event.payload["value"]))
        return event

    # --- what the page shows ----------------------------------------------------------

    def digest(self) -> str:
        return f"{super().digest()}-{grounding_digest(self.grounder.grounding)}"

    def _picture(self, signal_index: int) -> list[list[list[float]]]:
        """A pose as the grounding compares it, for the page to draw: each hand's landmarks
        (x, y) from its palm's centre in palm radii, as a right hand (the features' own)."""
        features = self.grounder.grounding.features[signal_index]
        n_hands = int(features[0])
        hands = features[1 : 1 + n_hands * HAND_FEATURES].reshape(n_hands, N_LANDMARKS, 3)
        return np.round(hands[:, :, :2], 3).tolist()

    def view(self) -> dict[str, Any]:
        view = super().view()
        grounding = self.grounder.grounding
        gestures, reading = gestures_and_reading(
            view, self.grounder, "poses", "picture", self._picture
        )
        view["gestures"] = 0  # no palette: the gesture keys stay off
        view["camera"] = {
            "grounding": grounding.name,
            "gestures": gestures,
            "last_reading": reading,
            "last_head": self.last_head,
            "poses_read": grounding.n_signals,
        }
        return view


def pose(live: CameraSession, message: dict[str, Any]) -> Event:
    """A ``pose`` message: a hand pose held still (``hands``), read as a gesture; the robot acts."""
    return live.guide_pose(message.get("hands"))


def head(live: CameraSession, message: dict[str, Any]) -> Event:
    """A ``head`` message: a recognised nod or shake (``value``, ``start``, ``time``)."""
    return live.head_gesture(message.get("value"), message.get("start"), message.get("time"))


def describe(settings: SessionSettings) -> str:
    return f"camera: head gestures and hand poses, {settings.grounding} grounding"


MODE = SignalMode(
    name="camera",
    summary=(
        "the teacher nods, shakes and shows hand poses to the webcam, read in the browser "
        "(video never leaves it); the robot grounds what the poses mean"
    ),
    session=CameraSession,
    handlers={"pose": pose, "head": head},
    page="camera/page.js",
    describe=describe,
    event_kinds=(HEAD, HAND_POSE),
    gestures=MAX_GESTURES,
)
