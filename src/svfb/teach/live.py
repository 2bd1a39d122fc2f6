"""The live teaching session: the teacher's commands, applied to the learner and logged.

Each command is checked against the session's phase first, then applied to the
:class:`~svfb.session.InteractiveRun` (the simulation's learner code), then committed to
the store; only then is it acknowledged. :meth:`LiveSession.view` is what the page draws.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np

from svfb.engine import CONTINUES, FAILED, SUCCEEDED, TRUNCATED
from svfb.session import Phase, SessionError
from svfb.teach.replay import (
    LoggedStep,
    SessionSettings,
    check_pace,
    learner_digest,
    replay,
)
from svfb.teach.store import ACT, FEEDBACK, OBJECT, OPEN, PACE, Event, EventStore

OUTCOME_NAMES = {
    CONTINUES: "continues",
    SUCCEEDED: "sorted",
    FAILED: "wrong zone",
    TRUNCATED: "time limit",
}


class CommandError(ValueError):
    """A teacher's command that cannot be carried out now; nothing was changed or stored."""


class LiveSession:
    """One session being taught, backed by its event store.

    Use :meth:`start` for a new session and :meth:`resume` to continue a stored one.
    """

    def __init__(self, store: EventStore, session: int, events: list[Event]) -> None:
        rebuilt = replay(events)
        self.store = store
        self.session = session
        self.settings = rebuilt.settings
        self.run = rebuilt.run
        self.task = self.run.task
        self.steps: list[LoggedStep] = rebuilt.steps
        self._pending: Event | None = rebuilt.pending_act
        self.pace = self.settings.pace
        self.guidance_window = self.settings.guidance_window
        self.feedback_window = self.settings.feedback_window
        for event in events:
            if event.kind == PACE:
                self.pace = event.payload["pace"]
                self.guidance_window = event.payload["guidance_window"]
                self.feedback_window = event.payload["feedback_window"]
        self.objects_placed = sum(e.kind == OBJECT for e in events)
        self.last_outcome: int | None = self.steps[-1].outcome if self.steps else None
        self._random = random.Random()

    @classmethod
    def start(cls, store: EventStore, settings: SessionSettings) -> LiveSession:
        settings.validate()
        session = store.create_session(settings.to_dict())
        store.append(session, OPEN, {"resumed": False})
        return cls(store, session, store.events(session))

    @classmethod
    def resume(cls, store: EventStore, session: int) -> LiveSession:
        events = store.events(session)
        live = cls(store, session, events)  # replays, and checks, before anything is written
        store.append(session, OPEN, {"resumed": True})
        return live

    # --- the teacher's commands --------------------------------------------------------

    @property
    def phase(self) -> Phase:
        return self.run.phase

    def place_object(self, choice: Any) -> Event:
        """Put object ``choice`` (0..5) on z2, or a random one for ``"random"``."""
        n_objects = len(self.task.config.objects)
        if choice == "random":
            index = self._random.randrange(n_objects)
        elif isinstance(choice, int) and not isinstance(choice, bool) and 0 <= choice < n_objects:
            index = choice
        else:
            raise CommandError(f"object must be 0..{n_objects - 1} or 'random', got {choice!r}")
        if self.run.phase is not Phase.OBJECT:
            raise CommandError(
                f"an object is already on the table; the robot waits for {self.run.phase.value}"
            )
        world = self.task.start_world(index)
        self.run.start_trial(world)
        event = self.store.append(
            self.session,
            OBJECT,
            {
                "object": index,
                "world": world,
                "trial": self.run.trial,
                "random": choice == "random",
            },
        )
        self.objects_placed += 1
        self.last_outcome = None
        return event

    def act(self, gesture: Any) -> Event:
        """The robot acts, after guidance ``gesture`` (an int) or none (``None``)."""
        if gesture is not None and (not isinstance(gesture, int) or isinstance(gesture, bool)):
            raise CommandError(
                f"a gesture is a number 0..{self.settings.gestures - 1}, got {gesture!r}"
            )
        if self.run.phase is Phase.OBJECT:
            raise CommandError("no object is on the table: place one first")
        if self.run.phase is Phase.FEEDBACK:
            raise CommandError("the robot has acted and waits for feedback (nod or shake)")
        if gesture is not None and not 0 <= gesture < self.settings.gestures:
            raise CommandError(
                f"gesture {gesture} does not exist (0..{self.settings.gestures - 1})"
            )
        trial = self.run.trial
        try:
            result = self.run.act(gesture)
        except SessionError as error:
            raise CommandError(str(error)) from None
        event = self.store.append(
            self.session,
            ACT,
            {
                "trial": trial,
                "state": result.state,
                "guidance": result.guidance,
                "recalled": result.recalled,
                "action": result.action,
                "world_before": result.world_before,
                "world_after": result.world_after,
                "outcome": result.outcome,
            },
        )
        self._pending = event
        return event

    def give_feedback(self, value: Any) -> Event:
        """Feedback on the robot's last action: +1 (nod), -1 (shake) or None (no signal)."""
        if value is not None and (isinstance(value, bool) or value not in (1, -1)):
            raise CommandError(f"feedback is +1 (nod), -1 (shake) or none, got {value!r}")
        if self.run.phase is not Phase.FEEDBACK or self._pending is None:
            raise CommandError("the robot has not acted yet: there is nothing to give feedback on")
        stored = 0 if value is None else int(value)
        try:
            self.run.give_feedback(None if value is None else stored)
        except SessionError as error:
            raise CommandError(str(error)) from None
        event = self.store.append(self.session, FEEDBACK, {"value": stored})
        a = self._pending.payload
        self.steps.append(
            LoggedStep(
                a["trial"],
                a["state"],
                a["guidance"],
                a["recalled"],
                a["action"],
                a["world_before"],
                a["world_after"],
                a["outcome"],
                stored,
                self._pending.time,
                event.time,
            )
        )
        self._pending = None
        self.last_outcome = a["outcome"] if a["outcome"] != CONTINUES else None
        return event

    def set_pace(self, pace: Any, guidance_window: Any, feedback_window: Any) -> Event:
        """Change the step rhythm: the robot waits for the teacher, or for timed windows."""
        try:
            check_pace(pace, guidance_window, feedback_window)
        except ValueError as error:
            raise CommandError(str(error)) from None
        event = self.store.append(
            self.session,
            PACE,
            {
                "pace": pace,
                "guidance_window": float(guidance_window),
                "feedback_window": float(feedback_window),
            },
        )
        self.pace, self.guidance_window, self.feedback_window = (
            pace,
            float(guidance_window),
            float(feedback_window),
        )
        return event

    # --- what the page shows ----------------------------------------------------------

    def digest(self) -> str:
        return learner_digest(self.run)

    def gesture_meanings(self) -> list[int]:
        """The action the robot believes each gesture means, -1 while it knows none.

        A gesture means an action once that action's Teaching Model value has risen
        above where every value starts, i.e. a nod reinforced it under this gesture.
        """
        values = self.run.teaching_values()[: self.settings.gestures]
        initial = self.run.learner.initial_value
        best = values.argmax(axis=1)
        return [int(b) if values[g, b] > initial else -1 for g, b in enumerate(best)]

    def view(self) -> dict[str, Any]:
        run, task = self.run, self.task
        config = task.config
        world = None
        perceived = None
        if run.world >= 0:
            w = task.decode_world(run.world)
            obj = config.objects[w.object_index]
            world = {
                "left_hand": w.left_hand,
                "right_hand": w.right_hand,
                "location": w.location,
                "photographed": w.photographed,
                "object": {
                    "index": w.object_index,
                    "type": obj.type,
                    "colour": obj.colour,
                    "size": obj.size,
                },
            }
            perceived = _perceived(task, run.state)
        last = None
        if self._pending is not None or self.steps:
            if self._pending is not None:
                a, feedback = self._pending.payload, None
            else:
                step = self.steps[-1]
                a, feedback = step.__dict__, step.feedback
            last = {
                "state": a["state"],
                "perceived": _perceived(task, a["state"]),
                "guidance": a["guidance"],
                "recalled": a["recalled"],
                "action": a["action"],
                "action_name": task.action_names[a["action"]],
                "outcome": OUTCOME_NAMES[a["outcome"]],
                "reward": feedback if self.settings.learner in ("svfb", "fb") else None,
            }
        steps = self.steps
        guidance = np.cumsum([s.guidance >= 0 for s in steps]).tolist() if steps else []
        negative = np.cumsum([s.feedback < 0 for s in steps]).tolist() if steps else []
        teaching = self.run.teaching_values()[: self.settings.gestures]
        return {
            "type": "view",
            "session": self.session,
            "learner": self.settings.learner,
            "condition": self.settings.condition,
            "picture": self.settings.picture,
            "gestures": self.settings.gestures,
            "uses_guidance": self.run.learner.uses_guidance,
            "action_names": list(task.action_names),
            "objects": [
                {"index": i, "type": o.type, "colour": o.colour, "size": o.size, "label": o.label}
                for i, o in enumerate(config.objects)
            ],
            "pace": {
                "pace": self.pace,
                "guidance_window": self.guidance_window,
                "feedback_window": self.feedback_window,
            },
            "phase": run.phase.value,
            "world": world,
            "perceived": perceived,
            "recalled": run.recalled_signal() if run.phase is Phase.GUIDANCE else None,
            "last": last,
            "last_outcome": None if self.last_outcome is None else OUTCOME_NAMES[self.last_outcome],
            "counters": {
                "trial": run.trial + 1,
                "steps": len(steps),
                "feedback": sum(s.feedback != 0 for s in steps),
                "negative_feedback": sum(s.feedback < 0 for s in steps),
                "guidance": sum(s.guidance >= 0 for s in steps),
            },
            "history": {"guidance": guidance, "negative_feedback": negative},
            "teaching": {
                "values": np.round(teaching, 4).tolist(),
                "initial": self.run.learner.initial_value,
                "meanings": self.gesture_meanings(),
            },
            "digest": self.digest(),
        }


def _perceived(task, state: int) -> dict[str, Any]:
    """A perceived state's parts, by name; descriptor parts the robot lacks read "Unknown"."""
    name = task.state_names[state]
    parts = dict(item.split("=", 1) for item in name.split(" "))
    descriptor = parts["D"].split("/")
    kinds = ("type", "colour", "size")
    described = {k: (descriptor[i] if i < len(descriptor) else None) for i, k in enumerate(kinds)}
    return {
        "index": state,
        "name": name,
        "left_hand": parts["lh"],
        "right_hand": parts["rh"],
        "location": parts["object"],
        **described,
    }
