"""The statistics of per-run values against hand-computed cases."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from svfb.stats import (
    Resamples,
    _resampled_slice_means,
    bootstrap_ci,
    interquartile_mean,
    summarize,
)


def test_iqm_by_hand():
    assert interquartile_mean(np.array([1.0, 2, 3, 4, 5, 6, 7, 100])) == pytest.approx(4.5)
    assert interquartile_mean(np.array([1.0, 2, 3, np.inf])) == pytest.approx(2.5)


def test_summary_counts_unconverged_runs_as_infinite():
    s = summarize(np.array([10.0, 20, 30, np.nan]))
    assert s.n == 4 and s.n_converged == 3
    assert s.median == 25 and math.isinf(s.maximum)
    assert s.median_ci[0] <= 25 <= s.median_ci[1]
    assert s.as_dict()["max"] is None


def test_bootstrap_interval_covers_the_median_of_a_tight_sample():
    rng = np.random.default_rng(0)
    values = rng.normal(100, 5, size=400)
    s = summarize(values)
    assert s.median_ci[0] < np.median(values) < s.median_ci[1]
    assert s.median_ci[1] - s.median_ci[0] < 3  # 95% CI of a median of 400 N(100, 5): width ~1.5


def test_bootstrap_interval_of_the_mean_of_two_values_by_hand():
    # Resamples of (1, 2) have mean 1 (1/4), 1.5 (1/2) or 2 (1/4): the 2.5% and 97.5%
    # percentiles of 2000 of them are 1 and 2 unless fewer than 50 fall at either end,
    # about 14 standard deviations away.
    low, high = bootstrap_ci(np.array([1.0, 2.0]), np.mean, np.random.default_rng(0))
    assert (low, high) == (1.0, 2.0)
    assert math.isnan(bootstrap_ci(np.array([]), np.mean, np.random.default_rng(0))[0])


def test_resampled_medians_and_iqms_are_the_sorts_bit_for_bit():
    rng = np.random.default_rng(1)
    values = np.concatenate([rng.integers(0, 5, 30).astype(float), [np.inf, np.inf, 0.1]])
    resamples = Resamples.draw(values.size, seed=2, n_resamples=300)
    n = values.size
    for indices, lo, hi in ((resamples.median, (n - 1) // 2, n // 2 + 1), (resamples.iqm, 8, 25)):
        expected = np.sort(values[indices], axis=1)[:, lo:hi].mean(axis=1)
        np.testing.assert_array_equal(_resampled_slice_means(values, indices, lo, hi), expected)


def test_the_statistics_import_no_numba():
    code = "import sys, svfb.stats; print('numba' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
