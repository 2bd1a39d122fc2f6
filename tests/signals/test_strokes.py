"""Strokes: bad input is a one-line SignalError that stores nothing; normalisation works."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.errors import SignalError, UserError
from svfb.signals import FeedbackGrounding, GlyphKind, OnlineClustering, Stroke, StrokeKind
from svfb.signals.shapes import SHAPE_NAMES, SHAPES

CIRCLE = SHAPES["circle-ccw"] * 200

BAD_STROKES = {
    "empty": [],
    "one point": [(1.0, 2.0)],
    "NaN": [(0.0, 0.0), (float("nan"), 1.0), (2.0, 2.0)],
    "infinity": [(0.0, 0.0), (float("inf"), 1.0)],
    "100,000 points": np.random.default_rng(0).random((100_000, 2)),
    "a string": "0,0 1,1",
    "a number": 3.5,
    "None": None,
    "a dict": {"x": [0, 1], "y": [0, 1]},
    "words for numbers": [("a", "b"), ("c", "d")],
    "three coordinates": [(0, 0, 0), (1, 1, 1)],
    "ragged": [(0, 0), (1,)],
    "a single dot drawn twice": [(5.0, 5.0), (5.0, 5.0)],
}


@pytest.mark.parametrize("name", list(BAD_STROKES))
@pytest.mark.parametrize("grounding_type", [OnlineClustering, FeedbackGrounding])
def test_bad_stroke_is_a_one_line_user_error_and_stores_nothing(name, grounding_type):
    kind = StrokeKind()
    grounding = (
        OnlineClustering(kind)
        if grounding_type is OnlineClustering
        else FeedbackGrounding(kind, n_actions=3)
    )
    grounding.read(CIRCLE)
    with pytest.raises(SignalError) as caught:
        grounding.read(BAD_STROKES[name])
    assert isinstance(caught.value, UserError)
    message = str(caught.value)
    assert message and "\n" not in message
    assert grounding.n_signals == 1 and grounding.n_gestures_made == 1


@pytest.mark.parametrize(
    "times, reason",
    [
        ([0.0, 0.2, 0.1], "backwards"),
        ([0.0, 0.1], "timestamps"),
        ([0.0, float("nan"), 0.2], "finite"),
        ("soon", "timestamps"),
    ],
)
def test_bad_timestamps_are_rejected(times, reason):
    with pytest.raises(SignalError, match=reason):
        Stroke.parse([(0, 0), (1, 1), (2, 0)], times)


def test_point_count_scale_and_position_do_not_matter():
    kind = StrokeKind()
    dense = kind.features(SHAPES["zigzag"])
    coarse_points = SHAPES["zigzag"] * 37.0 + 500.0  # 5 corners only, larger, elsewhere
    # The two feature vectors are the same up to rounding: every coordinate goes through a
    # few dozen operations at unit scale (resampling, centring, scaling), so each differs by
    # at most ~100 ulps of 1, and the distance (a root of a sum over feature_size squared
    # differences, computed from direct differences) by at most 100 eps * sqrt(feature_size).
    bound = 100 * np.finfo(float).eps * np.sqrt(kind.feature_size)
    assert kind.distances(dense, kind.features(coarse_points)[None])[0] < bound


def test_small_tilt_is_forgiven_but_direction_is_not():
    kind = StrokeKind(max_rotation=25.0)
    right = kind.features(np.array([(0.0, 0.0), (1.0, 0.0)]))
    # 16.7 degrees: one of the seven tilts tried in [-25, 25].
    tilted = kind.features(np.array([(0.0, 0.0), (1.0, np.tan(np.radians(50 / 3)))]))
    left = kind.features(np.array([(1.0, 0.0), (0.0, 0.0)]))
    assert kind.distances(right, tilted[None])[0] < 1e-6
    assert kind.distances(right, left[None])[0] > 1.0


def test_the_library_has_at_least_16_mutually_distinct_shapes():
    kind = StrokeKind()
    assert len(SHAPE_NAMES) >= 16
    features = np.array([kind.features(SHAPES[name]) for name in SHAPE_NAMES])
    for i, f in enumerate(features):
        d = kind.distances(f, features)
        d[i] = np.inf
        assert d.min() > 0.5, SHAPE_NAMES[i]


def test_glyphs_are_exact_symbols():
    kind = GlyphKind(4)
    grounding = OnlineClustering(kind, threshold=1e9)
    assert [grounding.read(g).gesture for g in (2, 0, 2, 3, 0)] == [0, 1, 0, 2, 1]
    for bad in (4, -1, "1", 1.0, True):
        with pytest.raises(SignalError):
            grounding.read(bad)
    assert grounding.n_signals == 5


def test_a_tuple_of_two_points_is_a_stroke_and_timestamps_go_through_parse():
    kind = StrokeKind()
    line = kind.features(((0.0, 0.0), (1.0, 1.0)))
    timed = kind.features(Stroke.parse([(0.0, 0.0), (1.0, 1.0)], [0.0, 0.5]))
    assert np.array_equal(line, timed)
