"""Grounding thresholds for a signal kind, from that kind's own distances.

The strokes' thresholds (online clustering 0.45, the feedback-informed reading 0.5, its
merge and widest reading distance 1.2) were set by hand for strokes. A distance of 0.45
means something else for another kind, so each kind gets its thresholds by one rule:

    each threshold is a fixed quantile of the kind's **between-meaning** distances (every
    distance between two signals of different meanings) in simulated sessions of the
    kind's teacher at its default noise (level 1), ``sessions`` sessions of
    ``per_action`` signals per action, seeded apart from the study's runs and its
    quality sessions.

The quantile levels (:data:`QUANTILES`) are the strokes': the share of between-meaning
stroke pairs that each stroke threshold lets in. So for every kind each threshold admits
the same share of different-meaning pairs: the same rate of false joins. Between-meaning
distances, not within-meaning ones: at level 1 only 14 of 32,000 same-meaning stroke pairs
are more than 1.2 apart, so a within-meaning quantile for the merge threshold would rest on
a handful of pairs; each stroke threshold lets in hundreds of between-meaning pairs or more
(0.24% of 280,000 at 0.45).

The rule was fixed from the strokes' distances alone, before any pose result was seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from svfb.signals.drawing_teacher import DrawingNoise, DrawingTeacher
from svfb.signals.hand_poses import HandPoseKind
from svfb.signals.kinds import SignalKind
from svfb.signals.posing_teacher import PosingNoise, PosingTeacher
from svfb.signals.strokes import StrokeKind

QUANTILES = {"clustering": 0.0024, "feedback": 0.0055, "merge": 0.35, "max": 0.35}
"""Quantile levels of the between-meaning distances, one per threshold: the share of
between-meaning stroke pairs within 0.45, 0.5 and 1.2 (1.2 twice: merge and widest
reading), over the calibration sessions below (400 of 5 strokes per action, seed 0: 0.24%,
0.55%, 35.5%), to two significant digits. A second seed gives 0.18%, 0.47% and 35.2% over
200 sessions: the levels are known to about a fifth at the lowest."""
CALIBRATION_STREAM = 0xCA1B
"""Added to a calibration session's seed, so it shares no stream with a run or a quality
session."""


@dataclass(frozen=True)
class Thresholds:
    """One kind's grounding thresholds."""

    clustering: float
    """Online clustering: the farthest a signal may be from a known gesture to join it."""
    feedback: float
    """Feedback-informed grounding: the same, for reading a new signal."""
    merge: float
    """Feedback-informed grounding: how near two gestures of one meaning must be to merge."""
    max: float
    """Feedback-informed grounding: the widest its adaptive reading distance may become."""


def between_meaning_distances(
    poses: bool, n_actions: int, sessions: int = 400, per_action: int = 5, seed: int = 0
) -> np.ndarray:
    """Every distance between two signals of different meanings, session by session, of
    strokes (:class:`StrokeKind`) or hand poses (:class:`HandPoseKind`) at level-1 noise.

    Infinite distances (a one-hand pose and a two-hand pose) are kept: they are the
    largest distances there are.
    """
    kind: SignalKind = HandPoseKind() if poses else StrokeKind()
    found = []
    for session in range(sessions):
        stream = [seed, 2_000_000 + session, 1000, CALIBRATION_STREAM]
        rng = np.random.default_rng([*stream, 1] if poses else stream)
        teacher: DrawingTeacher | PosingTeacher = (
            PosingTeacher(n_actions, rng, PosingNoise())
            if poses
            else DrawingTeacher(n_actions, rng, DrawingNoise())
        )
        meanings = np.tile(np.arange(n_actions), per_action)
        features = np.array([kind.features(teacher.draw_for(int(a))[0]) for a in meanings])
        for i in range(len(meanings) - 1):
            d = kind.distances(features[i], features[i + 1 :])
            found.append(d[meanings[i + 1 :] != meanings[i]])
    return np.concatenate(found)


def share_within(distances: np.ndarray, threshold: float) -> float:
    """The share of ``distances`` at most ``threshold``: a threshold's quantile level."""
    return float(np.mean(distances <= threshold))


def thresholds_from(distances: np.ndarray) -> Thresholds:
    """The rule: each threshold the :data:`QUANTILES` level of ``distances``.

    The quantile is the lower order statistic (``inverted_cdf``), so an infinite distance
    is never interpolated with a finite one; every level here sits among finite ones.
    """
    ordered = np.sort(distances)
    values = {
        name: float(np.quantile(ordered, level, method="inverted_cdf"))
        for name, level in QUANTILES.items()
    }
    return Thresholds(**values)


def rule_thresholds(poses: bool, n_actions: int, seed: int = 0) -> Thresholds:
    """The rule's thresholds for strokes or for hand poses."""
    return thresholds_from(between_meaning_distances(poses, n_actions, seed=seed))
