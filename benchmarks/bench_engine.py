"""Throughput of the simulation engine and the time of ``svfb reproduce``.

Prints agent-steps per second (best of several repeats, on every core) for every
learner on the large condition at 100 and 10,000 runs, per-run setup and step record
included, compilation excluded (each setting is warmed up first); the time of
``import svfb``, and the wall time of ``svfb reproduce`` on its defaults.

On a machine shared with other work the wall-clock rates swing with the load;
``--cpu`` prints instead the rate per CPU-second of one thread (2,000 runs), which
the load moves far less: compare two versions with it, run back to back.

    python benchmarks/bench_engine.py [--quick] [--cpu]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

from svfb.engine import Experiment, simulate
from svfb.learners import LEARNERS, make_learner
from svfb.tasks.sorting import make_sorting_task


def steps_per_second(name: str, runs: int, repeats: int) -> tuple[float, int]:
    task = make_sorting_task(condition="large")
    experiment = Experiment(task, make_learner(name), n_trials=200)
    simulate(experiment, 2, seed=0)  # compile (or load from the cache) outside the timing
    simulate(experiment, runs, seed=99)  # warm the allocator and the caches
    best = float("inf")
    steps = 0
    for repeat in range(repeats):
        started = time.perf_counter()
        record = simulate(experiment, runs, seed=repeat)
        best = min(best, time.perf_counter() - started)
        steps = record.n_steps
    return steps / best, steps


def steps_per_cpu_second(name: str, runs: int = 2000, repeats: int = 3) -> float:
    """Agent-steps per CPU-second of a single worker thread, best of ``repeats``."""
    task = make_sorting_task(condition="large")
    experiment = Experiment(task, make_learner(name), n_trials=200)
    simulate(experiment, 2, seed=0, workers=1)  # compile (or load from the cache) first
    best = float("inf")
    steps = 0
    for repeat in range(repeats):
        started = time.process_time()
        steps = simulate(experiment, runs, seed=repeat, workers=1).n_steps
        best = min(best, time.process_time() - started)
    return steps / best


def timed(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="skip the 10,000-run setting")
    parser.add_argument(
        "--cpu", action="store_true", help="agent-steps per CPU-second of one thread only"
    )
    args = parser.parse_args()
    if args.cpu:
        print(f"{'learner':<22}{'M agent-steps per CPU-s':>26}")
        for name in LEARNERS:
            print(f"{name:<22}{steps_per_cpu_second(name) / 1e6:>26.2f}")
        return
    sizes = (100,) if args.quick else (100, 10_000)
    print(f"{'learner':<22}{'runs':>8}{'agent-steps':>14}{'M agent-steps/s':>18}")
    for name in LEARNERS:
        for runs in sizes:
            rate, steps = steps_per_second(name, runs, repeats=5 if runs <= 100 else 3)
            print(f"{name:<22}{runs:>8}{steps:>14,}{rate / 1e6:>18.2f}")
    imports = min(timed([sys.executable, "-c", "import svfb"]) for _ in range(3))
    print(f"\nimport svfb (fresh process, best of 3): {imports:.2f} s")
    with tempfile.TemporaryDirectory() as out:
        seconds = timed([sys.executable, "-m", "svfb.cli", "reproduce", "--out", out])
    print(f"svfb reproduce on its defaults (compiled code cached): {seconds:.1f} s")


if __name__ == "__main__":
    main()
