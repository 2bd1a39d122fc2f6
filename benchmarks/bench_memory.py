"""Peak memory per agent-step of ``simulate``, of ``run_metrics`` on its record, and of
the summary path (``simulate(record=False)`` and ``summary_metrics``).

Each setting runs in a fresh process: it compiles and warms up on two runs, then resets
its peak resident set (``/proc/self/clear_refs``) and measures, for the summary path
first, then ``simulate`` and then ``run_metrics``, the peak of numpy allocations
(``tracemalloc``) and the growth of the peak resident set over the warm baseline, each
divided by the record's agent-steps. The step record itself holds 20 bytes per step;
the summary path holds about 100 bytes per run, whatever the steps.

    python benchmarks/bench_memory.py [--learners svfb q-learning] [--runs 10000 100000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

MEASURE = r"""
import json, sys, tracemalloc
from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import run_metrics, summary_metrics
from svfb.tasks.sorting import make_sorting_task

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024

name, runs, trials = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
task = make_sorting_task(condition="large")
experiment = Experiment(task, make_learner(name), n_trials=trials)
run_metrics(simulate(experiment, 2, seed=0), task.undesired)
summary_metrics(simulate(experiment, 2, seed=0, record=False))
baseline = status("VmRSS")
with open("/proc/self/clear_refs", "w") as reset:
    reset.write("5")  # the peak resident set starts again from here
tracemalloc.start()
summary = summary_metrics(simulate(experiment, runs, seed=1, record=False))
summary_traced = tracemalloc.get_traced_memory()[1]
summary_rss = status("VmHWM") - baseline
del summary
tracemalloc.stop()
with open("/proc/self/clear_refs", "w") as reset:
    reset.write("5")
baseline = status("VmRSS")
tracemalloc.start()
record = simulate(experiment, runs, seed=1)
simulate_traced = tracemalloc.get_traced_memory()[1]
simulate_rss = status("VmHWM") - baseline
tracemalloc.reset_peak()
held = tracemalloc.get_traced_memory()[0]
metrics = run_metrics(record, task.undesired)
metrics_traced = tracemalloc.get_traced_memory()[1]
metrics_rss = status("VmHWM") - baseline
print(json.dumps(dict(steps=record.n_steps, summary_traced=summary_traced,
    summary_rss=summary_rss, simulate_traced=simulate_traced,
    simulate_rss=simulate_rss, held=held, metrics_traced=metrics_traced,
    metrics_rss=metrics_rss)))
"""


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--learners", nargs="+", default=["svfb", "q-learning"])
    parser.add_argument("--runs", nargs="+", type=int, default=[10_000, 100_000])
    parser.add_argument("--trials", type=int, default=200, help="trials per run")
    args = parser.parse_args()
    print("bytes per agent-step at peak (numpy allocations by tracemalloc / peak RSS growth)")
    header = f"{'learner':<12}{'runs':>9}{'agent-steps':>15}"
    print(f"{header}{'summary only':>20}{'simulate':>20}{'+ run_metrics':>20}{'record held':>14}")
    for name in args.learners:
        for runs in args.runs:
            done = subprocess.run(
                [sys.executable, "-c", MEASURE, name, str(runs), str(args.trials)],
                capture_output=True,
                text=True,
            )
            if done.returncode != 0:
                tail = done.stderr.strip().splitlines()[-1:] or [f"exit {done.returncode}"]
                print(f"{name:<12}{runs:>9}  failed: {tail[0]}")
                continue
            m = json.loads(done.stdout)
            steps = m["steps"]
            summary_cell = f"{m['summary_traced'] / steps:.1f} / {m['summary_rss'] / steps:.1f}"
            simulate_cell = f"{m['simulate_traced'] / steps:.1f} / {m['simulate_rss'] / steps:.1f}"
            metrics_cell = f"{m['metrics_traced'] / steps:.1f} / {m['metrics_rss'] / steps:.1f}"
            print(
                f"{name:<12}{runs:>9}{steps:>15,}{summary_cell:>20}{simulate_cell:>20}"
                f"{metrics_cell:>20}"
                f"{m['held'] / steps:>14.1f}"
            )


if __name__ == "__main__":
    main()
