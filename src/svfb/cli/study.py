"""``svfb study NAME``: run one study of :data:`svfb.studies.STUDIES`; write its JSON, figures and report.md."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from svfb.cli.args import (
    parse,
    require_output_folder,
    require_positive,
    require_seed,
    writing_into,
)
from svfb.studies import STUDIES, study_named
from svfb.studies.base import study_json

DESCRIPTION = (
    "Run one study and write NAME.json, its PNG figures and report.md. Studies: "
    + "; ".join(f"{name}: {study.summary}" for name, study in STUDIES.items())
)


@dataclass
class StudyFlags:
    """Run one study by name."""

    name: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="{" + ",".join(STUDIES) + "}")]]
    """The study, one of svfb.studies.STUDIES (listed above)."""
    runs: int = 100
    """Runs per experiment (the robot protocol spreads them over its four orders)."""
    trials: int = 200
    """Trials per run (the robot protocol's runs are its fixed presentations)."""
    seed: int = 0
    """The seed every run's randomness comes from."""
    out: Path | None = None
    """Folder for the JSON, PNG figures and report.md (default: studies/NAME)."""
    figures: bool = True
    """Draw the PNG figures."""


def main(argv: list[str]) -> int:
    flags = parse(StudyFlags, argv, prog="svfb study", description=DESCRIPTION)
    study_type = study_named(flags.name)
    require_positive(runs=flags.runs, trials=flags.trials)
    require_seed(flags.seed)
    out = require_output_folder(flags.out or Path("studies") / flags.name)

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from svfb.report.output import write_json, write_text
    from svfb.report.studies import render_study

    study = study_type.from_budget(flags.runs, flags.trials, flags.seed)
    started = time.perf_counter()
    with Progress(
        TextColumn(f"study {flags.name}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        transient=False,
    ) as bar:
        job = bar.add_task(flags.name, total=study.total_runs())
        result = study.run(progress=lambda n: bar.advance(job, n))
    data = {**study_json(study_type, result), "seconds": round(time.perf_counter() - started, 2)}
    with writing_into(out):
        write_json(out / f"{flags.name}.json", data)
        write_text(out / "report.md", render_study(study_type, result, out, figures=flags.figures))
    print(f"study {flags.name}: {data['seconds']} s; wrote {out / 'report.md'}")
    return 0
