"""What a signal mode is: one entry of :data:`svfb.teach.modes.MODES`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from svfb.teach.live import LiveSession
from svfb.teach.settings import SessionSettings
from svfb.teach.store import Event

S = TypeVar("S", bound=LiveSession)

Handler = Callable[[S, dict[str, Any]], Event]
"""Carries out one teacher message of the mode on its session; returns the committed event,
or raises :class:`svfb.teach.live.CommandError` with nothing stored."""


@dataclass(frozen=True)
class SignalMode(Generic[S]):
    """How the teacher gives guidance in a session: its session class, messages, events, page.

    ``svfb teach --signals NAME`` and a stored session's ``signals`` setting pick the mode.
    The console's own messages (start, act, feedback, undo, end, pace, ...) are every
    mode's; ``handlers`` are the messages only this mode takes.
    """

    name: str
    summary: str
    """One line for ``svfb teach --help``: what the teacher does in this mode."""
    session: type[S]
    """The live session class: it applies the mode's signals and rebuilds them from the log."""
    handlers: Mapping[str, Handler[S]]
    """Message type -> its handler, for the messages this mode adds to the console's."""
    page: str
    """The page module (under ``svfb/teach/static``) that draws the mode's input and panels."""
    describe: Callable[[SessionSettings], str]
    """The session's signals in words, for the command line and reports."""
    event_kinds: tuple[str, ...] = ()
    """Kinds of stored event only this mode writes (its session reads them on replay)."""
    gestures: int | None = None
    """The learner's gesture tables in every session of the mode; None: the settings' own."""
