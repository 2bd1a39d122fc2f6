"""Finite tasks: the interface every teacher and learner is written against, and the tasks built on it."""

from svfb.tasks.finite import FiniteTask, TaskError
from svfb.tasks.sorting import Action, SortingConfig, SortingTask, make_sorting_task
from svfb.tasks.specs import TASK_KINDS, load_task_spec

__all__ = [
    "TASK_KINDS",
    "Action",
    "FiniteTask",
    "SortingConfig",
    "SortingTask",
    "TaskError",
    "load_task_spec",
    "make_sorting_task",
]
