"""Hand poses in the raw-signals study: matched to the strokes' signal quality by the same
estimator, run beside them, reported beside them."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from svfb.errors import ConfigError
from svfb.studies.raw_signals import (
    POSES,
    RawSignalsConfig,
    RawSignalsStudy,
    match_pose_levels,
    pose_groundings,
    run_raw_signals,
    signal_quality,
)

TINY = RawSignalsConfig(
    runs=2,
    trials=10,
    noise_levels=(0.0, 6.0),
    default_noise=0.0,
    sloppy_noise=6.0,
    quality_sessions=2,
    quality_many_sessions=1,
    quality_many_strokes_per_action=4,
    check_runs=1,
    workers=1,
    pose_levels=(0.0, 0.25, 0.5, 8.0),
)
N_ACTIONS = 8  # the study's task: the large sorting condition without TakePicture


def test_each_drawing_level_gets_the_posing_level_of_nearest_quality():
    quality = {noise: signal_quality(TINY, noise, N_ACTIONS) for noise in TINY.noise_levels}
    assert quality[0.0]["accuracy"] == 1.0 and quality[6.0]["accuracy"] < 0.6
    matched, matches, curve = match_pose_levels(TINY, quality, N_ACTIONS)
    # The curve is the strokes' estimator run on poses: the same sessions and signals.
    for level, accuracy in curve.items():
        assert accuracy == signal_quality(TINY, level, N_ACTIONS, poses=True)["accuracy"]
    assert curve[0.0] == curve[0.25] == curve[0.5] == 1.0 and curve[8.0] < 0.6
    # Clean strokes match clean poses (the lowest of the tied levels); very noisy strokes
    # the noisiest poses searched.
    assert matches[0.0] == {"pose_noise": 0.0, "stroke_quality": 1.0, "pose_quality": 1.0}
    assert matches[6.0]["pose_noise"] == 8.0
    assert matches[6.0]["stroke_quality"] == quality[6.0]["accuracy"]
    assert set(matched) == {0.0, 8.0}
    assert matched[8.0] == signal_quality(TINY, 8.0, N_ACTIONS, poses=True)


def test_pose_runs_stand_beside_the_strokes_and_count_in_the_progress():
    counted: list[int] = []
    totals: list[int] = []
    result = run_raw_signals(TINY, progress=counted.append, on_start=totals.append)
    assert totals == [RawSignalsStudy(TINY).total_runs()] == [sum(counted)]
    for noise in TINY.noise_levels:
        match = result.pose_matches[noise]
        for grounding in pose_groundings(TINY):
            pose = result.matched(grounding, noise)
            assert pose.condition == POSES + grounding and pose.matched_noise == noise
            assert pose.noise == match["pose_noise"]
            assert pose.quality == match["pose_quality"]
            assert pose.steps["n"] == TINY.runs
            assert result.condition(grounding, noise).matched_noise is None
    assert {c.condition for c in result.conditions} >= {POSES + g for g in pose_groundings(TINY)}
    # Clean poses are as good as exact glyphs, as clean strokes are.
    symbolic = result.condition("symbolic")
    assert result.matched("feedback", 0.0).steps == symbolic.steps
    data = result.to_json()
    assert set(data["pose_matches"]) == {"0.0", "6.0"}
    json.dumps(data)
    targets = data["targets"][POSES + "feedback"]
    assert targets["noise"] == 0.0 and targets["pose_noise"] == 0.0
    assert targets["sloppy_pose_noise"] == 8.0
    assert "pose_noise" not in data["targets"]["feedback"]


def test_without_hand_poses_the_study_is_the_strokes_alone():
    result = run_raw_signals(replace(TINY, hand_poses=False, noise_levels=(0.0,), sloppy_noise=0.0))
    assert not any(c.condition.startswith(POSES) for c in result.conditions)
    data = result.to_json()
    assert "pose_matches" not in data and "pose_quality" not in data


def test_the_report_sets_poses_beside_strokes(tmp_path):
    from svfb.report.raw_signals import write_report

    text = write_report(run_raw_signals(TINY), tmp_path, figures=False).read_text()
    assert "## Hand poses beside strokes, at matched signal quality" in text
    assert "SVFB, hand poses, feedback-informed grounding" in text
    assert "(matches drawing 6)" in text and "posing noise 0 and 8" in text


def test_bad_pose_levels_are_config_errors():
    for levels in ((), (-1.0,), (float("nan"),)):
        with pytest.raises(ConfigError, match="pose_levels"):
            replace(TINY, pose_levels=levels).validate()
    replace(TINY, pose_levels=(), hand_poses=False).validate()


def test_hand_poses_are_run_with_the_plain_groundings_only():
    # The denoised comparison smooths a stroke's path; a hand pose has none.
    config = RawSignalsConfig(groundings=("clustering", "feedback", "feedback-denoised"))
    assert pose_groundings(config) == ["clustering", "feedback"]
    assert pose_groundings(RawSignalsConfig(groundings=("feedback-denoised",))) == []
