"""The errors a user can cause, as one family.

The command line prints a :class:`UserError` as one line and exits with status 2. Any
other exception is a bug and keeps its traceback, so a bug never looks like bad input.
Each subclass is also a ``ValueError`` where the mistake is a bad value, so code that
catches ``ValueError`` around a config keeps working.
"""

from __future__ import annotations


class UserError(Exception):
    """Something the user gave (a flag, a file, a setting, a message) cannot be used."""


class CommandError(UserError):
    """A command that cannot be carried out as given, and changed nothing: a flag or argument
    on the command line, or a teacher's message to the console that does not fit now."""


class ConfigError(UserError, ValueError):
    """A setting of a learner, teacher, experiment or study is out of range."""


class TaskError(UserError, ValueError):
    """A task's tables are inconsistent, or a task could not be built or loaded."""


class SessionError(UserError, ValueError):
    """A signal or command that does not fit a run's current phase or range."""


class StoreError(UserError):
    """A database cannot be used as a teaching store (corrupt, foreign, locked, full)."""


class RecordFileError(UserError, ValueError):
    """A file (Parquet) or table cannot be read as a step record: missing, foreign or corrupt."""


class SignalError(UserError, ValueError):
    """A raw guidance signal (a stroke, a press) is malformed or cannot be grounded."""


def one_line(text: str) -> str:
    """``text`` with its line breaks folded into spaces: a user's error is printed in one
    line, even when it quotes the message of an exception raised in the user's own code."""
    return " ".join(text.split())
