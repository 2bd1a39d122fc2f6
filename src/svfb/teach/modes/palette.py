"""The palette: guidance is a press of one of the page's gesture symbols (or its key).

The paper's setting: the robot is never told what a symbol means and learns it from the
feedback. The session is :class:`~svfb.teach.live.LiveSession` itself; the page module
``palette.js`` draws the symbols.
"""

from __future__ import annotations

from typing import Any

from svfb.teach.live import CommandError, LiveSession
from svfb.teach.modes.mode import SignalMode
from svfb.teach.settings import SessionSettings
from svfb.teach.store import Event


def guide(live: LiveSession, message: dict[str, Any]) -> Event:
    """A ``guide`` message: gesture G of the palette, then the robot acts."""
    if message.get("gesture") is None:
        raise CommandError(
            "a guide message needs a 'gesture' number; send {'type': 'act'} to let the robot act unguided"
        )
    return live.act(message["gesture"])


def describe(settings: SessionSettings) -> str:
    return f"{settings.gestures} gestures"


MODE = SignalMode(
    name="palette",
    summary="guidance is a press of a gesture symbol",
    session=LiveSession,
    handlers={"guide": guide},
    page="palette.js",
    describe=describe,
)
