"""``svfb reproduce``: the paper's simulation and robot-protocol studies, figures and tables."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from svfb.cli.args import (
    parse,
    require_output_folder,
    require_positive,
    require_seed,
    writing_into,
)
from svfb.readings import DEFAULT_CONVERGENCE_READING, ConvergenceReading
from svfb.studies.paper import SIMULATION_MODELS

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
    models: tuple[str, ...] = SIMULATION_MODELS
    """Learners of the simulation study (Fig. 5): the paper's four, or any others of svfb.learners.LEARNERS (e.g. coach). The robot protocol always compares svfb and fb."""
    convergence: ConvergenceReading = DEFAULT_CONVERGENCE_READING
    """When a simulation run has converged (Fig. 5 and its tables): after its last trial not done right, where a trial is done right under
    every-action-intended (default): when every action was the teacher's intended one;
    correct-placement: when it ended with a correct placement, however long it took;
    shortest-placement: when it placed correctly within the teacher's shortest path's length;
    first-intended-trial: converged at the run's first trial of intended actions only (the steps before it count);
    settled-path: when it placed correctly in as many steps as the run's last trial from the same first state.
    The default is the task specification's, decided from the paper's words before any comparison (docs/decisions.md); the others are for comparison. Every reading is reported either way, for the robot protocol's minutes to convergence too; runs that never converge stay null under each."""


def main(argv: list[str]) -> int:
    flags = parse(ReproduceFlags, argv, prog="svfb reproduce", description=DESCRIPTION)
    require_positive(runs=flags.runs, trials=flags.trials)
    require_seed(flags.seed)
    from svfb.studies.paper import RobotProtocolStudy, SimulationConfig, SimulationStudy

    simulation = SimulationStudy(
        SimulationConfig(
            runs=flags.runs,
            trials=flags.trials,
            seed=flags.seed,
            models=tuple(dict.fromkeys(flags.models)),
            convergence=flags.convergence,
        )
    )
    robot = RobotProtocolStudy.from_budget(flags.runs, flags.trials, flags.seed)
    require_output_folder(flags.out)

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table as RichTable

    from svfb.report.paper_report import robot_tables, write_reproduction
    from svfb.report.paper_tables import (
        convergence_readings_table,
        direction_checks,
        ordering_checks,
        reversals,
        simulation_tables,
    )
    from svfb.teacher_time import paper_time_fit_statement

    console = Console(stderr=False)
    started = time.perf_counter()
    total = simulation.total_runs() + robot.total_runs()
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=True) as progress:
        bar = progress.add_task("simulating runs (first use compiles the engine)", total=total)

        def advance(n: int) -> None:
            progress.advance(bar, n)

        sim_result = simulation.run(progress=advance)
        robot_result = robot.run(progress=advance)
    seconds = time.perf_counter() - started
    with writing_into(flags.out):
        paths = write_reproduction(sim_result, robot_result, flags.out, seconds)

    tables = [
        *simulation_tables(sim_result),
        convergence_readings_table(sim_result),
        *robot_tables(robot_result, compact=True),
    ]
    for table in tables:
        rich_table = RichTable(title=table.title, title_justify="left")
        for column in table.header:
            # Fold a long cell rather than cut it short: every number stays whole.
            rich_table.add_column(column, overflow="fold")
        for row in table.rows:
            rich_table.add_row(*row)
        console.print(rich_table)
    console.print(
        f"Runs converged (reading `{flags.convergence}`) and on the intended greedy policy"
        " from every start at the end:",
        highlight=False,
    )
    for model in sim_result.metrics:
        console.print(f"  simulation, {model}: {sim_result.outcome_counts(model).describe()}")
    for condition, models in robot_result.outcome_counts().items():
        for model, counts in models.items():
            console.print(f"  robot protocol, {condition} {model}: {counts.describe()}")
    console.print(paper_time_fit_statement(), highlight=False)
    for claim, held, numbers in ordering_checks(sim_result):
        console.print(
            f"{'[green]held[/]' if held else '[red]did NOT hold[/]'}: {claim} ({numbers})"
        )
    mismatched = [c for c in direction_checks(robot_result) if not c[2]]
    console.print(
        f"Table I rows with the paper's SVFB-vs-FB direction: "
        f"{len(direction_checks(robot_result)) - len(mismatched)} of {len(direction_checks(robot_result))}"
    )
    for line in reversals(robot_result):
        console.print(f"[red]against the paper[/] {line.removeprefix('- ')}", highlight=False)
    console.print(f"Done in {seconds:.1f} s. Wrote " + ", ".join(str(p) for p in paths))
    return 0
