"""Q-learning in the paper's simulation: what else the paper may have done, measured.

The paper has every Q-learning run converge, in at most 2359 steps; with its stated
settings and the task specification's convergence (every action of every later trial the
intended one) ours does not. This script measures the candidates named in
``docs/reproduction-notes.md``: more trials, slower or faster exploration decay, other
discounts, and the other readings of convergence, each over 100 runs of seed 0 (the
paper's large condition without TakePicture, guidance irrelevant: Q-learning takes none).

    python benchmarks/qlearning_convergence.py [--runs 100] [--seed 0]

For every setting it prints the runs converged under the default reading, their maximum
and median steps to convergence, and the runs that end on the intended greedy policy from
every start (``svfb.policy``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from svfb import Experiment, make_learner, make_sorting_task, readings, simulate
from svfb.engine import deal_runs
from svfb.policy import off_policy_states
from svfb.teacher import GuidanceProtocol, TeacherConfig

PAPER_MAX = 2359
SETTINGS: list[tuple[str, dict[str, float], int]] = [
    ("the paper's settings, 200 trials", {}, 200),
    ("400 trials", {}, 400),
    ("800 trials", {}, 800),
    ("2000 trials", {}, 2000),
    ("epsilon lowered 0.0001 a step (0 after 1000 steps)", {"epsilon_decay": 0.0001}, 200),
    ("epsilon lowered 0.00001 a step (0 after 10000 steps)", {"epsilon_decay": 0.00001}, 200),
    ("epsilon 0.3, lowered 0.001 a step", {"epsilon": 0.3}, 200),
    ("epsilon 0.1, never lowered", {"epsilon_decay": 0.0}, 200),
    ("gamma 0.9", {"gamma": 0.9}, 200),
    ("gamma 0.99", {"gamma": 0.99}, 200),
    ("every value starting at 0", {"initial_value": 0.0}, 200),
]


def measure(runs: int, seed: int, settings: dict[str, float], trials: int) -> dict[str, object]:
    task = make_sorting_task(condition="large", take_picture=False)
    teacher = TeacherConfig(guidance=GuidanceProtocol.NEW_STATES)
    experiment = Experiment(task, make_learner("q-learning", **settings), teacher, n_trials=trials)
    record = simulate(experiment, runs, seed=seed)
    by_reading = {
        name: readings.steps_to_convergence(record, name, task)
        for name in readings.CONVERGENCE_READINGS
    }
    steps = by_reading[readings.DEFAULT_CONVERGENCE_READING]
    converged = ~np.isnan(steps)
    starts = deal_runs(task, teacher, runs, trials, seed).starts
    off = off_policy_states(record, experiment, starts)
    return {
        "converged": int(converged.sum()),
        "max": float(steps[converged].max()) if converged.any() else float("nan"),
        "median": float(np.median(np.where(converged, steps, np.inf))),
        "on_policy": int((off == 0).sum()),
        "by_reading": {
            name: (int((~np.isnan(v)).sum()), float(np.nanmax(v)) if (~np.isnan(v)).any() else None)
            for name, v in by_reading.items()
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100, help="runs per setting")
    parser.add_argument("--seed", type=int, default=0, help="the seed of every setting")
    args = parser.parse_args()
    print(
        f"Q-learning, {args.runs} runs, seed {args.seed}; the paper: all converged, max {PAPER_MAX}"
    )
    print(
        f"reading `{readings.DEFAULT_CONVERGENCE_READING}`\n"
        "| setting | converged | max steps | median steps | on the intended policy |\n"
        "|---|---|---|---|---|"
    )
    readings_rows = []
    for label, settings, trials in SETTINGS:
        started = time.perf_counter()
        m = measure(args.runs, args.seed, settings, trials)
        print(
            f"| {label} | {m['converged']}/{args.runs} | {m['max']:.0f} | {m['median']:.0f}"
            f" | {m['on_policy']}/{args.runs} |  ({time.perf_counter() - started:.1f} s)",
            flush=True,
        )
        if not settings and trials == 200:
            readings_rows = m["by_reading"].items()  # type: ignore[attr-defined]
    print("\nThe paper's settings, 200 trials, under every reading (converged, max steps):")
    for name, (n, top) in readings_rows:
        print(f"- {name}: {n}/{args.runs}, max {top:.0f}" if top is not None else f"- {name}: 0")


if __name__ == "__main__":
    main()
