"""Teaching-cost study: worst-case and measured teaching signals as the state space grows.

The paper's claim (Section VI): a teacher using guidance needs at most n + a² signals,
against n × a with feedback alone (945 against 7776 in the large condition, with its nine
actions), and SVFB learns a value for more actions per state. Measured here with
TakePicture (a = 9, the paper's count) on the small and large conditions and on two
larger descriptor sets whose every type, colour and size combination is an object.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from svfb.engine import Experiment
from svfb.learners import make_learner
from svfb.stats import Summary, summarize
from svfb.studies.base import Cell, CellStudy, Measured, StudySettings
from svfb.tasks.sorting import SortingObject, SortingTask, make_sorting_task

COMPARED = ("svfb", "fb")
"""The paper's comparison (Section VI): SVFB, taught with guidance, against FB, taught by
feedback alone. The claim is about these two, so the study names them rather than
taking learners by their flags."""


def _every_object(colours: Sequence[str], sizes: Sequence[str]) -> tuple[SortingObject, ...]:
    return tuple(
        SortingObject(t, c, z)
        for t, c, z in itertools.product(("Plain", "Pattern"), colours, sizes)
    )


def conditions() -> dict[str, SortingTask]:
    """The task variants, smallest first."""
    wider = ("Red", "Green", "Blue", "Yellow"), ("Large", "Small", "Medium")
    widest = (
        ("Red", "Green", "Blue", "Yellow", "Black", "White"),
        ("Large", "Small", "Medium", "Tiny"),
    )
    return {
        "small": make_sorting_task(condition="small", take_picture=True),
        "large": make_sorting_task(condition="large", take_picture=True),
        "large-4x3": make_sorting_task(
            condition="large",
            take_picture=True,
            colours=wider[0],
            sizes=wider[1],
            objects=_every_object(*wider),
        ),
        "large-6x4": make_sorting_task(
            condition="large",
            take_picture=True,
            colours=widest[0],
            sizes=widest[1],
            objects=_every_object(*widest),
        ),
    }


@dataclass(frozen=True)
class LearnerCost:
    """One learner's teaching signals to convergence, and the values it learned."""

    converged_share: float
    teaching_signals: Summary
    max_teaching_signals: float | None
    """The most signals over every run; None when a run did not converge."""
    max_teaching_signals_converged: float | None
    """The most signals over the runs that converged; None when none did."""
    q_values_median: float
    states_median: float
    q_values_per_state: float

    def to_json(self) -> dict[str, object]:
        return {
            "converged_share": self.converged_share,
            "teaching_signals": self.teaching_signals.as_dict(),
            "max_teaching_signals": self.max_teaching_signals,
            "max_teaching_signals_converged": self.max_teaching_signals_converged,
            "q_values_median": self.q_values_median,
            "states_median": self.states_median,
            "q_values_per_state": self.q_values_per_state,
        }


@dataclass(frozen=True)
class ConditionCost:
    """One task variant: its size, the paper's two worst cases, and each learner's cost."""

    n: int
    a: int
    learners: dict[str, LearnerCost]

    @property
    def n_plus_a2(self) -> int:
        return self.n + self.a * self.a

    @property
    def n_times_a(self) -> int:
        return self.n * self.a

    def to_json(self) -> dict[str, object]:
        return {
            "n": self.n,
            "a": self.a,
            "n_plus_a2": self.n_plus_a2,
            "n_times_a": self.n_times_a,
            "learners": {name: c.to_json() for name, c in self.learners.items()},
        }


@dataclass(frozen=True)
class CostResult:
    settings: StudySettings
    conditions: dict[str, ConditionCost]

    def to_json(self) -> dict[str, object]:
        return {
            "conditions": {name: c.to_json() for name, c in self.conditions.items()},
            "settings": self.settings.to_json(),
        }


class CostStudy(CellStudy[CostResult]):
    name = "cost"
    summary = "worst-case and measured teaching signals as the state space grows"
    renderer = "svfb.report.studies:COST"

    def cells(self) -> list[Cell]:
        return [
            Cell(
                (name, learner),
                Experiment(task, make_learner(learner), n_trials=self.config.trials),
            )
            for name, task in conditions().items()
            for learner in COMPARED
        ]

    def analyse(self, measured: Mapping[tuple[object, ...], Measured]) -> CostResult:
        out = {}
        for name, task in conditions().items():
            learners = {}
            for learner in COMPARED:
                m = measured[(name, learner)].metrics
                signals = m.teaching_signals
                converged = ~np.isnan(signals)
                learners[learner] = LearnerCost(
                    converged_share=float(m.converged.mean()),
                    teaching_signals=summarize(signals, self.config.seed),
                    max_teaching_signals=None if not converged.all() else float(signals.max()),
                    max_teaching_signals_converged=float(np.nanmax(signals))
                    if converged.any()
                    else None,
                    q_values_median=float(np.median(m.q_values)),
                    states_median=float(np.median(m.states)),
                    q_values_per_state=float(np.median(m.q_values / np.maximum(m.states, 1))),
                )
            out[name] = ConditionCost(task.n_states, task.n_actions, learners)
        return CostResult(self.config, out)
