"""svfb: teach an agent a task with evaluative feedback and unlabeled guidance signals.

The core (tasks, teacher, learners, engine, metrics, studies) imports neither the
command line, nor the web app, nor plotting.
"""

from svfb.compiled import configure_cache

configure_cache()  # before any compiled function is defined, hence the imports below it

from svfb.engine import Experiment, StepRecord, simulate  # noqa: E402
from svfb.learners import LEARNERS, make_learner  # noqa: E402
from svfb.tasks import FiniteTask, SortingConfig, make_sorting_task  # noqa: E402
from svfb.teacher import GuidanceProtocol, TeacherConfig  # noqa: E402

__version__ = "0.1.0"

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
