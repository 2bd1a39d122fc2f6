"""Where compiled code is cached, and how per-step code is compiled.

Numba checks a cached function against its own source file only, so an edit to a learner
would leave a stale engine in the cache, and so would an edit to a constant that compiled
code reads from another module (numba freezes globals into the code it compiles). The
cache folder is therefore keyed by a digest of the modules that define compiled code and
of every package module they import, directly or not: editing any of them recompiles
everything once, and editing anything else (the command line, the reports, the pages)
recompiles nothing.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from svfb.engine import Experiment

_DEFINES_COMPILED_CODE = re.compile(r"@step_function\b|@njit\b|\bnjit\s*\(|@overload\s*\(")
"""What marks a module that defines compiled code: a decorator or a call that compiles."""

_IMPORTS = re.compile(
    r"^[ \t]*(?:from[ \t]+(svfb(?:\.\w+)*)\s+import\s+(\([^)]*\)|[^\n]+)|import\s+(svfb(?:\.\w+)*))",
    re.MULTILINE,
)

_UNUSED_DAYS = 30
"""A cache folder no process has started with for this long is removed (see _prune)."""


def compiled_sources(package: Path) -> list[Path]:
    """The modules of ``package`` the compiled code depends on, sorted.

    Those that define compiled code (``@step_function``, ``njit``, numba's ``@overload``)
    and every module of the package they import, directly or through others, with the
    ``__init__`` of each subpackage on the way. Imports are read from the source text,
    including those inside functions, so the set errs on the side of too many.
    """
    package = package.resolve()
    sources = {path: path.read_text(encoding="utf-8") for path in package.rglob("*.py")}
    todo = [path for path, text in sources.items() if _defines_compiled_code(text)]
    keyed: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in keyed:
            continue
        keyed.add(path)
        todo.extend(m for m in _imported_modules(package, sources[path]) if m in sources)
    return sorted(keyed)


def _defines_compiled_code(text: str) -> bool:
    # The substring tests skip the pattern for most modules: it is the slow part of the key.
    marked = "njit" in text or "step_function" in text or "overload" in text
    return marked and _DEFINES_COMPILED_CODE.search(text) is not None


def _imported_modules(package: Path, text: str) -> list[Path]:
    """The files of the package's modules (and subpackages' ``__init__``) that ``text``
    may import: some of them may not exist."""
    found = []
    for match in _IMPORTS.finditer(text):
        dotted = match.group(1) or match.group(3)
        parts = dotted.split(".")[1:]
        names = []
        if match.group(2):  # from svfb.x import a, b: a and b may be modules themselves
            names = re.findall(r"\b(\w+)\b(?:\s+as\s+\w+)?", match.group(2).strip("()"))
        for depth in range(1, len(parts) + 1):  # the subpackages on the way run too
            found.append(package.joinpath(*parts[:depth], "__init__.py"))
        found.append(package.joinpath(*parts).with_suffix(".py") if parts else package)
        found.extend(package.joinpath(*parts, f"{name}.py") for name in names)
    return found


def source_digest(package: Path) -> str:
    """A digest of :func:`compiled_sources`: their paths and contents."""
    package = package.resolve()
    digest = hashlib.sha1()
    for path in compiled_sources(package):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def configure_cache() -> None:
    """Point numba's cache at a folder keyed by the compiled code's source, unless the
    user chose one, and remove folders long unused."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    root = _cache_root()
    folder = root / source_digest(Path(__file__).parent)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # started with now: see _prune
    except OSError:
        return  # numba falls back to __pycache__ beside the sources
    _prune(root, folder)
    import numba

    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]


def _prune(root: Path, current: Path, unused_days: float = _UNUSED_DAYS) -> None:
    """Remove the cache folders of other sources that no process has started with lately.

    Numba takes no lock on its cache, and another process (another checkout, an older
    install, a long-running server) may be using another folder right now, so a folder
    is only removed once its modification time, which every process sets as it starts,
    is ``unused_days`` old: a process running longer than that without restarting is the
    only one that could lose cached code, and numba then compiles again. Only folders
    named like a digest are touched.
    """
    cutoff = time.time() - unused_days * 86400
    with contextlib.suppress(OSError):
        for folder in root.iterdir():
            if folder == current or not re.fullmatch(r"[0-9a-f]{16}", folder.name):
                continue
            with contextlib.suppress(OSError):
                if folder.is_dir() and folder.stat().st_mtime < cutoff:
                    shutil.rmtree(folder, ignore_errors=True)


def _cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "svfb" / "numba"


# Every module with compiled code imports this one (directly or through the learners)
# before it defines any, so the cache is pointed at the right folder first.
configure_cache()


STEP_FUNCTION_OPTIONS = {"forceinline": True, "_nrt": False}
"""Options of per-step compiled code; the overloads of :mod:`svfb.learners.dispatch` use them too."""


# A numba dispatcher: called as the function it compiles, with its ``py_func``; the learner
# protocols of svfb.learners.base state each one's signature.
def step_function(function: Callable[..., object]) -> Any:
    """Compile ``function`` as code the engine runs at every step.

    Such code is inlined into the engine (``forceinline``) and compiled without reference
    counting (``_nrt=False``): it never allocates, and the atomic reference counts numba
    would otherwise put around every array argument cost more than the step's work.
    """
    from numba import njit

    options: dict[str, Any] = {"cache": True, "nogil": True, **STEP_FUNCTION_OPTIONS}
    # numba's stubs know no _nrt option, hence the untyped options.
    return njit(**options)(function)


def compile_ahead(experiments: Iterable[Experiment]) -> None:
    """Compile the engine for every distinct learner of ``experiments`` at once, in
    processes side by side, into numba's cache, so that the first run of many learners
    does not compile them one after another. (The engine counts each run's final greedy
    policy itself, so the paper's studies need no replay of a step record compiled.)

    A learner compiled this way before (a marker beside the cache says so), one from
    outside the package (never cached) and a single learner (as fast here) are skipped,
    and so is a process running other threads that are not daemons (a server's), which
    cannot fork safely (a progress display's refresh thread is a daemon and does no harm).
    """
    import multiprocessing
    import threading
    from dataclasses import replace

    import numba

    folder = numba.config.CACHE_DIR  # type: ignore[attr-defined]
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if not folder or any(not t.daemon for t in others):
        return
    todo: dict[str, tuple[Experiment, Path]] = {}
    for experiment in experiments:
        params_type = type(experiment.learner.params())
        name = params_type.__qualname__
        if not params_type.__module__.startswith("svfb.") or name in todo:
            continue
        marker = Path(folder) / f"svfb-engine-{name}.compiled"
        if not marker.exists():
            todo[name] = (experiment, marker)
    if len(todo) < 2:
        return
    _AHEAD.clear()
    _AHEAD.extend(
        replace(
            experiment,
            n_trials=1,
            switch_trial=None if experiment.changed_task is None else 1,
        )
        for experiment, _ in todo.values()
    )
    # Each child compiles its learners and, once, the functions they share (the world,
    # the teacher, the counts, the random streams). With fewer cores than learners a child
    # takes several in turn; the shared functions are then compiled once per core, which
    # costs CPU time but leaves no core waiting, as compiling the first learner here alone
    # first did (a cold reproduce on two cores took longer that way).
    cores = os.cpu_count() or 1
    context = multiprocessing.get_context("fork")
    try:
        with context.Pool(min(len(todo), cores)) as pool:
            pool.map(_compile_one, range(len(_AHEAD)))
    finally:
        _AHEAD.clear()
    for _, marker in todo.values():
        with contextlib.suppress(OSError):
            marker.touch()


_AHEAD: list[Experiment] = []
"""What :func:`compile_ahead` hands its forked children, by index."""


def _compile_one(index: int) -> None:
    from svfb.engine import simulate

    simulate(_AHEAD[index], 1, workers=1, record=False)
