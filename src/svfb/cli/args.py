"""Turning a flags dataclass into a parsed instance, with one-line errors.

Tyro reports a rejected command line through its parse-error hook
(``tyro._errors.on_parse_error``) as a structured event; :func:`parse` turns that event
into a :class:`svfb.cli.CommandError`, which the ``svfb`` command prints as one line. ``--help`` is
tyro's own, so every field's docstring explains its flag.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import TypeVar

import tyro
import tyro._errors as tyro_errors

from svfb.cli import CommandError

T = TypeVar("T")


def parse(config_type: type[T], argv: list[str], prog: str, description: str) -> T:
    """Parse ``argv`` into ``config_type`` with tyro; ``--help`` documents every field.

    Raises:
        CommandError: one line naming the flag and what is wrong with it.
    """
    if any(a in ("-h", "--help") for a in argv):
        return tyro.cli(config_type, args=argv, prog=prog, description=description)
    try:
        with tyro_errors.on_parse_error(_raise_flag_error):
            return tyro.cli(
                config_type, args=argv, prog=prog, description=description, console_outputs=False
            )
    except SystemExit as exit_:
        # An event kind this tyro added after ours: tyro exited without printing.
        if exit_.code in (0, None):
            raise
        raise CommandError(f"invalid arguments {' '.join(argv)!r}; see {prog} --help") from None


def _raise_flag_error(event: tyro_errors.ParseErrorEvent) -> None:
    """Tyro's hook: raise the one-line error for ``event`` (unknown kinds fall through)."""
    message = flag_error_message(event)
    if message is not None:
        raise CommandError(message)


def flag_error_message(event: tyro_errors.ParseErrorEvent) -> str | None:
    """One line saying what tyro rejected, or None for an event kind it does not know."""
    if isinstance(event, tyro_errors.MissingArgs):
        names = ", ".join(a.arg.display_name() for a in event.missing_arguments)
        return f"missing argument: {names}; see {event.prog} --help"
    if isinstance(event, tyro_errors.UnrecognizedArgs):
        return f"unrecognized arguments: {' '.join(event.tokens)}"
    if isinstance(event, tyro_errors.InvalidChoice):
        return (
            f"{event.argument.display_name()}: invalid choice {event.value!r};"
            f" choose from {', '.join(event.choices)}"
        )
    if isinstance(event, tyro_errors.BadValue):
        if event.offending_value is None:
            return f"{event.argument.display_name()} needs a value"
        return f"{event.argument.display_name()}: unexpected value {event.offending_value!r}"
    if isinstance(event, tyro_errors.InstantiationFailure):
        where = f"{event.argument.display_name()}: " if event.argument is not None else ""
        return f"{where}{' '.join(event.message.split())}"
    if isinstance(event, tyro_errors.MutexConflict):
        return f"{event.first_token} and {event.second_token} cannot be given together"
    return None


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
