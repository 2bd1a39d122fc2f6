"""Counterbalancing: balanced Latin squares for within-subject orders, least-filled groups between subjects.

A Williams design orders ``n`` conditions so that each appears in each position equally
often and, for even ``n``, each ordered pair of conditions is adjacent equally often; for
odd ``n`` the square and its mirror image together have that property.
"""

from __future__ import annotations

import random
from collections.abc import Sequence


def williams_square(n: int) -> list[list[int]]:
    """The rows (participant orders) of a balanced Latin square of ``n`` conditions.

    Returns ``n`` rows for even ``n`` and ``2n`` rows (the square and its reversed rows)
    for odd ``n``; each row is a permutation of ``0..n-1``.
    """
    if n < 1:
        raise ValueError(f"a Latin square needs at least one condition, got {n}")
    # The first row runs 0, 1, n-1, 2, n-2, ...; each later row adds 1 modulo n.
    first = [0]
    low, high = 1, n - 1
    for position in range(1, n):
        if position % 2 == 1:
            first.append(low)
            low += 1
        else:
            first.append(high)
            high -= 1
    rows = [[(c + shift) % n for c in first] for shift in range(n)]
    if n % 2 == 1:
        rows += [list(reversed(row)) for row in rows]
    return rows


def least_filled(counts: Sequence[int], seed: int, draw: int) -> int:
    """The index of a smallest count; ties are broken by a draw seeded by ``(seed, draw)``.

    ``draw`` should be the number of assignments made so far, so the same study gets the
    same assignments whatever process makes them.
    """
    if not counts:
        raise ValueError("nothing to assign to")
    smallest = min(counts)
    tied = [i for i, c in enumerate(counts) if c == smallest]
    return random.Random(f"svfb-lab:{seed}:{draw}").choice(tied)


def lowest_least_filled(counts: Sequence[int]) -> int:
    """The first index of a smallest count: rows of a square are filled in their order."""
    return min(range(len(counts)), key=lambda i: (counts[i], i))


def assignment_arms(design: str, n_conditions: int) -> list[list[int]]:
    """What participants are assigned to: Latin-square orders (within) or single conditions (between)."""
    if design == "within":
        return williams_square(n_conditions)
    return [[i] for i in range(n_conditions)]
