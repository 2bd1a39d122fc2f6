"""``svfb run``: one experiment (task x learner x runs) from the command line.

Writes ``run.json`` (the config and per-run lists, shaped like ``simulation.json`` of
``svfb reproduce``) and ``convergence.png``, and prints a summary table. The metrics come
from the engine as the runs go; with ``--steps`` every step is also written to Parquet,
a block of runs at a time, so no run count is too big for memory.
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from svfb.cli import CommandError
from svfb.cli.args import (
    parse,
    require_output_folder,
    require_positive,
    require_seed,
    writing_into,
)
from svfb.errors import ConfigError
from svfb.readings import DEFAULT_CONVERGENCE_READING

if TYPE_CHECKING:
    from rich.table import Table

    from svfb.engine import Experiment
    from svfb.metrics import RunMetrics, Summary

DESCRIPTION = (
    "Teach one finite task with one or more learners, many independent runs each, and report"
    " how fast each converged. Tasks: gymnasium:ENV_ID (a Gymnasium environment with a"
    " transition model, e.g. gymnasium:Taxi-v4, gymnasium:FrozenLake-v1),"
    " sorting:small, sorting:large, sorting:small-picture, sorting:large-picture, or"
    " python:MODULE:FUNCTION (a function of yours that returns a FiniteTask, in a module"
    " importable from the working folder or PYTHONPATH), or module:PATH.py:NAME (a task file"
    " of yours, by its path)."
    " Writes OUT/run.json and OUT/convergence.png."
)

METRIC_LABELS = {"steps_to_convergence": "steps", "teaching_signals": "teaching signals"}


@dataclass
class RunFlags:
    """Flags of ``svfb run``."""

    task: str = "gymnasium:Taxi-v4"
    """The task: gymnasium:ENV_ID (e.g. gymnasium:FrozenLake-v1), sorting:VARIANT (small, large, small-picture, large-picture), python:MODULE:FUNCTION or module:PATH.py:NAME (a task file of your own)."""
    task_kwargs: tuple[str, ...] = ()
    """The task's keyword arguments as NAME=VALUE, e.g. is_slippery=false map_name=8x8 (true/false, none, numbers or text)."""
    learner: tuple[str, ...] = ("svfb",)
    """Learner(s) to teach, by name in svfb.learners.LEARNERS (e.g. svfb fb); several share the seeds and one plot."""
    runs: int = 50
    """Independent runs per learner."""
    trials: int = 500
    """Trials (episodes) per run; a run whose last trial is still incorrect has not converged."""
    seed: int = 0
    """Seed every run's randomness comes from; the same seed gives the same results."""
    time_limit: int | None = None
    """Steps per trial; default the task's own (a Gymnasium environment's max_episode_steps)."""
    out: Path = Path("results/run")
    """Folder run.json and convergence.png are written to (created if missing)."""
    steps: Path | None = None
    """Also write every step of every run to this Parquet file (one row per step, see svfb.dataframes); with several learners, one file each, named STEM-LEARNER.parquet."""


def _nullable(values: np.ndarray) -> list[float | None]:
    return [None if math.isnan(v) else float(v) for v in np.asarray(values, float)]


def main(argv: list[str]) -> int:
    flags = parse(RunFlags, argv, prog="svfb run", description=DESCRIPTION)
    require_positive(runs=flags.runs, trials=flags.trials, time_limit=flags.time_limit)
    require_seed(flags.seed)
    if not flags.learner:
        raise CommandError("--learner needs at least one learner name")

    from svfb.learners import LearnerConfig, make_learner
    from svfb.tasks.specs import load_task_spec, parse_task_kwargs

    learners: dict[str, LearnerConfig] = {}
    for name in dict.fromkeys(flags.learner):
        try:
            learners[name] = make_learner(name)
        except ValueError as error:
            # Until every learner config raises ConfigError itself.
            raise ConfigError(str(error)) from None
    task_kwargs = parse_task_kwargs(flags.task_kwargs)
    started = time.perf_counter()
    task = load_task_spec(flags.task, task_kwargs, flags.time_limit)
    steps_files = _steps_files(flags.steps, list(learners), flags.out)
    require_output_folder(flags.out)

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from svfb.engine import Experiment
    from svfb.metrics import simulate_metrics
    from svfb.report.convergence import plot_convergence
    from svfb.report.output import write_text
    from svfb.stats import summarize

    console = Console()
    console.print(task.describe())
    metrics = {}
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=True) as progress:
        for name, learner in learners.items():
            bar = progress.add_task(
                f"{name}: simulating runs (first use compiles the engine)", total=flags.runs
            )
            experiment = Experiment(task, learner, n_trials=flags.trials)
            advance = functools.partial(progress.advance, bar)
            # Chunks of about a twentieth of the runs let the bar move; runs do not depend on them.
            chunk_size = min(64, max(4, -(-flags.runs // 20)))
            if name in steps_files:
                metrics[name] = _write_steps(
                    experiment, flags.runs, flags.seed, chunk_size, advance, steps_files[name]
                )
            else:
                metrics[name] = simulate_metrics(
                    experiment, flags.runs, seed=flags.seed, chunk_size=chunk_size, progress=advance
                )
    seconds = time.perf_counter() - started

    result: dict[str, Any] = {
        "command": "run",
        "convergence": DEFAULT_CONVERGENCE_READING,
        "config": {
            **asdict(flags),
            "out": str(flags.out),
            "steps": None if flags.steps is None else str(flags.steps),
            "task_kwargs": task_kwargs,
        },
        "task": {
            "name": task.name,
            "states": task.n_states,
            "actions": task.n_actions,
            "world_states": task.n_worlds,
            "time_limit": task.time_limit,
        },
        "seconds": round(seconds, 3),
    }
    summaries = {}
    for name, m in metrics.items():
        summaries[name] = {
            "steps_to_convergence": summarize(m.steps_to_convergence, seed=flags.seed),
            "teaching_signals": summarize(m.teaching_signals, seed=flags.seed),
        }
        result[name] = {
            "converged": int(m.converged.sum()),
            "steps_to_convergence": _nullable(m.steps_to_convergence),
            "teaching_signals": _nullable(m.teaching_signals),
            "feedback": _nullable(m.feedback),
            "guidance": _nullable(m.guidance),
            "summary": {metric: s.as_dict() for metric, s in summaries[name].items()},
        }
    run_json = flags.out / "run.json"
    with writing_into(flags.out):
        write_text(run_json, json.dumps(result, indent=1) + "\n")
        plot = plot_convergence(
            {name: m.steps_to_convergence for name, m in metrics.items()},
            flags.out / "convergence.png",
            title=f"{task.name}\nprobability of converging before n steps ({flags.runs} runs per learner)",
        )
    console.print(_summary_table(summaries, flags.trials))
    for name, m in metrics.items():
        missing = int((~m.converged).sum())
        if missing:
            console.print(
                f"[yellow]{name}: {missing} of {m.n_runs} runs did not converge within {flags.trials}"
                " trials[/] (their last trial was still incorrect); they count as infinite above."
            )
    written = "".join(f", {path}" for path in steps_files.values())
    console.print(f"Done in {seconds:.1f} s. Wrote {run_json}, {plot}{written}")
    return 0


_BLOCK_STEPS = 1 << 22
"""Steps of a block of runs held in memory while ``--steps`` writes them."""


def _steps_files(steps: Path | None, learners: list[str], out: Path) -> dict[str, Path]:
    """Where each learner's steps go: ``steps`` itself for one learner, ``STEM-NAME.parquet`` for several.

    The file may go into ``--out``, which is created after this check.
    """
    if steps is None:
        return {}
    if steps.suffix != ".parquet":
        raise CommandError(f"--steps must name a .parquet file, got {str(steps)!r}")
    if steps.is_dir():
        raise CommandError(f"--steps names a folder, not a file: {str(steps)!r}")
    if not steps.parent.is_dir() and steps.parent.resolve() != out.resolve():
        raise CommandError(f"--steps: no such folder {str(steps.parent)!r}")
    if len(learners) == 1:
        return {learners[0]: steps}
    return {name: steps.with_name(f"{steps.stem}-{name}{steps.suffix}") for name in learners}


def _write_steps(
    experiment: Experiment,
    n_runs: int,
    seed: int,
    chunk_size: int,
    advance: Callable[[int], None],
    path: Path,
) -> RunMetrics:
    """Simulate a block of runs at a time, appending its steps to ``path``; the runs' metrics.

    The file appears only once every run is in it (see ``ParquetStepWriter``).
    """
    from svfb.dataframes import ParquetStepWriter
    from svfb.engine import simulate
    from svfb.metrics import concatenate_metrics, run_metrics

    parts = []
    first = 0
    block = min(n_runs, chunk_size)
    try:
        writer = ParquetStepWriter(path, experiment.n_trials, experiment.task)
    except OSError as error:
        raise CommandError(f"cannot write {str(path)!r}: {error.strerror or error}") from None
    with writer:
        while first < n_runs:
            runs = min(block, n_runs - first)
            record = simulate(
                experiment,
                runs,
                seed=seed,
                chunk_size=chunk_size,
                progress=advance,
                first_run=first,
            )
            writer.write(record)
            parts.append(run_metrics(record, experiment.task.undesired))
            first += runs
            # About _BLOCK_STEPS steps a block, from the runs so far.
            mean_steps = max(1, record.n_steps // runs)
            block = max(1, _BLOCK_STEPS // mean_steps)
    return concatenate_metrics(parts)


def _summary_table(summaries: dict[str, dict[str, Summary]], trials: int) -> Table:
    from rich.table import Table

    from svfb.report.cells import NOT_CONVERGED, TERSE_NOT_CONVERGED, convergence_number

    # A terminal is narrow: a value that never converged is written tersely, named in the
    # title, rather than the reports' spelled-out one in all eight columns.
    def number(x: float) -> str:
        return convergence_number(x, 1, terse=True).removesuffix(".0")

    def interval(ci: tuple[float, float]) -> str:
        return f"{number(ci[0])} - {number(ci[1])}"

    table = Table(
        title=f"Up to convergence within {trials} trials; 95% bootstrap CIs; "
        f"{TERSE_NOT_CONVERGED}: {NOT_CONVERGED}",
        title_justify="left",
    )
    for column in ("learner", "metric", "converged", "median", "CI", "IQM", "CI", "max"):
        table.add_column(column, justify="left" if column in ("learner", "metric") else "right")
    for name, by_metric in summaries.items():
        for metric, s in by_metric.items():
            table.add_row(
                name,
                METRIC_LABELS[metric],
                f"{s.n_converged}/{s.n}",
                number(s.median),
                interval(s.median_ci),
                number(s.iqm),
                interval(s.iqm_ci),
                number(s.maximum),
            )
    return table
