"""Each signal kind's grounding thresholds, by one rule from its own distances: the rule
gives back the strokes' hand-set thresholds, and the study's pose thresholds are the rule's."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from svfb.errors import ConfigError
from svfb.signals.grounding import FeedbackGrounding
from svfb.signals.strokes import StrokeKind
from svfb.signals.thresholds import (
    QUANTILES,
    between_meaning_distances,
    share_within,
    thresholds_from,
)
from svfb.studies.raw_signals import RawSignalsConfig, _make_grounding

N_ACTIONS = 8  # the study's task: the large sorting condition without TakePicture
STROKES_MAX_THRESHOLD = FeedbackGrounding(StrokeKind(), N_ACTIONS).max_threshold
"""The strokes' widest adaptive reading distance: FeedbackGrounding's default, 1.2."""


@pytest.fixture(scope="module")
def stroke_distances() -> np.ndarray:
    return between_meaning_distances(False, N_ACTIONS)


@pytest.fixture(scope="module")
def pose_distances() -> np.ndarray:
    return between_meaning_distances(True, N_ACTIONS)


def test_the_quantile_levels_are_the_strokes_shares_of_between_meaning_pairs(stroke_distances):
    config = RawSignalsConfig()
    measured = {
        "clustering": share_within(stroke_distances, config.clustering_threshold),
        "feedback": share_within(stroke_distances, config.feedback_threshold),
        "merge": share_within(stroke_distances, config.merge_threshold),
        "max": share_within(stroke_distances, STROKES_MAX_THRESHOLD),
    }
    for name, level in QUANTILES.items():
        # QUANTILES holds the measured shares to two significant digits: half a unit of
        # the second digit is the most rounding can move them.
        digit = 10 ** (math.floor(math.log10(level)) - 1)
        assert abs(measured[name] - level) <= digit / 2, name


def test_the_rule_gives_back_the_strokes_thresholds(stroke_distances):
    config = RawSignalsConfig()
    found = thresholds_from(stroke_distances)
    # Rounding a level by up to half its second digit moves the quantile by that share over
    # the distances' density there; measured, the rule is within 0.006 of each (1.194 for
    # 1.2, where the density is lowest), so 0.01 holds it.
    assert found.clustering == pytest.approx(config.clustering_threshold, abs=0.01)
    assert found.feedback == pytest.approx(config.feedback_threshold, abs=0.01)
    assert found.merge == pytest.approx(config.merge_threshold, abs=0.01)
    assert found.max == pytest.approx(STROKES_MAX_THRESHOLD, abs=0.01)


def test_the_study_s_pose_thresholds_are_the_rule_s(pose_distances):
    config = RawSignalsConfig()
    found = thresholds_from(pose_distances)
    # The config holds the rule's values rounded to two decimals.
    assert config.pose_clustering_threshold == pytest.approx(found.clustering, abs=0.005)
    assert config.pose_feedback_threshold == pytest.approx(found.feedback, abs=0.005)
    assert config.pose_merge_threshold == pytest.approx(found.merge, abs=0.005)
    assert config.pose_max_threshold == pytest.approx(found.max, abs=0.005)


def test_an_infinite_distance_is_the_largest_and_never_interpolated():
    distances = np.array([np.inf, 0.1, 0.2, 0.3, np.inf, np.inf, np.inf])
    found = thresholds_from(distances)
    # The lower order statistics: the smallest distance whose share reaches the level.
    assert found.clustering == 0.1 and found.merge == 0.3


def test_the_pose_groundings_get_the_pose_thresholds_and_strokes_their_own():
    config = RawSignalsConfig()
    strokes = _make_grounding(config, "feedback", N_ACTIONS)
    poses = _make_grounding(config, "feedback", N_ACTIONS, poses=True)
    assert isinstance(strokes, FeedbackGrounding) and isinstance(poses, FeedbackGrounding)
    assert (strokes.threshold, strokes.merge_threshold, strokes.max_threshold) == (0.5, 1.2, 1.2)
    assert (poses.threshold, poses.merge_threshold, poses.max_threshold) == (0.87, 1.66, 1.66)
    assert _make_grounding(config, "clustering", N_ACTIONS).threshold == 0.45
    assert _make_grounding(config, "clustering", N_ACTIONS, poses=True).threshold == 0.83


@pytest.mark.parametrize("name", ["pose_clustering_threshold", "merge_threshold"])
def test_a_threshold_that_is_not_positive_is_a_config_error(name):
    with pytest.raises(ConfigError, match=name):
        replace(RawSignalsConfig(), **{name: 0.0}).validate()
