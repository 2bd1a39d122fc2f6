"""svfb.lab.rank_tests: exact p-values worked by hand, with ties, and the method named."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from svfb.lab.analysis import independent_comparison, paired_comparison
from svfb.lab.export import study_tables
from svfb.lab.outcomes import taught_conditions
from svfb.lab.rank_tests import (
    matched_pairs_rank_biserial_rows,
    rank_biserial_rows,
    rank_sum_test,
    signed_rank_test,
)


def test_separated_groups_without_ties_get_the_exact_u_distribution():
    # 1, 2, 3 against 4, 5, 6: of the C(6, 3) = 20 equally likely splits, only this one
    # and its mirror image are as extreme, so p = 2 / 20.
    result = rank_sum_test(np.array([1, 2, 3]), np.array([4, 5, 6]), seed=0)
    assert result.statistic == 0.0
    # scipy sums the exact distribution's terms (at most 20 here), one rounding each.
    assert result.p_value == pytest.approx(2 / 20, rel=20 * np.finfo(float).eps)
    assert result.method == "exact (the U distribution)"


def test_separated_groups_of_five_with_ties_get_the_exact_permutation_p():
    # Ties within each group, none between them: still only 2 of the C(10, 5) = 252
    # splits are as extreme, p = 2/252 = 0.00794 (the normal approximation with the tie
    # correction says about 0.0067).
    result = rank_sum_test(np.array([1, 1, 2, 2, 3]), np.array([4, 5, 5, 6, 6]), seed=0)
    assert result.statistic == 0.0
    assert result.p_value == 2 / 252  # a share of enumerated splits: exact
    assert result.method == "exact permutation (all 252 splits into groups of 5 and 5)"


def test_ties_across_groups_by_enumeration():
    # 1, 2, 2 against 2, 3, 3. Mid-ranks of the pooled 1, 2, 2, 2, 3, 3: 1, 3, 3, 3, 5.5,
    # 5.5; the first group's rank sum is 7, U = 7 - 6 = 1, |U - 4.5| = 3.5. Rank sums of
    # the 20 splits, by hand: a split is as extreme when its rank sum is at most 7.5 or at
    # least 13.5 (U <= 1 or U >= 8): {1,3,3} three ways (7) and {3,5.5,5.5} three ways (14),
    # {1, 5.5, 5.5} is 12 (U = 6, not extreme). So p = 6/20.
    first, second = np.array([1, 2, 2]), np.array([2, 3, 3])
    result = rank_sum_test(first, second, seed=0)
    assert result.statistic == 1.0
    assert result.p_value == 6 / 20
    assert result.method.startswith("exact permutation")


def test_paired_differences_all_of_one_sign_by_hand():
    # Differences 1, 2, 3, 4, 5: of the 2^5 = 32 sign patterns only all-plus and
    # all-minus are as extreme: p = 2/32, the exact signed-rank distribution.
    first = np.array([2.0, 4, 6, 8, 10])
    result = signed_rank_test(first, first / 2, seed=0)
    assert result.statistic == 0.0
    # scipy sums the exact distribution's terms (at most 32 here), one rounding each.
    assert result.p_value == pytest.approx(2 / 32, rel=32 * np.finfo(float).eps)
    assert result.method == "exact (the signed-rank distribution)"


def test_paired_ties_and_zeros_by_enumerating_sign_flips():
    # Differences 1, 1, 2, 0: the zero is dropped; mid-ranks of 1, 1, 2 are 1.5, 1.5, 3,
    # R+ = 6 of 6, centre 3. Of the 8 sign flips only all-plus (6) and all-minus (0) are
    # 3 from the centre: p = 2/8.
    result = signed_rank_test(np.array([3, 3, 4, 5]), np.array([2, 2, 2, 5]), seed=0)
    assert result.statistic == 0.0
    assert result.p_value == 2 / 8
    assert result.method == "exact permutation (all 8 sign flips of the non-zero differences)"


def brute_force_sign_flip_p(d: np.ndarray) -> float:
    """Plain enumeration: every sign pattern of the non-zero differences, mid-ranks."""
    from scipy.stats import rankdata

    nonzero = d[d != 0]
    ranks = rankdata(np.abs(nonzero))
    observed = ranks[nonzero > 0].sum()
    centre = ranks.sum() / 2
    patterns = list(itertools.product((0, 1), repeat=nonzero.size))
    extreme = sum(
        abs(sum(r for r, s in zip(ranks, p, strict=True) if s) - centre) >= abs(observed - centre)
        for p in patterns
    )
    return extreme / len(patterns)


@pytest.mark.parametrize("seed", range(5))
def test_sign_flips_agree_with_plain_enumeration(seed):
    rng = np.random.default_rng(seed)
    first, second = rng.integers(0, 4, 7), rng.integers(0, 4, 7)
    if not np.any(first != second):
        pytest.skip("every difference is zero")
    result = signed_rank_test(first, second, seed=0)
    if result.method.startswith("exact permutation"):
        assert result.p_value == brute_force_sign_flip_p((first - second).astype(float))


def test_many_tied_pairs_fall_back_to_seeded_random_sign_flips():
    rng = np.random.default_rng(3)
    first, second = rng.integers(0, 3, 30), rng.integers(0, 3, 30)
    a = signed_rank_test(first, second, seed=11)
    b = signed_rank_test(first, second, seed=11)
    assert a == b and a.method == "permutation (20000 seeded random sign flips)"
    assert 0 < a.p_value <= 1


def test_effect_sizes_row_by_row_by_hand():
    # Differences 3, -1, 2, 0 (zero dropped): ranks 3, 1, 2, r = (5 - 1) / 6.
    rows = matched_pairs_rank_biserial_rows(np.array([[3.0, -1, 2, 0], [0, 0, 0, 0]]))
    assert rows.tolist() == pytest.approx([4 / 6, 0.0])
    # 1, 2 against 3: U = 0, r = -1; 3 against 1, 2: U = 2 = n1 n2, r = +1.
    assert rank_biserial_rows(np.array([[1.0, 2]]), np.array([[3.0]])).tolist() == [-1.0]
    assert rank_biserial_rows(np.array([[3.0]]), np.array([[1.0, 2]])).tolist() == [1.0]


def test_comparisons_name_their_method_and_bound_their_effect_size():
    paired = paired_comparison(
        "steps", ("a", "b"), np.array([2, 4, 6, 8]), np.array([1, 2, 3, 4]), 4
    )
    assert paired.method == "exact (the signed-rank distribution)"
    assert paired.as_dict()["p_method"] == paired.method
    low, high = paired.rank_biserial_ci
    assert low <= paired.rank_biserial <= high  # every pair goes one way: r = 1
    assert (low, high) == (1.0, 1.0)
    group = independent_comparison("steps", ("a", "b"), np.array([1, 1, 2]), np.array([4, 4, 5]), 4)
    assert group.method.startswith("exact permutation") and group.p_value == 2 / 20
    assert group.as_dict()["rank_biserial_ci95"] == [-1.0, -1.0]
    again = independent_comparison("steps", ("a", "b"), np.array([1, 1, 2]), np.array([4, 4, 5]), 4)
    assert again == group  # seeded


def test_a_condition_started_but_never_taught_is_not_converged(study):
    pid = study.enroll("dana").participant
    study.record_consent(pid, True)
    study.start_condition(pid, 0)  # and nothing taught
    taught = taught_conditions(study)
    rows = study_tables(study, taught)["participant_conditions"]
    assert rows["taught"] == [False]
    assert rows["converged"] == [None] and rows["steps_to_convergence"] == [None]
    assert rows["steps"] == [0.0] and rows["finished"] == [False]
