"""How good signals and groundings are: nearest-neighbour accuracy and the adjusted Rand index.

Signal quality follows Grizou: the accuracy of a 1-nearest-neighbour classifier that is
given the true meanings, so a grounding's results can be set against "no task below 60%
accuracy, fast above 90%".
"""

from __future__ import annotations

import numpy as np

from svfb.signals.kinds import SignalKind


def adjusted_rand_index(truth: np.ndarray, found: np.ndarray) -> float:
    """The adjusted Rand index (Hubert & Arabie, 1985) of two labellings of the same items.

    1 for identical partitions (whatever the label names), about 0 for chance agreement.
    Two labellings that each put every item in one cluster, or each in its own, give 1.
    """
    truth = np.asarray(truth)
    found = np.asarray(found)
    if truth.shape != found.shape or truth.ndim != 1:
        raise ValueError("the two labellings must be 1-D and of one length")
    n = truth.size
    if n < 2:
        return 1.0
    _, t = np.unique(truth, return_inverse=True)
    _, f = np.unique(found, return_inverse=True)
    table = np.zeros((t.max() + 1, f.max() + 1), np.int64)
    np.add.at(table, (t, f), 1)

    def pairs(x: np.ndarray) -> float:
        return float(np.sum(x * (x - 1)) / 2)

    index = pairs(table)
    rows, cols = pairs(table.sum(axis=1)), pairs(table.sum(axis=0))
    expected = rows * cols / (n * (n - 1) / 2)
    best = (rows + cols) / 2
    if best == expected:
        return 1.0
    return (index - expected) / (best - expected)


def nearest_neighbour_accuracy(kind: SignalKind, features: np.ndarray, labels: np.ndarray) -> float:
    """Leave-one-out accuracy of a 1-nearest-neighbour classifier given the true ``labels``."""
    labels = np.asarray(labels)
    n = len(labels)
    if n < 2:
        raise ValueError("nearest-neighbour accuracy needs at least two signals")
    correct = 0
    for i in range(n):
        d = kind.distances(features[i], features)
        d[i] = np.inf
        correct += int(labels[int(np.argmin(d))] == labels[i])
    return correct / n
