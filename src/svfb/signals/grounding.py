"""Grounding: turning raw signals into the gesture identities SVFB's models are indexed by.

Neither grounding is told labels or the number of gestures. :class:`OnlineClustering`
reads a new signal as the gesture of its nearest past signal, or as a new gesture when
none is near: the baseline. :class:`FeedbackGrounding` reads more boldly and lets the
feedback decide: a signal whose state's feedback contradicts its gesture's meaning leaves
that gesture (one gesture was two), and a gesture whose confirmed meaning and drawings
match an older one joins it (two gestures were one).

Gesture ids are never reused, so the learner's tables stay valid. When a past signal is
re-grounded, :meth:`gesture_of` says its new gesture; the run passes it on as that
state's signal the next time the state is met.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.errors import SignalError
from svfb.signals.kinds import SignalKind


@dataclass(frozen=True)
class Reading:
    """How one raw signal was read."""

    gesture: int
    signal_index: int  # its index among the signals read so far
    new_gesture: bool
    distance: float  # to the nearest past signal (inf for the first)


class OnlineClustering:
    """A new signal joins the gesture of its nearest past signal within ``threshold``.

    Args:
        kind: the signal kind (features and distance).
        threshold: the largest distance at which a signal joins a known gesture.
        max_gestures: the most gestures the learner's tables were sized for.
    """

    name = "clustering"

    def __init__(self, kind: SignalKind, threshold: float = 0.45, max_gestures: int = 64) -> None:
        if not threshold > 0.0:
            raise SignalError(f"a grounding threshold must be positive, got {threshold}")
        self.kind = kind
        self.threshold = float(threshold)
        self.max_gestures = int(max_gestures)
        self._features = np.empty((16, kind.feature_size))
        self._gesture = np.empty(16, np.int64)
        self.n_signals = 0
        self.n_gestures_made = 0

    # --- storage --------------------------------------------------------------------

    @property
    def features(self) -> np.ndarray:
        return self._features[: self.n_signals]

    @property
    def labels(self) -> np.ndarray:
        """The gesture every signal read so far is now grounded as (int ``[n_signals]``)."""
        return self._gesture[: self.n_signals].copy()

    def gesture_of(self, signal_index: int) -> int:
        return int(self._gesture[signal_index])

    @property
    def n_gestures(self) -> int:
        """Gestures that hold at least one signal now."""
        return int(np.unique(self._gesture[: self.n_signals]).size)

    def _append(self, features: np.ndarray, gesture: int) -> int:
        if self.n_signals == len(self._gesture):
            self._features = np.concatenate((self._features, np.empty_like(self._features)))
            self._gesture = np.concatenate((self._gesture, np.empty_like(self._gesture)))
        i = self.n_signals
        self._features[i] = features
        self._gesture[i] = gesture
        self.n_signals += 1
        return i

    def _new_gesture_id(self) -> int:
        if self.n_gestures_made >= self.max_gestures:
            raise SignalError(
                f"more than {self.max_gestures} distinct gestures; raise max_gestures "
                "or draw fewer kinds of gesture"
            )
        self.n_gestures_made += 1
        return self.n_gestures_made - 1

    # --- reading --------------------------------------------------------------------

    def _nearest(self, features: np.ndarray) -> tuple[int, float]:
        if self.n_signals == 0:
            return -1, float("inf")
        d = self.kind.distances(features, self.features)
        i = int(np.argmin(d))
        return i, float(d[i])

    def _join_distance(self) -> float:
        return self.threshold

    def _choose(self, features: np.ndarray) -> tuple[int, float]:
        """The known gesture a signal reads as (-1: a new one), and its nearest past signal's distance."""
        nearest, distance = self._nearest(features)
        if nearest >= 0 and distance <= self._join_distance():
            return int(self._gesture[nearest]), distance
        return -1, distance

    def read(self, raw: Any, state: int = -1) -> Reading:
        """Read one raw signal given in task state ``state``; nothing is stored if it is bad."""
        features = self.kind.features(raw)  # raises SignalError before anything is stored
        gesture, distance = self._choose(features)
        new = gesture < 0
        if new:
            gesture = self._new_gesture_id()
        index = self._append(features, gesture)
        self._after_read(index, state)
        return Reading(gesture, index, new, distance)

    def _after_read(self, index: int, state: int) -> None:
        """Hook for groundings that keep more per signal."""

    def feedback(self, signal_index: int, action: int, value: float) -> None:
        """The teacher's feedback on ``action`` in the state signal ``signal_index`` was given in."""


READINGS = ("nearest", "evidence")
"""How :class:`FeedbackGrounding` reads a new signal."""

_CALIBRATION_PAIRS = 8
"""Confirmed same-meaning gaps needed before the reading distance adapts to them."""


class FeedbackGrounding(OnlineClustering):
    """Reading and re-grounding decided by the feedback's evidence of what signals mean.

    Every signal keeps the evidence of the feedback in its state: the action confirmed by
    a +1, the actions ruled out by -1s. A gesture means the action most of its signals
    have confirmed.

    Args:
        kind: the signal kind.
        threshold: the distance within which a new signal is read as a known gesture; it
            can be larger than clustering's, since feedback undoes a wrong reading.
        merge_threshold: the distance within which two gestures of one confirmed meaning
            become one.
        adaptive: widen the reading distance to the spread the feedback reveals.
        max_threshold: the widest the reading distance may become.
        n_actions: the task's number of actions.
        max_gestures: as for :class:`OnlineClustering`.
        reading: ``"nearest"``: a new signal is its nearest past signal's gesture, if within
            the reading distance; ``"evidence"``: every past signal is evidence, weighed by
            its distance, and gestures of one confirmed meaning pool theirs
            (:meth:`_choose_by_evidence`).
    """

    name = "feedback"

    def __init__(
        self,
        kind: SignalKind,
        n_actions: int,
        threshold: float = 0.5,
        merge_threshold: float = 1.2,
        max_gestures: int = 64,
        adaptive: bool = True,
        max_threshold: float = 1.2,
        reading: str = "nearest",
    ) -> None:
        super().__init__(kind, threshold, max_gestures)
        if reading not in READINGS:
            raise SignalError(f"a reading must be one of {', '.join(READINGS)}, got {reading!r}")
        self.reading = reading
        self.n_actions = int(n_actions)
        self.merge_threshold = float(merge_threshold)
        self.adaptive = adaptive
        self.max_threshold = max(float(max_threshold), self.threshold)
        # For each newly confirmed signal: how far its nearest confirmed signal of the
        # same meaning is, and of another meaning. They show how sloppy this teacher is.
        self._same_meaning_gaps: list[float] = []
        self._other_meaning_gaps: list[float] = []
        self._join = self.threshold
        self._confirmed = np.empty(16, np.int64)  # action confirmed by a +1, -1 if none
        self._ruled_out = np.empty((16, self.n_actions), np.bool_)
        self.moves = 0

    def _join_distance(self) -> float:
        return self._join

    def _choose(self, features: np.ndarray) -> tuple[int, float]:
        if self.reading == "nearest" or self.n_signals == 0:
            return super()._choose(features)
        return self._choose_by_evidence(features)

    def _choose_by_evidence(self, features: np.ndarray) -> tuple[int, float]:
        """Every past signal is evidence for its gesture, ``exp(-d^2 / 2 sigma^2)`` at distance
        ``d`` (``sigma``: half the reading distance); gestures that mean one confirmed action
        pool their evidence, since the teacher meant that action either way. A new gesture
        has the evidence of one signal at the reading distance. The best pool wins; within
        it, its gesture with the most evidence.
        """
        n = self.n_signals
        d = self.kind.distances(features, self.features)
        nearest = float(d.min())
        sigma = 0.5 * self._join_distance()
        with np.errstate(over="ignore", invalid="ignore"):
            weight = np.where(np.isfinite(d), np.exp(-0.5 * (d / sigma) ** 2), 0.0)
        labels = self._gesture[:n]
        evidence = np.bincount(labels, weights=weight, minlength=self.n_gestures_made)
        meaning = self._gesture_meanings()
        # A pool per confirmed meaning, and one per gesture that has none yet.
        pool = np.where(meaning >= 0, meaning, self.n_actions + np.arange(meaning.size))
        pooled = np.bincount(pool, weights=evidence)
        best_pool = int(np.argmax(pooled))
        if not pooled[best_pool] > np.exp(-2.0):  # one signal at the reading distance
            return -1, nearest
        members = np.flatnonzero(pool == best_pool)
        return int(members[np.argmax(evidence[members])]), nearest

    def _gesture_meanings(self) -> np.ndarray:
        """``int [gestures made]``: the action most of each gesture's signals confirm, -1 if none."""
        n = self.n_signals
        confirmed = self._confirmed[:n]
        known = confirmed >= 0
        counts = np.zeros((self.n_gestures_made, self.n_actions), np.int64)
        np.add.at(counts, (self._gesture[:n][known], confirmed[known]), 1)
        meaning = np.argmax(counts, axis=1)
        return np.where(counts.max(axis=1) > 0, meaning, -1)

    def _calibrate(self, i: int) -> None:
        """Widen the reading distance to what the feedback shows one gesture's spread to be.

        The join distance becomes the 95th percentile of the gaps between confirmed signals
        of one meaning, but never beyond 0.8 of the median gap between meanings, nor below
        ``threshold`` or above ``max_threshold``.
        """
        confirmed = self._confirmed[: self.n_signals]
        others = np.flatnonzero(confirmed >= 0)
        others = others[others != i]
        if others.size == 0:
            return
        d = self.kind.distances(self._features[i], self._features[others])
        same = confirmed[others] == confirmed[i]
        if np.any(same):
            self._same_meaning_gaps.append(float(d[same].min()))
        if np.any(~same):
            self._other_meaning_gaps.append(float(d[~same].min()))
        if len(self._same_meaning_gaps) < _CALIBRATION_PAIRS:
            return
        spread = float(np.quantile(self._same_meaning_gaps, 0.95))
        if self._other_meaning_gaps:
            # Well short of where other meanings typically lie: a misreading costs more
            # than a new gesture that feedback soon merges.
            spread = min(spread, 0.8 * float(np.median(self._other_meaning_gaps)))
        self._join = float(np.clip(spread, self.threshold, self.max_threshold))

    def _after_read(self, index: int, state: int) -> None:
        if index == len(self._confirmed):
            self._confirmed = np.concatenate((self._confirmed, np.empty_like(self._confirmed)))
            self._ruled_out = np.concatenate((self._ruled_out, np.empty_like(self._ruled_out)))
        self._confirmed[index] = -1
        self._ruled_out[index] = False

    def meaning(self, gesture: int, without: int = -1) -> tuple[int, int]:
        """(action, how many signals confirm it) for ``gesture``; (-1, 0) if none confirms any.

        ``without`` leaves one signal out of the count.
        """
        members = self._gesture[: self.n_signals] == gesture
        if 0 <= without < self.n_signals:
            members[without] = False
        confirmed = self._confirmed[: self.n_signals][members]
        confirmed = confirmed[confirmed >= 0]
        if confirmed.size == 0:
            return -1, 0
        counts = np.bincount(confirmed, minlength=self.n_actions)
        best = int(np.argmax(counts))
        return best, int(counts[best])

    def feedback(self, signal_index: int, action: int, value: float) -> None:
        if not 0 <= signal_index < self.n_signals:
            raise SignalError(f"no signal {signal_index} has been read")
        if not 0 <= action < self.n_actions:
            raise SignalError(f"action {action} is out of range (0..{self.n_actions - 1})")
        if value > 0 and self._confirmed[signal_index] == action:
            return  # nothing new: most feedback repeats what is known
        if value < 0 and self._ruled_out[signal_index, action]:
            return
        if value > 0:
            self._confirmed[signal_index] = action
            self._ruled_out[signal_index, action] = False
            if self.adaptive:
                self._calibrate(signal_index)
        elif value < 0:
            self._ruled_out[signal_index, action] = True
            if self._confirmed[signal_index] == action:
                self._confirmed[signal_index] = -1
        else:
            return
        self._reground(signal_index)

    def _reground(self, i: int) -> None:
        gesture = int(self._gesture[i])
        believed, support = self.meaning(gesture, without=i)
        own = int(self._confirmed[i])
        contradicted = support > 0 and (
            (own >= 0 and own != believed) or bool(self._ruled_out[i, believed])
        )
        if contradicted:
            self._move_out(i, gesture)
        elif own >= 0:
            self._merge_into_older(i)

    def _move_out(self, i: int, gesture: int) -> None:
        """Signal ``i`` is not what its gesture means: the nearest fitting gesture, or a new one."""
        d = self.kind.distances(self._features[i], self.features)
        d[self._gesture[: self.n_signals] == gesture] = np.inf
        own = int(self._confirmed[i])
        for j in np.argsort(d):
            if not d[j] <= self._join_distance():
                break
            candidate = int(self._gesture[j])
            meaning, support = self.meaning(candidate)
            fits = meaning == own if own >= 0 else not self._ruled_out[i, meaning]
            if support > 0 and fits:
                self._gesture[i] = candidate
                self.moves += 1
                return
        self._gesture[i] = self._new_gesture_id()
        self.moves += 1

    def _merge_into_older(self, i: int) -> None:
        """Signal ``i``'s gesture joins an older, near gesture that has the same confirmed meaning.

        Only signal ``i``'s own neighbours are looked at, so a merge costs one distance row.
        """
        gesture = int(self._gesture[i])
        meaning, support = self.meaning(gesture)
        if support == 0:
            return
        labels = self._gesture[: self.n_signals]
        d = self.kind.distances(self._features[i], self.features)
        d[labels >= gesture] = np.inf  # only older gestures
        for j in np.argsort(d)[:8]:
            if not d[j] <= self.merge_threshold:
                return
            candidate = int(labels[j])
            other_meaning, other_support = self.meaning(candidate)
            if other_support > 0 and other_meaning == meaning:
                members = labels == gesture
                labels[members] = candidate
                self.moves += int(members.sum())
                return
