"""The compiled cache's key: the compiled modules' source, and only theirs."""

from __future__ import annotations

import importlib
import os
import pkgutil
import shutil
import sys
import time
from pathlib import Path

from numba.core.dispatcher import Dispatcher

import svfb
from svfb.compiled import _prune, compiled_sources, source_digest

PACKAGE = Path(svfb.__file__).resolve().parent


def _importable_modules():
    for info in pkgutil.walk_packages(svfb.__path__, "svfb."):
        if info.name.endswith("__main__"):
            continue
        try:
            yield importlib.import_module(info.name)
        except ImportError:  # an optional dependency is missing: nothing of it is compiled
            continue


def test_every_module_with_compiled_code_and_what_it_reads_is_in_the_key():
    keyed = set(compiled_sources(PACKAGE))
    compiled_modules = set()
    for module in _importable_modules():
        for value in vars(module).values():
            if isinstance(value, Dispatcher) and value.py_func.__module__.startswith("svfb."):
                compiled_modules.add(value.py_func.__module__)
    assert {"svfb.kernel", "svfb.run_counter", "svfb.learners.svfb"} <= compiled_modules
    for name in compiled_modules:
        module = sys.modules[name]
        assert Path(module.__file__).resolve() in keyed, f"{name} defines compiled code"
        # Compiled code freezes the globals it reads: the modules they come from count too.
        for value in vars(module).values():
            origin = getattr(value, "__module__", None) or getattr(value, "__name__", "")
            if isinstance(origin, str) and origin.startswith("svfb.") and origin in sys.modules:
                source = Path(sys.modules[origin].__file__).resolve()
                assert source in keyed, f"{name} reads {origin}, which is not in the key"


def _copy_package(tmp_path: Path) -> Path:
    copy = tmp_path / "svfb"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__", "static"))
    return copy


def test_an_edit_outside_the_compiled_code_keeps_the_key(tmp_path):
    copy = _copy_package(tmp_path)
    before = source_digest(copy)
    assert source_digest(PACKAGE) == before  # the key is the sources', wherever they are
    assert copy / "cli" / "report.py" not in compiled_sources(copy)
    with (copy / "cli" / "report.py").open("a") as file:
        file.write("# a comment\n")
    assert source_digest(copy) == before
    with (copy / "learners" / "svfb.py").open("a") as file:
        file.write("# a comment\n")
    assert source_digest(copy) != before


def test_a_module_that_starts_to_compile_joins_the_key(tmp_path):
    copy = _copy_package(tmp_path)
    before = source_digest(copy)
    (copy / "readings.py").write_text(
        (copy / "readings.py").read_text() + "\n\n@step_function\ndef f(x):\n    return x\n"
    )
    assert copy / "readings.py" in compiled_sources(copy)
    assert source_digest(copy) != before


def test_only_cache_folders_long_unused_are_pruned(tmp_path):
    old = time.time() - 40 * 86400
    folders = {
        name: tmp_path / name
        for name in ("0123456789abcdef", "fedcba9876543210", "00000000000000aa", "keep-me")
    }
    for folder in folders.values():
        folder.mkdir()
        (folder / "index.nbi").write_bytes(b"")
    for name in ("0123456789abcdef", "00000000000000aa", "keep-me"):
        os.utime(folders[name], (old, old))
    current = folders["00000000000000aa"]  # the current one stays, however old
    _prune(tmp_path, current)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "00000000000000aa",
        "fedcba9876543210",
        "keep-me",
    ]


def test_prune_with_no_root_does_nothing(tmp_path):
    _prune(tmp_path / "missing", tmp_path / "missing" / "0123456789abcdef", unused_days=0)
    assert not (tmp_path / "missing").exists()
