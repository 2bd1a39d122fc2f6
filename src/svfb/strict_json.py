"""JSON as the servers accept it from a page: no NaN or Infinity, no huge numbers, no deep nesting.

Python's :func:`json.loads` takes ``NaN`` and ``Infinity``, turns ``1e400`` into
infinity, and raises a ``ValueError`` (not a decoding error) for an integer of more than
4,300 digits. Every message and request body of the lab and the console is read here
instead, so each of those is one :class:`MalformedJSON` line, never a 500 or a dropped socket.
"""

from __future__ import annotations

import json
import math
from typing import Any

from svfb.errors import UserError

MAX_NUMBER_DIGITS = 30  # far beyond any count, index or answer a page sends


class MalformedJSON(UserError, ValueError):
    """Text that is not JSON as the servers take it; the message says what is wrong."""


def _constant(name: str) -> Any:
    raise MalformedJSON(f"{name} is not a number JSON allows: numbers must be finite")


def _integer(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_NUMBER_DIGITS:
        raise MalformedJSON(f"a number of {digits} digits (at most {MAX_NUMBER_DIGITS})")
    return int(text)


def _real(text: str) -> float:
    if len(text) > 4 * MAX_NUMBER_DIGITS:
        raise MalformedJSON(f"a number of {len(text)} characters")
    value = float(text)
    if not math.isfinite(value):
        raise MalformedJSON(f"the number {text[:40]} is out of range: numbers must be finite")
    return value


def loads(text: str | bytes) -> Any:
    """The value of ``text``; :class:`MalformedJSON` for anything the servers refuse."""
    try:
        return json.loads(text, parse_constant=_constant, parse_int=_integer, parse_float=_real)
    except json.JSONDecodeError as error:
        raise MalformedJSON(f"not JSON: {error.msg}") from None
    except RecursionError:  # deep nesting well under any size limit
        raise MalformedJSON("nested too deeply") from None
    except UnicodeDecodeError:
        raise MalformedJSON("not UTF-8 text") from None
