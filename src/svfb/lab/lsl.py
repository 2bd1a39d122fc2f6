"""A Lab Streaming Layer marker outlet: every signal, action and feedback as a timestamped marker.

A study that records physiology (EEG, EDA, eye tracking) with LSL gets the teaching
events on the same clock. Markers are JSON strings on one irregular-rate string channel.
pylsl's Linux, macOS and Windows wheels bundle liblsl; elsewhere it must be installed.
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any

from svfb.lab.errors import MissingExtraError

STREAM_TYPE = "Markers"
# liblsl reads its settings from the file LSLAPICFG names, once, when it first needs them.
MACHINE_ONLY_CONFIG = """[multicast]
ResolveScope = machine
"""


def keep_on_this_machine() -> None:
    """Make liblsl announce and resolve streams on this machine only (unless LSLAPICFG is set)."""
    if "LSLAPICFG" in os.environ:
        return  # the researcher's own liblsl settings win
    handle, path = tempfile.mkstemp(prefix="svfb-lsl-", suffix=".cfg")
    with os.fdopen(handle, "w") as config:
        config.write(MACHINE_ONLY_CONFIG)
    os.environ["LSLAPICFG"] = path


def _pylsl() -> Any:
    try:
        import pylsl
    except ImportError:
        raise MissingExtraError("--lsl needs the 'lab' extra: pip install 'svfb[lab]'") from None
    except RuntimeError as error:  # pylsl without a liblsl it can load
        raise MissingExtraError(f"--lsl: pylsl cannot load liblsl ({error})") from None
    return pylsl


class MarkerOutlet:
    """An LSL outlet named after the study; :meth:`push` sends one event as a marker.

    Args:
        study: the study's name, the stream's name.
        source_id: a stable id, so recorders reconnect to the same stream after a restart.
        loopback: announce the stream on this machine only (for a server on loopback).
    """

    def __init__(self, study: str, source_id: str | None = None, loopback: bool = False) -> None:
        if loopback:
            keep_on_this_machine()
        pylsl = _pylsl()
        info = pylsl.StreamInfo(
            name=f"svfb-lab-{study}",
            type=STREAM_TYPE,
            channel_count=1,
            nominal_srate=pylsl.IRREGULAR_RATE,
            channel_format=pylsl.cf_string,
            source_id=source_id or f"svfb-lab-{study}",
        )
        self.name = info.name()
        self._outlet = pylsl.StreamOutlet(info)

    def push(self, participant: str, session: int, kind: str, payload: dict[str, Any]) -> str:
        """Send one event (``act``, ``feedback``, ``object``, ...) of a participant's session."""
        marker = json.dumps(
            {"participant": participant, "session": session, "kind": kind, **payload},
            sort_keys=True,
        )
        self._outlet.push_sample([marker])
        return marker

    def close(self) -> None:
        del self._outlet
