"""Statistics of per-run values: summaries, the interquartile mean and bootstrap intervals.

In the manner of rliable (Agarwal et al., 2021): medians and IQMs with percentile
bootstrap confidence intervals, never means alone. Numpy only, but for one loop over
the resamples that numba compiles on first use (``import svfb.stats`` loads no numba).
A run that did not converge is NaN in the values and counts as +inf.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class Summary:
    """A distribution over runs. Runs that did not converge count as +inf."""

    n: int
    n_converged: int
    median: float
    median_ci: tuple[float, float]
    iqm: float
    iqm_ci: tuple[float, float]
    mean: float
    maximum: float

    def as_dict(self) -> dict[str, object]:
        def clean(x: float) -> float | None:
            return None if not np.isfinite(x) else float(x)

        return {
            "n": self.n,
            "converged": self.n_converged,
            "median": clean(self.median),
            "median_ci95": [clean(self.median_ci[0]), clean(self.median_ci[1])],
            "iqm": clean(self.iqm),
            "iqm_ci95": [clean(self.iqm_ci[0]), clean(self.iqm_ci[1])],
            "mean": clean(self.mean),
            "max": clean(self.maximum),
        }


def interquartile_mean(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Mean of the middle 50% of values (the IQM of Agarwal et al., 2021).

    Args:
        values: samples; +inf is allowed and sorts last.
        axis: the axis to reduce.

    Returns:
        The IQM along ``axis``; +inf if an infinite value falls in the middle half.
    """
    ordered = np.sort(values, axis=axis)
    n = ordered.shape[axis]
    lo, hi = int(np.floor(n * 0.25)), int(np.ceil(n * 0.75))
    middle = np.take(ordered, np.arange(lo, max(hi, lo + 1)), axis=axis)
    with np.errstate(invalid="ignore"):
        return middle.mean(axis=axis)


class Statistic(Protocol):
    """A statistic of each row of a ``[B, n]`` array of resamples: ``[B]`` values."""

    def __call__(self, samples: np.ndarray, /, *, axis: int) -> Any: ...


def bootstrap_ci(
    values: np.ndarray,
    statistic: Statistic,
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic(samples, axis=1)``.

    Args:
        values: the samples (1-D).
        statistic: a function of ``(array [B, n], axis)`` returning ``[B]``.
        rng: the source of resampling indices.
        n_resamples: bootstrap resamples.
        confidence: the interval's coverage.

    Returns:
        (low, high). Quantiles are taken without interpolation so that +inf stays +inf.
    """
    values = np.asarray(values, float)
    if values.size == 0:
        return (np.nan, np.nan)
    resamples = values[rng.integers(0, values.size, size=(n_resamples, values.size))]
    return _percentile_interval(statistic(resamples, axis=1), confidence)


def _percentile_interval(stats: np.ndarray, confidence: float) -> tuple[float, float]:
    """The central ``confidence`` interval of ``stats``, its ends values of ``stats``."""
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(stats, [tail, 1.0 - tail], method="inverted_cdf")
    return float(low), float(high)


@dataclass(frozen=True)
class Resamples:
    """The bootstrap resample indices a seed gives for ``n`` samples, drawn once.

    Every statistic of the same size and seed (the columns of one cell, or cells of a
    study) reuses them: they are exactly the indices :func:`summarize` has always drawn,
    the median's first and the IQM's second, so sharing them changes no number.
    """

    median: np.ndarray  # int64 [B, n]
    iqm: np.ndarray  # int64 [B, n]

    @classmethod
    def draw(cls, n: int, seed: int = 0, n_resamples: int = 2000) -> Resamples:
        """Draw the indices.

        Args:
            n: the number of samples resampled.
            seed: the seed of the resampling.
            n_resamples: resamples per statistic.

        Returns:
            The median's and the IQM's ``[n_resamples, n]`` indices.
        """
        rng = np.random.default_rng(seed)
        median = rng.integers(0, n, size=(n_resamples, n))
        return cls(median, rng.integers(0, n, size=(n_resamples, n)))

    @property
    def n(self) -> int:
        return int(self.median.shape[1])


def summarize(
    values: np.ndarray,
    seed: int = 0,
    n_resamples: int = 2000,
    resamples: Resamples | None = None,
) -> Summary:
    """Median, IQM (each with a 95% bootstrap CI), mean and maximum of per-run values.

    Args:
        values: one value per run; NaN marks a run that did not converge and is
            counted as +inf, so a median is finite only if most runs converged.
        seed: seed of the bootstrap resampling.
        n_resamples: bootstrap resamples.
        resamples: the indices ``Resamples.draw(len(values), seed, n_resamples)`` gives,
            if already drawn (then ``seed`` and ``n_resamples`` are not used).

    Returns:
        The summary; every figure NaN for no values.
    """
    values = np.asarray(values, float)
    n_converged = int(np.sum(~np.isnan(values)))
    as_inf = np.where(np.isnan(values), np.inf, values)
    if values.size == 0:
        nan = float("nan")
        return Summary(0, 0, nan, (nan, nan), nan, (nan, nan), nan, nan)
    if resamples is None:
        resamples = Resamples.draw(values.size, seed, n_resamples)
    elif resamples.n != values.size:
        raise ValueError(f"resamples are for {resamples.n} values, got {values.size}")
    n = values.size
    iqm_lo, iqm_hi = int(np.floor(n * 0.25)), int(np.ceil(n * 0.75))
    median_ci = _percentile_interval(
        _resampled_slice_means(as_inf, resamples.median, (n - 1) // 2, n // 2 + 1), 0.95
    )
    iqm_ci = _percentile_interval(
        _resampled_slice_means(as_inf, resamples.iqm, iqm_lo, max(iqm_hi, iqm_lo + 1)), 0.95
    )
    return Summary(
        n=int(n),
        n_converged=n_converged,
        median=float(np.median(as_inf)),
        median_ci=median_ci,
        iqm=float(interquartile_mean(as_inf)),
        iqm_ci=iqm_ci,
        mean=float(np.mean(as_inf)),
        maximum=float(np.max(as_inf)),
    )


def summarize_many(
    columns: Mapping[str, np.ndarray], seed: int = 0, n_resamples: int = 2000
) -> dict[str, Summary]:
    """:func:`summarize` of each column, drawing the resample indices once per column length.

    Equal to calling :func:`summarize` on each column with the same seed.

    Args:
        columns: per-run values by name.
        seed: seed of the bootstrap resampling.
        n_resamples: bootstrap resamples.

    Returns:
        The summary of each column, by name.
    """
    drawn: dict[int, Resamples] = {}
    summaries: dict[str, Summary] = {}
    for name, values in columns.items():
        n = int(np.size(values))
        if n and n not in drawn:
            drawn[n] = Resamples.draw(n, seed, n_resamples)
        summaries[name] = summarize(values, resamples=drawn.get(n))
    return summaries


_RESAMPLE_BLOCK_VALUES = 1 << 20
"""Resamples are sorted a block at a time, holding at most this many middle values."""


def _resampled_slice_means(values: np.ndarray, indices: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """``np.sort(values[indices], axis=1)[:, lo:hi].mean(axis=1)``, without the sort.

    A resample is a multiset of the values, so counting how often it draws each rank of
    the sorted values gives its sorted order in one linear pass. The mean is numpy's own
    over the same contiguous rows, so the result is bit for bit the sort's: the median
    (the middle one or two) and the IQM (the middle half) of each resample.
    """
    sorted_slices = _compiled_sorted_slices()
    order = np.argsort(values, kind="stable")
    rank = np.empty(values.size, np.int64)
    rank[order] = np.arange(values.size)
    ordered = values[order]
    stats = np.empty(len(indices))
    rows_per_block = max(1, min(len(indices), _RESAMPLE_BLOCK_VALUES // (hi - lo)))
    middle = np.empty((rows_per_block, hi - lo))
    for first in range(0, len(indices), rows_per_block):
        block = indices[first : first + rows_per_block]
        rows = middle[: len(block)]
        sorted_slices(block, rank, ordered, lo, rows)
        stats[first : first + len(block)] = rows.mean(axis=1)
    return stats


@functools.cache
def _compiled_sorted_slices() -> Callable[..., None]:
    from numba import njit

    import svfb.compiled  # noqa: F401  (points numba's cache at its folder first)

    return njit(cache=True, nogil=True)(_sorted_slices)


def _sorted_slices(
    indices: np.ndarray, rank: np.ndarray, ordered: np.ndarray, lo: int, out: np.ndarray
) -> None:
    """Row ``b`` of ``out``: positions ``lo..`` of the sorted resample ``indices[b]``."""
    n = rank.shape[0]
    width = out.shape[1]
    drawn = np.zeros(n, np.int64)
    for b in range(indices.shape[0]):
        drawn[:] = 0
        for j in range(indices.shape[1]):
            drawn[rank[indices[b, j]]] += 1
        position = 0
        written = 0
        for k in range(n):
            c = drawn[k]
            if c == 0:
                continue
            # Copies of ordered[k] fill sorted positions position..position+c-1.
            start = max(position, lo)
            stop = min(position + c, lo + width)
            for _ in range(start, stop):
                out[b, written] = ordered[k]
                written += 1
            position += c
            if position >= lo + width:
                break
