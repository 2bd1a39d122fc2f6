"""Wrong-feedback study: the intended action is punished the first time it is taken in each state.

The paper's claim (Section VI): with feedback alone a punished optimal action waits
until every other action has been tried and punished in that state; with SVFB the
guidance-action value is shared by many states, so one wrong feedback weighs less and
is corrected sooner. Recovery cost = steps and signals to convergence under this
teacher minus under the perfect one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from svfb.engine import Experiment
from svfb.learners import LearnerConfig, make_learner
from svfb.studies.base import (
    Cell,
    CellStudy,
    ConvergenceSummary,
    Measured,
    StudySettings,
    finite_or_none,
    summarise_convergence,
)
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig

TEACHERS = {"perfect": TeacherConfig(), "punished": TeacherConfig(punish_first_correct=True)}


@dataclass(frozen=True)
class Recovery:
    """One learner under the perfect teacher and under the punishing one."""

    perfect: ConvergenceSummary
    punished: ConvergenceSummary

    @property
    def extra_steps(self) -> float | None:
        """Median steps to convergence when punished minus when perfect (None: not converged)."""
        return _minus(self.punished.steps.median, self.perfect.steps.median)

    @property
    def extra_signals(self) -> float | None:
        return _minus(self.punished.teaching_signals.median, self.perfect.teaching_signals.median)

    def to_json(self) -> dict[str, object]:
        return {
            "perfect": self.perfect.to_json(),
            "punished": self.punished.to_json(),
            "extra_steps": self.extra_steps,
            "extra_signals": self.extra_signals,
        }


@dataclass(frozen=True)
class WrongFeedbackResult:
    settings: StudySettings
    learners: dict[str, Recovery]

    def to_json(self) -> dict[str, object]:
        return {
            "learners": {name: r.to_json() for name, r in self.learners.items()},
            "settings": self.settings.to_json(),
        }


class WrongFeedbackStudy(CellStudy[WrongFeedbackResult]):
    name = "wrong-feedback"
    summary = "the intended action punished the first time; the cost of recovering"
    renderer = "svfb.report.studies:WRONG_FEEDBACK"

    @classmethod
    def takes(cls, learner: type[LearnerConfig]) -> bool:
        return learner.uses_feedback  # the mistake is in the feedback

    def cells(self) -> list[Cell]:
        task = make_sorting_task()
        return [
            Cell(
                (name, learner),
                Experiment(task, make_learner(learner), teacher, n_trials=self.config.trials),
            )
            for name, teacher in TEACHERS.items()
            for learner in self.learners()
        ]

    def analyse(self, measured: Mapping[tuple[object, ...], Measured]) -> WrongFeedbackResult:
        seed = self.config.seed
        summarise_convergence(measured.values(), seed)
        return WrongFeedbackResult(
            self.config,
            {
                learner: Recovery(
                    measured[("perfect", learner)].convergence(seed),
                    measured[("punished", learner)].convergence(seed),
                )
                for learner in dict.fromkeys(str(learner) for _, learner in measured)
            },
        )


def _minus(x: float, y: float) -> float | None:
    a, b = finite_or_none(x), finite_or_none(y)
    return None if a is None or b is None else a - b
