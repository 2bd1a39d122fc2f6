"""How a report writes a number up to convergence: one spelling for "never converged".

A run that never converges has infinite steps (and signals) to convergence, and so has a
median over runs when half of them or more never converge. Every table, markdown report and
terminal summary writes that as :data:`NOT_CONVERGED` through :func:`convergence_number`; a
value that does not exist at all (no runs, nothing measured) is :data:`NO_VALUE`.

Results stored as JSON hold ``None`` where a median or bound was infinite
(:meth:`svfb.stats.Summary.as_dict`, :func:`svfb.studies.base.finite_or_none`);
:func:`stored_convergence_number` writes those.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

NOT_CONVERGED = "not converged"
NO_VALUE = "—"
TERSE_NOT_CONVERGED = "inf"
"""The terminal's spelling, in a narrow table whose title says what it means."""


def convergence_number(value: float | None, digits: int = 0, terse: bool = False) -> str:
    """``value`` with ``digits`` decimals; infinity is :data:`NOT_CONVERGED`, None or NaN :data:`NO_VALUE`.

    ``terse`` (a terminal's table) writes infinity as :data:`TERSE_NOT_CONVERGED`.
    """
    if value is None or math.isnan(value):
        return NO_VALUE
    if math.isinf(value):
        return TERSE_NOT_CONVERGED if terse else NOT_CONVERGED
    return f"{value:.{digits}f}"


def stored_convergence_number(value: float | None, digits: int = 0) -> str:
    """A stored median or bound up to convergence: ``None`` there is a median of runs that did
    not converge (the JSON form of infinity)."""
    return convergence_number(math.inf if value is None else float(value), digits)


def median_with_ci(median: float, ci: tuple[float, float], digits: int = 0) -> str:
    """``"median [low, high]"``, each through :func:`convergence_number`."""
    low, high = ci
    return (
        f"{convergence_number(median, digits)} "
        f"[{convergence_number(low, digits)}, {convergence_number(high, digits)}]"
    )


def stored_median_with_ci(summary: Mapping[str, Any], digits: int = 0) -> str:
    """:func:`median_with_ci` of a stored summary (:meth:`svfb.stats.Summary.as_dict`).

    Its ``None`` values are infinite medians or bounds, since a summary of runs counts the
    runs that did not converge as infinite; a summary of no runs has no values at all.
    """
    if not summary["n"]:
        return median_with_ci(math.nan, (math.nan, math.nan), digits)
    low, high = summary["median_ci95"]
    return (
        f"{stored_convergence_number(summary['median'], digits)} "
        f"[{stored_convergence_number(low, digits)}, {stored_convergence_number(high, digits)}]"
    )
