"""Whom a console's page is for, and what it is sent: the researcher, or a study's participant.

The researcher's console shows the learner's insides (its name, its Teaching Model, the
chart, the state numbers, Table I). A participant's shows the table, the robot's action,
the signal input, feedback, undo and progress, and of the robot's insides only what the
study's ``transparency`` chooses:

- ``"none"``: nothing of the robot's insides;
- ``"robot-screen"``: what the robot's head screen showed in the paper's experiment (its
  section IV-A): the task state as the robot perceives it, the guidance signal it recalls,
  the action it performed and the reward it perceived.

The participant's view is built from a list of what it may hold (never by removing what
it may not), so a field the researcher's view gains later is not sent to participants
until it is named here. A signal mode's own part of the view reaches a participant only
through its entry of :data:`MODE_PARTS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

Transparency = Literal["none", "robot-screen"]
TRANSPARENCIES: tuple[Transparency, ...] = ("none", "robot-screen")

PARTICIPANT_REFUSED = {
    "pace": "the pace of this session is set by the study",
    "new_session": "the next session starts from the study's page",
    "digest": "a participant's page is not sent the learner's digest",
}
"""Messages a participant's console refuses, and why (one line each)."""

NO_GUIDANCE = "in this part the robot takes no guidance: let it act, then give feedback"
"""A participant's guidance when the learner takes none (the learner's own refusal names it)."""


@dataclass(frozen=True)
class Audience:
    """Whom a console serves: ``participant`` False is the researcher's console (everything)."""

    participant: bool = False
    transparency: Transparency = "none"
    instructions: str = ""
    """The condition's own instructions, shown in the participant's guide."""

    def __post_init__(self) -> None:
        if self.transparency not in TRANSPARENCIES:
            raise ValueError(f"transparency must be one of {TRANSPARENCIES}")

    @property
    def robot_screen(self) -> bool:
        return self.participant and self.transparency == "robot-screen"

    def describe(self) -> dict[str, Any]:
        """What the page needs to know of its audience (in every view)."""
        return {
            "participant": self.participant,
            "transparency": self.transparency if self.participant else "researcher",
            "instructions": self.instructions,
        }

    def view(self, view: dict[str, Any]) -> dict[str, Any]:
        """The view this audience is sent: the researcher's whole, or the participant's part."""
        if not self.participant:
            return {**view, "audience": self.describe()}
        return participant_view(view, self)


def _perceived(perceived: dict[str, Any] | None) -> dict[str, Any] | None:
    """The robot's perception in words: its fields, never its state number."""
    if perceived is None:
        return None
    return {k: v for k, v in perceived.items() if k != "index"}


def _world(world: dict[str, Any] | None) -> dict[str, Any] | None:
    """The table as anyone in the room sees it (a task's world by its name, not its number)."""
    if world is None:
        return None
    return {k: v for k, v in world.items() if k != "index"}


def participant_view(view: dict[str, Any], audience: Audience) -> dict[str, Any]:
    """A participant's view: what the study shows of a researcher's ``view``."""
    screen = audience.robot_screen
    last = view["last"]
    shown_last = None
    if last is not None:
        shown_last = {k: last[k] for k in ("trial", "action", "action_name", "changed", "outcome")}
        if screen:  # what the robot's screen showed: its state, the signal, the reward
            shown_last.update(
                perceived=_perceived(last["perceived"]),
                recalled=last["recalled"],
                reward=last["reward"],
            )
    task = view["task"]
    out: dict[str, Any] = {
        "type": "view",
        "session": view["session"],
        "gestures": view["gestures"],
        "uses_guidance": view["uses_guidance"],
        "action_names": view["action_names"],
        "task": {
            "name": task["name"],
            "kind": task["kind"],
            "help": task["help"],
            "start_word": task["start_word"],
            "spec": "",
        },
        "starts": view["starts"],
        "objects": view["objects"],
        "phase": view["phase"],
        "world": _world(view["world"]),
        "world_before": _world(view["world_before"]),  # the table before the robot's action
        "frame": view["frame"],
        "perceived": _perceived(view["perceived"]) if screen else None,
        "recalled": view["recalled"] if screen else None,
        "last": shown_last,
        "last_outcome": view["last_outcome"],
        "undoable": view["undoable"],
        "counters": {"trial": view["counters"]["trial"]},
        "progress": [
            {k: p[k] for k in ("object", "label", "trials", "sorted")} for p in view["progress"]
        ],
        "ended": view["ended"],
        "signals": view["signals"],
        "deadline_in": view.get("deadline_in"),
        "broken": view.get("broken"),
        "audience": audience.describe(),
    }
    mode = view["signals"]["mode"]
    part = MODE_PARTS.get(mode)
    if part is not None and mode in view:
        out[mode] = part(view[mode], screen)
    return out


def _strokes_part(strokes: dict[str, Any], screen: bool) -> dict[str, Any]:
    """The pad's stamps and how the latest stroke was taken; which gesture it was read as
    only on the robot's screen, and what a gesture means never."""
    reading = strokes["last_reading"]
    shown = None
    if reading is not None:
        shown = {"seq": reading["seq"], "thumbnail": reading["thumbnail"]}
        if screen:
            shown.update(gesture=reading["gesture"], new=reading["new"])
    return {
        "stamps": strokes["stamps"],
        "last_reading": shown,
        "gestures": [
            {"gesture": g["gesture"], "thumbnail": g["thumbnail"]} for g in strokes["gestures"]
        ]
        if screen
        else [],
    }


def _camera_part(camera: dict[str, Any], screen: bool) -> dict[str, Any]:
    """What the camera saw of the participant; the pose gestures' groups are the robot's."""
    reading = camera["last_reading"]
    return {
        "grounding": "",
        "gestures": [],
        "last_reading": None
        if reading is None or not screen
        else {"seq": reading["seq"], "gesture": reading["gesture"], "new": reading["new"]},
        "last_head": camera["last_head"],
        "poses_read": camera["poses_read"],
    }


MODE_PARTS: dict[str, Callable[[dict[str, Any], bool], dict[str, Any]]] = {
    "strokes": _strokes_part,
    "camera": _camera_part,
}
"""A signal mode's part of a participant's view, by the mode's name (the view's key); a
mode without an entry sends a participant none of its part."""
