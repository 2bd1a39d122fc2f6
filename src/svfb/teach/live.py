"""The live teaching session: the teacher's commands, applied to the learner and logged.

Each command is checked against the session's phase first, then applied to the
:class:`~svfb.session.InteractiveRun` (the simulation's learner code), then committed to
the store; only then is it acknowledged. An undo is an appended event after which the
learner is rebuilt from the log, so it is exactly the learner that never got the signal.
:meth:`LiveSession.view` is what the page draws.
"""

from __future__ import annotations

import random
from dataclasses import asdict
from typing import Any

import numpy as np

from svfb.errors import CommandError, ConfigError, SessionError
from svfb.session import ActResult, Phase
from svfb.tasks.finite import FiniteTask
from svfb.tasks.sorting import SortingTask
from svfb.teach.replay import (
    LoggedStep,
    act_payload,
    drawn_start,
    effective_events,
    learner_digest,
    replay,
    undo_target,
)
from svfb.teach.settings import SessionSettings, check_pace
from svfb.teach.store import (
    ACT,
    CLOSE,
    EVENT_KINDS,
    FEEDBACK,
    OBJECT,
    OPEN,
    PACE,
    UNDO,
    Event,
    EventStore,
)
from svfb.world import Outcome


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


class LiveSession:
    """One session being taught, backed by its event store: the palette mode's session, and
    the base of every signal mode's (:mod:`svfb.teach.modes`).

    Use :meth:`start` for a new session and :meth:`resume` to continue a stored one, or
    :func:`svfb.teach.modes.start` and :func:`~svfb.teach.modes.resume`, which pick the
    class the settings' signal mode names.
    """

    def __init__(self, store: EventStore, session: int, events: list[Event]) -> None:
        self.store = store
        self.session = session
        self._random = random.Random()
        self._load(events)

    def _load(self, events: list[Event]) -> None:
        """Rebuild everything from the log (at start, resume and after an undo)."""
        rebuilt = replay(events)
        mode = rebuilt.settings.signal_mode()
        if not isinstance(self, mode.session):
            raise TypeError(
                f"a {mode.name} session is a {mode.session.__name__}, not a {type(self).__name__}"
            )
        self.settings = rebuilt.settings
        self.run = rebuilt.run
        self.task: FiniteTask = self.run.task
        self.task_view = self.settings.make_view()
        self.outcome_names = self.task_view.outcome_names
        self.steps: list[LoggedStep] = rebuilt.steps
        self.trial_objects = rebuilt.trial_objects
        self.closed = rebuilt.closed
        self._pending: Event | None = rebuilt.pending_act
        self._pending_result: ActResult | None = rebuilt.pending_result
        self._events = list(events)
        self.pace = self.settings.pace
        self.guidance_window = self.settings.guidance_window
        self.feedback_window = self.settings.feedback_window
        for event in events:
            if event.kind == PACE:
                self.pace = event.payload["pace"]
                self.guidance_window = event.payload["guidance_window"]
                self.feedback_window = event.payload["feedback_window"]
        self._summary: dict[str, Any] | None = None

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
        live._log(OPEN, {"resumed": True})
        return live

    def _log(self, kind: str, payload: dict[str, Any]) -> Event:
        if kind not in EVENT_KINDS and kind not in self.settings.signal_mode().event_kinds:
            raise ValueError(f"a {self.settings.signals} session writes no {kind!r} events")
        event = self.store.append(self.session, kind, payload)
        self._events.append(event)
        return event

    # --- the teacher's commands --------------------------------------------------------

    @property
    def phase(self) -> Phase:
        return self.run.phase

    def _check_open(self) -> None:
        if self.closed:
            raise CommandError("this session has ended; start a new session to teach again")

    def start_trial(self, choice: Any) -> Event:
        """Start a trial at named start ``choice`` (an index; the sorting task's objects),
        or at one the task's start distribution draws for ``"random"`` (its seed is stored)."""
        self._check_open()
        starts = self.task_view.named_starts
        word = self.task_view.start_word
        draw_seed = None
        if choice == "random":
            draw_seed = self._random.randrange(2**31)
            world = drawn_start(self.task, draw_seed)
            index = next((i for i, s in enumerate(starts) if s.world == world), -1)
        elif _is_int(choice) and 0 <= choice < len(starts):
            index, world = choice, starts[choice].world
        else:
            choices = f"0..{len(starts) - 1} or 'random'" if starts else "'random'"
            raise CommandError(f"{word} must be {choices}, got {choice!r}")
        if self.run.phase is not Phase.OBJECT:
            under_way = (
                "an object is already on the table" if word == "object" else "a trial is under way"
            )
            raise CommandError(f"{under_way}; the robot waits for {self.run.phase.value}")
        self.run.start_trial(world)
        trial = self.run.trial
        self.trial_objects.append(index)
        payload: dict[str, Any] = {
            "object": index,
            "world": world,
            "trial": trial,
            "random": choice == "random",
        }
        if draw_seed is not None:
            payload["draw_seed"] = draw_seed
        return self._log(OBJECT, payload)

    place_object = start_trial  # the sorting task's words for it

    def act(self, gesture: Any, window_closed: bool = False) -> Event:
        """The robot acts, after guidance ``gesture`` (an int) or none (``None``).

        The gesture's type is checked here; its range, and whether the learner takes
        guidance at all, by the run itself (one check each, one place each).
        """
        self._check_open()
        if gesture is not None and not _is_int(gesture):
            raise CommandError(
                f"a gesture is a number 0..{self.settings.gestures - 1}, got {gesture!r}"
            )
        if self.run.phase is Phase.OBJECT:
            raise CommandError(
                "no object is on the table: place one first"
                if self.task_view.start_word == "object"
                else "no trial is under way: start one first"
            )
        if self.run.phase is Phase.FEEDBACK:
            raise CommandError("the robot has acted and waits for feedback (nod or shake)")
        trial = self.run.trial
        try:
            result = self.run.act(gesture)
        except SessionError as error:
            raise CommandError(str(error)) from None
        payload = act_payload(trial, result)
        if window_closed:
            payload["window_closed"] = True
        event = self._log(ACT, payload)
        self._pending, self._pending_result = event, result
        return event

    def give_feedback(self, value: Any, window_closed: bool = False) -> Event:
        """Feedback on the robot's last action: +1 (nod), -1 (shake) or None (no signal)."""
        self._check_open()
        # The JSON type here (true is not 1); the value itself is the run's to check.
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise CommandError(f"feedback is +1 (nod), -1 (shake) or none, got {value!r}")
        if self.run.phase is not Phase.FEEDBACK or self._pending is None:
            last = self._events[-1] if self._events else None
            if last is not None and last.kind == FEEDBACK and last.payload.get("window_closed"):
                raise CommandError(
                    "the feedback window closed: that action counted as no feedback (undo takes it back)"
                )
            raise CommandError("the robot has not acted yet: there is nothing to give feedback on")
        try:
            self.run.give_feedback(value)
        except SessionError as error:
            raise CommandError(str(error)) from None
        stored = 0 if value is None else int(value)
        payload: dict[str, Any] = {"value": stored}
        if window_closed:
            payload["window_closed"] = True
        event = self._log(FEEDBACK, payload)
        assert self._pending_result is not None
        self.steps.append(LoggedStep.of(self._pending, self._pending_result, event))
        self._pending, self._pending_result = None, None
        return event

    def undo(self) -> Event:
        """Take back the latest signal (a feedback, or a guidance with the act it caused).

        Only within the current step: once an object is placed nothing before it can be
        taken back. The undo is appended; the learner is then rebuilt from the log.
        """
        self._check_open()
        effective = effective_events(self._events)
        target = undo_target(effective)
        if target is None:
            raise CommandError(
                f"nothing to undo: the robot has had no signal since the {self.task_view.start_word}"
            )
        if target.kind == ACT and target.payload["guidance"] < 0:
            raise CommandError(
                "nothing to undo: the robot acted unguided; give feedback, or undo the feedback"
            )
        event = self.store.append(self.session, UNDO, {"undoes": target.seq, "kind": target.kind})
        self._load([*self._events, event])
        return event

    def end(self) -> Event:
        """Close the session: no more signals; the page shows its Table I."""
        self._check_open()
        event = self._log(CLOSE, {"steps": len(self.steps)})
        self.closed = True
        return event

    def set_pace(self, pace: Any, guidance_window: Any, feedback_window: Any) -> Event:
        """Change the step rhythm: the robot waits for the teacher, or for timed windows."""
        self._check_open()
        try:
            check_pace(pace, guidance_window, feedback_window)
        except ConfigError as error:
            raise CommandError(str(error)) from None
        event = self._log(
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

    def progress(self) -> list[dict[str, Any]]:
        """Per named start (the sorting task's objects): its trials, how many reached the
        goal, and whether its latest trial was done by the robot alone (goal reached, no
        shake, no guidance)."""
        by_trial: dict[int, list[LoggedStep]] = {}
        for step in self.steps:
            by_trial.setdefault(step.trial, []).append(step)
        rows = []
        # A task with too many starts to name (Taxi) has one row: its drawn starts.
        groups = [(i, s.name) for i, s in enumerate(self.task_view.named_starts)] or [
            (-1, "drawn starts")
        ]
        for index, name in groups:
            trials = [t for t, o in enumerate(self.trial_objects) if o == index]
            finished = [
                t
                for t in trials
                if by_trial.get(t) and by_trial[t][-1].outcome != Outcome.CONTINUES
            ]
            sorted_ = [t for t in finished if by_trial[t][-1].outcome == Outcome.SUCCEEDED]
            latest = by_trial[finished[-1]] if finished else None
            alone = latest is not None and (
                latest[-1].outcome == Outcome.SUCCEEDED
                and all(s.feedback >= 0 and s.guidance < 0 for s in latest)
            )
            rows.append(
                {
                    "object": index,
                    "label": name,
                    "trials": len(finished),
                    "sorted": len(sorted_),
                    "alone": alone,
                }
            )
        return rows

    def summary(self) -> dict[str, Any]:
        """Table I of the session beside the paper's (computed once the session has ended)."""
        if self._summary is None or not self.closed:
            from svfb.teach.summary import session_table

            table = session_table(self._events)
            self._summary = {
                "rows": table.rows(),
                "trials": table.trials.finished,
                "unfinished_trials": table.trials.unfinished,
                "trials_text": str(table.trials),
            }
        return self._summary

    def _perceived(self, state: int) -> dict[str, Any]:
        fields = [list(f) for f in self.task_view.perceived_fields(state)]
        named = {"index": state, "name": self.task.state_names[state], "fields": fields}
        if isinstance(self.task, SortingTask):
            return {**asdict(self.task.describe_state(state)), **named}
        return named

    def _world(self, world: int) -> dict[str, Any]:
        if not isinstance(self.task, SortingTask):
            return {"index": world, "name": self.task.world_names[world]}
        w = self.task.decode_world(world)
        obj = self.task.config.objects[w.object_index]
        return {
            "left_hand": w.left_hand,
            "right_hand": w.right_hand,
            "location": w.location,
            "photographed": w.photographed,
            "object": {
                "index": w.object_index,
                "type": obj.type,
                "colour": obj.colour,
                "size": obj.size,
                "label": obj.label,
            },
        }

    def view(self) -> dict[str, Any]:
        run, task, task_view = self.run, self.task, self.task_view
        world = world_before = perceived = frame = None
        pending = self._pending_result if run.phase is Phase.FEEDBACK else None
        if run.world >= 0:
            # While the robot waits for feedback, the table already shows what its action
            # did: the teacher judges an action they can see.
            shown = pending.world_after if pending else run.world
            world = self._world(shown)
            world_before = self._world(run.world)
            perceived = self._perceived(pending.state if pending else run.state)
            frame = task_view.frame(shown, pending.action if pending else None)
        last = None
        if pending is not None or self.steps:
            a: ActResult | LoggedStep
            if pending is not None:
                a, feedback = pending, None
                trial = run.trial
            else:
                step = self.steps[-1]
                a, feedback, trial = step, step.feedback, step.trial
            last = {
                "trial": trial,
                "state": a.state,
                "perceived": self._perceived(a.state),
                "guidance": a.guidance,
                "recalled": a.recalled,
                "action": a.action,
                "action_name": task.action_names[a.action],
                "changed": a.world_after != a.world_before,
                "outcome": self.outcome_names[a.outcome],
                "task_reward": a.reward,
                "reward": feedback if self.run.learner.uses_feedback else None,
            }
        steps = self.steps
        last_outcome = steps[-1].outcome if steps and run.phase is Phase.OBJECT else None
        guidance = np.cumsum([s.guidance >= 0 for s in steps]).tolist() if steps else []
        negative = np.cumsum([s.feedback < 0 for s in steps]).tolist() if steps else []
        teaching = self.run.teaching_values()[: self.settings.gestures]
        progress = self.progress()
        effective = effective_events(self._events)
        target = undo_target(effective)
        undoable = (
            None
            if self.closed
            or target is None
            or (target.kind == ACT and target.payload["guidance"] < 0)
            else target.kind
        )
        return {
            "type": "view",
            "session": self.session,
            "learner": self.settings.learner,
            "condition": self.settings.condition,
            "picture": self.settings.picture,
            "gestures": self.settings.gestures,
            "uses_guidance": self.run.learner.uses_guidance,
            "action_names": list(task.action_names),
            "task": {
                "name": task.name,
                "kind": task_view.kind,
                "spec": self.settings.task,
                "help": task_view.help(),
                "start_word": task_view.start_word,
            },
            "starts": [{"index": i, "name": s.name} for i, s in enumerate(task_view.named_starts)],
            "objects": [
                {"index": i, "type": o.type, "colour": o.colour, "size": o.size, "label": o.label}
                for i, o in enumerate(task.config.objects)
            ]
            if isinstance(task, SortingTask)
            else [],
            "pace": {
                "pace": self.pace,
                "guidance_window": self.guidance_window,
                "feedback_window": self.feedback_window,
            },
            "phase": "ended" if self.closed else run.phase.value,
            "world": world,
            "world_before": world_before,
            "frame": frame,
            "perceived": perceived,
            "recalled": run.recalled_signal() if run.phase is Phase.GUIDANCE else None,
            "last": last,
            "last_outcome": None if last_outcome is None else self.outcome_names[last_outcome],
            "undoable": undoable,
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
            "progress": progress,
            # Learned: the robot alone from every named start (drawn starts prove less).
            "learned": bool(task_view.named_starts) and all(p["alone"] for p in progress),
            "ended": self.closed,
            "summary": self.summary() if self.closed else None,
            "digest": self.digest(),
        }
