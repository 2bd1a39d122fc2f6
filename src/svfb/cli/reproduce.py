"""``svfb reproduce``: the paper's simulation and robot-protocol studies, figures and tables."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from svfb.cli import CommandError
from svfb.cli.args import parse

DESCRIPTION = (
    "Reproduce the paper's results: the simulation of its Section IV (Fig. 5 and the"
    " teaching-signal count) and the robot protocol of its Section V (Table I and Fig. 6)."
    " Writes fig5.png, fig6.png, simulation.json, robot.json and report.md, and prints the"
    " tables beside the paper's numbers."
)


@dataclass
class ReproduceFlags:
    """Flags of ``svfb reproduce``."""

    out: Path = Path("results")
    """Folder the figures, JSON files and report.md are written to (created if missing)."""
    runs: int = 100
    """Runs per model in the simulation; the robot protocol runs each of its 4 orders ceil(runs/4) times."""
    seed: int = 0
    """Seed every run's randomness comes from; the same seed gives the same results."""
    trials: int = 200
    """Trials per run in the simulation."""


def check_writable(out: Path) -> None:
    """Fail early, in one line, if ``out`` cannot be created or written."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CommandError(f"cannot create output folder {str(out)!r}: {error.strerror}") from None
    if not out.is_dir() or not os.access(out, os.W_OK):
        raise CommandError(f"output folder {str(out)!r} is not writable")


def main(argv: list[str]) -> int:
    flags = parse(ReproduceFlags, argv, prog="svfb reproduce", description=DESCRIPTION)
    if flags.runs < 1:
        raise CommandError(f"--runs must be a positive integer, got {flags.runs}")
    if flags.trials < 1:
        raise CommandError(f"--trials must be a positive integer, got {flags.trials}")
    if flags.seed < 0:
        raise CommandError(f"--seed must be a non-negative integer, got {flags.seed}")
    check_writable(flags.out)

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table as RichTable

    from svfb.report.paper_report import write_reproduction
    from svfb.report.paper_tables import direction_checks, ordering_checks, robot_table, simulation_tables
    from svfb.studies.paper import (
        CONDITIONS,
        N_ORDERS,
        ROBOT_MODELS,
        SIMULATION_MODELS,
        RobotStudy,
        SimulationStudy,
        robot_replicates,
        run_robot_protocol,
        run_simulation,
    )

    console = Console(stderr=False)
    started = time.perf_counter()
    simulation = SimulationStudy(runs=flags.runs, trials=flags.trials, seed=flags.seed)
    robot = RobotStudy(replicates=robot_replicates(flags.runs), seed=flags.seed)
    total = flags.runs * len(SIMULATION_MODELS) + N_ORDERS * robot.replicates * len(ROBOT_MODELS) * len(CONDITIONS)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True) as progress:
        bar = progress.add_task("simulating runs (first use compiles the engine)", total=total)

        def advance(n: int) -> None:
            progress.advance(bar, n)

        sim_result = run_simulation(simulation, progress=advance)
        robot_result = run_robot_protocol(robot, progress=advance)
    seconds = time.perf_counter() - started
    paths = write_reproduction(sim_result, robot_result, flags.out, seconds)

    for table in [*simulation_tables(sim_result), robot_table(robot_result)]:
        rich_table = RichTable(title=table.title, title_justify="left")
        for column in table.header:
            rich_table.add_column(column)
        for row in table.rows:
            rich_table.add_row(*row)
        console.print(rich_table)
    for claim, held, numbers in ordering_checks(sim_result):
        console.print(f"{'[green]held[/]' if held else '[red]did NOT hold[/]'}: {claim} ({numbers})")
    mismatched = [c for c in direction_checks(robot_result) if not c[2]]
    console.print(
        f"Table I rows with the paper's SVFB-vs-FB direction: "
        f"{len(direction_checks(robot_result)) - len(mismatched)} of {len(direction_checks(robot_result))}"
    )
    console.print(f"Done in {seconds:.1f} s. Wrote " + ", ".join(str(p) for p in paths))
    return 0
