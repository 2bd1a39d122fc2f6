"""The engine against a plain one-core C loop over the same tables and runs, per core.

For SVFB taught by the paper's perfect teacher on the large condition (default 10,000
runs x 200 trials) it times, compilation excluded, the summary-only path
(``simulate(record=False)`` and ``summary_metrics``, every per-run metric) and the full
record (``simulate()``), each on one worker and on every core; ``run_metrics`` on the
record; Advise and COACH on the summary path beside SVFB's; and the C loop of
``benchmarks/c_loop/svfb_loop.c`` without a record, with an in-loop summary and with the
full record. It checks first that the C loop's runs are the engine's: the same steps to
convergence and teaching signals per run, the same record.

It prints the per-core ratios first: one worker against the one-core C loop, the same
work on one core each, from wall-clock time and from the CPU time of the calling thread
(which runs a one-worker path and the C loop), which the machine's other load moves far
less. Then the scaling from one worker to ``--workers`` (default every core), which the
other load bounds: the cores the workers got (CPU seconds per wall second) are printed
beside it. Then every path's ns per step. The load average is printed with each part.
Each figure is the median of the repeats; the repeats go round every path in turn, so a
busy spell falls on all of them. The engine's figures include each chunk's setup of its
runs (their streams and signal meanings); the C loop's leave out ``deal_runs``, which
prepares its runs.

The C loop is compiled with the system compiler (``cc -O2``) into a temporary folder;
without a compiler only our own figures are printed.

    python benchmarks/bench_vs_c.py [--runs 10000] [--trials 200] [--repeats 5] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

sys.path.insert(0, str(Path(__file__).parent / "c_loop"))

from c_loop import CLoop, build, compiler

from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import run_metrics, summary_metrics
from svfb.record import STEP_FIELDS
from svfb.tasks.sorting import make_sorting_task


class Times(NamedTuple):
    """One path's samples: wall seconds, and CPU seconds of the calling thread (the one
    that runs a one-worker path and the C loop) or, for a path on several workers, of
    the whole process."""

    wall: list[float]
    cpu: list[float]


def timed(
    repeats: int, actions: dict[str, Callable[[], object]], threaded: set[str]
) -> dict[str, Times]:
    """The wall and CPU times of each action; the repeats go round all of them in turn,
    so that a busy spell on a shared machine falls on every path rather than on one.

    A one-worker path runs on the calling thread, so its thread's CPU time is the work
    of one core whatever else the machine runs; the actions in ``threaded`` run on
    several threads, whose CPU time only the process's clock sums.
    """
    times = {label: Times([], []) for label in actions}
    for _ in range(repeats):
        for label, action in actions.items():
            clock = time.process_time if label in threaded else time.thread_time
            cpu, started = clock(), time.perf_counter()
            action()
            times[label].wall.append(time.perf_counter() - started)
            times[label].cpu.append(clock() - cpu)
    return times


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=int, default=10_000, help="runs per measurement")
    parser.add_argument("--trials", type=int, default=200, help="trials per run")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; the median is kept")
    parser.add_argument("--seed", type=int, default=0, help="seed of the runs")
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="workers of the scaling"
    )
    args = parser.parse_args()

    task = make_sorting_task(condition="large")
    experiment = Experiment(task, make_learner("svfb"), n_trials=args.trials)
    runs, seed, repeats, workers = args.runs, args.seed, args.repeats, args.workers
    simulate(experiment, 2, seed=0)  # compile (or load from the cache) outside the timing
    record = simulate(experiment, runs, seed=seed)
    metrics = run_metrics(record, task.undesired)
    steps = record.n_steps
    print(
        f"SVFB, perfect teacher, {task.name}: {runs:,} runs x {args.trials} trials,"
        f" {steps:,} agent-steps; median of {repeats}; {os.cpu_count()} cores"
    )
    print(f"before: {load()}\n")
    advise = Experiment(task, make_learner("advise"), n_trials=args.trials)
    coach = Experiment(task, make_learner("coach"), n_trials=args.trials)
    steps_of = {}
    for label, peer in (("advise", advise), ("coach", coach)):
        steps_of[label] = int(simulate(peer, runs, seed=seed, record=False).steps.sum())

    def summary_only(ex: Experiment, workers: int) -> object:
        return summary_metrics(simulate(ex, runs, seed=seed, workers=workers, record=False))

    many = f"{workers} workers"
    ours: dict[str, Callable[[], object]] = {
        "summary only, 1 worker": lambda: summary_only(experiment, 1),
        "full record, 1 worker": lambda: simulate(experiment, runs, seed=seed, workers=1),
        "advise, summary only, 1 worker": lambda: summary_only(advise, 1),
        "coach, summary only, 1 worker": lambda: summary_only(coach, 1),
        "run_metrics on the record, 1 core": lambda: run_metrics(record, task.undesired),
        f"summary only, {many}": lambda: summary_only(experiment, workers),
        f"full record, {many}": lambda: simulate(experiment, runs, seed, workers=workers),
    }
    c_paths: dict[str, Callable[[], object]] = {}
    folder = tempfile.TemporaryDirectory()
    if compiler() is not None:
        loop = build(Path(folder.name))
        prepared = CLoop.prepare(experiment, runs, seed)
        check_same_runs(loop, prepared, record, metrics)
        c_paths = {
            "C loop, no record": lambda: loop.bare(prepared),
            "C loop, in-loop summary": lambda: loop.summary(prepared),
            "C loop, full record": lambda: loop.record(prepared, steps),
        }
    threaded = {f"summary only, {many}", f"full record, {many}"} if workers > 1 else set()
    measured = timed(repeats, {**ours, **c_paths}, threaded)
    folder.cleanup()

    report(measured, steps_of, steps, many, with_c=bool(c_paths))


def report(
    measured: dict[str, Times],
    steps_of: dict[str, int],
    steps: int,
    many: str,
    with_c: bool,
) -> None:
    """Print the per-core ratios first, then the scaling to several workers, then every
    path's ns per step."""

    def steps_for(label: str) -> int:
        """The agent-steps a path simulates: the peers' own, SVFB's for every other."""
        return steps_of.get(label.split(",")[0], steps)

    def ns(label: str, cpu: bool = False) -> float:
        """Median ns per agent-step of a path, wall-clock or CPU."""
        samples = measured[label].cpu if cpu else measured[label].wall
        return statistics.median(samples) * 1e9 / steps_for(label)

    def ratio_row(label: str, ours: str, theirs: str) -> None:
        wall, cpu = ns(ours) / ns(theirs), ns(ours, cpu=True) / ns(theirs, cpu=True)
        print(f"  {label:<58}{wall:>7.2f}x{cpu:>7.2f}x")

    print("per core: one worker against the C loop on one core (above 1: ours is slower)")
    print(f"  {'':<58}{'wall':>8}{'CPU':>8}")
    if with_c:
        for path, c_path in (("summary only", "in-loop summary"), ("full record", "full record")):
            ratio_row(
                f"{path}, 1 worker / C loop, {c_path}", f"{path}, 1 worker", f"C loop, {c_path}"
            )
    else:
        print("  no C compiler (cc) on this machine: the C loop is skipped")
    for label in ("advise", "coach"):
        ratio_row(
            f"{label} / SVFB per step, summary only, 1 worker",
            f"{label}, summary only, 1 worker",
            "summary only, 1 worker",
        )
    print(f"  ({load()})")

    print(f"\nscaling: {many} against 1 worker, wall-clock (the other load takes cores)")
    for path in ("summary only", "full record"):
        scaling = ns(f"{path}, 1 worker") / ns(f"{path}, {many}")
        times = measured[f"{path}, {many}"]
        # The process's CPU seconds per wall second: how many cores the workers got.
        busy = statistics.median(c / w for c, w in zip(times.cpu, times.wall, strict=True))
        label = f"{path}: {many} / 1 worker"
        print(f"  {label:<58}{scaling:>7.2f}x faster, {busy:.2f} cores busy")
    print(f"  ({load()})")

    print(f"\n{'ns per agent-step':<48}{'wall':>8} {'(best)':>7}{'CPU':>8}{'M steps/s':>11}")
    labels = ["summary only, 1 worker", "full record, 1 worker"]
    if with_c:
        labels += [
            f"C loop, {c_path}" for c_path in ("no record", "in-loop summary", "full record")
        ]
    labels += ["run_metrics on the record, 1 core"]
    labels += [f"{label}, summary only, 1 worker" for label in ("advise", "coach")]
    labels += [f"summary only, {many}", f"full record, {many}"]
    for label in labels:
        best = min(measured[label].wall) * 1e9 / steps_for(label)
        print(
            f"{label:<48}{ns(label):>8.1f} ({best:5.1f}){ns(label, cpu=True):>8.1f}"
            f"{1e3 / ns(label):>11.1f}"
        )
    print("(CPU: of the calling thread on one worker and the C loop; of every thread on many)")
    print(f"\nafter: {load()}")


def check_same_runs(loop: CLoop, prepared, record, metrics) -> None:
    """The C loop's runs are the engine's, or the comparison means nothing."""
    _, stc, signals = loop.summary(prepared)
    same_convergence = np.array_equal(stc, metrics.steps_to_convergence, equal_nan=True)
    same_signals = np.array_equal(signals, metrics.teaching_signals, equal_nan=True)
    c_record = loop.record(prepared, record.n_steps)
    same_record = np.array_equal(c_record.run_offsets, record.run_offsets) and all(
        np.array_equal(getattr(c_record, f), getattr(record, f)) for f in STEP_FIELDS
    )
    print(
        "C loop vs engine, same seed: steps to convergence per run"
        f" {'equal' if same_convergence else 'DIFFER'}, teaching signals"
        f" {'equal' if same_signals else 'DIFFER'}, step record"
        f" {'equal' if same_record else 'DIFFERS'}\n"
    )
    if not (same_convergence and same_signals and same_record):
        raise SystemExit("the C loop does not reproduce the engine's runs")


if __name__ == "__main__":
    main()
