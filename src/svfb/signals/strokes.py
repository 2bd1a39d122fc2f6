"""Drawn strokes as guidance signals: validation, $1-style normalisation, shape features.

A stroke is a list of ``(x, y)`` points with timestamps. It is resampled to evenly
spaced points along its path (so point count and drawing speed do not matter), optionally
smoothed along it (a shaky hand's jitter averages out), centred,
scaled to unit size, and compared point by point after the best of a few small rotations
(so a slightly tilted drawing still matches, but a line drawn left still differs from
one drawn right). A few whole-shape features (closedness, straightness, turning) are
appended to the points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from svfb.errors import SignalError

MAX_POINTS = 10_000
"""The most points one stroke may have (a pen at 240 Hz for 40 seconds)."""
MIN_POINTS = 2


@dataclass(frozen=True)
class Stroke:
    """One drawn stroke: ``points`` float64 ``[n, 2]`` and ``times`` float64 ``[n]`` in seconds."""

    points: np.ndarray
    times: np.ndarray

    @classmethod
    def parse(cls, points: Any, times: Any = None) -> Stroke:
        """Check raw points (and timestamps, default 60 Hz) and build a stroke.

        Raises:
            SignalError: with a one-line reason, for anything that is not a usable stroke.
        """
        if isinstance(points, str | bytes) or not hasattr(points, "__len__"):
            raise SignalError(
                f"a stroke's points must be a list of (x, y) pairs, got {type(points).__name__}"
            )
        n = len(points)
        if n < MIN_POINTS:
            raise SignalError(f"a stroke needs at least {MIN_POINTS} points, got {n}")
        if n > MAX_POINTS:
            raise SignalError(f"a stroke may have at most {MAX_POINTS} points, got {n}")
        try:
            xy = np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError):
            raise SignalError("a stroke's points must be numbers, as (x, y) pairs") from None
        if xy.ndim != 2 or xy.shape[1] != 2:
            raise SignalError(f"a stroke's points must be (x, y) pairs, got shape {xy.shape}")
        if not np.all(np.isfinite(xy)):
            raise SignalError("a stroke's points must be finite numbers (no NaN or infinity)")
        if times is None:
            t = np.arange(n, dtype=np.float64) / 60.0
        else:
            if isinstance(times, str | bytes) or not hasattr(times, "__len__"):
                raise SignalError("a stroke's timestamps must be a list of numbers")
            try:
                t = np.asarray(times, dtype=np.float64)
            except (TypeError, ValueError):
                raise SignalError("a stroke's timestamps must be numbers") from None
            if t.shape != (n,):
                raise SignalError(f"a stroke has {n} points but {t.size} timestamps")
            if not np.all(np.isfinite(t)):
                raise SignalError("a stroke's timestamps must be finite numbers")
            if np.any(np.diff(t) < 0):
                raise SignalError("a stroke's timestamps must not go backwards")
        if np.max(np.ptp(xy, axis=0)) <= 0.0:
            raise SignalError("a stroke must move: all its points are the same")
        return cls(xy, t)


def resample(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced along the path of ``points`` ($1's first step)."""
    steps = np.sqrt(np.sum(np.diff(points, axis=0) ** 2, axis=1))
    along = np.concatenate(([0.0], np.cumsum(steps)))
    targets = np.linspace(0.0, along[-1], n)
    return np.column_stack(
        (np.interp(targets, along, points[:, 0]), np.interp(targets, along, points[:, 1]))
    )


_DENSE = 128
"""Points a stroke is resampled to before it is smoothed."""


def smooth(points: np.ndarray, width: float) -> np.ndarray:
    """The path of ``points`` smoothed by a Gaussian along it, ``width`` its standard
    deviation as a share of the path's length, at :data:`_DENSE` evenly spaced points.

    The path is extended past each end by its point reflection there, so a straight end
    stays straight and in place (padding with the end point would pull the ends inward).
    """
    dense = resample(points, _DENSE)
    sigma = width * (_DENSE - 1)
    reach = max(1, int(np.ceil(3.0 * sigma)))
    reach = min(reach, _DENSE - 1)
    kernel = np.exp(-0.5 * (np.arange(-reach, reach + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    head = 2.0 * dense[0] - dense[reach:0:-1]
    tail = 2.0 * dense[-1] - dense[-2 : -reach - 2 : -1]
    padded = np.concatenate((head, dense, tail))
    return np.column_stack(
        (np.convolve(padded[:, 0], kernel, "valid"), np.convolve(padded[:, 1], kernel, "valid"))
    )


def normalise(points: np.ndarray) -> np.ndarray:
    """Centred on its centroid and scaled to unit root-mean-square radius.

    Uniform scaling (not $1's squaring of the bounding box) keeps a straight line a line.
    """
    centred = points - points.mean(axis=0)
    radius = np.sqrt(np.mean(np.sum(centred**2, axis=1)))
    return centred / radius


def shape_features(path: np.ndarray) -> np.ndarray:
    """Closedness, straightness and total signed turning (in turns) of a resampled path."""
    steps = np.diff(path, axis=0)
    length = float(np.sum(np.sqrt(np.sum(steps**2, axis=1))))
    gap = float(np.hypot(*(path[-1] - path[0])))
    closedness = 1.0 - min(1.0, gap / max(length, 1e-12))
    extent = float(np.hypot(*np.ptp(path, axis=0)))
    straightness = min(1.0, extent / max(length, 1e-12))
    headings = np.arctan2(steps[:, 1], steps[:, 0])
    turns = np.diff(headings)
    turns = (turns + np.pi) % (2 * np.pi) - np.pi
    turning = float(np.sum(turns)) / (2 * np.pi)
    return np.array([closedness, straightness, np.tanh(turning / 2.0)])


class StrokeKind:
    """Unistroke drawings compared $1-style.

    Args:
        n_points: points each stroke is resampled to.
        max_rotation: the largest tilt (degrees) forgiven when two strokes are compared.
        rotation_steps: tilts tried in ``[-max_rotation, max_rotation]`` (odd, includes 0).
        feature_weight: weight of the whole-shape features against the points.
        smoothing: the standard deviation of a Gaussian smoothing along the path, as a
            share of its length (0: none). Jitter on every point is independent noise:
            on a densely drawn stroke it makes the path wiggle, which moves the resampled
            points and stretches the path's length; smoothing averages it out.
    """

    name = "strokes"

    def __init__(
        self,
        n_points: int = 32,
        max_rotation: float = 25.0,
        rotation_steps: int = 7,
        feature_weight: float = 0.5,
        smoothing: float = 0.0,
    ) -> None:
        if n_points < 8:
            raise SignalError(f"strokes must be resampled to at least 8 points, got {n_points}")
        if rotation_steps < 1 or rotation_steps % 2 == 0:
            raise SignalError(f"rotation_steps must be odd and positive, got {rotation_steps}")
        if not 0.0 <= smoothing <= 0.25:
            raise SignalError(
                f"smoothing must be in [0, 0.25] of a stroke's length, got {smoothing}"
            )
        self.smoothing = float(smoothing)
        self.n_points = n_points
        self.feature_weight = feature_weight
        self.feature_size = 2 * n_points + 3
        angles = np.radians(np.linspace(-max_rotation, max_rotation, rotation_steps))
        self._cos, self._sin = np.cos(angles), np.sin(angles)

    @classmethod
    def denoised(cls) -> StrokeKind:
        """Strokes compared for a shaky hand: smoothed along 4% of their length (jitter
        averaged over about a resampled point either side, while a corner that spans a
        tenth of the stroke survives); tilts forgiven as by default. (Forgiving tilts up to
        45 degrees as well would bring the heart and the triangle within 0.28 of each other.)"""
        return cls(smoothing=0.04)

    def features(self, raw: Any) -> np.ndarray:
        """Features of a :class:`Stroke` (build one with :meth:`Stroke.parse` to give
        timestamps), or of bare points."""
        stroke = raw if isinstance(raw, Stroke) else Stroke.parse(raw)
        points = stroke.points
        if self.smoothing > 0.0:
            points = smooth(points, self.smoothing)
        path = normalise(resample(points, self.n_points))
        scaled = path.ravel() / np.sqrt(self.n_points)
        return np.concatenate((scaled, self.feature_weight * shape_features(path)))

    def distances(self, query: np.ndarray, exemplars: np.ndarray) -> np.ndarray:
        """Root-mean-square point distance after the best small rotation, plus feature gaps."""
        n = self.n_points
        if exemplars.shape[0] == 0:
            return np.zeros(0)
        xy = query[: 2 * n].reshape(n, 2)
        x, y = xy[:, 0], xy[:, 1]
        points = exemplars[:, : 2 * n].reshape(-1, n, 2)
        # Squared distances from direct differences, each tilt of the query in turn: the
        # expanded form |q|^2 + |p|^2 - 2 q.p cancels catastrophically for near-equal
        # strokes (the square root of a rounding error, which differs from CPU to CPU).
        squared = np.full(exemplars.shape[0], np.inf)
        for cos, sin in zip(self._cos, self._sin, strict=True):
            dx = points[:, :, 0] - (cos * x - sin * y)
            dy = points[:, :, 1] - (sin * x + cos * y)
            np.minimum(
                squared, np.einsum("ij,ij->i", dx, dx) + np.einsum("ij,ij->i", dy, dy), out=squared
            )
        gaps = exemplars[:, 2 * n :] - query[2 * n :]
        squared += np.einsum("ij,ij->i", gaps, gaps)
        return np.sqrt(squared)
