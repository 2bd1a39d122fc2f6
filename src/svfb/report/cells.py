"""How a report writes a number up to convergence: one spelling for "never converged".

A run that never converges has infinite steps (and signals) to convergence, and so has a
median over runs when half of them or more never converge. Every table, markdown report and
terminal summary writes that as :data:`NOT_CONVERGED`; a value that does not exist at all
(no runs, nothing measured) is :data:`NO_VALUE`.
"""

from __future__ import annotations

import math

NOT_CONVERGED = "not converged"
NO_VALUE = "—"


def convergence_number(value: float | None, digits: int = 0) -> str:
    """``value`` with ``digits`` decimals; infinity is :data:`NOT_CONVERGED`, None or NaN :data:`NO_VALUE`."""
    if value is None or math.isnan(value):
        return NO_VALUE
    if math.isinf(value):
        return NOT_CONVERGED
    return f"{value:.{digits}f}"
