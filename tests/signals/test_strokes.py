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


def test_smoothing_leaves_a_straight_line_straight_and_in_place():
    # A straight line's evenly spaced points are linear in their index; the point
    # reflection past each end continues that line exactly, and a symmetric kernel that
    # sums to 1 maps a linear sequence to itself. What is left is rounding: each point is
    # a sum of at most 2 * 96 + 1 products of numbers of size <= 1, about 1e-14 here;
    # 1e-7 is the floor for results of numpy that are not bit-identical code paths.
    from svfb.signals.strokes import resample, smooth

    line = np.array([(0.0, 0.0), (1.0, 0.5)])
    for width in (0.01, 0.04, 0.25):
        smoothed = smooth(line, width)
        assert np.max(np.abs(smoothed - resample(line, len(smoothed)))) < 1e-7


@pytest.mark.parametrize("shape", ["circle-ccw", "zigzag", "star"])
def test_smoothing_brings_a_jittered_stroke_nearer_its_shape(shape):
    # Independent jitter on 60 points along a shape makes its path wiggle: the resampled
    # points move and the path's length stretches. Averaged along the path it mostly
    # cancels. Over 200 jittered strokes (seeded) the mean distance to the clean shape
    # must fall by a third at least (it falls by 45 to 65%).
    from svfb.signals.strokes import resample

    plain, smoothed = StrokeKind(), StrokeKind(smoothing=0.04)
    rng = np.random.default_rng(0)
    clean = resample(SHAPES[shape], 60)
    gaps: dict[StrokeKind, list[float]] = {plain: [], smoothed: []}
    for _ in range(200):
        jittered = clean + rng.normal(0.0, 0.09, clean.shape)
        for kind, found in gaps.items():
            found.append(kind.distances(kind.features(jittered), kind.features(clean)[None])[0])
    assert np.mean(gaps[smoothed]) < (2 / 3) * np.mean(gaps[plain])


def test_no_smoothing_is_the_plain_comparison():
    stroke = SHAPES["zigzag"] * 50.0
    assert np.array_equal(StrokeKind(smoothing=0.0).features(stroke), StrokeKind().features(stroke))


@pytest.mark.parametrize("width", [-0.01, 0.3, float("nan")])
def test_a_bad_smoothing_is_a_one_line_error(width):
    with pytest.raises(SignalError, match="smoothing") as caught:
        StrokeKind(smoothing=width)
    assert "\n" not in str(caught.value)


def test_the_library_stays_distinct_when_strokes_are_denoised():
    # Smoothing rounds corners a little: the nearest two shapes (check and vee) come to
    # 0.49 from 0.52; every shape stays well apart from every other.
    kind = StrokeKind.denoised()
    features = np.array([kind.features(SHAPES[name]) for name in SHAPE_NAMES])
    for i, f in enumerate(features):
        d = kind.distances(f, features)
        d[i] = np.inf
        assert d.min() > 0.45, SHAPE_NAMES[i]


def test_denoised_strokes_are_told_apart_better_at_the_default_noise():
    # Leave-one-out 1-NN accuracy given true meanings, 5 strokes per action for 8 actions,
    # over 10 sessions (400 strokes) at noise 3: about 74% compared plainly, 88% denoised.
    # The standard error of each is about 2 points, of their paired difference less;
    # a margin of 6 points is more than three standard errors below what is seen.
    from svfb.signals import DrawingNoise, DrawingTeacher
    from svfb.signals.quality import nearest_neighbour_accuracy

    accuracy = {"plain": [], "denoised": []}
    for session in range(10):
        teacher = DrawingTeacher(
            8, np.random.default_rng([5, session]), DrawingNoise().at_level(3.0)
        )
        meanings = np.tile(np.arange(8), 5)
        strokes = [teacher.draw_for(int(a))[0] for a in meanings]
        for name, kind in (("plain", StrokeKind()), ("denoised", StrokeKind.denoised())):
            features = np.array([kind.features(s) for s in strokes])
            accuracy[name].append(nearest_neighbour_accuracy(kind, features, meanings))
    assert np.mean(accuracy["denoised"]) > np.mean(accuracy["plain"]) + 0.06
