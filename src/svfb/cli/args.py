"""Turning a flags dataclass into a parsed instance, with one-line errors.

Only tyro's public API is used: :func:`tyro.cli`, and a
:class:`tyro.constructors.ConstructorRegistry` whose number rules say what a number flag
expected (``--runs: expected an integer, got 'abc'``). A rejected command line is one
:class:`svfb.errors.CommandError` line: tyro's own message, taken out of the box tyro
prints it in. ``--help`` is tyro's own, so every field's docstring explains its flag.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TypeVar

import tyro
from tyro.constructors import ConstructorRegistry, PrimitiveConstructorSpec, PrimitiveTypeInfo

from svfb.errors import CommandError

T = TypeVar("T")


def _number_spec(kind: type, metavar: str, expected: str) -> PrimitiveConstructorSpec:
    def from_str(args: list[str]) -> int | float:
        try:
            return kind(args[0])
        except ValueError:
            # A ValueError still, so tyro tries the other types of a union (int | None).
            raise ValueError(f"expected {expected}, got {args[0]!r}") from None

    return PrimitiveConstructorSpec(
        nargs=1,
        metavar=metavar,
        instance_from_str=from_str,
        is_instance=lambda value: isinstance(value, kind) and not isinstance(value, bool),
        str_from_instance=lambda value: [str(value)],
    )


NUMBERS = ConstructorRegistry()
"""tyro's rules for int and float flags, with a message that names what was expected."""


@NUMBERS.primitive_rule
def _numbers(info: PrimitiveTypeInfo) -> PrimitiveConstructorSpec | None:
    if info.type is int:
        return _number_spec(int, "INT", "an integer")
    if info.type is float:
        return _number_spec(float, "FLOAT", "a number")
    return None


def parse(config_type: type[T], argv: list[str], prog: str, description: str) -> T:
    """Parse ``argv`` into ``config_type`` with tyro; ``--help`` documents every field.

    Raises:
        CommandError: one line naming the flag and what is wrong with it.
    """
    if any(a in ("-h", "--help") for a in argv):
        return tyro.cli(
            config_type, args=argv, prog=prog, description=description, registry=NUMBERS
        )
    printed = io.StringIO()
    try:
        with _wide_terminal(), contextlib.redirect_stderr(printed):
            parsed = tyro.cli(
                config_type, args=argv, prog=prog, description=description, registry=NUMBERS
            )
    except SystemExit as exit_:
        if exit_.code in (0, None):
            raise
        message = tyro_message(printed.getvalue())
        if not message:
            message = f"invalid arguments {' '.join(argv)!r}"
        raise CommandError(f"{message}; see {prog} --help") from None
    sys.stderr.write(printed.getvalue())  # a warning tyro printed on the way
    return parsed


_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_EDGE = re.compile(r"^[\s│┃|]+|[\s│┃|]+$")
_RULE = re.compile(r"^[-─━═\s]+$")


def tyro_message(printed: str) -> str:
    """The message of the error box tyro printed, on one line.

    The box is a title line, the message (after a rule, in plain text), then a rule
    before the help. Text that is no such box gives "".
    """
    lines = [_EDGE.sub("", line) for line in _ANSI.sub("", printed).splitlines()]
    lines = [line for line in lines if line]
    message: list[str] = []
    for line in lines[1:]:  # after the title
        if _RULE.match(line):
            if message:
                break
            continue
        message.append(line)
    text = " ".join(message).removeprefix("Error parsing ")
    return " ".join(text.split())


@contextlib.contextmanager
def _wide_terminal() -> Iterator[None]:
    """Let tyro lay its message out on one line: it wraps at the terminal's width."""
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "10000"
    try:
        yield
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved


def require_positive(**counts: int | None) -> None:
    """One-line error for the first count given below 1 (None means not given)."""
    for name, value in counts.items():
        if value is not None and value < 1:
            raise CommandError(
                f"--{name.replace('_', '-')} must be a positive integer, got {value}"
            )


def require_seed(seed: int | None) -> None:
    if seed is not None and seed < 0:
        raise CommandError(f"--seed must be a non-negative integer, got {seed}")


def require_output_folder(out: Path) -> Path:
    """Create ``out`` if needed and check that a file can be written in it, before any work.

    A failure is one line naming the folder, so no long run ends in an unwritable folder.
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".svfb-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise CommandError(
            f"cannot write to output folder {str(out)!r}: {error.strerror or error}"
        ) from None
    return out


@contextlib.contextmanager
def writing_into(out: Path) -> Iterator[None]:
    """Turn a failure to write the results into ``out`` (disk full, a folder in a file's way) into one line."""
    try:
        yield
    except OSError as error:
        raise CommandError(
            f"cannot write the results into {str(out)!r}: {error.strerror or error}"
            + (f" ({error.filename})" if error.filename else "")
        ) from None
