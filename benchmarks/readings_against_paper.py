"""Measure the readings of svfb.readings against the paper's own figures (docs/reproduction-notes.md).

Run: ``.venv/bin/python benchmarks/readings_against_paper.py [--runs N] [--seed S]``.
Prints three Markdown tables: Table I under every reading (robot protocol), the §V
relative reductions and values per state, and the convergence readings' maxima at the
paper's simulation setting (100 runs x 200 trials).
"""

from __future__ import annotations

import argparse

import numpy as np

from svfb import readings
from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import run_metrics
from svfb.studies.paper import (
    PAPER_MAX_STEPS,
    PAPER_TABLE_ONE,
    PRESENTATIONS,
    presentation_orders,
    robot_replicates,
)
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import GuidanceProtocol, TeacherConfig
from svfb.teacher_time import PAPER_TIME_MODEL

CELLS = [(c, m) for c in ("small", "large") for m in ("svfb", "fb")]
# Our row -> the paper's Table I row it is read against.
ROWS = {
    "training_time_minutes": "training_time_minutes",
    "steps": "steps",
    "negative_feedback": "negative_feedback",
    "guidance": "guidance",
    "signals": "signals",
    "states (acted-in)": "states",
    "states (perceived)": "states",
    "undesired_states": "undesired_states",
    "steps_in_undesired_states": "steps_in_undesired_states",
    "q_values (moved)": "q_values",
    "q_values (written)": "q_values",
}


def paper_value(condition: str, model: str, row: str) -> float:
    cell = PAPER_TABLE_ONE[condition][model]
    if row == "signals":
        return cell["feedback"] + cell["guidance"]
    return cell[row]


# Section V: "the feedback-only model converged after at most 36 minutes, while the model
# with guidance converged within 17 minutes. In the large state space however, the
# feedback-only model did not completely converge after an hour of training, while the
# model with guidance converged after at most 24 minutes."
PAPER_CONVERGED_MINUTES = {
    ("small", "svfb"): "17",
    ("small", "fb"): "36",
    ("large", "svfb"): "24",
    ("large", "fb"): "not all after 60",
}


def minutes_to_convergence(record, task, reading: str) -> np.ndarray:
    """``float [R]``: modelled minutes to the end of each run's convergence step (NaN: never)."""
    steps = readings.steps_to_convergence(record, reading, task)
    clock = PAPER_TIME_MODEL.step_clock(record)
    minutes = np.full(len(steps), np.nan)
    for run, count in enumerate(steps):
        if not np.isnan(count):
            last = record.run_offsets[run] + int(count) - 1
            minutes[run] = clock[last] / 60 if count > 0 else 0.0
    return minutes


CONVERGED: dict[tuple[str, str], dict[str, np.ndarray]] = {}


def robot_rows(runs: int, seed: int) -> dict[tuple[str, str], dict[str, float]]:
    orders = presentation_orders(seed)
    replicates = robot_replicates(runs)
    teacher = TeacherConfig(guidance=GuidanceProtocol.NEW_OR_WRONG)
    rows = {}
    for condition, model in CELLS:
        task = make_sorting_task(condition=condition, take_picture=True)
        starts = np.array(
            [
                [task.start_world(o) for o in order * PRESENTATIONS[condition]]
                for order in orders
                for _ in range(replicates)
            ],
            np.int32,
        )
        experiment = Experiment(task, make_learner(model), teacher, n_trials=starts.shape[1])
        record = simulate(experiment, len(starts), seed=seed, starts=starts)
        metrics = run_metrics(record, task.undesired)
        CONVERGED[(condition, model)] = {
            reading: minutes_to_convergence(record, task, reading)
            for reading in readings.CONVERGENCE_READINGS
        }
        rows[(condition, model)] = {
            "training_time_minutes": PAPER_TIME_MODEL.training_minutes(record).mean(),
            "steps": metrics.total_steps.mean(),
            "negative_feedback": metrics.total_negative_feedback.mean(),
            "guidance": metrics.total_guidance.mean(),
            "signals": (metrics.total_feedback + metrics.total_guidance).mean(),
            "states (acted-in)": readings.states_acted_in(record).mean(),
            "states (perceived)": readings.states_perceived(record, task).mean(),
            "undesired_states": metrics.undesired_states.mean(),
            "steps_in_undesired_states": metrics.steps_in_undesired_states.mean(),
            "q_values (moved)": readings.q_values_moved(record).mean(),
            "q_values (written)": readings.q_values_written(record, model, task.n_actions).mean(),
        }
    return rows


def print_robot(rows: dict[tuple[str, str], dict[str, float]]) -> None:
    print("| row | " + " | ".join(f"{c} {m.upper()} (paper)" for c, m in CELLS) + " |")
    print("|---" * (len(CELLS) + 1) + "|")
    for row, paper_row in ROWS.items():
        cells = [f"{rows[cell][row]:.1f} ({paper_value(*cell, paper_row):g})" for cell in CELLS]
        print(f"| {row} | " + " | ".join(cells) + " |")
    print("\n| SVFB's reduction against FB | small: ours (paper) | large: ours (paper) |")
    print("|---|---|---|")
    for row, paper_row in ROWS.items():
        if row == "guidance":
            continue  # FB has none
        cells = []
        for condition in ("small", "large"):
            ours = 1 - rows[(condition, "svfb")][row] / rows[(condition, "fb")][row]
            paper = 1 - paper_value(condition, "svfb", paper_row) / paper_value(
                condition, "fb", paper_row
            )
            cells.append(f"{100 * ours:.0f}% ({100 * paper:.1f}%)")
        print(f"| {row} | " + " | ".join(cells) + " |")
    print("\n| values per state | " + " | ".join(f"{c} {m.upper()}" for c, m in CELLS) + " |")
    print("|---" * (len(CELLS) + 1) + "|")
    for q in ("q_values (moved)", "q_values (written)"):
        for s in ("states (acted-in)", "states (perceived)"):
            ratios = [f"{rows[cell][q] / rows[cell][s]:.2f}" for cell in CELLS]
            print(f"| {q} / {s} | " + " | ".join(ratios) + " |")
    paper = [f"{paper_value(*c, 'q_values') / paper_value(*c, 'states'):.2f}" for c in CELLS]
    print("| paper | " + " | ".join(paper) + " |")
    print(
        "\n| robot protocol: modelled minutes to convergence, max (converged runs) | "
        + " | ".join(f"{c} {m.upper()} (paper {PAPER_CONVERGED_MINUTES[(c, m)]})" for c, m in CELLS)
        + " |"
    )
    print("|---" * (len(CELLS) + 1) + "|")
    for reading in readings.CONVERGENCE_READINGS:
        cells = []
        for cell in CELLS:
            minutes = CONVERGED[cell][reading]
            converged = ~np.isnan(minutes)
            top = np.nanmax(minutes) if converged.any() else np.nan
            cells.append(f"{top:.1f} ({converged.sum()}/{len(minutes)})")
        print(f"| {reading} | " + " | ".join(cells) + " |")


def print_convergence(runs: int, trials: int, seed: int) -> None:
    task = make_sorting_task(condition="large")
    values = {}
    for model in PAPER_MAX_STEPS:
        experiment = Experiment(task, make_learner(model), TeacherConfig(), n_trials=trials)
        record = simulate(experiment, runs, seed=seed)
        for reading in readings.CONVERGENCE_READINGS:
            values[(model, reading)] = readings.steps_to_convergence(record, reading, task)
    print(
        "\n| reading | "
        + " | ".join(f"{m} (paper {v})" for m, v in PAPER_MAX_STEPS.items())
        + " | mean abs log ratio of the maxima |"
    )
    print("|---" * (len(PAPER_MAX_STEPS) + 2) + "|")
    for reading in readings.CONVERGENCE_READINGS:
        cells, errors = [], []
        for model, paper in PAPER_MAX_STEPS.items():
            v = values[(model, reading)]
            converged = ~np.isnan(v)
            top = np.nanmax(v) if converged.any() else np.nan
            cells.append(f"max {top:.0f}, {converged.sum()}/{len(v)} converged")
            errors.append(abs(np.log(top / paper)))
        print(f"| {reading} | " + " | ".join(cells) + f" | {np.mean(errors):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print_robot(robot_rows(args.runs, args.seed))
    print_convergence(args.runs, args.trials, args.seed)


if __name__ == "__main__":
    main()
