"""The signal-mode registry: the only list of modes, and a new mode as one entry of it."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import Tab, svfb
from fastapi.testclient import TestClient

from svfb.teach import modes
from svfb.teach.access import AccessPolicy
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.modes import MODES, SignalMode
from svfb.teach.modes.strokes import StrokeSession
from svfb.teach.replay import ReplayError, replay
from svfb.teach.server import create_app
from svfb.teach.settings import SessionSettings
from svfb.teach.store import EventStore

TAP = "tap"


class TapSession(LiveSession):
    """A made-up modality: the teacher taps a gesture; each tap is stored before its act."""

    def _load(self, events):
        super()._load(events)
        self.taps = sum(e.kind == TAP for e in events)

    def tap(self, gesture: Any) -> Any:
        self._log(TAP, {"gesture": gesture})
        self.taps += 1
        return self.act(gesture)


def tap(live: TapSession, message: dict[str, Any]) -> Any:
    if "gesture" not in message:
        raise CommandError("a tap message needs a 'gesture'")
    return live.tap(message["gesture"])


TAPS = SignalMode(
    name="taps",
    summary="the teacher taps a gesture",
    session=TapSession,
    handlers={"tap": tap},
    page="taps.js",
    describe=lambda settings: f"taps on {settings.gestures} gestures",
    event_kinds=(TAP,),
)


@pytest.fixture
def with_taps(monkeypatch):
    monkeypatch.setitem(MODES, TAPS.name, TAPS)


def client_of(live: LiveSession) -> TestClient:
    return TestClient(create_app(live, AccessPolicy(frozenset({"testserver"}))))


def test_the_registry_holds_palette_strokes_and_camera_and_the_flag_offers_its_names():
    assert list(MODES) == ["palette", "strokes", "camera"]
    assert MODES["palette"].session is LiveSession and MODES["strokes"].session is StrokeSession
    assert set(MODES["strokes"].handlers) == {"guide", "stroke"}
    assert set(MODES["camera"].handlers) == {"head", "pose"}
    done = svfb("teach", "--help")
    assert done.returncode == 0 and "{palette,strokes,camera}" in done.stdout
    refused = svfb("teach", "--signals", "speech", "--db", "/nonexistent/x.db")
    assert refused.returncode == 2
    (line,) = refused.stderr.strip().splitlines()
    assert line.startswith("svfb teach: error: ") and "'speech'" in line and "--signals" in line
    assert all(name in line for name in MODES)


def test_a_new_mode_is_one_registry_entry(store: EventStore, with_taps):
    settings = SessionSettings(seed=4, pace="teacher", signals="taps", condition="small")
    live = modes.start(store, settings)
    assert isinstance(live, TapSession)
    assert settings.describe().endswith("taps on 10 gestures, seed 4")
    with client_of(live) as client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
        reply = tab.send({"type": "tap", "gesture": 2})
        assert reply["type"] == "ack" and reply["kind"] == "act"
        assert tab.send({"type": "feedback", "value": 1})["type"] == "ack"
        assert "needs a 'gesture'" in tab.send({"type": "tap"})["message"]
        assert tab.view["signals"] == {"mode": "taps", "page": "/static/taps.js"}
    kinds = [e.kind for e in store.events(live.session)]
    assert kinds == ["settings", "open", "object", TAP, "act", "feedback"]
    # Its own events replay (the learner's part) and resume as its session class.
    assert replay(store.events(live.session)).steps[0].guidance == 2
    resumed = modes.resume(store, live.session)
    assert isinstance(resumed, TapSession) and resumed.taps == 1
    assert resumed.digest() == live.digest()


def test_a_message_of_another_mode_is_refused_in_one_line_naming_its_flag(store, with_taps):
    live = modes.start(store, SessionSettings(seed=1, pace="teacher"))
    before = store.events(live.session)
    with client_of(live) as client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        tab.send({"type": "place", "object": 0})
        reply = tab.send({"type": "tap", "gesture": 0})
    assert reply["type"] == "error" and "\n" not in reply["message"]
    assert "--signals taps" in reply["message"] and "palette" in reply["message"]
    assert [e.kind for e in store.events(live.session)] == [e.kind for e in before] + ["object"]


def test_a_session_writes_only_its_own_modes_events(store):
    live = modes.start(store, SessionSettings(seed=1, pace="teacher"))
    with pytest.raises(ValueError, match="writes no 'stroke' events"):
        live._log("stroke", {})


def test_a_stored_session_of_a_mode_no_longer_registered_is_refused_in_one_line(store, monkeypatch):
    monkeypatch.setitem(MODES, TAPS.name, TAPS)
    live = modes.start(store, SessionSettings(seed=1, pace="teacher", signals="taps"))
    monkeypatch.delitem(MODES, TAPS.name)
    with pytest.raises(
        ReplayError, match="signals must be one of palette, strokes, camera, got 'taps'"
    ):
        modes.resume(store, live.session)
    with pytest.raises(ReplayError, match="unusable"):
        replay(store.events(live.session))


def test_a_session_class_must_be_its_modes(store):
    live = modes.start(store, SessionSettings(seed=1, pace="teacher", signals="strokes"))
    with pytest.raises(TypeError, match="a strokes session is a StrokeSession"):
        LiveSession(store, live.session, store.events(live.session))
