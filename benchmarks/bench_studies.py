"""Time ``svfb study robustness`` at its defaults (every imperfection × 5 levels × every learner, 100 runs × 200 trials).

Run: ``.venv/bin/python benchmarks/bench_studies.py [--runs N]``. The first run after a
source edit includes numba's compile; the figure printed last is the warm one.
"""

from __future__ import annotations

import argparse
import os
import time

from svfb.studies import STUDIES, StudySettings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    settings = StudySettings(runs=args.runs, trials=args.trials)
    seconds = 0.0
    for i in range(args.repeats):
        started = time.perf_counter()
        study = STUDIES["robustness"](settings)
        result = study.run()
        seconds = time.perf_counter() - started
        total_runs = study.total_runs()
        print(
            f"robustness run {i + 1}: {seconds:.1f} s for {total_runs} simulated runs "
            f"({total_runs / seconds:.0f} runs/s) on {os.cpu_count()} cores"
        )
    print(
        f"robustness (warm): {seconds:.1f} s; budget 120 s; {'ok' if seconds < 120 else 'OVER BUDGET'}"
    )
    assert set(result.to_json()["learners"]) == set(STUDIES["robustness"].learners())


if __name__ == "__main__":
    main()
