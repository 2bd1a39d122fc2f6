"""The Contingency Model: which guidance signal goes with which task state.

``get_contingency(s) = argmax_g P(g|s)`` from counts. Among equally frequent signals the
most recently given one wins, so that a teacher who corrects a wrong signal is heard at
once (the robot protocol gives guidance again exactly when the recalled one is wrong).

The functions take any learner state with ``signal_counts`` (int32 ``[S, G]``) and
``recalled_signal`` (int32 ``[S]``, -1 for none) fields.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba import njit

from svfb.compiled import step_function


class HasContingency(Protocol):
    """A learner state with a Contingency Model (see the module's docstring)."""

    @property
    def signal_counts(self) -> np.ndarray: ...
    @property
    def recalled_signal(self) -> np.ndarray: ...


@njit(cache=True, nogil=True)
def new_signal_counts(n_states: int, n_signals: int) -> np.ndarray:
    """``[S, G]`` zero counts (``G`` at least 1, so that the table always has a column)."""
    return np.zeros((n_states, max(n_signals, 1)), np.int32)


@step_function
def update_contingency(state: HasContingency, s: int, g: int) -> None:
    """Algorithm 1, line 4: count signal ``g`` in state ``s``."""
    counts = state.signal_counts
    counts[s, g] += 1
    best = state.recalled_signal[s]
    # The new count ties or beats the recalled one: the newest signal is recalled.
    if best < 0 or counts[s, g] >= counts[s, best]:
        state.recalled_signal[s] = g


@step_function
def get_contingency(state: HasContingency, s: int) -> int:
    """Algorithm 1, line 5: the most likely signal for ``s``, or -1 if none was ever given."""
    return state.recalled_signal[s]
