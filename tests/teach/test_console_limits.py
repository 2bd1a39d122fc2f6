"""The console's limits: NaN, Infinity and huge numbers are one line; a freed disk needs no restart."""

from __future__ import annotations

import pytest
from conftest import Tab, make_client

from svfb import strict_json
from svfb.errors import StoreError
from svfb.teach.store import EventStore


@pytest.mark.parametrize(
    "text, words",
    [
        ('{"type": "feedback", "value": NaN}', "NaN is not a number"),
        ('{"type": "feedback", "value": -Infinity}', "-Infinity is not a number"),
        ('{"type": "feedback", "value": 1e400}', "out of range"),
        ('{"type": "place", "object": 1' + "0" * 5000 + "}", "5001 digits"),
    ],
)
def test_numbers_json_does_not_allow_are_one_line_and_the_socket_stays(store, text, words):
    client, live = make_client(store)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        socket.send_text(text)
        reply = tab.receive()
        assert reply["type"] == "error" and words in reply["message"], reply
        assert "\n" not in reply["message"]
        assert tab.send({"type": "place", "object": 0})["type"] == "ack"
    assert len(store.events(live.session)) == 3  # settings, open, the one placement


def test_strict_json_reads_what_json_reads_otherwise():
    assert strict_json.loads('{"a": [1, -2.5, "x", null, true]}') == {
        "a": [1, -2.5, "x", None, True]
    }
    assert strict_json.loads("9" * 30) == int("9" * 30)
    for text in ("NaN", "[Infinity]", "9" * 31, "1e999", "[" * 100_000, b"\xff"):
        with pytest.raises(strict_json.MalformedJSON):
            strict_json.loads(text)


def test_after_a_full_disk_is_freed_the_next_signal_is_taken(store, monkeypatch):
    client, live = make_client(store)
    real = EventStore.append
    full = {"on": False}

    def append(self, session, kind, payload):
        if full["on"]:
            raise StoreError(f"could not write to {self.path}: database or disk is full")
        return real(self, session, kind, payload)

    monkeypatch.setattr(EventStore, "append", append)
    with client, client.websocket_connect("/ws") as socket:
        tab = Tab(socket)
        assert tab.send({"type": "place", "object": 2})["type"] == "ack"
        full["on"] = True
        refused = tab.send({"type": "act"})
        assert refused["type"] == "error" and "disk is full" in refused["message"]
        assert "restart" not in refused["message"] and "\n" not in refused["message"]
        full["on"] = False  # the disk has room again
        assert tab.send({"type": "act"})["type"] == "ack"
        assert tab.send({"type": "feedback", "value": 1})["type"] == "ack"
    kinds = [e.kind for e in store.events(live.session)]
    assert kinds == ["settings", "open", "object", "act", "feedback"]  # one act, as given
