"""Relearning study: the sorting rule swaps mid-run (Plain to z3, Pattern to z1).

The paper's claim (Section VI): once the Teaching Model has learned what the signals
mean, relearning takes only the new guidance signals, one per state (n), while
feedback alone restarts from scratch (n × a). The teacher's signals keep their
meanings; it guides again each state whose intended action changed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from svfb.engine import Experiment
from svfb.learners import LearnerConfig, make_learner
from svfb.metrics import run_metrics
from svfb.record import trials_between
from svfb.stats import Summary, summarize_many
from svfb.studies.base import Cell, CellStudy, Measured, StudySettings
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig, plan_intended_actions


@dataclass(frozen=True)
class Relearned:
    """One learner's runs: converged before the switch, and the cost of reconverging after it."""

    converged_before_share: float
    converged_after_share: float
    steps: Summary
    teaching_signals: Summary
    guidance: Summary
    feedback: Summary
    states_met_after_median: float
    changed_states_met_after_median: float

    def to_json(self) -> dict[str, object]:
        return {
            "converged_before_share": self.converged_before_share,
            "converged_after_share": self.converged_after_share,
            "steps": self.steps.as_dict(),
            "teaching_signals": self.teaching_signals.as_dict(),
            "guidance": self.guidance.as_dict(),
            "feedback": self.feedback.as_dict(),
            "states_met_after_median": self.states_met_after_median,
            "changed_states_met_after_median": self.changed_states_met_after_median,
        }


@dataclass(frozen=True)
class RelearningResult:
    settings: StudySettings
    switch_trial: int
    n_actions: int
    learners: dict[str, Relearned]

    def to_json(self) -> dict[str, object]:
        return {
            "switch_trial": self.switch_trial,
            "n_actions": self.n_actions,
            "learners": {name: r.to_json() for name, r in self.learners.items()},
            "settings": self.settings.to_json(),
        }


class RelearningStudy(CellStudy[RelearningResult]):
    name = "relearning"
    summary = "the sorting rule swaps mid-run; the cost of relearning it"
    renderer = "svfb.report.studies:RELEARNING"

    @classmethod
    def takes(cls, learner: type[LearnerConfig]) -> bool:
        return learner.uses_feedback  # the teacher's feedback is what tells of the new rule

    @property
    def switch_trial(self) -> int:
        return max(1, self.config.trials // 2)

    def cells(self) -> list[Cell]:
        task, swapped = make_sorting_task(), make_sorting_task(swapped_rule=True)
        return [
            Cell(
                (learner,),
                Experiment(
                    task,
                    make_learner(learner),
                    TeacherConfig(),
                    n_trials=self.config.trials,
                    changed_task=swapped,
                    switch_trial=self.switch_trial,
                ),
                keep_record=True,
            )
            for learner in self.learners()
        ]

    def analyse(self, measured: Mapping[tuple[object, ...], Measured]) -> RelearningResult:
        task, swapped = make_sorting_task(), make_sorting_task(swapped_rule=True)
        changed = plan_intended_actions(task) != plan_intended_actions(swapped)
        switch, seed = self.switch_trial, self.config.seed
        learners = {}
        for (learner,), m in measured.items():
            record = m.kept_record()
            before = run_metrics(trials_between(record, 0, switch), task.undesired)
            after_record = trials_between(record, switch)
            after = run_metrics(after_record, task.undesired)
            runs = np.repeat(np.arange(after_record.n_runs), np.diff(after_record.run_offsets))
            pairs = np.unique(runs * task.n_states + after_record.state)
            states_met = np.bincount(pairs // task.n_states, minlength=after_record.n_runs)
            changed_met = np.bincount(
                pairs // task.n_states,
                weights=changed[pairs % task.n_states],
                minlength=after_record.n_runs,
            )
            summaries = summarize_many(
                {
                    "steps": after.steps_to_convergence,
                    "teaching_signals": after.teaching_signals,
                    "guidance": after.guidance,
                    "feedback": after.feedback,
                },
                seed,
            )
            learners[str(learner)] = Relearned(
                converged_before_share=float(before.converged.mean()),
                converged_after_share=float(after.converged.mean()),
                **summaries,
                states_met_after_median=float(np.median(states_met)),
                changed_states_met_after_median=float(np.median(changed_met)),
            )
        return RelearningResult(self.config, switch, task.n_actions, learners)
