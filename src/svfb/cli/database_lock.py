"""One server per database: ``svfb teach`` and ``svfb lab serve`` hold a lock beside it.

The lock is an advisory lock (``flock``) on a side file, ``DB.lock``. The system drops it
when the process dies, even by SIGKILL, so a restart after a crash is never blocked. A
server removes the side file when it stops or is refused, so it leaves nothing behind.

Removing a lock file is safe only while it is held, and a rival may have opened the file
just before: so :func:`hold` checks, once it has the lock, that the path still names the
file it locked, and starts again if not.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import IO

from svfb.cli import CommandError


class DatabaseLock:
    """The held lock of ``db``; :meth:`release` removes its file and lets go."""

    def __init__(self, path: Path, handle: IO[str]) -> None:
        self.path = path
        self._handle: IO[str] | None = handle

    def release(self) -> None:
        """Remove the lock file (still holding it), then let go; a second call does nothing."""
        if self._handle is None:
            return
        self.path.unlink(missing_ok=True)
        self._handle.close()
        self._handle = None


def lock_path(db: Path) -> Path:
    return db.with_name(db.name + ".lock")


def hold(db: Path, refusal: str) -> DatabaseLock:
    """Lock ``db`` for this process, or refuse with ``refusal`` if another server holds it."""
    path = lock_path(db)
    while True:
        try:
            handle = open(path, "a")
        except OSError as error:
            raise CommandError(f"cannot create {path}: {error.strerror}") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise CommandError(refusal) from None
        try:
            same = os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return DatabaseLock(path, handle)
        handle.close()  # the holder removed this file as we opened it: lock the new one
