"""The shape every study has: a config, the runs it simulates, and a typed result.

A :class:`Study` is built from its config (or from a plain budget of runs, trials and a
seed, as ``svfb study`` gives it), says how many runs it will simulate, and runs them
into a result whose ``to_json()`` is what ``svfb study``/``svfb reproduce`` write
(:func:`study_json` stamps the study's name on it). A study takes the learners its
:meth:`Study.takes` selects by their flags, from the learner registry; a study that
compares learners the paper names says so in its config instead. Rendering a result
(markdown, figures) belongs to :mod:`svfb.report`, never here: the study names its
renderer (``Study.renderer``), which is imported only when a report is written.

Most studies are grids of experiments: :class:`CellStudy` simulates each distinct
:class:`Cell` once and hands the measured cells to the study's ``analyse``.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import ClassVar, Generic, Protocol, Self, TypeVar

import numpy as np

from svfb.compiled import compile_ahead
from svfb.engine import Experiment, simulate
from svfb.errors import ConfigError
from svfb.learners import LearnerConfig, learners_where
from svfb.metrics import RunMetrics, run_metrics, simulate_metrics
from svfb.record import StepRecord
from svfb.stats import Summary, summarize_many
from svfb.teacher import TeacherConfig

Progress = Callable[[int], None]
"""Called with the number of runs just finished."""


class StudyResult(Protocol):
    """What every study's result can do: become the JSON its command writes."""

    def to_json(self) -> dict[str, object]: ...


ConfigT = TypeVar("ConfigT")
ResultT = TypeVar("ResultT", bound=StudyResult)


class Study(ABC, Generic[ConfigT, ResultT]):
    """A study: its config in, its typed result out.

    Subclasses set ``name`` (the ``svfb study NAME`` it answers to), ``summary`` (one
    line for ``--help`` and the reports) and ``renderer``, implement the three abstract
    methods below, and override :meth:`takes` if they take learners by their flags.
    """

    name: ClassVar[str]
    summary: ClassVar[str]
    renderer: ClassVar[str]
    """Its renderer, as ``"module:attribute"``: a :class:`svfb.report.studies.StudyRenderer`
    (its report.md and figures). A name, not an import, so a study never loads plotting."""

    @classmethod
    def takes(cls, learner: type[LearnerConfig]) -> bool:
        """Whether the study runs ``learner``, by the learner's flags.

        False by default: a study that compares the learners the paper names (Fig. 5's
        four, Table I's two) lists them in its config, and takes no other.
        """
        return False

    @classmethod
    def learners(cls) -> tuple[str, ...]:
        """The registered learners :meth:`takes` selects, in registry order, those taught by
        feedback first. An alias (``alias_of``) is left out: with on-time, consistent
        feedback its numbers would repeat its original's."""
        return learners_where(lambda config: config.alias_of is None and cls.takes(config))

    def __init__(self, config: ConfigT) -> None:
        self.config = config

    @classmethod
    @abstractmethod
    def from_budget(cls, runs: int, trials: int, seed: int) -> Self:
        """The study at a budget of ``runs`` runs of ``trials`` trials, seeded by ``seed``."""

    @abstractmethod
    def total_runs(self) -> int:
        """How many runs :meth:`run` simulates (the length of its progress bar)."""

    @abstractmethod
    def run(self, progress: Progress | None = None) -> ResultT:
        """Simulate every run and return the result."""


@dataclass(frozen=True)
class StudySettings:
    """The budget of a study beyond the paper: runs per experiment, trials per run, seed."""

    runs: int = 100
    trials: int = 200
    seed: int = 0

    def validate(self) -> None:
        if self.runs < 1 or self.trials < 1:
            raise ConfigError("runs and trials must be at least 1")
        if self.seed < 0:
            raise ConfigError(f"the seed must be non-negative, got {self.seed}")

    def to_json(self) -> dict[str, int]:
        return {"runs": self.runs, "trials": self.trials, "seed": self.seed}


@dataclass(frozen=True)
class Cell:
    """One experiment of a study, under a key its analysis looks it up by."""

    key: tuple[object, ...]
    experiment: Experiment
    keep_record: bool = False
    """Keep the step record (for analyses that slice it); otherwise only its metrics."""


@dataclass(frozen=True)
class Measured:
    """What one cell's runs gave: their metrics, and the step record if the cell kept it.

    Cells that are the same simulation share one ``Measured``, and so its summaries.
    """

    metrics: RunMetrics
    record: StepRecord | None = None
    _convergence: dict[int, ConvergenceSummary] = field(
        default_factory=dict, compare=False, repr=False
    )

    def convergence(self, seed: int = 0) -> ConvergenceSummary:
        """``ConvergenceSummary.of(self.metrics, seed)``, computed once per seed."""
        if seed not in self._convergence:
            self._convergence[seed] = ConvergenceSummary.of(self.metrics, seed)
        return self._convergence[seed]

    def kept_record(self) -> StepRecord:
        if self.record is None:
            raise RuntimeError("this cell did not keep its step record (Cell.keep_record)")
        return self.record


def summarise_convergence(measured: Iterable[Measured], seed: int = 0) -> None:
    """Compute every distinct cell's :meth:`Measured.convergence` at once, on every core.

    The bootstrap's compiled pass releases the GIL, so the cells' summaries run side by
    side; each ``Measured`` is summarised by one thread only.
    """
    distinct = list({id(m): m for m in measured}.values())
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        list(pool.map(lambda m: m.convergence(seed), distinct))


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


def _cell_signature(cell: Cell) -> tuple[object, ...]:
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


class CellStudy(Study[StudySettings, ResultT]):
    """A study that is a grid of experiments at one budget of runs and trials.

    Subclasses list their cells and analyse the measured ones; cells that are the same
    simulation for the learner (a teacher setting it cannot notice) are run once.
    """

    def __init__(self, config: StudySettings) -> None:
        config.validate()
        super().__init__(config)
        self._cells = self.cells()
        self._unique: dict[tuple[object, ...], Cell] = {}
        for cell in self._cells:
            signature = _cell_signature(cell)
            if signature not in self._unique or cell.keep_record:
                self._unique[signature] = cell

    @classmethod
    def from_budget(cls, runs: int, trials: int, seed: int) -> Self:
        return cls(StudySettings(runs=runs, trials=trials, seed=seed))

    @abstractmethod
    def cells(self) -> list[Cell]:
        """The experiments this study simulates."""

    @abstractmethod
    def analyse(self, measured: Mapping[tuple[object, ...], Measured]) -> ResultT:
        """The result, from every cell's measurement under the cell's key."""

    def total_runs(self) -> int:
        return self.config.runs * len(self._unique)

    def run(self, progress: Progress | None = None) -> ResultT:
        done: dict[tuple[object, ...], Measured] = {}
        compile_ahead(cell.experiment for cell in self._unique.values())
        for signature, cell in self._unique.items():
            # Only a cell whose analysis slices the steps keeps them; the rest get their
            # metrics from the engine as the runs go, in memory of the runs, not the steps.
            if cell.keep_record:
                record = simulate(
                    cell.experiment, self.config.runs, seed=self.config.seed, progress=progress
                )
                done[signature] = Measured(
                    run_metrics(record, cell.experiment.task.undesired), record
                )
            else:
                metrics = simulate_metrics(
                    cell.experiment, self.config.runs, seed=self.config.seed, progress=progress
                )
                done[signature] = Measured(metrics)
        measured = {cell.key: done[_cell_signature(cell)] for cell in self._cells}
        return self.analyse(measured)


def study_json(study: type[Study], result: StudyResult) -> dict[str, object]:
    """What ``svfb study`` and ``svfb reproduce`` write for a result: its JSON, stamped with
    the study's name under ``"study"``."""
    data = result.to_json()
    if "study" in data:
        raise ValueError(f"{study.__name__}'s result has a 'study' key of its own")
    return {"study": study.name, **data}


@dataclass(frozen=True)
class ConvergenceSummary:
    """How a set of runs converged: the share that did, and the cost to convergence."""

    converged_share: float
    steps: Summary
    teaching_signals: Summary
    guidance: Summary
    feedback: Summary

    @classmethod
    def of(cls, metrics: RunMetrics, seed: int = 0) -> ConvergenceSummary:
        """Share converged, and median (95% bootstrap CI) of steps and signals to convergence."""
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
        return cls(converged_share=float(np.mean(metrics.converged)), **summaries)

    def to_json(self) -> dict[str, object]:
        return {
            "converged_share": self.converged_share,
            "steps": self.steps.as_dict(),
            "teaching_signals": self.teaching_signals.as_dict(),
            "guidance": self.guidance.as_dict(),
            "feedback": self.feedback.as_dict(),
        }


def finite_or_none(value: float) -> float | None:
    """A median or maximum for JSON and comparisons: ``None`` where runs did not converge."""
    return float(value) if np.isfinite(value) else None
