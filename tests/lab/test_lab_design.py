"""Balanced Latin squares and least-filled assignment: the balance properties, exactly."""

from __future__ import annotations

from collections import Counter

import pytest

from svfb.lab.design import least_filled, williams_square


@pytest.mark.parametrize("n", range(1, 10))
def test_each_condition_in_each_position_equally_often(n):
    rows = williams_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for position in range(n):
        counts = Counter(row[position] for row in rows)
        assert set(counts) == set(range(n))
        assert len(set(counts.values())) == 1


@pytest.mark.parametrize("n", range(2, 10))
def test_each_ordered_pair_adjacent_equally_often(n):
    rows = williams_square(n)
    pairs = Counter((row[i], row[i + 1]) for row in rows for i in range(n - 1))
    expected = 1 if n % 2 == 0 else 2
    assert pairs == {(a, b): expected for a in range(n) for b in range(n) if a != b}


def test_the_square_of_four_by_hand():
    assert williams_square(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]


def test_least_filled_picks_a_smallest_count_reproducibly():
    assert least_filled([3, 1, 2], seed=0, draw=5) == 1
    picks = [least_filled([2, 0, 0, 2, 0], seed=7, draw=d) for d in range(40)]
    assert set(picks) == {1, 2, 4}
    assert picks == [least_filled([2, 0, 0, 2, 0], seed=7, draw=d) for d in range(40)]
    assert picks != [least_filled([2, 0, 0, 2, 0], seed=8, draw=d) for d in range(40)]
