"""Task specs: the ``KIND:NAME`` strings that name a finite task (``sorting:large``,
``gymnasium:Taxi-v4``, ``python:my_tasks:gridworld``, ``module:path/to/my_task.py:build``),
and the registry of their kinds.

``svfb run --task SPEC`` and the teaching console both call :func:`load_task_spec`, so
it imports nothing from the command line. Every mistake in a spec is a one-line
:class:`~svfb.errors.TaskError`.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from svfb.errors import TaskError, one_line
from svfb.tasks.finite import FiniteTask

TaskLoader = Callable[[str, dict[str, Any], "int | None"], FiniteTask]
"""``loader(name, kwargs, time_limit)``: the task a spec's NAME part names."""

SORTING_VARIANTS: Mapping[str, Mapping[str, object]] = {
    "small": dict(condition="small", take_picture=False),
    "large": dict(condition="large", take_picture=False),
    "small-picture": dict(condition="small", take_picture=True),
    "large-picture": dict(condition="large", take_picture=True),
}
"""The sorting task's named variants: the paper's two conditions, with or without TakePicture."""

SORTING_SETTINGS: Mapping[str, type] = {
    "condition": str,
    "take_picture": bool,
    "swapped_rule": bool,
    "time_limit": int,
}
_KIND_WORDS = {str: "text", bool: "true or false", int: "an integer"}
"""The sorting settings a spec's keyword arguments may set, and their types (descriptor
sets and objects are tuples of values, which only Python can give: ``make_sorting_task``)."""


def load_sorting(name: str, kwargs: dict[str, Any], time_limit: int | None) -> FiniteTask:
    from svfb.tasks.sorting import make_sorting_task

    if name not in SORTING_VARIANTS:
        raise TaskError(
            f"unknown sorting variant {name!r}; choose from {', '.join(SORTING_VARIANTS)}"
        )
    for key, value in kwargs.items():
        kind = SORTING_SETTINGS.get(key)
        if kind is None:
            raise TaskError(
                f"sorting:{name}: unknown task argument {key!r}; choose from {', '.join(SORTING_SETTINGS)}"
            )
        # bool is an int in Python, so a flag's true/false must not pass as a time limit.
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise TaskError(f"sorting:{name}: {key} must be {_KIND_WORDS[kind]}, got {value!r}")
    settings = {**SORTING_VARIANTS[name], **kwargs}
    if time_limit is not None:
        settings["time_limit"] = time_limit
    return make_sorting_task(**settings)


def load_gymnasium(name: str, kwargs: dict[str, Any], time_limit: int | None) -> FiniteTask:
    from svfb.tasks.gym import finite_task_from_gymnasium

    if name.startswith("svfb/Sorting"):
        raise TaskError(
            f"{name} has no transition model P; use --task sorting:large (or small, -picture)"
        )
    return finite_task_from_gymnasium(name, time_limit=time_limit, **kwargs)


def load_python(name: str, kwargs: dict[str, Any], time_limit: int | None) -> FiniteTask:
    """``python:MODULE:FUNCTION``: a task a user wrote (e.g. with ``build_task``), by import path.

    MODULE is imported as ``python -m`` would: from the working folder first, then from
    ``sys.path`` (installed packages, ``PYTHONPATH``). The function is called with the
    spec's keyword arguments (and ``time_limit`` when given) and must return a
    :class:`FiniteTask`.
    """
    module_name, sep, function_name = name.rpartition(":")
    if not sep or not module_name or not function_name:
        raise TaskError(f"python: expected python:MODULE:FUNCTION, got python:{name}")
    try:
        module = _import_from_working_folder(module_name)
    except ImportError as error:
        raise TaskError(
            f"python:{name}: cannot import {module_name!r}: {error} (python: imports from the"
            " working folder and PYTHONPATH; module:PATH.py:NAME loads a file by its path)"
        ) from None
    except Exception as error:  # the user's module: whatever its import raises is theirs
        raise TaskError(
            one_line(
                f"python:{name}: importing {module_name!r} raised {type(error).__name__}: {error}"
            )
        ) from None
    return _task_from(f"python:{name}", module, function_name, kwargs, time_limit)


def _import_from_working_folder(module_name: str) -> Any:
    """``importlib.import_module``, with the working folder on the path while it imports
    (the ``svfb`` script's own ``sys.path`` starts at its installed folder instead)."""
    folder = os.getcwd()
    if folder in sys.path or "" in sys.path:
        return importlib.import_module(module_name)
    sys.path.insert(0, folder)
    try:
        return importlib.import_module(module_name)
    finally:
        sys.path.remove(folder)


def load_module_file(name: str, kwargs: dict[str, Any], time_limit: int | None) -> FiniteTask:
    """``module:PATH.py:NAME``: a task in a Python file, by its path (no package needed).

    NAME is a function that returns a :class:`FiniteTask` (called as for ``python:``), or
    a module-level :class:`FiniteTask` itself (then no keyword arguments apply).
    """
    path_text, sep, attribute = name.rpartition(":")
    spec_text = f"module:{name}"
    if not sep or not path_text or not attribute:
        raise TaskError(f"module: expected module:PATH.py:NAME, got {spec_text}")
    path = Path(path_text)
    if path.suffix != ".py":
        raise TaskError(f"{spec_text}: not a Python file (a .py file is needed)")
    if not path.is_file():
        where = "" if path.is_absolute() else f" (a relative path starts in {Path.cwd()})"
        raise TaskError(f"{spec_text}: no such file{where}")
    module_name = f"svfb_task_file_{abs(hash(str(path.resolve())))}"
    loader_spec = importlib.util.spec_from_file_location(module_name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise TaskError(f"{spec_text}: cannot load {path}")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module
    try:
        loader_spec.loader.exec_module(module)
    except Exception as error:  # the user's file: whatever it raises is theirs to fix
        sys.modules.pop(module_name, None)
        raise TaskError(
            one_line(f"{spec_text}: {path} fails to load: {type(error).__name__}: {error}")
        ) from None
    return _task_from(spec_text, module, attribute, kwargs, time_limit)


def _task_from(
    spec_text: str, module: Any, attribute: str, kwargs: dict[str, Any], time_limit: int | None
) -> FiniteTask:
    """The task ``module.attribute`` gives: a FiniteTask, or a function's result."""
    make = getattr(module, attribute, None)
    if isinstance(make, FiniteTask):
        if kwargs or time_limit is not None:
            raise TaskError(f"{spec_text} is a task, not a function: it takes no task arguments")
        make.check_goal_reachable()
        return make
    if not callable(make):
        raise TaskError(
            f"{spec_text}: there is no function {attribute!r} (nor a task of that name)"
        )
    arguments = dict(kwargs) if time_limit is None else {**kwargs, "time_limit": time_limit}
    _check_arguments(spec_text, make, arguments)
    try:
        task = make(**arguments)
    except TaskError:
        raise
    except Exception as error:
        # The user's own task code failed, as an import of it can: say which, in one line.
        raise TaskError(
            one_line(f"{spec_text}: building the task raised {type(error).__name__}: {error}")
        ) from None
    if not isinstance(task, FiniteTask):
        raise TaskError(
            f"{spec_text} returned {type(task).__name__}, not a FiniteTask (see build_task)"
        )
    # A task made without build_task gets its one check that needs the whole table.
    task.check_goal_reachable()
    return task


def _check_arguments(spec_text: str, make: Callable[..., Any], arguments: dict[str, Any]) -> None:
    """The task arguments fit the function's signature: only then is a TypeError raised
    inside it the task code's own, not a sign of bad ``--task-kwargs``."""
    try:
        signature = inspect.signature(make)
    except (TypeError, ValueError):  # a builtin without a signature: its call will say
        return
    try:
        signature.bind(**arguments)
    except TypeError as error:
        raise TaskError(f"{spec_text}: bad task arguments {arguments}: {error}") from None


TASK_KINDS: dict[str, TaskLoader] = {
    "sorting": load_sorting,
    "gymnasium": load_gymnasium,
    "python": load_python,
    "module": load_module_file,
}
"""Every spec kind, by the prefix before its first colon. A new kind is one line here."""

SPEC_FORMS = "sorting:VARIANT, gymnasium:ENV_ID or python:MODULE:FUNCTION (or module:PATH.py:NAME)"


def load_task_spec(
    spec: str, kwargs: dict[str, Any] | None = None, time_limit: int | None = None
) -> FiniteTask:
    """The finite task ``spec`` names, built with ``kwargs`` (and ``time_limit`` if given).

    Raises:
        TaskError: one line naming what is wrong with the spec or its arguments.
    """
    kind, sep, name = spec.partition(":")
    if not sep or not name:
        raise TaskError(f"--task must be {SPEC_FORMS}, got {spec!r}")
    loader = TASK_KINDS.get(kind)
    if loader is None:
        raise TaskError(f"unknown task kind {kind!r} in {spec!r}; use {SPEC_FORMS}")
    return loader(name, dict(kwargs or {}), time_limit)


def absolute_spec(spec: str) -> str:
    """``spec`` with a ``module:`` file's path made absolute, so that a stored spec loads
    the same file from any working folder (every other spec is returned as it is)."""
    kind, _, name = spec.partition(":")
    path_text, sep, attribute = name.rpartition(":")
    if kind != "module" or not sep or not path_text:
        return spec
    return f"module:{Path(path_text).resolve()}:{attribute}"


def parse_task_kwargs(pairs: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """``("is_slippery=false", "map_name=8x8")`` -> ``{"is_slippery": False, "map_name": "8x8"}``.

    Values read as true/false, none/null, an int, a float, or else text.
    """
    kwargs: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        name = name.strip()
        if not sep or not name.isidentifier():
            raise TaskError(f"--task-kwargs: expected NAME=VALUE, got {pair!r}")
        if name in kwargs:
            raise TaskError(f"--task-kwargs: {name} is given twice")
        kwargs[name] = _value(text.strip())
    return kwargs


def _value(text: str) -> Any:
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    if lowered in ("none", "null"):
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text
