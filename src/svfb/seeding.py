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


@step_function
def counter_uniform(key: np.uint64, i: int) -> float:
    """Draw ``i`` (from 0) of a counter-based table: ``to_unit(counter_words(key, n))[i]``.

    The compiled engine draws a run's trial starts this way, one as each trial begins,
    instead of holding every run's table of them.
    """
    z = key + np.uint64(i + 1) * _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    z = z ^ (z >> _S31)
    return float(z >> _S11) * _TO_UNIT


def mix64(x: np.ndarray) -> np.ndarray:
    """splitmix64's output function on uint64 words, vectorized (it wraps modulo 2**64)."""
    z = np.asarray(x, np.uint64)
    with np.errstate(over="ignore"):
        z = (z ^ (z >> _S30)) * _MIX1
        z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


def counter_words(keys: np.ndarray, n: int) -> np.ndarray:
    """``[len(keys), n]`` independent words: splitmix64 stepped ``n`` times from each key.

    splitmix64 is counter-based, so whole tables of draws are computed at once.
    """
    steps = (np.arange(1, n + 1, dtype=np.uint64) * _GOLDEN)[None, :]
    with np.errstate(over="ignore"):
        return mix64(np.asarray(keys, np.uint64)[:, None] + steps)


def to_unit(words: np.ndarray) -> np.ndarray:
    """Floats in [0, 1) from uint64 words, as :func:`uniform` makes them."""
    return (words >> _S11).astype(np.float64) * _TO_UNIT


def run_keys(seed: int, n_runs: int, purposes: int, first: int = 0) -> np.ndarray:
    """``[purposes, n_runs]`` keys of runs ``first..first+n_runs-1``, per run and purpose.

    Run ``i``'s keys are a function of (seed, i) only, whatever ``n_runs`` and ``first``
    are: a run can be simulated alone, and any range of runs set up on its own.
    """
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    if n_runs <= 0:
        return np.zeros((purposes, 0), np.uint64)
    base = np.random.SeedSequence(seed).generate_state(purposes, np.uint64)
    counters = np.arange(first + 1, first + n_runs + 1, dtype=np.uint64) * _GOLDEN
    with np.errstate(over="ignore"):
        return mix64(base[:, None] + counters[None, :])


SETUP_DRAWS = 4
"""The keys each run is dealt by purpose, in this order: its in-engine stream, its trials'
start states, its signal permutation, its action order (see ``svfb.engine.deal_runs``)."""


def run_stream(seed: int, run: int = 0) -> np.ndarray:
    """The in-engine random stream (``uint64[1]``) of run ``run`` of ``seed``: the one the
    engine gives that run, so that a session stepped by hand draws what the engine would."""
    keys = run_keys(seed, 1, SETUP_DRAWS, first=run)[0]
    return mix64(keys).copy()
