"""Grounding, worked by hand on a one-dimensional signal kind whose distance is |x - y|."""

from __future__ import annotations

import numpy as np
import pytest

from svfb.errors import SignalError
from svfb.signals import FeedbackGrounding, OnlineClustering, SignalKind
from svfb.signals.quality import adjusted_rand_index, nearest_neighbour_accuracy


class PointKind:
    """A signal is one number; two signals are as far apart as the numbers."""

    name = "points"
    feature_size = 1

    def features(self, raw):
        if not isinstance(raw, float):
            raise SignalError("a point signal is a float")
        return np.array([raw])

    def distances(self, query, exemplars):
        return np.abs(exemplars[:, 0] - query[0])


def test_point_kind_is_a_signal_kind():
    assert isinstance(PointKind(), SignalKind)


def feedback_grounding():
    return FeedbackGrounding(PointKind(), n_actions=3, threshold=1.0, merge_threshold=3.0)


def test_clustering_joins_the_nearest_within_threshold_or_starts_a_gesture():
    grounding = OnlineClustering(PointKind(), threshold=1.0)
    readings = [grounding.read(x) for x in (0.0, 10.0, 0.5, 20.0, 1.0, 2.5)]
    assert [r.gesture for r in readings] == [0, 1, 0, 2, 0, 3]
    assert [r.new_gesture for r in readings] == [True, True, False, True, False, True]
    assert readings[2].distance == pytest.approx(0.5)
    # Feedback changes nothing: clustering never looks at it.
    grounding.feedback(4, 1, -1.0)
    assert grounding.labels.tolist() == [0, 1, 0, 2, 0, 3]


def test_a_new_gesture():
    grounding = feedback_grounding()
    grounding.read(0.0)
    grounding.feedback(0, 1, +1.0)
    reading = grounding.read(20.0)
    assert reading.new_gesture and reading.gesture == 1
    assert grounding.meaning(1) == (-1, 0)  # nothing known of it yet
    grounding.feedback(1, 0, -1.0)
    grounding.feedback(1, 2, +1.0)
    assert grounding.meaning(1) == (2, 1)
    assert grounding.labels.tolist() == [0, 1]


def test_a_sloppy_drawing_read_as_the_wrong_gesture_leaves_it_when_feedback_says_no():
    grounding = feedback_grounding()
    grounding.read(0.0)  # gesture 0, which feedback says means action 1
    grounding.feedback(0, 1, +1.0)
    grounding.read(10.0)  # gesture 1, meaning action 2
    grounding.feedback(1, 2, +1.0)
    sloppy = grounding.read(1.0)  # meant as action 2, drawn near gesture 0
    assert sloppy.gesture == 0
    # The robot did what gesture 0 means; the teacher says no: it was not gesture 0.
    grounding.feedback(sloppy.signal_index, 1, -1.0)
    assert grounding.gesture_of(sloppy.signal_index) == 2  # nothing else near: a new gesture
    grounding.feedback(sloppy.signal_index, 2, +1.0)
    # It means what gesture 1 means, but is drawn too far from it (9 > 3) to be one with it:
    # two gestures that are synonyms.
    assert grounding.gesture_of(sloppy.signal_index) == 2
    assert grounding.meaning(2) == (2, 1) and grounding.meaning(1) == (2, 1)


def test_a_sloppy_drawing_moves_to_a_near_gesture_that_fits():
    grounding = feedback_grounding()
    for x, action in ((0.0, 1), (1.8, 2)):
        r = grounding.read(x)
        grounding.feedback(r.signal_index, action, +1.0)
    assert grounding.labels.tolist() == [0, 1]
    sloppy = grounding.read(0.9)  # nearer 0.0 (gesture 0) than 1.8 (gesture 1)
    assert sloppy.gesture == 0
    grounding.feedback(sloppy.signal_index, 1, -1.0)
    assert grounding.gesture_of(sloppy.signal_index) == 1


def test_two_drawings_of_one_action_become_one_gesture_once_feedback_says_so():
    grounding = feedback_grounding()
    grounding.read(0.0)
    grounding.feedback(0, 1, +1.0)
    second = grounding.read(2.5)  # too far to be read as gesture 0 (2.5 > 1)
    assert second.new_gesture and second.gesture == 1
    grounding.feedback(1, 0, -1.0)
    assert grounding.gesture_of(1) == 1  # no meaning confirmed yet: nothing to merge on
    grounding.feedback(1, 1, +1.0)  # it means what gesture 0 means, and is near it (2.5 <= 3)
    assert grounding.labels.tolist() == [0, 0]
    assert grounding.n_gestures == 1
    # A later drawing near the second one is now read as gesture 0.
    assert grounding.read(3.0).gesture == 0


def test_different_meanings_never_merge():
    grounding = feedback_grounding()
    grounding.read(0.0)
    grounding.feedback(0, 1, +1.0)
    grounding.read(2.5)
    grounding.feedback(1, 2, +1.0)
    assert grounding.labels.tolist() == [0, 1]


def test_too_many_gestures_is_a_clear_error_that_stores_nothing():
    grounding = OnlineClustering(PointKind(), threshold=1.0, max_gestures=2)
    grounding.read(0.0)
    grounding.read(10.0)
    with pytest.raises(SignalError, match="more than 2 distinct gestures"):
        grounding.read(20.0)
    assert grounding.n_signals == 2


def test_feedback_on_an_unknown_signal_or_action_is_refused():
    grounding = feedback_grounding()
    grounding.read(0.0)
    with pytest.raises(SignalError):
        grounding.feedback(5, 0, 1.0)
    with pytest.raises(SignalError):
        grounding.feedback(0, 3, 1.0)


def test_adjusted_rand_index_by_hand():
    assert adjusted_rand_index(np.array([0, 0, 1, 1]), np.array([5, 5, 7, 7])) == 1.0
    assert adjusted_rand_index(np.array([0, 0, 1, 1]), np.array([0, 1, 0, 1])) == pytest.approx(
        -0.5
    )
    # Truth {0,1,2},{3,4}; found {0,1},{2,3,4}: index 2, rows 4, cols 4, expected 1.6.
    value = adjusted_rand_index(np.array([0, 0, 0, 1, 1]), np.array([0, 0, 1, 1, 1]))
    assert value == pytest.approx((2 - 1.6) / (4 - 1.6))


def test_nearest_neighbour_accuracy_by_hand():
    kind = PointKind()
    features = np.array([[0.0], [0.1], [5.0], [5.1]])
    assert nearest_neighbour_accuracy(kind, features, np.array([0, 0, 1, 1])) == 1.0
    assert nearest_neighbour_accuracy(kind, features, np.array([0, 1, 0, 1])) == 0.0


def test_the_reading_distance_widens_to_the_spread_feedback_reveals():
    grounding = FeedbackGrounding(
        PointKind(), n_actions=3, threshold=1.0, merge_threshold=3.0, max_threshold=2.0
    )
    for k in range(10):  # one meaning, drawn 1.5 apart: wider than the threshold of 1.0
        r = grounding.read(1.5 * k)
        grounding.feedback(r.signal_index, 0, +1.0)
    assert grounding.n_gestures == 1  # each new gesture merged into the first
    assert grounding.read(13.5 + 1.4).new_gesture is False  # 1.4 > 1.0, within the spread
    assert grounding.read(30.0).new_gesture is True


@pytest.mark.parametrize(("reading", "expected"), [("nearest", 1), ("evidence", 0)])
def test_reading_by_evidence_weighs_every_signal_of_a_gesture(reading, expected):
    # Three signals of gesture 0 near 0 (action 0) and one of gesture 1 at 1.8 (action 1).
    # A signal at 0.96 is nearest to 1.8 (0.84 away), but with sigma = 0.5 the evidence for
    # gesture 0 is exp(-0.96²/0.5) + exp(-0.86²/0.5) + exp(-1.06²/0.5) = 0.492 against
    # exp(-0.84²/0.5) = 0.244 for gesture 1.
    grounding = FeedbackGrounding(
        PointKind(), 3, threshold=1.0, merge_threshold=0.01, adaptive=False, reading=reading
    )
    for i, (x, action) in enumerate([(0.0, 0), (0.1, 0), (-0.1, 0), (1.8, 1)]):
        grounding.read(x)
        grounding.feedback(i, action, +1.0)
    assert grounding.labels.tolist() == [0, 0, 0, 1]
    assert grounding.read(0.96).gesture == expected
    # Far from everything (evidence below one signal at the reading distance): a new gesture.
    assert grounding.read(5.0).new_gesture


def test_an_unknown_reading_is_refused():
    with pytest.raises(SignalError, match="reading"):
        FeedbackGrounding(PointKind(), 3, reading="psychic")
