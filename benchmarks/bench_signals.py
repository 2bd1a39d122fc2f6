"""Time reading one stroke with 500 already seen (each grounding of the raw-signals study), and ``svfb study raw-signals`` at its defaults.

Run: ``.venv/bin/python benchmarks/bench_signals.py [--runs N] [--skip-study]``. Each
figure is printed beside a baseline measured in the same run: one Python-stepped SVFB
step for a stroke read, the engine's symbolic SVFB (100 x 200) for the study.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from svfb.engine import Experiment, deal_runs, simulate
from svfb.learners import make_learner
from svfb.session import InteractiveRun
from svfb.signals import (
    DrawingNoise,
    DrawingTeacher,
    FeedbackGrounding,
    OnlineClustering,
    StrokeKind,
)
from svfb.studies.raw_signals import RawSignalsConfig, run_with_progress, study_task
from svfb.teacher import TeacherConfig
from svfb.world import Outcome

SEEN = 500
READS = 200


def time_reads(grounding: OnlineClustering, teacher: DrawingTeacher, n_actions: int) -> float:
    """Milliseconds per stroke read (and, for feedback grounding, its feedback) after SEEN strokes."""
    rng = np.random.default_rng(1)
    for _ in range(SEEN):
        action = int(rng.integers(n_actions))
        reading = grounding.read(teacher.draw_for(action)[0])
        grounding.feedback(reading.signal_index, action, 1.0)
    strokes = [teacher.draw_for(int(rng.integers(n_actions))) for _ in range(READS)]
    started = time.perf_counter()
    for stroke, _ in strokes:
        reading = grounding.read(stroke)
        grounding.feedback(reading.signal_index, 0, -1.0)
    return (time.perf_counter() - started) / READS * 1000


def time_step() -> float:
    """Milliseconds per Python-stepped SVFB step (act and feedback) on the study's task."""
    task = study_task()
    setup = deal_runs(task, TeacherConfig(), 1, 200, 0)
    run = InteractiveRun(task, make_learner("svfb"), 64)
    steps = 0
    started = time.perf_counter()
    for trial in range(200):
        run.start_trial(int(setup.starts[0, trial]))
        while True:
            result = run.act(None)
            run.give_feedback(1.0)
            steps += 1
            if result.outcome != Outcome.CONTINUES:
                break
    return (time.perf_counter() - started) / steps * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--skip-study", action="store_true")
    args = parser.parse_args()
    n_actions = study_task().n_actions
    time_step()  # compile and warm
    step_ms = time_step()
    for label, grounding in (
        ("clustering", OnlineClustering(StrokeKind(), max_gestures=10_000)),
        ("feedback", FeedbackGrounding(StrokeKind(), n_actions, max_gestures=10_000)),
        (
            "feedback-denoised",
            FeedbackGrounding(StrokeKind.denoised(), n_actions, max_gestures=10_000),
        ),
    ):
        teacher = DrawingTeacher(n_actions, np.random.default_rng(0), DrawingNoise())
        ms = time_reads(grounding, teacher, n_actions)
        print(
            f"read one stroke, {label} grounding, {SEEN} seen: {ms:.3f} ms "
            f"(baseline: one SVFB step {step_ms:.3f} ms); budget 2 ms; "
            f"{'ok' if ms < 2 else 'OVER BUDGET'}"
        )
    if args.skip_study:
        return
    task = study_task()
    started = time.perf_counter()
    simulate(Experiment(task, make_learner("svfb"), n_trials=args.trials), args.runs)
    baseline = time.perf_counter() - started
    config = RawSignalsConfig(runs=args.runs, trials=args.trials)
    started = time.perf_counter()
    result = run_with_progress(config)
    seconds = time.perf_counter() - started
    print(
        f"study raw-signals ({args.runs} x {args.trials}, {len(config.noise_levels)} levels x "
        f"{len(config.groundings)} groundings): {seconds:.1f} s on {os.cpu_count()} cores "
        f"(baseline: engine symbolic SVFB {baseline:.2f} s); budget 180 s; "
        f"{'ok' if seconds < 180 else 'OVER BUDGET'}"
    )
    for name, verdict in result.targets.items():
        print(f"  {name} at default noise: {verdict}")


if __name__ == "__main__":
    main()
