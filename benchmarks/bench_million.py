"""A million runs in bounded memory: Q-learning x 200 trials, summary only.

Simulates ``--runs`` runs (default 1,000,000) of Q-learning, the learner with the
longest runs, on the large condition with ``simulate(record=False)`` and turns them into
every per-run metric (``summary_metrics``), with a progress bar. Prints the wall time,
agent-steps per second and the process's peak resident memory (``VmHWM``), with the
baseline after compiling on two runs; the target is a peak under 1 GB.

    python benchmarks/bench_million.py [--runs 1000000] [--learner q-learning]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import summary_metrics
from svfb.tasks.sorting import make_sorting_task


def resident(key: str) -> int:
    """A ``/proc/self/status`` memory figure, in bytes."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=int, default=1_000_000)
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--learner", default="q-learning")
    args = parser.parse_args()

    task = make_sorting_task(condition="large")
    experiment = Experiment(task, make_learner(args.learner), n_trials=args.trials)
    summary_metrics(simulate(experiment, 2, record=False))  # compile outside the timing
    baseline = resident("VmRSS")
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns, TimeElapsedColumn(), transient=False) as progress:
        bar = progress.add_task(f"{args.learner}, summary only", total=args.runs)
        started = time.perf_counter()
        summary = simulate(
            experiment,
            args.runs,
            seed=0,
            chunk_size=1024,
            progress=lambda n: progress.advance(bar, n),
            record=False,
        )
        metrics = summary_metrics(summary)
        seconds = time.perf_counter() - started
    steps = int(summary.steps.sum())
    peak = resident("VmHWM")
    # The median only: a bootstrap CI of a million values would draw 2,000 x 1,000,000
    # resample indices, far more memory than the runs themselves.
    stc = np.where(metrics.converged, metrics.steps_to_convergence, np.inf)
    print(
        f"{args.runs:,} runs x {args.trials} trials of {args.learner}: {steps:,} agent-steps"
        f" in {seconds:.1f} s, {steps / seconds / 1e6:.1f} M agent-steps/s"
    )
    print(
        f"peak resident memory {peak / 1e6:,.0f} MB (after compiling: {baseline / 1e6:,.0f} MB);"
        f" {(peak - baseline) / args.runs:.0f} bytes per run over it; target: under 1,000 MB"
    )
    print(
        f"converged {int(metrics.converged.sum()):,} of {metrics.n_runs:,};"
        f" median steps to convergence {np.median(stc):,.0f}"
    )


if __name__ == "__main__":
    main()
