"""One spelling of "never converged" in every report, table and terminal summary."""

import math

import pytest

from svfb.report.cells import NO_VALUE, NOT_CONVERGED, convergence_number


@pytest.mark.parametrize(
    ("value", "digits", "expected"),
    [
        (12.0, 0, "12"),
        (12.25, 1, "12.2"),  # round half to even, as Python's format
        (0.0, 2, "0.00"),
        (math.inf, 0, NOT_CONVERGED),
        (math.inf, 3, NOT_CONVERGED),
        (None, 0, NO_VALUE),
        (math.nan, 1, NO_VALUE),
    ],
)
def test_convergence_number(value, digits, expected):
    assert convergence_number(value, digits) == expected


def test_the_renderers_share_it():
    from svfb.report import paper_tables, studies

    for number in (paper_tables.number, studies.number):
        assert number(math.inf) == NOT_CONVERGED
        assert number(None) == NO_VALUE
        assert number(3.0, 1) == "3.0"


def test_the_terminal_summary_names_the_same_spelling():
    """The terminal table is narrow: it writes "inf" and says in its title what that means."""
    import numpy as np
    from rich.console import Console

    from svfb.cli.run import _summary_table
    from svfb.metrics import summarize

    # One run of four converged: the median, the IQM and the maximum are all infinite.
    summary = summarize(np.array([3.0, np.nan, np.nan, np.nan]), seed=0)
    assert math.isinf(summary.median) and math.isinf(summary.maximum)
    table = _summary_table(
        {"fb": {"steps_to_convergence": summary, "teaching_signals": summary}}, 10
    )
    console = Console(width=200, record=True)
    console.print(table)
    text = console.export_text()
    assert f"inf: {NOT_CONVERGED}" in text
    assert "median" in text and "IQM" in text


def test_stored_values_up_to_convergence():
    """JSON holds None where a median or bound over runs was infinite."""
    from svfb.report.cells import stored_convergence_number, stored_median_with_ci

    assert stored_convergence_number(None) == NOT_CONVERGED
    assert stored_convergence_number(7.0) == "7"
    summary = {"n": 4, "median": None, "median_ci95": [12.0, None]}
    assert stored_median_with_ci(summary) == f"{NOT_CONVERGED} [12, {NOT_CONVERGED}]"
    empty = {"n": 0, "median": None, "median_ci95": [None, None]}
    assert stored_median_with_ci(empty) == f"{NO_VALUE} [{NO_VALUE}, {NO_VALUE}]"


def test_every_report_writes_a_median_that_never_converged_the_same_way():
    import numpy as np

    from svfb.metrics import summarize
    from svfb.report import late_feedback, raw_signals, studies

    summary = summarize(np.array([3.0, np.nan, np.nan, np.nan]), seed=0)
    expected = f"{NOT_CONVERGED} [3, {NOT_CONVERGED}]"
    assert studies.median_with_ci(summary) == expected
    assert late_feedback._steps(summary) == expected
    assert raw_signals._median_ci(summary.as_dict()) == expected


def test_only_the_cells_module_spells_it():
    """Reports, studies, the lab's report and the CLI take the spelling from svfb.report.cells."""
    import pathlib

    import svfb

    root = pathlib.Path(svfb.__file__).parent
    for path in root.rglob("*.py"):
        if path == root / "report" / "cells.py":
            continue
        text = path.read_text().replace('float("inf")', "")  # infinity itself, not a cell
        for quote in ('"', "'"):
            for spelling in (NOT_CONVERGED, "inf"):
                assert f"{quote}{spelling}{quote}" not in text, (
                    f"{path.relative_to(root)} spells {spelling!r}"
                )
