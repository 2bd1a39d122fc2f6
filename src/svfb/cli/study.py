"""``svfb study NAME``: run a study beyond the paper; write its JSON, figures and report.md."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

from svfb.cli.args import parse, require_output_folder, require_positive, require_seed

StudyName = Literal["robustness", "relearning", "cost", "wrong-feedback"]


@dataclass
class StudyFlags:
    """Run a study beyond the paper."""

    name: tyro.conf.Positional[StudyName]
    """The study: robustness, relearning, cost or wrong-feedback."""
    runs: int = 100
    """Runs per experiment."""
    trials: int = 200
    """Trials per run."""
    seed: int = 0
    """The seed every run's randomness comes from."""
    out: Path | None = None
    """Folder for the JSON, PNG figures and report.md (default: studies/NAME)."""
    figures: bool = True
    """Draw the PNG figures."""


def main(argv: list[str]) -> int:
    flags = parse(
        StudyFlags,
        argv,
        prog="svfb study",
        description="Run a study beyond the paper: robustness, relearning, cost or wrong-feedback.",
    )
    require_positive(runs=flags.runs, trials=flags.trials)
    require_seed(flags.seed)
    out = require_output_folder(flags.out or Path("studies") / flags.name)

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from svfb.studies.beyond import StudySettings, run_study, study_module

    settings = StudySettings(runs=flags.runs, trials=flags.trials, seed=flags.seed)
    started = time.perf_counter()
    with Progress(
        TextColumn(f"study {flags.name}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        transient=False,
    ) as bar:
        job = bar.add_task(flags.name, total=None)
        data = run_study(
            flags.name,
            settings,
            progress=lambda n: bar.advance(job, n),
            on_start=lambda total: bar.update(job, total=total),
        )
    data["seconds"] = round(time.perf_counter() - started, 2)
    (out / f"{flags.name}.json").write_text(json.dumps(data, indent=1))
    report = study_module(flags.name).report(data)
    if flags.figures:
        from svfb.report.studies import study_figures

        paths = study_figures(data, out)
        report += "\n## Figures\n\n" + "\n".join(f"![{p.stem}]({p.name})" for p in paths) + "\n"
    (out / "report.md").write_text(report)
    print(f"study {flags.name}: {data['seconds']} s; wrote {out / 'report.md'}")
    return 0
