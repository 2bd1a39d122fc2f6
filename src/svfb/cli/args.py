"""Turning a flags dataclass into a parsed instance, with one-line errors."""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path
from typing import TypeVar

import tyro

T = TypeVar("T")


def parse(config_type: type[T], argv: list[str], prog: str, description: str) -> T:
    """Parse ``argv`` into ``config_type`` with tyro; ``--help`` documents every field.

    A parse error becomes one line on stderr and exit status 2, instead of tyro's panel.
    """
    if any(a in ("-h", "--help") for a in argv):
        return tyro.cli(config_type, args=argv, prog=prog, description=description)
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured), contextlib.redirect_stdout(captured):
            return tyro.cli(config_type, args=argv, prog=prog, description=description)
    except SystemExit as exit_:
        if exit_.code in (0, None):
            raise
        print(f"{prog}: error: {_one_line(captured.getvalue())}", file=sys.stderr)
        raise SystemExit(2) from None


def _one_line(text: str) -> str:
    """The gist of tyro's error panel, on one line."""
    import re

    plain = re.sub(r"\x1b\[[0-9;]*m", "", text)
    lines = [ln.strip(" │╭╮╰╯─┃━┏┓┗┛|") for ln in plain.splitlines()]
    kept: list[str] = []
    for line in (ln.strip() for ln in lines):
        if line.lower().startswith(("argument helptext", "for full helptext")):
            break
        if line and not set(line) <= set("─━- ") and not line.lower().startswith("usage"):
            kept.append(line)
    # The panel's first line is its title ("Value error"); the detail follows it.
    message = " ".join(kept[1:] if len(kept) > 1 else kept) or "invalid arguments"
    return re.sub(r"\s+", " ", message)[:300]


def require_positive(**counts: int | None) -> None:
    """One-line error for the first count given below 1 (None means not given)."""
    from svfb.cli import CommandError

    for name, value in counts.items():
        if value is not None and value < 1:
            raise CommandError(
                f"--{name.replace('_', '-')} must be a positive integer, got {value}"
            )


def require_seed(seed: int | None) -> None:
    from svfb.cli import CommandError

    if seed is not None and seed < 0:
        raise CommandError(f"--seed must be a non-negative integer, got {seed}")


def require_output_folder(out: Path) -> Path:
    """Create ``out`` if needed and check that a file can be written in it, before any work.

    A failure is one line naming the folder, so no long run ends in an unwritable folder.
    """
    from svfb.cli import CommandError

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
