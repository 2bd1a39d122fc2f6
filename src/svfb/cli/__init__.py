"""The ``svfb`` command. Each subcommand lives in its own module: a dataclass of flags and a ``main``.

Errors a user can cause (bad flags, unreadable files, bad task specs or settings) are
:class:`svfb.errors.UserError` and end in one line on stderr and exit status 2. Any other
exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import importlib
import sys

from svfb.errors import CommandError, UserError

# name -> (module, one-line description). Modules are imported only when their
# subcommand runs, so ``svfb --help`` and each command stay quick.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "reproduce": (
        "svfb.cli.reproduce",
        "Reproduce the paper's simulation and robot-protocol results.",
    ),
    "run": (
        "svfb.cli.run",
        "Run one experiment on any finite task (sorting or a Gymnasium toy-text task).",
    ),
    "study": (
        "svfb.cli.study",
        "Run one study of svfb.studies.STUDIES by name ('svfb study --help' lists them).",
    ),
    "teach": ("svfb.cli.teach", "Open the teaching console: teach the robot in a browser."),
    "sessions": ("svfb.cli.sessions", "List the teaching sessions stored in a database."),
    "report": ("svfb.cli.report", "Table I and Fig. 6 for a stored teaching session."),
    "lab": (
        "svfb.cli.lab",
        "Run a user study: check its protocol, serve it, simulate participants, withdraw, export, analyze.",
    ),
}


__all__ = ["SUBCOMMANDS", "CommandError", "main"]


def _usage() -> str:
    lines = [
        "usage: svfb COMMAND [--help] [FLAGS]",
        "",
        "Teach an agent with evaluative feedback and unlabeled guidance.",
        "",
        "commands:",
    ]
    width = max(len(n) for n in SUBCOMMANDS)
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in SUBCOMMANDS.items()]
    lines += ["", "Run 'svfb COMMAND --help' for the flags of a command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        # No command is a usage error: the usage goes to stderr, and the status says so.
        print(_usage(), file=sys.stderr)
        return 2
    if argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv[0] == "--version":
        from svfb import __version__

        print(f"svfb {__version__}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(
            f"svfb: error: unknown command {name!r}; choose from {', '.join(SUBCOMMANDS)}",
            file=sys.stderr,
        )
        return 2
    module = importlib.import_module(SUBCOMMANDS[name][0])
    try:
        return int(module.main(rest) or 0)
    except UserError as error:
        print(f"svfb {name}: error: {' '.join(str(error).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"svfb {name}: interrupted", file=sys.stderr)
        return 130
