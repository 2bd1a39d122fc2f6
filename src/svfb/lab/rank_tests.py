"""Rank tests for a study's few participants: p-values exact where n is small or values tie.

A study has a handful of participants per condition, and counts such as steps or
negative feedback tie often. The normal approximation of the Wilcoxon and Mann-Whitney
tests is poor there (with 5 per group and ties it gave p = 0.0067 where the exact p is
0.0079), so each test here says which method gave its p-value:

- no ties (and, paired, no zero difference), n up to :data:`EXACT_N`: scipy's exact
  distribution of the statistic;
- ties or zero differences: a permutation test of the same statistic, exact (every
  arrangement enumerated) when there are at most :data:`EXACT_ARRANGEMENTS`, otherwise
  :data:`MONTE_CARLO_RESAMPLES` seeded random arrangements;
- larger n without ties: the normal approximation.

Two-sided p-values count the arrangements whose statistic lies at least as far from its
mean under the null hypothesis as the observed one. Rank statistics use mid-ranks, so
every statistic is a multiple of 1/2 and these comparisons are exact in floating point.
Effect sizes (rank-biserial correlations) come with seeded percentile bootstrap CIs.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

EXACT_N = 50
"""Up to this many pairs (or participants in both groups), a tie-free test uses scipy's exact distribution."""
EXACT_ARRANGEMENTS = 100_000
"""A permutation test enumerates every arrangement when there are at most this many."""
MONTE_CARLO_RESAMPLES = 20_000
"""Random arrangements of a permutation test that cannot enumerate them all."""
BOOTSTRAP_RESAMPLES = 5000
"""Resamples of an effect size's bootstrap CI."""


@dataclass(frozen=True)
class TestResult:
    """A test's statistic, its two-sided p-value and the method that gave it."""

    statistic: float
    p_value: float
    method: str

    __test__ = False  # not a pytest class, whatever its name


def signed_rank_test(first: np.ndarray, second: np.ndarray, seed: int) -> TestResult:
    """Wilcoxon's signed-rank test of paired values; W = min(R+, R-), zero differences dropped."""
    from scipy.stats import rankdata, wilcoxon

    d = np.asarray(first, float) - np.asarray(second, float)
    nonzero = d[d != 0]
    n = nonzero.size
    if n == 0:
        return TestResult(math.nan, math.nan, "none: every difference is zero")
    ranks = rankdata(np.abs(nonzero))
    plus = float(ranks[nonzero > 0].sum())
    statistic = min(plus, float(ranks.sum()) - plus)
    ties = np.unique(np.abs(nonzero)).size < n
    if not ties and n == d.size and n <= EXACT_N:
        p = float(wilcoxon(first, second, method="exact").pvalue)
        return TestResult(statistic, p, "exact (the signed-rank distribution)")
    if not ties and n == d.size:
        p = float(wilcoxon(first, second, method="asymptotic").pvalue)
        return TestResult(statistic, p, "normal approximation")
    centre = float(ranks.sum()) / 2
    if 2**n <= EXACT_ARRANGEMENTS:
        signs = np.array(list(itertools.product((False, True), repeat=n)))
        method = f"exact permutation (all {2**n} sign flips of the non-zero differences)"
    else:
        signs = np.random.default_rng(seed).random((MONTE_CARLO_RESAMPLES, n)) < 0.5
        method = f"permutation ({MONTE_CARLO_RESAMPLES} seeded random sign flips)"
    sums = np.where(signs, ranks, 0.0).sum(axis=1)
    extreme = np.abs(sums - centre) >= abs(plus - centre)
    return TestResult(statistic, _p_value(extreme, 2**n <= EXACT_ARRANGEMENTS), method)


def rank_sum_test(first: np.ndarray, second: np.ndarray, seed: int) -> TestResult:
    """The Mann-Whitney U test of two independent groups; U is the first group's."""
    from scipy.stats import mannwhitneyu, rankdata

    first, second = np.asarray(first, float), np.asarray(second, float)
    n1, n2 = first.size, second.size
    pooled = np.concatenate([first, second])
    ranks = rankdata(pooled)
    statistic = float(ranks[:n1].sum()) - n1 * (n1 + 1) / 2
    ties = np.unique(pooled).size < pooled.size
    if not ties:
        exact = n1 + n2 <= EXACT_N
        how = "exact" if exact else "asymptotic"
        p = float(mannwhitneyu(first, second, alternative="two-sided", method=how).pvalue)
        return TestResult(
            statistic, p, "exact (the U distribution)" if exact else "normal approximation"
        )
    centre = n1 * n2 / 2
    arrangements = math.comb(n1 + n2, n1)
    if arrangements <= EXACT_ARRANGEMENTS:
        chosen = np.array(list(itertools.combinations(range(n1 + n2), n1)), np.int64)
        method = f"exact permutation (all {arrangements} splits into groups of {n1} and {n2})"
    else:
        rng = np.random.default_rng(seed)
        chosen = np.argsort(rng.random((MONTE_CARLO_RESAMPLES, n1 + n2)), axis=1)[:, :n1]
        method = f"permutation ({MONTE_CARLO_RESAMPLES} seeded random splits)"
    u = ranks[chosen].sum(axis=1) - n1 * (n1 + 1) / 2
    extreme = np.abs(u - centre) >= abs(statistic - centre)
    return TestResult(statistic, _p_value(extreme, arrangements <= EXACT_ARRANGEMENTS), method)


def _p_value(extreme: np.ndarray, exact: bool) -> float:
    """The share of arrangements as extreme as the observed one; a Monte Carlo estimate
    counts the observed arrangement among them, so that it is never 0."""
    if exact:
        return float(extreme.mean())
    return float((extreme.sum() + 1) / (extreme.size + 1))


def matched_pairs_rank_biserial_rows(differences: np.ndarray) -> np.ndarray:
    """``(R+ - R-) / (R+ + R-)`` of each row of ``differences`` ``[B, n]``; zeros dropped.

    A zero difference ranks below every non-zero one, so a non-zero difference's rank
    among the non-zero ones is its rank among all less the row's count of zeros.
    """
    from scipy.stats import rankdata

    d = np.atleast_2d(np.asarray(differences, float))
    zeros = (d == 0).sum(axis=1, keepdims=True)
    ranks = rankdata(np.abs(d), axis=1) - zeros
    plus = np.where(d > 0, ranks, 0.0).sum(axis=1)
    minus = np.where(d < 0, ranks, 0.0).sum(axis=1)
    total = plus + minus
    return np.divide(plus - minus, total, out=np.zeros_like(total), where=total > 0)


def rank_biserial_rows(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """``2 U / (n1 n2) - 1`` of each row pair of ``first`` ``[B, n1]`` and ``second`` ``[B, n2]``."""
    from scipy.stats import rankdata

    a, b = np.atleast_2d(first), np.atleast_2d(second)
    n1, n2 = a.shape[1], b.shape[1]
    ranks = rankdata(np.concatenate([a, b], axis=1), axis=1)
    u = ranks[:, :n1].sum(axis=1) - n1 * (n1 + 1) / 2
    return 2.0 * u / (n1 * n2) - 1.0


def paired_effect_ci(first: np.ndarray, second: np.ndarray, seed: int) -> tuple[float, float]:
    """95% percentile bootstrap CI of the matched-pairs rank-biserial correlation (pairs resampled)."""
    d = np.asarray(first, float) - np.asarray(second, float)
    if d.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    rows = d[rng.integers(0, d.size, (BOOTSTRAP_RESAMPLES, d.size))]
    low, high = np.quantile(matched_pairs_rank_biserial_rows(rows), [0.025, 0.975])
    return (float(low), float(high))


def independent_effect_ci(first: np.ndarray, second: np.ndarray, seed: int) -> tuple[float, float]:
    """95% percentile bootstrap CI of the rank-biserial correlation (each group resampled)."""
    a, b = np.asarray(first, float), np.asarray(second, float)
    if a.size == 0 or b.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    rows_a = a[rng.integers(0, a.size, (BOOTSTRAP_RESAMPLES, a.size))]
    rows_b = b[rng.integers(0, b.size, (BOOTSTRAP_RESAMPLES, b.size))]
    low, high = np.quantile(rank_biserial_rows(rows_a, rows_b), [0.025, 0.975])
    return (float(low), float(high))
