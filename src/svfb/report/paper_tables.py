"""The tables of ``svfb reproduce``: ours beside the paper's, as rows for markdown or the terminal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from svfb.metrics import summarize
from svfb.studies.paper import (
    CONDITIONS,
    PAPER_MAX_STEPS,
    PAPER_MAX_TEACHING_SIGNALS,
    PAPER_SVFB_SIGNALS,
    PAPER_TABLE_ONE,
    TABLE_ONE_LABELS,
    TABLE_ONE_ROWS,
    RobotResult,
    SimulationResult,
)


@dataclass(frozen=True)
class Table:
    title: str
    header: list[str]
    rows: list[list[str]]

    def markdown(self) -> str:
        lines = [f"| {' | '.join(self.header)} |", f"|{'|'.join('---' for _ in self.header)}|"]
        lines += [f"| {' | '.join(row)} |" for row in self.rows]
        return "\n".join(lines)


def number(x: float | None, digits: int = 0) -> str:
    if x is None or not np.isfinite(x):
        return "—" if x is None or np.isnan(x) else "not converged"
    return f"{x:.{digits}f}"


def interval(low: float, high: float) -> str:
    return f"[{number(low)}, {number(high)}]"


def simulation_tables(result: SimulationResult) -> list[Table]:
    steps_rows, signal_rows = [], []
    for model, m in result.metrics.items():
        s = summarize(m.steps_to_convergence)
        not_converged = s.n - s.n_converged
        maximum = (
            number(s.maximum)
            if not_converged == 0
            else f"not converged in {not_converged} of {s.n} runs"
        )
        steps_rows.append(
            [
                model,
                number(PAPER_MAX_STEPS.get(model)),
                maximum,
                f"{number(s.median)} {interval(*s.median_ci)}",
                f"{number(s.iqm, 1)} {interval(*s.iqm_ci)}",
                f"{s.n_converged}/{s.n}",
            ]
        )
        if model in PAPER_MAX_TEACHING_SIGNALS:
            t = summarize(m.teaching_signals)
            worst = int(np.nanargmax(m.teaching_signals)) if s.n_converged else None
            split = (
                f" ({number(m.feedback[worst])} feedback + {number(m.guidance[worst])} guidance)"
                if worst is not None
                else ""
            )
            paper = number(PAPER_MAX_TEACHING_SIGNALS[model])
            if model == "svfb":
                paper += f" ({PAPER_SVFB_SIGNALS['feedback']} feedback + {PAPER_SVFB_SIGNALS['guidance']} guidance)"
            signal_rows.append(
                [
                    model,
                    paper,
                    number(t.maximum) + split,
                    f"{number(t.median)} {interval(*t.median_ci)}",
                ]
            )
    return [
        Table(
            "Steps to convergence (Fig. 5)",
            [
                "model",
                "paper: max",
                "ours: max",
                "ours: median [95% CI]",
                "ours: IQM [95% CI]",
                "converged",
            ],
            steps_rows,
        ),
        Table(
            "Teaching signals to convergence (feedback + guidance)",
            ["model", "paper: max", "ours: max", "ours: median [95% CI]"],
            signal_rows,
        ),
    ]


def robot_table(
    result: RobotResult, human: dict[str, dict[str, dict[str, float]]] | None = None
) -> Table:
    """Table I: for each condition and model, ours beside the paper's."""
    ours = result.table()
    header = [
        "",
        *[
            f"{c} {m.upper()} {who}"
            for c in CONDITIONS
            for m in ("svfb", "fb")
            for who in ("ours", "paper")
        ],
    ]
    rows = []
    for row in ("training_time_minutes", *TABLE_ONE_ROWS):
        cells = [TABLE_ONE_LABELS[row]]
        for condition in CONDITIONS:
            for model in ("svfb", "fb"):
                value = ours.get(condition, {}).get(model, {}).get(row)
                cells.append(
                    "— (simulated)" if row == "training_time_minutes" else number(value, 1)
                )
                cells.append(number(PAPER_TABLE_ONE[condition][model][row]))
        rows.append(cells)
    return Table("Table I: experiment statistics, averaged over runs", header, rows)


def direction_checks(result: RobotResult) -> list[tuple[str, str, bool, float, float]]:
    """For each condition and Table I row: does SVFB vs FB go the paper's way?

    Returns (condition, row, same direction, ours SVFB - FB, paper SVFB - FB).
    """
    ours = result.table()
    checks: list[tuple[str, str, bool, float, float]] = []
    for condition in CONDITIONS:
        if condition not in ours:
            continue
        for row in TABLE_ONE_ROWS:
            paper = PAPER_TABLE_ONE[condition]["svfb"][row] - PAPER_TABLE_ONE[condition]["fb"][row]
            mine = ours[condition]["svfb"][row] - ours[condition]["fb"][row]
            checks.append((condition, row, bool(np.sign(paper) == np.sign(mine)), mine, paper))
    return checks


def ordering_checks(result: SimulationResult) -> list[tuple[str, bool, str]]:
    """The paper's orderings of the simulation: (claim, held, the numbers behind it)."""
    med = {m: summarize(v.steps_to_convergence).median for m, v in result.metrics.items()}
    mx = {m: summarize(v.steps_to_convergence).maximum for m, v in result.metrics.items()}
    checks = []
    for better, worse in (("svfb", "fb"), ("fb", "svrl"), ("svrl", "q-learning")):
        if better in med and worse in med:
            held = med[better] < med[worse] and mx[better] < mx[worse]
            checks.append(
                (
                    f"{better} needs fewer steps than {worse}",
                    held,
                    f"median {number(med[better])} vs {number(med[worse])}, max {number(mx[better])} vs {number(mx[worse])}",
                )
            )
    if "svfb" in result.metrics and "fb" in result.metrics:
        a = summarize(result.metrics["svfb"].teaching_signals)
        b = summarize(result.metrics["fb"].teaching_signals)
        checks.append(
            (
                "svfb needs fewer teaching signals than fb",
                a.maximum < b.maximum and a.median < b.median,
                f"median {number(a.median)} vs {number(b.median)}, max {number(a.maximum)} vs {number(b.maximum)}",
            )
        )
    return checks
