"""svfb: teach an agent a task with evaluative feedback and unlabeled guidance signals.

The core (tasks, teacher, learners, engine, metrics, studies) imports neither the
command line, nor the web app, nor plotting.

The public names below load on first use (PEP 562), so ``import svfb`` stays light: the
compiled engine, and numba with it (which imports SciPy whenever SciPy is installed),
load only when something is simulated.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_PUBLIC = {
    "Experiment": "svfb.engine",
    "StepRecord": "svfb.record",
    "simulate": "svfb.engine",
    "LEARNERS": "svfb.learners",
    "make_learner": "svfb.learners",
    "FiniteTask": "svfb.tasks",
    "SortingConfig": "svfb.tasks",
    "make_sorting_task": "svfb.tasks",
    "GuidanceProtocol": "svfb.teacher",
    "TeacherConfig": "svfb.teacher",
}

__all__ = [
    "LEARNERS",
    "Experiment",
    "FiniteTask",
    "GuidanceProtocol",
    "SortingConfig",
    "StepRecord",
    "TeacherConfig",
    "make_learner",
    "make_sorting_task",
    "simulate",
]

if TYPE_CHECKING:
    from svfb.engine import Experiment, simulate
    from svfb.learners import LEARNERS, make_learner
    from svfb.record import StepRecord
    from svfb.tasks import FiniteTask, SortingConfig, make_sorting_task
    from svfb.teacher import GuidanceProtocol, TeacherConfig


def __getattr__(name: str) -> Any:
    try:
        module = _PUBLIC[name]
    except KeyError:
        raise AttributeError(f"module 'svfb' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})


def _register_environments() -> None:
    # Gymnasium finds the env by its id as soon as svfb is imported; the entry point is a
    # string, so registering loads none of the task code.
    import gymnasium

    if "svfb/Sorting-v0" not in gymnasium.registry:
        gymnasium.register(
            id="svfb/Sorting-v0",
            entry_point="svfb.tasks.gym:SortingEnv",
            kwargs={"condition": "large", "take_picture": False},
        )


_register_environments()
