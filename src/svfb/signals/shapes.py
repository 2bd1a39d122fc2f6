"""A library of distinct unistroke shapes for the simulated drawing teacher.

Each shape is a path in the unit square (y up), drawn from its first point to its last;
the direction of drawing is part of the shape, as it is in $1's gesture sets.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _polyline(*corners: tuple[float, float]) -> np.ndarray:
    return np.array(corners, dtype=np.float64)


def _curve(
    fx: Callable[[np.ndarray], np.ndarray],
    fy: Callable[[np.ndarray], np.ndarray],
    start: float,
    stop: float,
    n: int = 96,
) -> np.ndarray:
    t = np.linspace(start, stop, n)
    return np.column_stack((fx(t), fy(t)))


def _star() -> np.ndarray:
    angles = np.pi / 2 + np.arange(6) * 4 * np.pi / 5
    return np.column_stack((0.5 + 0.5 * np.cos(angles), 0.5 + 0.5 * np.sin(angles)))


SHAPES: dict[str, np.ndarray] = {
    "line-right": _polyline((0, 0.5), (1, 0.5)),
    "line-down": _polyline((0.5, 1), (0.5, 0)),
    "hook": np.concatenate(
        (
            _polyline((0.8, 1), (0.8, 0.35)),
            _curve(
                lambda t: 0.5 + 0.3 * np.cos(t), lambda t: 0.35 + 0.35 * np.sin(t), 0, -np.pi, 32
            ),
        )
    ),
    "circle-ccw": _curve(
        lambda t: 0.5 + 0.5 * np.cos(t), lambda t: 0.5 + 0.5 * np.sin(t), np.pi / 2, 2.5 * np.pi
    ),
    "circle-cw": _curve(
        lambda t: 0.5 + 0.5 * np.cos(t), lambda t: 0.5 + 0.5 * np.sin(t), np.pi / 2, -1.5 * np.pi
    ),
    "triangle": _polyline((0, 0), (1, 0), (0.5, 1), (0, 0)),
    "square": _polyline((0, 0), (0, 1), (1, 1), (1, 0), (0, 0)),
    "zigzag": _polyline((0, 1), (0.25, 0), (0.5, 1), (0.75, 0), (1, 1)),
    "check": _polyline((0, 0.5), (0.3, 0), (1, 1)),
    "caret": _polyline((0, 0), (0.5, 1), (1, 0)),
    "vee": _polyline((0, 1), (0.5, 0), (1, 1)),
    "pigtail": _curve(
        lambda t: t / (3 * np.pi) + 0.25 * np.cos(t - np.pi / 2),
        lambda t: 0.5 + 0.35 * np.sin(t - np.pi / 2),
        0,
        3 * np.pi,
    ),
    "star": _star(),
    "spiral": _curve(
        lambda t: 0.5 + (t / (5 * np.pi)) * 0.5 * np.cos(t),
        lambda t: 0.5 + (t / (5 * np.pi)) * 0.5 * np.sin(t),
        0.3,
        5 * np.pi,
    ),
    "s-curve": _curve(
        lambda t: 0.5 - 0.4 * np.sin(2 * np.pi * t),
        lambda t: 1 - t,
        0,
        1,
    ),
    "arrow-right": _polyline((0, 0.5), (1, 0.5), (0.7, 0.75), (1, 0.5), (0.7, 0.25)),
    "x-cross": _polyline((0, 1), (1, 0), (1, 1), (0, 0)),
    "left-bracket": _polyline((0.7, 1), (0.2, 1), (0.2, 0), (0.7, 0)),
    "heart": _curve(
        lambda t: 0.5 + 0.5 * np.sin(t) ** 3,
        lambda t: (
            0.45 + (13 * np.cos(t) - 5 * np.cos(2 * t) - 2 * np.cos(3 * t) - np.cos(4 * t)) / 32
        ),
        np.pi,
        -np.pi,
    ),
    "figure-eight": _curve(
        lambda t: 0.5 + 0.35 * np.sin(2 * t), lambda t: 0.5 + 0.5 * np.cos(t), 0, 2 * np.pi
    ),
}
"""Shape name -> its path (float64 ``[n, 2]``), at least 16 mutually distinct shapes."""

SHAPE_NAMES: tuple[str, ...] = tuple(SHAPES)
