"""Robustness study: every teacher imperfection at five levels, with every learner.

The paper did not verify robustness to sparse and inconsistent teaching signals, nor
several signals for one action or one signal for several actions (Section VII).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from svfb.engine import Experiment
from svfb.learners import LearnerConfig, make_learner
from svfb.studies.base import (
    Cell,
    CellStudy,
    ConvergenceSummary,
    Measured,
    StudySettings,
    summarise_convergence,
)
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig

IMPERFECTIONS: dict[str, tuple[float, ...]] = {
    "wrong_feedback": (0.0, 0.05, 0.1, 0.2, 0.3),
    "missing_feedback": (0.0, 0.1, 0.2, 0.4, 0.6),
    "feedback_decay": (1.0, 0.998, 0.995, 0.99, 0.98),
    "wrong_guidance": (0.0, 0.1, 0.2, 0.3, 0.5),
    "missing_guidance": (0.0, 0.1, 0.2, 0.4, 0.6),
    "synonyms": (1, 2, 3, 4, 5),
    "shared_signal": (0, 1, 2, 3, 4),
    "late_feedback": (0, 1, 2, 3, 4),
}
"""Each imperfection's five levels; the first is the perfect teacher."""

DESCRIPTIONS = {
    "wrong_feedback": "probability that a feedback's sign is flipped",
    "missing_feedback": "probability that a step gets no feedback",
    "feedback_decay": "a tiring teacher: feedback rate × this per trial",
    "wrong_guidance": "probability that a signal names another action",
    "missing_guidance": "probability that a new state is left unguided",
    "synonyms": "signals per action, picked at random",
    "shared_signal": "signals that each stand for two actions",
    "late_feedback": "steps by which feedback lands late",
}


@dataclass(frozen=True)
class ImperfectionSweep:
    """One imperfection's levels, and each learner's convergence at every level, in order."""

    levels: tuple[float, ...]
    description: str
    learners: dict[str, list[ConvergenceSummary]]


@dataclass(frozen=True)
class RobustnessResult:
    settings: StudySettings
    learners: tuple[str, ...]
    imperfections: dict[str, ImperfectionSweep]

    def to_json(self) -> dict[str, object]:
        return {
            "learners": list(self.learners),
            "imperfections": {
                name: {
                    "levels": list(sweep.levels),
                    "learners": {
                        learner: [row.to_json() for row in rows]
                        for learner, rows in sweep.learners.items()
                    },
                }
                for name, sweep in self.imperfections.items()
            },
            "descriptions": {name: sweep.description for name, sweep in self.imperfections.items()},
            "settings": self.settings.to_json(),
        }


class RobustnessStudy(CellStudy[RobustnessResult]):
    name = "robustness"
    summary = "every teacher imperfection at five levels, with every learner"
    renderer = "svfb.report.studies:ROBUSTNESS"

    @classmethod
    def takes(cls, learner: type[LearnerConfig]) -> bool:
        return True  # every learner: the teacher's imperfections reach each one differently

    def cells(self) -> list[Cell]:
        task = make_sorting_task()
        learners = self.learners()
        out = []
        for imperfection, levels in IMPERFECTIONS.items():
            for level in levels:
                overrides: dict[str, Any] = {imperfection: level}
                teacher = replace(TeacherConfig(), **overrides)
                for learner in learners:
                    experiment = Experiment(
                        task, make_learner(learner), teacher, n_trials=self.config.trials
                    )
                    out.append(Cell((imperfection, level, learner), experiment))
        return out

    def analyse(self, measured: Mapping[tuple[object, ...], Measured]) -> RobustnessResult:
        sweeps = {
            name: ImperfectionSweep(levels, DESCRIPTIONS[name], {})
            for name, levels in IMPERFECTIONS.items()
        }
        summarise_convergence(measured.values(), self.config.seed)
        # Cells were made level by level, so each learner's rows come in the levels' order.
        for (imperfection, _level, learner), m in measured.items():
            rows = sweeps[str(imperfection)].learners.setdefault(str(learner), [])
            rows.append(m.convergence(self.config.seed))
        learners = tuple(dict.fromkeys(str(learner) for _, _, learner in measured))
        return RobustnessResult(self.config, learners, sweeps)
