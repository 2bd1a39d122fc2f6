"""Hand poses as guidance signals: landmarks of one or both hands, held still for a moment.

A raw signal is what a hand tracker such as MediaPipe Hands reports: for each hand seen,
which hand it is (``"left"`` or ``"right"``) and its 21 landmarks ``(x, y, z)`` (wrist,
then four joints per finger from the thumb to the little finger), in isotropic units:
image coordinates with ``x`` right and ``y`` down, both in one unit (the page scales
MediaPipe's normalised ``x`` by the frame's aspect ratio), and ``z`` the tracker's depth.

Features read the *shape* of a pose, not where it was made nor how big the hand looks:

- **position**: every hand is centred on its palm (the wrist and the five finger bases);
- **scale**: and divided by the palm's root-mean-square radius, which a pose barely
  changes (a fist and an open hand have the same palm);
- **handedness**: a left hand is mirrored (``x`` negated) into a right hand. So a pose
  made with the left hand and its mirror image made with the right hand are the same
  pose: raising the left hand open is raising the right hand open, and pointing outward
  (left with the left hand, right with the right hand) is one gesture. What stays
  distinct is the pose relative to the hand: a right hand pointing left is not a right
  hand pointing right. A pose of two hands is the same as its mirror image (the hands
  swapped and each mirrored), so its two hands are compared in whichever order matches.

Rotation is not normalised: the direction a finger points is the gesture. A one-hand
pose and a two-hand pose are never the same gesture (distance ``inf``).

The distance is the root-mean-square landmark distance between the normalised hands,
computed from direct differences (never as ``|a|^2 + |b|^2 - 2ab``, which cancels
catastrophically when two poses are close). Depth is weighted down (``depth_weight``):
it is the tracker's least certain coordinate.

Segmentation (:class:`HoldSegmenter`): a pose is one raw signal when it is held still,
landmark motion below ``motion_threshold`` palm radii per frame for ``hold_frames``
frames in a row, with the same hands in view; the signal is the mean of those frames.
Holding on gives no second signal; moving, or a hand leaving or joining, starts over.
A pose never held still gives none. ``static/camera/hand_poses.js`` applies the same
rule in the page.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.errors import SignalError

N_LANDMARKS = 21
"""Landmarks per hand (MediaPipe Hands' numbering: 0 the wrist, 4 the thumb tip, 8 the index tip)."""
PALM = (0, 1, 5, 9, 13, 17)
"""The wrist and the base of each finger: the rigid part of the hand."""
SIDES = ("left", "right")
MAX_COORDINATE = 1e6
"""Largest landmark coordinate accepted: landmarks are image-relative, never astronomical."""
_MIN_PALM_SHARE = 1e-3
"""A palm smaller than this share of its hand's spread is degenerate (landmarks coincide)."""
HAND_FEATURES = 3 * N_LANDMARKS


@dataclass(frozen=True)
class Hand:
    """One tracked hand: ``side`` ``"left"`` or ``"right"``, ``landmarks`` float64 ``[21, 3]``."""

    side: str
    landmarks: np.ndarray

    @classmethod
    def parse(cls, raw: Any) -> Hand:
        """A hand from ``{"side": ..., "landmarks": [[x, y, z], ...]}`` or a :class:`Hand`.

        Raises:
            SignalError: with a one-line reason, for anything that is not a usable hand.
        """
        side: Any
        points: Any
        if isinstance(raw, Hand):
            side, points = raw.side, raw.landmarks
        elif isinstance(raw, dict):
            side, points = raw.get("side"), raw.get("landmarks")
        else:
            raise SignalError(
                f'a hand must be {{"side": ..., "landmarks": ...}}, got {type(raw).__name__}'
            )
        if side not in SIDES:
            raise SignalError(f'a hand\'s side must be "left" or "right", got {side!r}')
        return cls(str(side), _landmarks(points))


def _landmarks(points: Any) -> np.ndarray:
    if isinstance(points, str | bytes) or not hasattr(points, "__len__"):
        raise SignalError(
            f"a hand's landmarks must be a list of (x, y, z) triples, got {type(points).__name__}"
        )
    if len(points) != N_LANDMARKS:
        raise SignalError(f"a hand has {N_LANDMARKS} landmarks, got {len(points)}")
    try:
        xyz = np.array(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise SignalError("a hand's landmarks must be numbers, as (x, y, z) triples") from None
    if xyz.shape != (N_LANDMARKS, 3):
        raise SignalError(f"a hand's landmarks must be (x, y, z) triples, got shape {xyz.shape}")
    if not np.all(np.isfinite(xyz)):
        raise SignalError("a hand's landmarks must be finite numbers (no NaN or infinity)")
    if np.max(np.abs(xyz)) > MAX_COORDINATE:
        raise SignalError(f"a hand's landmarks must lie within ±{MAX_COORDINATE:g}")
    if not palm_radius(xyz) > _MIN_PALM_SHARE * _rms_radius(xyz):
        raise SignalError("a hand's palm is degenerate: its landmarks (nearly) coincide")
    return xyz


def _rms_radius(points: np.ndarray) -> float:
    centred = points - points.mean(axis=0)
    return float(np.sqrt(np.mean(np.sum(centred * centred, axis=1))))


def palm_radius(landmarks: np.ndarray) -> float:
    """The root-mean-square radius of a hand's palm: the unit of its normalised shape."""
    return _rms_radius(landmarks[list(PALM)])


@dataclass(frozen=True)
class HandPose:
    """One raw hand-pose signal: one or two hands."""

    hands: tuple[Hand, ...]

    @classmethod
    def parse(cls, raw: Any) -> HandPose:
        """A pose from ``{"hands": [hand, ...]}``, a list of hands, or a :class:`HandPose`.

        Raises:
            SignalError: with a one-line reason, for anything that is not a usable pose.
        """
        if isinstance(raw, HandPose):
            return raw
        hands = raw.get("hands") if isinstance(raw, dict) else raw
        if isinstance(hands, str | bytes | dict) or not isinstance(hands, Sequence):
            raise SignalError(
                f'a hand pose must be {{"hands": [...]}} or a list of hands, got {type(raw).__name__}'
            )
        if not 1 <= len(hands) <= 2:
            raise SignalError(f"a hand pose has one or two hands, got {len(hands)}")
        return cls(tuple(Hand.parse(hand) for hand in hands))

    def to_json(self) -> dict:
        """The pose as the page sends it (and the log stores it)."""
        return {"hands": [{"side": h.side, "landmarks": h.landmarks.tolist()} for h in self.hands]}


def normalise_hand(hand: Hand, depth_weight: float = 1.0) -> np.ndarray:
    """``hand``'s landmarks centred on its palm, in palm radii, as a right hand (``[21, 3]``)."""
    centre = hand.landmarks[list(PALM)].mean(axis=0)
    shape = (hand.landmarks - centre) / palm_radius(hand.landmarks)
    if hand.side == "left":
        shape[:, 0] = -shape[:, 0]
    shape[:, 2] *= depth_weight
    return shape


class HandPoseKind:
    """Hand poses of one or two hands, normalised for position, scale and handedness.

    Features: ``[n_hands, hand A (63), hand B (63)]``, each hand its normalised
    landmarks flattened (hand B zeros for a one-hand pose). Two-hand poses keep their
    hands in the order given; :meth:`distances` tries both orders.

    Args:
        depth_weight: the weight of depth against the image plane (0: ignore depth).
    """

    name = "hand-poses"
    feature_size = 1 + 2 * HAND_FEATURES

    def __init__(self, depth_weight: float = 0.5) -> None:
        if not 0.0 <= depth_weight <= 1.0:
            raise SignalError(f"depth_weight must be in [0, 1], got {depth_weight}")
        self.depth_weight = float(depth_weight)

    def features(self, raw: Any) -> np.ndarray:
        """Features of a :class:`HandPose`, or of its JSON form (checked by :meth:`HandPose.parse`)."""
        pose = HandPose.parse(raw)
        out = np.zeros(self.feature_size)
        out[0] = len(pose.hands)
        for k, hand in enumerate(pose.hands):
            start = 1 + k * HAND_FEATURES
            out[start : start + HAND_FEATURES] = normalise_hand(hand, self.depth_weight).ravel()
        return out

    def distances(self, query: np.ndarray, exemplars: np.ndarray) -> np.ndarray:
        """Root-mean-square landmark distance (palm radii); ``inf`` across hand counts."""
        out = np.full(exemplars.shape[0], np.inf)
        same_count = exemplars[:, 0] == query[0]
        if not np.any(same_count):
            return out
        rows = exemplars[same_count]
        a, b = slice(1, 1 + HAND_FEATURES), slice(1 + HAND_FEATURES, None)
        if query[0] == 1:
            out[same_count] = _rms(rows[:, a] - query[a], N_LANDMARKS)
            return out
        as_given = _squares(rows[:, a] - query[a]) + _squares(rows[:, b] - query[b])
        swapped = _squares(rows[:, a] - query[b]) + _squares(rows[:, b] - query[a])
        out[same_count] = np.sqrt(np.minimum(as_given, swapped) / (2 * N_LANDMARKS))
        return out


def _squares(differences: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", differences, differences)


def _rms(differences: np.ndarray, n_landmarks: int) -> np.ndarray:
    return np.sqrt(_squares(differences) / n_landmarks)


# --- segmentation ---------------------------------------------------------------------


def _ordered(hands: Sequence[Hand]) -> tuple[Hand, ...]:
    """Hands in a fixed order (side, then wrist x), so that frames can be compared hand by hand."""
    return tuple(sorted(hands, key=lambda h: (h.side, float(h.landmarks[0, 0]))))


def frame_motion(before: Sequence[Hand], after: Sequence[Hand]) -> float:
    """How far the hands moved between two frames: RMS landmark displacement in palm radii.

    Whole-hand movement counts as motion (a pose carried across the frame is not held
    still). ``inf`` when the frames do not show the same hands.
    """
    first, second = _ordered(before), _ordered(after)
    if not first or [h.side for h in first] != [h.side for h in second]:
        return float("inf")
    worst = 0.0
    for old, new in zip(first, second, strict=True):
        step = new.landmarks - old.landmarks
        moved = float(np.sqrt(np.mean(np.sum(step * step, axis=1))))
        worst = max(worst, moved / palm_radius(new.landmarks))
    return worst


class HoldSegmenter:
    """Turns tracked frames into raw signals: one per pose held still.

    A frame extends the current hold when it shows the same hands as the frame before
    and every hand moved less than ``motion_threshold`` palm radii (RMS over landmarks);
    any other frame with hands starts a new hold with itself, and a frame without hands
    ends the hold. When a hold reaches ``hold_frames`` frames it yields one
    :class:`HandPose`, the mean of those frames; a longer hold yields nothing more.

    Args:
        motion_threshold: the largest per-frame motion that still counts as holding.
        hold_frames: frames a pose must be held (at 15-20 fps, 8 is about half a second).
    """

    def __init__(self, motion_threshold: float = 0.15, hold_frames: int = 8) -> None:
        if not motion_threshold > 0.0:
            raise SignalError(f"motion_threshold must be positive, got {motion_threshold}")
        if hold_frames < 1:
            raise SignalError(f"hold_frames must be at least 1, got {hold_frames}")
        self.motion_threshold = float(motion_threshold)
        self.hold_frames = int(hold_frames)
        self._hold: list[tuple[Hand, ...]] = []

    def push(self, hands: Iterable[Any]) -> HandPose | None:
        """Take one frame (its hands, each checked by :meth:`Hand.parse`); a pose when one is held."""
        frame = _ordered([Hand.parse(h) for h in hands])
        if len(frame) > 2:
            raise SignalError(f"a frame shows at most two hands, got {len(frame)}")
        if not frame:
            self._hold = []
            return None
        still = bool(self._hold) and frame_motion(self._hold[-1], frame) < self.motion_threshold
        if not still:
            self._hold = []
        self._hold.append(frame)
        if len(self._hold) != self.hold_frames:
            return None
        return self._held_pose()

    def _held_pose(self) -> HandPose:
        stacked = [
            np.stack([f[k].landmarks for f in self._hold]) for k in range(len(self._hold[0]))
        ]
        sides = [h.side for h in self._hold[0]]
        return HandPose(
            tuple(Hand(side, s.mean(axis=0)) for side, s in zip(sides, stacked, strict=True))
        )

    def segment(self, frames: Iterable[Iterable[Any]]) -> list[tuple[int, HandPose]]:
        """Every held pose in ``frames``, with the index of the frame that completed it."""
        out = []
        for i, frame in enumerate(frames):
            pose = self.push(frame)
            if pose is not None:
                out.append((i, pose))
        return out
