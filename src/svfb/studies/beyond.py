"""The studies beyond the paper: their registry and what they share.

A study is a module with ``cells(settings)`` — the experiments it simulates, each a
:class:`Cell` — and ``analyse(settings, measured)``, which turns the measured cells into
a JSON-ready dict, and ``report(data)``, the markdown that says where the paper's claim
held. :func:`run_study` simulates every cell (the engine spreads each one's runs over
all cores) and reports progress in runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from svfb.engine import Experiment, StepRecord, simulate
from svfb.metrics import RunMetrics, run_metrics, summarize_many
from svfb.teacher import TeacherConfig

STUDY_MODULES = {
    "robustness": "svfb.studies.robustness",
    "relearning": "svfb.studies.relearning",
    "cost": "svfb.studies.cost",
    "wrong-feedback": "svfb.studies.wrong_feedback",
}

FEEDBACK_LEARNERS = ("svfb", "fb", "advise", "advise-guided", "coach", "preprogrammed")
"""Every learner taught by feedback. TAMER is FB under γ = 0 (tests/test_peers.py), so FB stands for it."""

EVERY_LEARNER = (*FEEDBACK_LEARNERS, "svrl", "q-learning")
"""The feedback learners and the two that learn from the goal-based reward."""


@dataclass(frozen=True)
class StudySettings:
    runs: int = 100
    trials: int = 200
    seed: int = 0


@dataclass(frozen=True)
class Cell:
    """One experiment of a study, under a key its analysis looks it up by."""

    key: tuple
    experiment: Experiment
    keep_record: bool = False
    """Keep the step record (for analyses that slice it); otherwise only its metrics."""


@dataclass
class Measured:
    metrics: RunMetrics
    record: StepRecord | None = None
    extra: dict = field(default_factory=dict)


def study_module(name: str):
    try:
        return importlib.import_module(STUDY_MODULES[name])
    except KeyError:
        raise ValueError(
            f"unknown study {name!r}; choose from {', '.join(STUDY_MODULES)}"
        ) from None


def canonical_teacher(
    teacher: TeacherConfig, uses_guidance: bool, uses_feedback: bool = True
) -> TeacherConfig:
    """The teacher with the settings a learner cannot notice reset, so equal cells run once."""
    if not uses_guidance:
        teacher = replace(
            teacher, wrong_guidance=0.0, missing_guidance=0.0, synonyms=1, shared_signal=0
        )
    if not uses_feedback:
        teacher = replace(
            teacher,
            wrong_feedback=0.0,
            missing_feedback=0.0,
            feedback_decay=1.0,
            late_feedback=0,
            punish_first_correct=False,
        )
    return teacher


def _cell_signature(cell: Cell) -> tuple:
    """What makes two cells the same simulation."""
    ex = cell.experiment
    teacher = canonical_teacher(ex.teacher, ex.learner.uses_guidance, ex.learner.uses_feedback)
    return (
        ex.task.name,
        id(ex.task),
        ex.learner,
        teacher,
        ex.n_trials,
        ex.switch_trial,
        id(ex.changed_task),
    )


def run_study(
    name: str,
    settings: StudySettings,
    progress: Callable[[int], None] | None = None,
    on_start: Callable[[int], None] | None = None,
) -> dict:
    """Simulate every cell of study ``name`` and return its analysed data (JSON-ready).

    Args:
        progress: called with the number of runs just finished.
        on_start: called once with the total number of runs to simulate.
    """
    if settings.runs < 1 or settings.trials < 1:
        raise ValueError("runs and trials must be at least 1")
    module = study_module(name)
    cells = module.cells(settings)
    unique: dict[tuple, Cell] = {}
    for cell in cells:
        signature = _cell_signature(cell)
        if signature not in unique or cell.keep_record:
            unique[signature] = cell
    if on_start is not None:
        on_start(settings.runs * len(unique))
    done: dict[tuple, Measured] = {}
    for signature, cell in unique.items():
        record = simulate(cell.experiment, settings.runs, seed=settings.seed, progress=progress)
        done[signature] = Measured(
            run_metrics(record, cell.experiment.task.undesired),
            record if cell.keep_record else None,
        )
    measured = {}
    for cell in cells:
        measured[cell.key] = done[_cell_signature(cell)]
    data = module.analyse(settings, measured)
    data["study"] = name
    data["settings"] = {"runs": settings.runs, "trials": settings.trials, "seed": settings.seed}
    return data


def convergence_summary(metrics: RunMetrics, seed: int = 0) -> dict:
    """Share converged, and median (95% bootstrap CI) of steps and teaching signals to convergence."""
    # One draw of resample indices serves all four (the same numbers as four draws).
    summaries = summarize_many(
        {
            "steps": metrics.steps_to_convergence,
            "teaching_signals": metrics.teaching_signals,
            "guidance": metrics.guidance,
            "feedback": metrics.feedback,
        },
        seed=seed,
    )
    return {
        "converged_share": float(np.mean(metrics.converged)),
        **{name: summary.as_dict() for name, summary in summaries.items()},
    }


def number(value, digits: int = 0) -> str:
    """A number for a report; ``None`` (not converged) reads as "—"."""
    if value is None:
        return "—"
    return f"{value:.{digits}f}"


def median_with_ci(summary: dict) -> str:
    low, high = summary["median_ci95"]
    return f"{number(summary['median'])} [{number(low)}, {number(high)}]"
