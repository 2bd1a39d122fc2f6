"""Where compiled code is cached.

Numba checks a cached function against its own source file only, so an edit to a learner
would leave a stale engine in the cache. Keying the cache folder by a digest of the
whole package's source makes any edit recompile everything once.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast


def configure_cache() -> None:
    """Point numba's cache at a folder keyed by the package source, unless the user chose one."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package = Path(__file__).resolve().parent
    digest = hashlib.sha1()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    folder = _cache_root() / digest.hexdigest()[:16]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # numba falls back to __pycache__ beside the sources
    import numba

    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]


def _cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "svfb" / "numba"


# Every module with compiled code imports this one (directly or through the learners)
# before it defines any, so the cache is pointed at the right folder first.
configure_cache()


STEP_FUNCTION_OPTIONS = {"forceinline": True, "_nrt": False}
"""Options of per-step compiled code; the overloads of :mod:`svfb.learners.dispatch` use them too."""


Step = TypeVar("Step", bound=Callable[..., object])


def step_function(function: Step) -> Step:
    """Compile ``function`` as code the engine runs at every step.

    Such code is inlined into the engine (``forceinline``) and compiled without reference
    counting (``_nrt=False``): it never allocates, and the atomic reference counts numba
    would otherwise put around every array argument cost more than the step's work.
    """
    from numba import njit

    options: dict[str, Any] = {"cache": True, "nogil": True, **STEP_FUNCTION_OPTIONS}
    # The dispatcher is called as the function it compiles (numba's stubs know no _nrt option).
    return cast(Step, njit(**options)(function))
