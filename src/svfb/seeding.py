"""Seeds: one integer seed gives every run its own reproducible random streams.

Each run draws from a splitmix64 stream that lives in a one-element array. Keeping the
generator this small and explicit is what lets the compiled engine, the same code run
uncompiled, the interactive session and the test oracle consume identical streams,
whatever thread a run lands on.
"""

from __future__ import annotations

import numpy as np

from svfb.compiled import step_function

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


@step_function
def uniform(stream: np.ndarray) -> float:
    """Advance a splitmix64 stream (``uint64[1]``) and return a float in [0, 1)."""
    z = stream[0] + _GOLDEN
    stream[0] = z
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    z = z ^ (z >> _S31)
    return float(z >> _S11) * _TO_UNIT


@step_function
def below(stream: np.ndarray, n: int) -> int:
    """A uniform integer in ``[0, n)``."""
    return min(int(uniform(stream) * n), n - 1)


def run_seed_sequences(seed: int, n_runs: int) -> list[np.random.SeedSequence]:
    """Independent seed sequences, one per run; run ``i`` is the same whatever ``n_runs`` is."""
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    return np.random.SeedSequence(seed).spawn(n_runs)


def stream_from(sequence: np.random.SeedSequence) -> np.ndarray:
    """A fresh in-engine stream (``uint64[1]``) drawn from a run's seed sequence."""
    return sequence.generate_state(1, np.uint64).copy()
