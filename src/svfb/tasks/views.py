"""What the teaching console shows of a task: a picture of its world, its named starts, and
what the robot perceives, so that one page can teach any finite task.

The sorting task keeps its table (the page draws it); a Gymnasium toy-text task draws from
its environment's own ``render()`` (an rgb_array frame as a PNG image, or its ansi text);
a task written with :func:`~svfb.tasks.custom.build_task` may give a ``render`` hook; any
other task gets a generic panel (state's name, actions, last outcome, reward).
"""

from __future__ import annotations

import base64
import html
import io
import logging
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.errors import TaskError, one_line
from svfb.tasks.finite import FiniteTask
from svfb.world import Outcome

MAX_NAMED_STARTS = 24
"""A task with more start states than this offers none by name: its starts are drawn."""

_LOG = logging.getLogger("svfb.teach")

RenderHook = Callable[[int], Any]
"""``hook(world)``: an SVG string, or a mapping with a ``"state"`` name and ``"actions"`` names."""


@dataclass(frozen=True)
class NamedStart:
    """A start the teacher can pick: a trial begins in world state ``world``."""

    name: str
    world: int


class TaskView:
    """The generic view: any finite task, shown by its names.

    Subclasses draw a picture (:meth:`frame`) and describe the perceived state in parts
    (:meth:`perceived_fields`); the page draws whatever kind of frame it is given.
    """

    kind = "generic"
    start_word = "start"  # what the teacher picks to start a trial
    outcome_names: Mapping[int, str] = {
        Outcome.CONTINUES: "continues",
        Outcome.SUCCEEDED: "goal reached",
        Outcome.FAILED: "failed",
        Outcome.TRUNCATED: "time limit",
    }

    def __init__(self, task: FiniteTask) -> None:
        self.task = task
        self._starts = self._named_starts()
        self._checked = False  # a view is checked once, however many sessions it serves

    def _named_starts(self) -> list[NamedStart]:
        worlds = np.flatnonzero(self.task.start_probability > 0)
        if len(worlds) > MAX_NAMED_STARTS:
            return []
        return [NamedStart(self.task.world_names[w], int(w)) for w in worlds]

    @property
    def named_starts(self) -> list[NamedStart]:
        return self._starts

    def help(self) -> str:
        """The task in a sentence, for the page's guide."""
        return (
            f"Teach the robot {self.task.name}: reach the goal. It perceives {self.task.n_states}"
            f" states and has {self.task.n_actions} actions ({', '.join(self.task.action_names)})."
        )

    def frame(self, world: int, action: int | None) -> dict[str, Any]:
        """What the page draws of world state ``world`` (just after ``action``, if any)."""
        return {"kind": "generic", "state": self.task.world_names[world], "actions": None}

    def perceived_fields(self, state: int) -> list[tuple[str, str]]:
        """The perceived state in parts, for the transparency panel."""
        return [("state", self.task.state_names[state])]

    def checked_worlds(self) -> list[int]:
        """The world states :meth:`check` draws: every named start (or the first start world)."""
        return [s.world for s in self._starts] or [int(np.argmax(self.task.start_probability))]

    def draw(self, world: int, action: int | None) -> dict[str, Any]:
        """The frame as :meth:`frame` gives it, failures raised (what :meth:`check` calls)."""
        return self.frame(world, action)

    def check(self) -> None:
        """Draw every world state of :meth:`checked_worlds` once, so a broken picture is
        refused before any teacher sees the page.

        Raises:
            TaskError: one line naming what the view could not draw.
        """
        if self._checked:
            return
        for world in self.checked_worlds():
            try:
                self.draw(world, None)
                self.perceived_fields(int(self.task.observation[world]))
            except TaskError as error:  # what the hook gave is not a picture: say of which state
                raise TaskError(f"{error} (on {self.task.world_names[world]!r})") from None
            except Exception as error:  # a user's hook: any failure is theirs to fix
                raise TaskError(
                    one_line(
                        f"task {self.task.name!r}: its render hook fails on"
                        f" {self.task.world_names[world]!r}: {type(error).__name__}: {error}"
                    )
                ) from None
        self._checked = True


class HookView(TaskView):
    """A task with its own ``render`` hook: an SVG picture, or names for the generic panel.

    The hook is checked on every world state a trial can reach; one that still fails
    during a session (it reads a file that has gone, say) is drawn as the generic panel
    for that state, with a note, and logged once: a session is never broken by a picture.
    """

    kind = "hook"

    def __init__(self, task: FiniteTask, hook: RenderHook) -> None:
        self.hook = hook
        self._failed: set[int] = set()  # the worlds whose failure is logged already
        super().__init__(task)

    def checked_worlds(self) -> list[int]:
        return [int(w) for w in self.task.reachable_worlds()]

    def frame(self, world: int, action: int | None) -> dict[str, Any]:
        try:
            return self.draw(world, action)
        except Exception as error:  # a user's hook: never the session's end
            reason = one_line(f"{type(error).__name__}: {error}")
            if world not in self._failed:
                self._failed.add(world)
                _LOG.warning(
                    "task %r: its render hook fails on %r (%s); the page shows its names instead",
                    self.task.name,
                    self.task.world_names[world],
                    reason,
                )
            fallback = TaskView.frame(self, world, action)
            return {**fallback, "note": f"The task's picture of this state failed ({reason})."}

    def draw(self, world: int, action: int | None) -> dict[str, Any]:
        drawn = self.hook(world)
        if isinstance(drawn, str):
            if not drawn.lstrip().startswith("<svg"):
                raise TaskError(
                    f"task {self.task.name!r}: its render hook must return an SVG string"
                    f" (starting '<svg') or a mapping with 'state' and 'actions', got text {drawn[:30]!r}"
                )
            # Drawn as an image on the page: a picture, never a script.
            encoded = base64.b64encode(drawn.encode()).decode()
            return {"kind": "image", "src": f"data:image/svg+xml;base64,{encoded}"}
        if isinstance(drawn, Mapping):
            state = drawn.get("state", self.task.world_names[world])
            actions = drawn.get("actions")
            if actions is not None and (
                len(actions) != self.task.n_actions or not all(isinstance(a, str) for a in actions)
            ):
                raise TaskError(
                    f"task {self.task.name!r}: its render hook's 'actions' must name all"
                    f" {self.task.n_actions} actions"
                )
            return {
                "kind": "generic",
                "state": str(state),
                "actions": None if actions is None else list(actions),
            }
        raise TaskError(
            f"task {self.task.name!r}: its render hook returned {type(drawn).__name__};"
            " expected an SVG string or a mapping with 'state' and 'actions'"
        )


_ANSI = re.compile(r"\x1b\[([0-9;]*)m")


_ANSI_COLOURS = {1: "red", 2: "green", 3: "yellow", 4: "blue", 5: "magenta", 6: "cyan"}


def ansi_to_html(text: str) -> str:
    """A toy-text render as escaped HTML, each coloured part in a ``<mark>`` classed by its
    colour. Gymnasium's ``colorize`` wraps text in one code and one reset, and may wrap
    coloured text again (Taxi's taxi on the passenger's stand), so marks nest."""
    parts, depth = [], 0
    position = 0
    for match in _ANSI.finditer(text):
        parts.append(html.escape(text[position : match.start()]))
        position = match.end()
        if match.group(1) in ("0", ""):
            if depth:
                parts.append("</mark>")
                depth -= 1
        else:
            # 31..36 a foreground colour, 41..46 the same as a highlight; 1 is bold.
            codes = [int(c) for c in match.group(1).split(";") if c.isdigit()]
            colour = next((_ANSI_COLOURS.get(c % 10) for c in codes if c >= 30), None)
            parts.append(f'<mark class="{colour}">' if colour else "<mark>")
            depth += 1
    parts.append(html.escape(text[position:]))
    parts.append("</mark>" * depth)
    return "".join(parts)


class GymnasiumView(TaskView):
    """A toy-text environment drawn by its own ``render()``, its state decoded in parts."""

    kind = "gymnasium"

    def __init__(self, task: FiniteTask, env_id: str, env_kwargs: Mapping[str, Any]) -> None:
        import gymnasium

        self.env_id = env_id
        self.env: Any = None
        for mode in ("rgb_array", "ansi"):
            try:
                env = gymnasium.make(env_id, render_mode=mode, **env_kwargs)
                env.reset(seed=0)
                if mode == "rgb_array":
                    env.render()  # needs pygame; without it the ansi text is drawn
                self.env, self.mode = env, mode
                break
            except (gymnasium.error.Error, ImportError, ValueError, TypeError, AssertionError):
                continue
        super().__init__(task)

    def _named_starts(self) -> list[NamedStart]:
        starts = super()._named_starts()
        return [
            NamedStart(", ".join(f"{k} {v}" for k, v in self.perceived_fields(s.world)), s.world)
            for s in starts
        ]

    def help(self) -> str:
        if "FrozenLake" in self.env_id:
            return (
                "Teach the robot to cross the frozen lake from S to the goal G without falling into"
                " a hole H (F is frozen ice it can walk on)."
            )
        if "CliffWalking" in self.env_id:
            return (
                "Teach the robot to walk from the start to the goal without stepping off the cliff."
            )
        if "Taxi" in self.env_id:
            return (
                "Teach the taxi to pick the passenger up and drop them at their destination: the"
                " taxi is highlighted in yellow (green once the passenger is aboard), the"
                " passenger's stand is blue and the destination magenta."
            )
        return super().help()

    def frame(self, world: int, action: int | None) -> dict[str, Any]:
        if self.env is None:
            return super().frame(world, action)
        unwrapped = self.env.unwrapped
        unwrapped.s = int(world)
        unwrapped.lastaction = action
        drawn = self.env.render()
        if self.mode == "rgb_array":
            from PIL import Image

            buffer = io.BytesIO()
            Image.fromarray(np.asarray(drawn, np.uint8)).save(buffer, format="PNG")
            encoded = base64.b64encode(buffer.getvalue()).decode()
            return {"kind": "image", "src": f"data:image/png;base64,{encoded}"}
        return {"kind": "text", "html": ansi_to_html(str(drawn))}

    def perceived_fields(self, state: int) -> list[tuple[str, str]]:
        if self.env is None:
            return super().perceived_fields(state)
        unwrapped: Any = self.env.unwrapped
        name = type(unwrapped).__name__
        if name == "FrozenLakeEnv":
            row, col = divmod(state, int(unwrapped.ncol))
            tile = unwrapped.desc[row, col].decode()
            words = {"S": "start", "F": "frozen", "H": "hole", "G": "goal"}
            return [("row", str(row)), ("column", str(col)), ("tile", f"{tile} ({words[tile]})")]
        if name == "CliffWalkingEnv":
            cell = np.unravel_index(state, unwrapped.shape)
            return [("row", str(int(cell[0]))), ("column", str(int(cell[1])))]
        if name == "TaxiEnv":
            taxi_row, taxi_col, passenger, destination = unwrapped.decode(state)
            places = ("R", "G", "Y", "B", "in the taxi")
            return [
                ("taxi row", str(taxi_row)),
                ("taxi column", str(taxi_col)),
                ("passenger", places[passenger]),
                ("destination", places[destination]),
            ]
        return super().perceived_fields(state)


class SortingView(TaskView):
    """The sorting task: the page draws its table; the objects are its named starts."""

    kind = "sorting"
    start_word = "object"
    outcome_names = {
        Outcome.CONTINUES: "continues",
        Outcome.SUCCEEDED: "sorted",
        Outcome.FAILED: "wrong zone",
        Outcome.TRUNCATED: "time limit",
    }

    def _named_starts(self) -> list[NamedStart]:
        task: Any = self.task
        return [
            NamedStart(obj.label, int(task.start_world(i)))
            for i, obj in enumerate(task.config.objects)
        ]

    def help(self) -> str:
        return "Sort each object into its zone."

    def frame(self, world: int, action: int | None) -> dict[str, Any]:
        return {"kind": "sorting"}

    def perceived_fields(self, state: int) -> list[tuple[str, str]]:
        task: Any = self.task
        p = task.describe_state(state)
        return [
            (name, "not perceived" if value is None else str(value))
            for name, value in (
                ("left hand", p.left_hand),
                ("right hand", p.right_hand),
                ("object at", p.location),
                ("type", p.type),
                ("colour", p.colour),
                ("size", p.size),
            )
        ]


def task_view(
    task: FiniteTask, spec: str = "", kwargs: Mapping[str, Any] | None = None
) -> TaskView:
    """The view of ``task``, loaded from ``spec`` (a :mod:`svfb.tasks.specs` string) if given."""
    from svfb.tasks.sorting import SortingTask

    if isinstance(task, SortingTask):
        return SortingView(task)
    if task.render_hook is not None:
        return HookView(task, task.render_hook)
    kind, _, name = spec.partition(":")
    if kind == "gymnasium":
        return GymnasiumView(task, name, dict(kwargs or {}))
    return TaskView(task)
