"""The console's signal modes: how a teacher gives guidance, one module per mode.

:data:`MODES` is the only list of them: ``svfb teach --signals`` offers its names, a
stored session's ``signals`` setting picks its entry on replay and resume, the server
routes a mode's messages to its handlers, and the page loads the mode's page module.
A new modality (a camera, speech) is one module with its :class:`SignalMode`, its page
module under ``teach/static``, and one line here (docs/teaching-console.md says how).
"""

from __future__ import annotations

from typing import Any

from svfb.errors import ConfigError
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.modes import camera, palette, strokes
from svfb.teach.modes.mode import Handler, SignalMode
from svfb.teach.replay import ReplayError
from svfb.teach.settings import SessionSettings
from svfb.teach.store import Event, EventStore

MODES: dict[str, SignalMode[Any]] = {
    mode.name: mode for mode in (palette.MODE, strokes.MODE, camera.MODE)
}
"""Every signal mode by name; the first is the default of ``svfb teach --signals``."""


def mode_named(name: object) -> SignalMode[Any]:
    """The mode called ``name``, or a one-line refusal naming the modes there are."""
    mode = MODES.get(name) if isinstance(name, str) else None
    if mode is None:
        raise ConfigError(f"signals must be one of {', '.join(MODES)}, got {name!r}")
    return mode


def message_types() -> tuple[str, ...]:
    """The messages some mode adds to the console's own, each once."""
    return tuple(dict.fromkeys(kind for mode in MODES.values() for kind in mode.handlers))


def handler_for(settings: SessionSettings, kind: str) -> Handler[Any]:
    """The handler of message ``kind`` in a session of these settings, or a one-line refusal."""
    mode = settings.signal_mode()
    handler = mode.handlers.get(kind)
    if handler is None:
        others = [m.name for m in MODES.values() if kind in m.handlers]
        flag = " or ".join(f"--signals {name}" for name in others)
        raise CommandError(
            f"this session takes {mode.name} signals; {kind!r} messages are for {flag} sessions"
        )
    return handler


def start(store: EventStore, settings: SessionSettings) -> LiveSession:
    """A new session of the mode its settings name."""
    return settings.signal_mode().session.start(store, settings)


def resume(store: EventStore, session: int) -> LiveSession:
    """Continue stored session ``session`` as the mode it was stored with (palette before strokes)."""
    return _stored_mode(store.settings(session)).session.resume(store, session)


def rebuilt(store: EventStore, session: int, events: list[Event]) -> LiveSession:
    """Stored session ``session`` rebuilt from ``events`` as its mode's session, writing nothing."""
    if not events:
        raise ReplayError(f"session {session} has no events")
    return _stored_mode(events[0].payload).session(store, session, events)


def _stored_mode(settings: dict[str, Any]) -> SignalMode[Any]:
    try:
        return SessionSettings.from_dict(settings).signal_mode()
    except (ConfigError, TypeError) as error:
        raise ReplayError(f"the session's stored settings are unusable: {error}") from None


__all__ = [
    "MODES",
    "Handler",
    "SignalMode",
    "handler_for",
    "message_types",
    "mode_named",
    "rebuilt",
    "resume",
    "start",
]
