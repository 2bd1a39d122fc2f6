"""The engine against a plain one-core C loop over the same tables and runs.

For SVFB taught by the paper's perfect teacher on the large condition (default 10,000
runs x 200 trials) it prints, best of several repeats and compilation excluded, ns per
agent-step and millions of agent-steps per second of: ``deal_runs`` (the runs' setup,
which ``simulate`` now does inside each chunk of parallel work); the summary-only path
(``simulate(record=False)`` and ``summary_metrics``, every per-run metric) and the full
record (``simulate()``), each on one worker and on every core, with the two-worker
scaling; ``run_metrics`` on the record; Advise and COACH on the summary path beside
SVFB's; and the C loop of ``benchmarks/c_loop/svfb_loop.c`` without a record, with an
in-loop summary and with the full record. Then the ratios of ours to the C loop's
matching path. It checks first that the C loop's runs are the engine's: the same steps
to convergence and teaching signals per run, the same record.

The C loop is compiled with the system compiler (``cc -O2``) into a temporary folder;
without a compiler only our own figures are printed.

    python benchmarks/bench_vs_c.py [--runs 10000] [--trials 200] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent / "c_loop"))

from c_loop import CLoop, build, compiler  # noqa: E402

from svfb.engine import Experiment, deal_runs, simulate  # noqa: E402
from svfb.learners import make_learner  # noqa: E402
from svfb.metrics import run_metrics, summary_metrics  # noqa: E402
from svfb.record import STEP_FIELDS  # noqa: E402
from svfb.tasks.sorting import make_sorting_task  # noqa: E402


def best_of(repeats: int, actions: dict[str, Callable[[], object]]) -> dict[str, float]:
    """The best wall time of each action; the repeats go round all of them in turn, so
    that a busy spell on a shared machine falls on every path rather than on one."""
    best = dict.fromkeys(actions, float("inf"))
    for _ in range(repeats):
        for label, action in actions.items():
            started = time.perf_counter()
            action()
            best[label] = min(best[label], time.perf_counter() - started)
    return best


def row(label: str, seconds: float, steps: int) -> None:
    print(f"{label:<44}{seconds * 1e9 / steps:>10.1f}{steps / seconds / 1e6:>12.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=int, default=10_000, help="runs per measurement")
    parser.add_argument("--trials", type=int, default=200, help="trials per run")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; the best is kept")
    parser.add_argument("--seed", type=int, default=0, help="seed of the runs")
    args = parser.parse_args()

    task = make_sorting_task(condition="large")
    experiment = Experiment(task, make_learner("svfb"), n_trials=args.trials)
    runs, seed, repeats = args.runs, args.seed, args.repeats
    simulate(experiment, 2, seed=0)  # compile (or load from the cache) outside the timing
    record = simulate(experiment, runs, seed=seed)
    metrics = run_metrics(record, task.undesired)
    steps = record.n_steps
    cores = os.cpu_count() or 1
    print(
        f"SVFB, perfect teacher, {task.name}: {runs:,} runs x {args.trials} trials,"
        f" {steps:,} agent-steps; best of {repeats}; {cores} cores\n"
    )
    advise = Experiment(task, make_learner("advise"), n_trials=args.trials)
    coach = Experiment(task, make_learner("coach"), n_trials=args.trials)
    peer_steps = {}
    for label, peer in (("advise", advise), ("coach", coach)):
        peer_steps[label] = int(simulate(peer, runs, seed=seed, record=False).steps.sum())

    def summary_only(ex: Experiment, workers: int | None = None) -> object:
        return summary_metrics(simulate(ex, runs, seed=seed, workers=workers, record=False))

    all_workers = f"{cores} workers"
    ours: dict[str, Callable[[], object]] = {
        "deal_runs": lambda: deal_runs(task, experiment.teacher, runs, args.trials, seed),
        "summary only, 1 worker": lambda: summary_only(experiment, 1),
        f"summary only, {all_workers}": lambda: summary_only(experiment),
        "full record, 1 worker": lambda: simulate(experiment, runs, seed=seed, workers=1),
        f"full record, {all_workers}": lambda: simulate(experiment, runs, seed),
        "run_metrics on the record (1 core)": lambda: run_metrics(record, task.undesired),
        "advise, summary only, 1 worker": lambda: summary_only(advise, 1),
        "coach, summary only, 1 worker": lambda: summary_only(coach, 1),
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
    measured = best_of(repeats, {**ours, **c_paths})
    folder.cleanup()
    times = {label: measured[label] for label in ours}
    print(f"{'':<44}{'ns/step':>10}{'M steps/s':>12}")
    for label, seconds in times.items():
        row(label, seconds, peer_steps.get(label.split(",")[0], steps))
    print()
    svfb_ns = times["summary only, 1 worker"] / steps
    for label in ("advise", "coach"):
        peer_ns = times[f"{label}, summary only, 1 worker"] / peer_steps[label]
        print(f"{label} / SVFB per step, summary only, 1 worker{peer_ns / svfb_ns:>19.2f}x")
    for path in ("summary only", "full record"):
        scaling = times[f"{path}, 1 worker"] / times[f"{path}, {all_workers}"]
        print(f"{path}: {all_workers} / 1 worker{scaling:>31.2f}x faster")

    if not c_paths:
        print("\nno C compiler (cc) on this machine: the C loop is skipped")
        return
    c_times = {label: measured[label] for label in c_paths}
    print()
    for label, seconds in c_times.items():
        row(label + " (1 core)", seconds, steps)
    summary, full = c_times["C loop, in-loop summary"], c_times["C loop, full record"]
    print("\nours / C loop (above 1: ours is slower; the C loop runs on one core)")
    ratios = {
        "summary only, 1 worker / C summary": times["summary only, 1 worker"] / summary,
        f"summary only, {all_workers} / C summary": times[f"summary only, {all_workers}"] / summary,
        "full record, 1 worker / C full record": times["full record, 1 worker"] / full,
        f"full record, {all_workers} / C full record": times[f"full record, {all_workers}"] / full,
        "run_metrics / C full record": times["run_metrics on the record (1 core)"] / full,
    }
    for label, ratio in ratios.items():
        print(f"{label:<56}{ratio:>8.2f}x")
    print("(the C loop's times leave out deal_runs, which prepares its runs)")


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
