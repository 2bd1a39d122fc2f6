"""Hand poses: validation, normalisation, the distance, held-still segmentation, grounding.

Hand-worked cases use a "hand" whose palm is six points at distance ``r`` from a centre
``c`` along the axes, so its palm centroid is ``c`` and its palm radius is ``r`` exactly.

Tolerances: the distances and motions are computed elementwise from direct differences
(no matrix product, so no BLAS kernel decides their rounding): a root of a mean of at most
63 squared differences of numbers of order 1. Each operation rounds by at most 2**-53
relative, so the result is within about 70 * 2**-53 (8e-15) relative of the exact value,
whatever order numpy sums in and whether a CPU fuses multiply-adds. The tests allow 1e-8:
a margin of a million over that bound, still far below what a wrong formula gives (1e-3
and more). A pose compared with itself, or a copy shifted by a constant, is within 1e-8
absolute for the same reason.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from svfb.errors import SignalError, UserError
from svfb.signals import FeedbackGrounding, OnlineClustering, SignalKind
from svfb.signals.hand_poses import (
    N_LANDMARKS,
    PALM,
    Hand,
    HandPose,
    HandPoseKind,
    HoldSegmenter,
    frame_motion,
    palm_radius,
)
from svfb.signals.posing_teacher import GESTURES, STATES, PosingNoise, PosingTeacher, mirror

EPS = np.finfo(np.float64).eps


def axis_hand(centre=(1.0, 2.0, 0.5), r=2.0, seed=0) -> np.ndarray:
    """Palm points at ``centre ± r`` along each axis; the other landmarks anywhere."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-3.0, 3.0, (N_LANDMARKS, 3)) + centre
    units = np.vstack((np.eye(3), -np.eye(3)))
    points[list(PALM)] = np.asarray(centre) + r * units
    return points


def as_pose(*hands: tuple[str, np.ndarray]) -> dict:
    return {"hands": [{"side": s, "landmarks": p.tolist()} for s, p in hands]}


def test_hand_pose_kind_is_a_signal_kind():
    assert isinstance(HandPoseKind(), SignalKind)


def test_features_of_a_hand_worked_right_hand():
    points = axis_hand()
    kind = HandPoseKind(depth_weight=0.5)
    features = kind.features(as_pose(("right", points)))
    expected = (points - [1.0, 2.0, 0.5]) / 2.0
    expected[:, 2] *= 0.5
    assert features[0] == 1.0
    np.testing.assert_allclose(features[1:64].reshape(21, 3), expected, rtol=0, atol=8 * EPS)
    assert np.all(features[64:] == 0.0)


def test_a_left_hand_reads_as_its_mirror_image():
    points = axis_hand()
    kind = HandPoseKind()
    right = kind.features(as_pose(("right", points)))
    left = kind.features(as_pose(("left", points)))
    shape = right[1:64].reshape(21, 3)
    np.testing.assert_array_equal(left[1:64].reshape(21, 3), shape * [-1.0, 1.0, 1.0])
    # The mirror image made with the other hand is the same pose, exactly here (the
    # mirror about x = 0 is a sign flip, exact in floating point).
    assert kind.distances(kind.features(as_pose(("left", mirror(points)))), right[None])[0] == 0.0


def test_the_distance_by_hand():
    kind = HandPoseKind()
    points = axis_hand(r=2.0)
    moved = points.copy()
    moved[8, 0] += 0.3  # the index tip, not a palm point: the palm stays as it was
    one, two = kind.features(as_pose(("right", points))), kind.features(as_pose(("right", moved)))
    # One landmark of 21 off by 0.3 / 2 palm radii.
    expected = 0.15 / np.sqrt(21)
    assert kind.distances(one, two[None])[0] == pytest.approx(expected, rel=1e-8)
    assert kind.distances(one, one[None])[0] == 0.0


def test_two_hands_match_in_either_order_and_never_match_one_hand():
    kind = HandPoseKind()
    a, b = axis_hand(seed=1), axis_hand(seed=2)
    ab = kind.features(as_pose(("left", a), ("right", b)))
    # The whole pose mirrored: the right hand does what the left did, mirrored.
    mirrored = kind.features(as_pose(("left", mirror(b)), ("right", mirror(a))))
    assert kind.distances(ab, mirrored[None])[0] == 0.0
    moved = b.copy()
    moved[12, 1] -= 0.4  # the middle tip of one hand of two: RMS over 42 landmarks
    other = kind.features(as_pose(("left", a), ("right", moved)))
    assert kind.distances(ab, other[None])[0] == pytest.approx(0.2 / np.sqrt(42), rel=1e-8)
    single = kind.features(as_pose(("left", a)))
    assert kind.distances(ab, single[None])[0] == np.inf
    assert kind.distances(single, ab[None])[0] == np.inf
    assert kind.distances(single, np.empty((0, kind.feature_size))).shape == (0,)


def test_near_poses_keep_their_distance_without_cancellation():
    """Direct differences: a pose 1e-10 palm radii off is 1e-10 / sqrt(21) away, to 1e-4.

    The offset coordinate itself rounds by up to half an ulp of a number below 1 (1.1e-16),
    up to 1.1e-6 of the 1e-10; 1e-4 allows for that. The expanded form |a|^2 + |b|^2 - 2ab would lose it: its rounding error (about
    eps * |a|^2, |a|^2 ~ 20 here) is some 4e-8 in the distance, far above 4e-11.
    """
    kind = HandPoseKind()
    one = kind.features(as_pose(("right", axis_hand())))
    two = one.copy()
    two[1 + 3 * 8] += 1e-10
    assert kind.distances(one, two[None])[0] == pytest.approx(1e-10 / np.sqrt(21), rel=1e-4)


BAD_POSES = {
    "no hands": {"hands": []},
    "three hands": as_pose(*[("right", axis_hand(seed=k)) for k in range(3)]),
    "a string": "open hand",
    "None": None,
    "a number": 3.0,
    "hands not a list": {"hands": {"side": "left"}},
    "a hand not a dict": {"hands": [[0.0, 1.0]]},
    "no side": {"hands": [{"landmarks": axis_hand().tolist()}]},
    "a side of its own": {"hands": [{"side": "middle", "landmarks": axis_hand().tolist()}]},
    "20 landmarks": {"hands": [{"side": "left", "landmarks": axis_hand().tolist()[:20]}]},
    "pairs not triples": {"hands": [{"side": "left", "landmarks": [[0.0, 1.0]] * 21}]},
    "words": {"hands": [{"side": "left", "landmarks": [["a", "b", "c"]] * 21}]},
    "NaN": as_pose(("left", np.where(np.eye(21, 3) > 0, np.nan, axis_hand()))),
    "infinity": as_pose(("right", np.where(np.eye(21, 3) > 0, np.inf, axis_hand()))),
    "astronomical": as_pose(("right", axis_hand() * 1e300)),
    "a point": as_pose(("right", np.ones((21, 3)))),
    "a collapsed palm": as_pose(("right", axis_hand(r=1e-9))),
    "landmarks a string": {"hands": [{"side": "left", "landmarks": "21 points"}]},
}


@pytest.mark.parametrize("name", list(BAD_POSES))
@pytest.mark.parametrize("grounding_type", [OnlineClustering, FeedbackGrounding])
def test_a_bad_pose_is_a_one_line_user_error_and_stores_nothing(name, grounding_type):
    kind = HandPoseKind()
    grounding = (
        OnlineClustering(kind) if grounding_type is OnlineClustering else FeedbackGrounding(kind, 3)
    )
    grounding.read(as_pose(("right", axis_hand())))
    with pytest.raises(SignalError) as caught:
        grounding.read(BAD_POSES[name])
    assert isinstance(caught.value, UserError)
    message = str(caught.value)
    assert message and "\n" not in message
    assert grounding.n_signals == 1 and grounding.n_gestures_made == 1


def test_a_pose_round_trips_through_its_json():
    pose = HandPose.parse(as_pose(("left", axis_hand(seed=1)), ("right", axis_hand(seed=2))))
    again = HandPose.parse(pose.to_json())
    kind = HandPoseKind()
    assert np.array_equal(kind.features(pose), kind.features(again))
    assert HandPose.parse(pose) is pose


# --- properties -----------------------------------------------------------------------

prototype_noise = PosingNoise().at_level(1.0)


@st.composite
def poses(draw, n_hands=None):
    """A noisy pose of any gesture from the posing teacher, with its own seed."""
    seed = draw(st.integers(0, 2**32 - 1))
    teacher = PosingTeacher(1, np.random.default_rng(seed), prototype_noise)
    candidates = [g for g in GESTURES if n_hands is None or len(g) == n_hands]
    gesture = candidates[draw(st.integers(0, len(candidates) - 1))]
    return teacher.pose(gesture)


def transformed(pose: HandPose, scale: float, shift: np.ndarray, mirror_at: float | None):
    hands = []
    for hand in pose.hands:
        points = hand.landmarks * scale + shift
        side = hand.side
        if mirror_at is not None:
            points[:, 0] = 2 * mirror_at - points[:, 0]
            side = "right" if side == "left" else "left"
        hands.append(Hand(side, points))
    return HandPose(tuple(hands))


def rounding_bound(*poses_: HandPose) -> float:
    """How far two exact copies of a pose can read apart after rounding: a few ulps of the
    largest coordinate, relative to the smallest palm, per normalised coordinate."""
    largest = max(float(np.max(np.abs(h.landmarks))) for p in poses_ for h in p.hands)
    palms = [
        np.sqrt(
            np.mean(np.sum((h.landmarks[list(PALM)] - h.landmarks[list(PALM)].mean(0)) ** 2, 1))
        )
        for p in poses_
        for h in p.hands
    ]
    return 64 * EPS * (1.0 + largest / min(palms))


shifts = st.tuples(*[st.floats(-100.0, 100.0)] * 3).map(np.array)
scales = st.floats(0.01, 100.0)


@settings(max_examples=60, deadline=None)
@given(pose=poses(), scale=scales, shift=shifts)
def test_a_pose_shifted_or_scaled_is_the_same_pose(pose, scale, shift):
    kind = HandPoseKind()
    moved = transformed(pose, scale, shift, None)
    distance = kind.distances(kind.features(pose), kind.features(moved)[None])[0]
    assert distance <= rounding_bound(pose, moved)


@settings(max_examples=60, deadline=None)
@given(pose=poses(), scale=scales, shift=shifts, at=st.floats(-10.0, 10.0))
def test_a_pose_and_its_mirror_on_the_other_hand_are_the_same_pose(pose, scale, shift, at):
    kind = HandPoseKind()
    mirrored = transformed(pose, scale, shift, at)
    distance = kind.distances(kind.features(pose), kind.features(mirrored)[None])[0]
    assert distance <= rounding_bound(pose, mirrored)


@settings(max_examples=40, deadline=None)
@given(pose=poses(n_hands=1))
def test_a_mirror_image_on_the_same_hand_is_another_pose_unless_symmetric(pose):
    """Mirroring the landmarks but keeping the hand is not the same pose: a right hand
    pointing left is not a right hand pointing right."""
    kind = HandPoseKind()
    (hand,) = pose.hands
    same_side = HandPose((Hand(hand.side, mirror(hand.landmarks)),))
    assert kind.distances(kind.features(pose), kind.features(same_side)[None])[0] > 0.3


@settings(max_examples=40, deadline=None)
@given(
    pose=poses(),
    steps=st.lists(st.floats(0.2, 5.0), min_size=1, max_size=30),
    direction=st.sampled_from([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, 0.8, 0.0)]),
)
def test_a_pose_never_held_still_gives_no_signal(pose, steps, direction):
    """Every frame moves the hands by ``step`` palm radii or more (above the threshold)."""
    segmenter = HoldSegmenter(motion_threshold=0.15, hold_frames=3)
    offset = np.zeros(3)
    frames = []
    for step in steps:
        hands = []
        for hand in pose.hands:
            hands.append(Hand(hand.side, hand.landmarks + offset))
        frames.append(hands)
        radius = min(palm_radius(h.landmarks) for h in pose.hands)
        offset = offset + np.array(direction) * step * radius * 1.01
    assert segmenter.segment(frames) == []


@settings(max_examples=40, deadline=None)
@given(pose=poses(), extra=st.integers(0, 20), n=st.integers(1, 10))
def test_a_pose_held_still_gives_exactly_one_signal(pose, extra, n):
    segmenter = HoldSegmenter(hold_frames=n)
    frames = [list(pose.hands)] * (n + extra)
    found = segmenter.segment(frames)
    assert [i for i, _ in found] == [n - 1]
    kind = HandPoseKind()
    assert kind.distances(kind.features(found[0][1]), kind.features(pose)[None])[0] <= 1e-8


# --- segmentation by hand ---------------------------------------------------------------


def test_frame_motion_by_hand():
    points = axis_hand(r=2.0)
    before = [Hand("right", points)]
    after = [Hand("right", points + np.array([0.3, 0.0, 0.4]))]  # every landmark 0.5 away
    assert frame_motion(before, after) == pytest.approx(0.25, rel=1e-8)
    assert frame_motion(before, [Hand("left", points)]) == np.inf
    assert frame_motion([], []) == np.inf


def test_the_hold_rule_frame_by_frame():
    points = axis_hand(r=2.0)
    right = {"side": "right", "landmarks": points.tolist()}
    nudged = {
        "side": "right",
        "landmarks": (points + np.array([0.2, 0.0, 0.0])).tolist(),
    }  # 0.1 radii
    jumped = {
        "side": "right",
        "landmarks": (points + np.array([1.0, 0.0, 0.0])).tolist(),
    }  # 0.5 radii
    left = {"side": "left", "landmarks": mirror(points).tolist()}
    segmenter = HoldSegmenter(motion_threshold=0.15, hold_frames=3)
    script = [
        ([right], False),  # a hold of 1
        ([nudged], False),  # 2: a tenth of a palm radius is still
        ([jumped], False),  # moved: a new hold of 1
        ([jumped], False),  # 2
        ([jumped], True),  # 3: held
        ([jumped], False),  # held on: nothing more
        ([], False),  # the hand left
        ([jumped], False),
        ([jumped], False),
        ([jumped, left], False),  # a hand joined: a new hold
        ([left, jumped], False),  # the order of hands in a frame does not matter
        ([jumped, left], True),
    ]
    for k, (frame, signal) in enumerate(script):
        pose = segmenter.push(frame)
        assert (pose is not None) == signal, k
    assert pose is not None and [h.side for h in pose.hands] == ["left", "right"]
    with pytest.raises(SignalError, match="at most two hands"):
        segmenter.push([right, right, left])


def test_a_held_signal_is_the_mean_of_its_frames():
    points = axis_hand(r=2.0)
    frames = [[Hand("right", points + np.array([0.1 * k, 0.0, 0.0]))] for k in range(3)]
    (index, pose), *_ = HoldSegmenter(hold_frames=3).segment(frames)
    assert index == 2
    np.testing.assert_allclose(
        pose.hands[0].landmarks, points + np.array([0.1, 0.0, 0.0]), atol=1e-8
    )


def test_segmenter_settings_are_checked():
    with pytest.raises(SignalError):
        HoldSegmenter(motion_threshold=0.0)
    with pytest.raises(SignalError):
        HoldSegmenter(hold_frames=0)
    with pytest.raises(SignalError):
        HandPoseKind(depth_weight=2.0)


def test_the_teachers_frames_segment_into_the_poses_held_long_enough():
    teacher = PosingTeacher(4, np.random.default_rng(5))
    gestures = [GESTURES[k] for k in (0, 3, 7, 12, 19)]
    poses_ = [teacher.pose(g) for g in gestures]
    hold = [8, 3, 12, 7, 30]  # the segmenter needs 8
    shown = teacher.frames_for(poses_, hold)
    found = HoldSegmenter(hold_frames=8).segment(shown.frames)
    expected = [first + 7 for first, n in shown.held if n >= 8]
    assert [i for i, _ in found] == expected
    kind = HandPoseKind()
    long_enough = [p for p, n in zip(poses_, hold, strict=True) if n >= 8]
    for (_, pose), original in zip(found, long_enough, strict=True):
        # The mean of held frames is near the pose shown (tracking jitter only).
        assert kind.distances(kind.features(pose), kind.features(original)[None])[0] < 0.05


# --- grounding --------------------------------------------------------------------------


def test_feedback_grounds_poses_by_hand():
    """An open hand means action 2 once a +1 confirms it; the other hand's open hand is the
    same gesture; a fist is a new one, and means what its own +1 says."""
    teacher = PosingTeacher(3, np.random.default_rng(0), PosingNoise().at_level(0.0))
    kind = HandPoseKind()
    grounding = FeedbackGrounding(kind, n_actions=3)
    one_hand = teacher.pose(("open",))
    (hand,) = one_hand.hands
    other = "right" if hand.side == "left" else "left"
    other_hand = HandPose((Hand(other, mirror(hand.landmarks)),))
    first = grounding.read(one_hand)
    grounding.feedback(first.signal_index, 2, +1.0)
    again = grounding.read(other_hand)
    assert not again.new_gesture and again.gesture == first.gesture and again.distance < 1e-8
    assert grounding.meaning(first.gesture) == (2, 1)
    fist = grounding.read(teacher.pose(("closed",)))
    assert fist.new_gesture
    grounding.feedback(fist.signal_index, 0, +1.0)
    assert grounding.meaning(fist.gesture) == (0, 1)
    assert grounding.labels.tolist() == [0, 0, 1]


@pytest.mark.parametrize("state", STATES)
def test_every_state_is_far_from_every_other(state):
    kind = HandPoseKind()
    teacher = PosingTeacher(1, np.random.default_rng(0), PosingNoise().at_level(0.0))
    own = kind.features(teacher.pose((state,)))
    others = np.array([kind.features(teacher.pose((s,))) for s in STATES if s != state])
    assert kind.distances(own, others).min() > 1.2
