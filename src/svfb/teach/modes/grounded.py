"""What the raw-signal modes share: a grounding rebuilt from the log, and the guidance checks.

A raw-signal mode (strokes, the camera's hand poses) stores each signal as its own event,
raw, right before the ``act`` it guides; the session's grounding reads it as a gesture
and learns from the feedback on every action in a state where a signal was given. A
signal counts exactly when the event after it is its ``act`` and that act is still in
force, so an undone signal, or one whose act a killed server never wrote, leaves no
trace. :class:`SignalGrounder` holds that rule once; a mode says only how its stored
payload becomes a raw signal (:meth:`SignalGrounder.parse`) and which kind reads it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from svfb.errors import SignalError
from svfb.session import Phase
from svfb.signals.grounding import FeedbackGrounding, OnlineClustering, Reading
from svfb.signals.kinds import SignalKind
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.replay import ReplayError, effective_events
from svfb.teach.settings import SessionSettings
from svfb.teach.store import ACT, FEEDBACK, Event


def make_grounding(kind: SignalKind, settings: SessionSettings, n_actions: int) -> OnlineClustering:
    """The session's grounding of ``kind``, sized to its learner's gesture tables."""
    if settings.grounding == "clustering":
        return OnlineClustering(kind, max_gestures=settings.gestures)
    return FeedbackGrounding(kind, n_actions, max_gestures=settings.gestures)


def grounding_digest(grounding: OnlineClustering) -> str:
    """A short fingerprint of everything the grounding has learned."""
    digest = hashlib.sha256()
    n = grounding.n_signals
    digest.update(np.ascontiguousarray(grounding.features).tobytes())
    digest.update(grounding.labels.tobytes())
    digest.update(repr((n, grounding.n_gestures_made, grounding._join_distance())).encode())
    if isinstance(grounding, FeedbackGrounding):
        digest.update(np.ascontiguousarray(grounding._confirmed[:n]).tobytes())
        digest.update(np.ascontiguousarray(grounding._ruled_out[:n]).tobytes())
        digest.update(repr((grounding._same_meaning_gaps, grounding._other_meaning_gaps)).encode())
    return digest.hexdigest()[:16]


def check_can_guide(live: LiveSession) -> None:
    """Refuse, in one line, a signal given when the robot takes no guidance now."""
    if live.run.phase is not Phase.GUIDANCE:
        if live.run.phase is Phase.FEEDBACK:
            raise CommandError("the robot has acted and waits for feedback (nod or shake)")
        raise CommandError(
            "no object is on the table: place one first"
            if live.task_view.start_word == "object"
            else "no trial is under way: start one first"
        )
    if not live.run.learner.uses_guidance:
        raise CommandError(
            f"the {live.run.learner.name} learner takes no guidance; give feedback only"
        )


def gestures_and_reading(
    view: dict[str, Any],
    grounder: SignalGrounder,
    count_key: str,
    picture_key: str,
    picture: Callable[[int], Any],
) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """What a raw-signal mode's view shows of its grounding: the robot's gestures (how many
    signals each holds, as ``count_key``; its believed meaning; ``picture`` of its latest
    signal, as ``picture_key``) and the last reading. The view's Teaching Model is cut to
    the gestures made."""
    grounding = grounder.grounding
    made = grounding.n_gestures_made
    meanings = view["teaching"]["meanings"][:made]
    gestures = []
    for g in range(made):
        members = np.flatnonzero(grounding.labels == g)
        if members.size == 0:
            continue  # merged into another, or all its signals moved out
        gestures.append(
            {
                "gesture": g,
                count_key: int(members.size),
                "meaning": meanings[g],
                picture_key: picture(int(members[-1])),
            }
        )
    reading = None
    if grounder.readings:
        seq, r = grounder.readings[-1]
        reading = {
            "seq": seq,
            "gesture": r.gesture,
            "now": grounding.gesture_of(r.signal_index),
            "new": r.new_gesture,
            picture_key: picture(r.signal_index),
        }
    view["teaching"] = {
        **view["teaching"],
        "values": view["teaching"]["values"][:made],
        "meanings": meanings,
    }
    return gestures, reading


class SignalGrounder:
    """The grounding and what it needs from the log: which signal was given in which state."""

    event_kind: ClassVar[str]
    """The stored event of one raw signal (its payload has ``state`` and ``gesture``)."""

    def __init__(self, settings: SessionSettings, n_actions: int) -> None:
        self.grounding = make_grounding(self.make_kind(), settings, n_actions)
        self.signal_in_state: dict[int, int] = {}  # state -> its latest signal's index
        self.last_act: dict[str, Any] | None = None
        self.readings: list[tuple[int, Reading]] = []  # (signal event seq, reading)

    @staticmethod
    def make_kind() -> SignalKind:
        raise NotImplementedError

    @staticmethod
    def parse(payload: dict[str, Any]) -> Any:
        """The raw signal of a stored event (raises KeyError, TypeError or SignalError)."""
        raise NotImplementedError

    def read(self, signal: Any, state: int) -> Reading:
        try:
            return self.grounding.read(signal, state)
        except SignalError:  # the signal was checked already: only the gesture ids can run out
            raise CommandError(
                f"the robot has found {self.grounding.max_gestures} gestures, the most a session "
                "holds: give one it knows (see its gestures), or start a new session"
            ) from None

    def noted(self, seq: int, state: int, reading: Reading) -> None:
        self.signal_in_state[state] = reading.signal_index
        self.readings.append((seq, reading))

    def acted(self, payload: dict[str, Any]) -> None:
        self.last_act = payload

    def fed_back(self, value: int) -> None:
        act = self.last_act
        if act is None or value == 0:
            return
        signal = self.signal_in_state.get(int(act["state"]))
        if signal is not None:
            self.grounding.feedback(signal, int(act["action"]), float(value))

    def _replay_signal(self, event: Event) -> None:
        p = event.payload
        try:
            reading = self.grounding.read(self.parse(p), int(p["state"]))
        except (KeyError, TypeError, SignalError) as error:
            raise ReplayError(f"event {event.seq} ({event.kind}) is malformed: {error}") from None
        if reading.gesture != int(p["gesture"]):
            raise ReplayError(
                f"event {event.seq}: the {event.kind} replays as gesture {reading.gesture}, "
                f"the log says {p['gesture']}"
            )
        self.noted(event.seq, int(p["state"]), reading)

    @classmethod
    def rebuilt(cls, settings: SessionSettings, n_actions: int, events: list[Event]) -> Any:
        """The grounding of a session's log: its signals in force and their feedback, in order."""
        grounder = cls(settings, n_actions)
        effective = effective_events(events)
        in_force = {e.seq for e in effective}
        by_seq = {e.seq: e for e in events}
        for event in effective:
            if event.kind == cls.event_kind:
                after = by_seq.get(event.seq + 1)
                if after is None or after.kind != ACT or after.seq not in in_force:
                    continue  # undone, or its act was never written
                grounder._replay_signal(event)
            elif event.kind == ACT:
                grounder.acted(event.payload)
            elif event.kind == FEEDBACK:
                grounder.fed_back(int(event.payload["value"]))
        return grounder
