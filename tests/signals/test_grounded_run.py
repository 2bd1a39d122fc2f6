"""The grounded run: exact glyphs repeat the engine; the same seed repeats a stroke run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from svfb.engine import Experiment, deal_runs, simulate
from svfb.errors import ConfigError
from svfb.learners import make_learner
from svfb.signals import DrawingNoise, DrawingTeacher, FeedbackGrounding, StrokeKind
from svfb.signals.grounded_run import grounded_run
from svfb.signals.shapes import SHAPE_NAMES
from svfb.studies.raw_signals import RawSignalsConfig, run_raw_signals, symbolic_runs_match_engine
from svfb.teacher import TeacherConfig, plan_intended_actions


def test_exact_glyphs_repeat_the_engines_symbolic_svfb(large_task):
    record = simulate(Experiment(large_task, make_learner("svfb"), n_trials=40), 4, seed=3)
    assert symbolic_runs_match_engine(large_task, record, 4, 40, seed=3)


def stroke_run(task, seed: int, noise: float = 1.0):
    setup = deal_runs(task, TeacherConfig(), 1, 30, seed)
    teacher = DrawingTeacher(
        task.n_actions, np.random.default_rng(seed), DrawingNoise().at_level(noise)
    )
    return grounded_run(
        task,
        plan_intended_actions(task),
        setup.starts[0],
        setup.streams[:1],
        FeedbackGrounding(StrokeKind(), task.n_actions),
        teacher.draw_for,
        30,
    )


def test_the_same_seed_gives_the_same_stroke_run(large_task):
    first, again, other = (
        stroke_run(large_task, 7),
        stroke_run(large_task, 7),
        stroke_run(large_task, 8),
    )
    for name in ("state", "guidance", "recalled", "action", "feedback", "outcome"):
        assert np.array_equal(getattr(first.record, name), getattr(again.record, name))
    assert first.ari_at == again.ari_at and first.final_ari == again.final_ari
    assert not np.array_equal(first.record.action, other.record.action)


def test_the_drawing_teacher_deals_distinct_shapes_and_synonyms():
    teacher = DrawingTeacher(8, np.random.default_rng(0), synonyms=2)
    shapes = [s for pair in teacher.shape_of for s in pair]
    assert len(set(shapes)) == 16 and set(shapes) <= set(SHAPE_NAMES)
    drawn = {teacher.draw_for(3)[1] for _ in range(40)}
    assert drawn == set(teacher.shape_of[3])
    with pytest.raises(ConfigError, match="need 24 shapes"):
        DrawingTeacher(8, np.random.default_rng(0), synonyms=3)


def test_noise_levels_scale_every_knob():
    level = DrawingNoise().at_level(2.0)
    assert level.jitter == pytest.approx(0.06) and level.rotation == pytest.approx(16.0)
    clean = DrawingNoise().at_level(0.0)
    assert clean.jitter == clean.rotation == clean.drift == clean.sloppy == 0.0
    with pytest.raises(ConfigError):
        DrawingNoise().at_level(-1.0)


def test_the_study_is_reproducible_and_does_not_depend_on_workers(tmp_path):
    config = RawSignalsConfig(
        runs=3,
        trials=15,
        noise_levels=(0.0, 1.0),
        default_noise=1.0,
        sloppy_noise=0.0,
        quality_sessions=2,
        quality_many_sessions=1,
        quality_many_strokes_per_action=4,
        check_runs=2,
        workers=1,
    )
    one = run_raw_signals(config).to_json()
    from dataclasses import replace

    two = run_raw_signals(replace(config, workers=2)).to_json()
    for data in (one, two):
        data.pop("seconds")
        data["config"].pop("workers")
    assert one == two
    assert one["runner_matches_engine"] is True
    json.dumps(one)  # JSON-ready


def test_the_report_is_written(tmp_path):
    from svfb.report.raw_signals import write_report

    config = RawSignalsConfig(
        runs=2,
        trials=10,
        noise_levels=(1.0,),
        default_noise=1.0,
        sloppy_noise=1.0,
        quality_sessions=2,
        quality_many_sessions=1,
        quality_many_strokes_per_action=4,
        check_runs=1,
        workers=1,
    )
    path = write_report(run_raw_signals(config), tmp_path)
    text = path.read_text()
    assert "Targets at the default noise" in text and "breaks" in text
    for name in ("steps-vs-quality", "signals-vs-quality", "grounding-quality", "stroke-gallery"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    assert json.loads((tmp_path / "raw-signals.json").read_text())["study"] == "raw-signals"


def test_bad_study_settings_are_config_errors():
    with pytest.raises(ConfigError):
        run_raw_signals(RawSignalsConfig(noise_levels=(1.0,), default_noise=2.0))
    with pytest.raises(ConfigError):
        run_raw_signals(RawSignalsConfig(groundings=("k-means",)))


def test_run_and_report_at_a_tiny_budget(tmp_path):
    from svfb.report.raw_signals import run_and_report

    config = RawSignalsConfig(
        runs=2,
        trials=5,
        noise_levels=(1.0,),
        default_noise=1.0,
        sloppy_noise=1.0,
        quality_sessions=1,
        quality_many_sessions=1,
        quality_many_strokes_per_action=4,
        check_runs=1,
        workers=1,
    )
    path = run_and_report(config, tmp_path / "out", figures=False)
    assert path.name == "report.md" and "## Figures" not in path.read_text()


def test_denoised_strokes_make_feedback_grounding_faster_at_the_default_noise():
    # 20 runs x 200 trials at noise 3, the same runs and strokes for both groundings. Over
    # 100 runs the medians are 196 [184, 206] steps (plain) and 124 [115, 136] (denoised);
    # with 20 runs the CIs are about twice as wide, and a ratio of 0.8 leaves a margin of
    # more than that on either side.
    config = RawSignalsConfig(
        runs=20,
        noise_levels=(3.0,),
        sloppy_noise=3.0,
        groundings=("feedback", "feedback-denoised"),
        quality_sessions=1,
        quality_many_sessions=1,
        quality_many_strokes_per_action=4,
        check_runs=0,
        workers=1,
    )
    result = run_raw_signals(config)
    plain = result.condition("feedback", 3.0).steps["median"]
    denoised = result.condition("feedback-denoised", 3.0).steps["median"]
    assert denoised < 0.8 * plain
    assert result.condition("feedback-denoised", 3.0).converged_share == 1.0
    assert "accuracy_denoised" in result.quality[3.0]
