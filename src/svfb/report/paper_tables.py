"""The tables of ``svfb reproduce``: ours beside the paper's, as rows for markdown or the terminal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from svfb import readings
from svfb.metrics import summarize
from svfb.report.cells import NO_VALUE, NOT_CONVERGED, convergence_number, median_with_ci
from svfb.studies.paper import (
    CONDITIONS,
    MODELLED_TABLE_ONE_LABELS,
    PAPER_CONVERGED_MINUTES,
    PAPER_MAX_STEPS,
    PAPER_MAX_TEACHING_SIGNALS,
    PAPER_REDUCTIONS,
    PAPER_SVFB_SIGNALS,
    PAPER_TABLE_ONE,
    TABLE_ONE_DEFINITIONS,
    TABLE_ONE_ROWS,
    RobotResult,
    RunOutcomes,
    SimulationResult,
)

CELLS = tuple((c, m) for c in CONDITIONS for m in ("svfb", "fb"))
ALL_ROWS = ("training_time_minutes", *TABLE_ONE_ROWS)
# Why each row is read as it is (docs/decisions.md has the measurements behind it).
DEFAULT_READING_WHY = {
    "training_time_minutes": "modelled, not measured: the teacher time model, 2 parameters fitted"
    " to Table I's own four training times (see above)",
    "states": "`perceived`: the only reading whose #Q-values per state come out 7 vs 3 as the"
    " paper's, and the only one that can reach the paper's large-FB 108 (116 states reachable"
    " that way, 88 acted in)",
    "q_values": "`written`: the paper explains its 7 vs 3 by the transfer, and it is the only"
    " reading with SVFB above FB in both conditions, as the paper has it",
}
SINGLE_READING = "one reading: the paper's name says what to count"
# Why a row goes against the paper's direction, where a cause was measured.
KNOWN_REVERSALS: dict[tuple[str, str | None], str] = {
    ("q_values", "moved"): "a transfer from a Teaching Model row still at its initial values"
    " writes 0.5 over 0.5 and does not count under this reading; a perfect teacher's guidance"
    " leaves SVFB few trained rows to transfer from",
}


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
    return convergence_number(None if x is None else float(x), digits)


def interval(low: float, high: float) -> str:
    return f"[{number(low)}, {number(high)}]"


def simulation_tables(result: SimulationResult) -> list[Table]:
    steps_rows, signal_rows = [], []
    for model, m in result.metrics.items():
        s = summarize(m.steps_to_convergence)
        outcomes = result.outcome_counts(model)
        not_converged = s.n - s.n_converged
        maximum = (
            number(s.maximum)
            if not_converged == 0
            else f"{NOT_CONVERGED} in {not_converged} of {s.n} runs"
        )
        steps_rows.append(
            [
                model,
                number(PAPER_MAX_STEPS.get(model)),
                maximum,
                median_with_ci(s.median, s.median_ci),
                f"{number(s.iqm, 1)} {interval(*s.iqm_ci)}",
                f"{s.n_converged}/{s.n}",
                _on_policy_cell(outcomes),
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
                    median_with_ci(t.median, t.median_ci),
                ]
            )
    return [
        Table(
            f"Steps to convergence (Fig. 5), reading `{result.config.convergence}`",
            [
                "model",
                "paper: max",
                "ours: max",
                "ours: median [95% CI]",
                "ours: IQM [95% CI]",
                "converged",
                "on the intended policy at the end",
            ],
            steps_rows,
        ),
        Table(
            f"Teaching signals to convergence (feedback + guidance), reading `{result.config.convergence}`",
            ["model", "paper: max", "ours: max", "ours: median [95% CI]"],
            signal_rows,
        ),
    ]


def _on_policy_cell(outcomes: RunOutcomes) -> str:
    """``k/N`` runs whose final greedy policy is the intended one from every start."""
    if outcomes.on_policy is None:
        return "— (no greedy policy)"
    unknown = outcomes.runs - (outcomes.known or 0)
    return f"{outcomes.on_policy}/{outcomes.runs}" + (f" ({unknown} unknown)" if unknown else "")


def robot_table(
    result: RobotResult,
    compact: bool = False,
) -> Table:
    """Table I: for each condition and model, ours beside the paper's.

    ``compact`` puts both in one cell, "ours (paper)", for a terminal's width.
    """
    ours = result.table()
    if compact:
        header = ["", *[f"{c} {m.upper()}" for c, m in CELLS]]
    else:
        header = ["", *[f"{c} {m.upper()} {who}" for c, m in CELLS for who in ("ours", "paper")]]
    rows = []
    for row in ALL_ROWS:
        cells = [MODELLED_TABLE_ONE_LABELS[row]]
        for condition, model in CELLS:
            value = number(ours.get(condition, {}).get(model, {}).get(row), 1)
            paper = number(PAPER_TABLE_ONE[condition][model][row])
            cells += [f"{value} ({paper})"] if compact else [value, paper]
        rows.append(cells)
    title = "Table I: experiment statistics, averaged over runs"
    return Table(title + (": ours (paper)" if compact else ""), header, rows)


def _alternative_cells(result: RobotResult, row: str) -> list[str]:
    """Every reading's mean for one of the rows the paper leaves undefined, per cell."""
    if row not in ("states", "q_values"):
        return [NO_VALUE for _ in CELLS]
    alternatives = result.alternatives()
    cells = []
    for condition, model in CELLS:
        values = alternatives.get(condition, {}).get(model, {}).get(row, {})
        cells.append("; ".join(f"{name} {number(v, 1)}" for name, v in values.items()))
    return cells


def definitions_table(result: RobotResult) -> Table:
    """Each Table I row: its definition, the default reading and why, every reading's numbers."""
    rows = []
    for row in ALL_ROWS:
        rows.append(
            [
                MODELLED_TABLE_ONE_LABELS[row],
                TABLE_ONE_DEFINITIONS[row],
                DEFAULT_READING_WHY.get(row, SINGLE_READING),
                *_alternative_cells(result, row),
            ]
        )
    return Table(
        "Table I's rows: definitions, default readings and the other readings' numbers",
        ["row", "definition", "default reading, and why", *[f"{c} {m.upper()}" for c, m in CELLS]],
        rows,
    )


def _reduction(svfb: float, fb: float) -> float:
    return 100.0 * (1.0 - svfb / fb) if fb else float("nan")


def reductions_table(result: RobotResult) -> Table:
    """Section V's relative reductions of SVFB against FB: ours beside the paper's percentages."""
    ours = result.table()
    alternatives = result.alternatives()

    def value(condition: str, model: str, row: str, reading: str | None = None) -> float:
        cell = ours[condition][model]
        if row == "signals":
            return cell["feedback"] + cell["guidance"]
        if reading is not None:
            return alternatives[condition][model][row][reading]
        return cell[row]

    rows = []
    for row, paper in PAPER_REDUCTIONS.items():
        variants: list[tuple[str, str | None]] = [(row, None)]
        if row == "states":
            variants = [
                (
                    f"states ({name}{', default' if name == readings.DEFAULT_STATE_READING else ''})",
                    name,
                )
                for name in readings.STATE_READINGS
            ]
        for label, reading in variants:
            cells = [label.replace("_", " ")]
            for i, condition in enumerate(CONDITIONS):
                if condition in ours:
                    mine = _reduction(
                        value(condition, "svfb", row, reading), value(condition, "fb", row, reading)
                    )
                    cells.append(f"{number(mine)}%")
                else:
                    cells.append(NO_VALUE)
                cells.append(f"{paper[i]}%")
            rows.append(cells)
    return Table(
        "SVFB's reduction against FB (Section V; signals = feedback + guidance)",
        ["row", "small: ours", "small: paper", "large: ours", "large: paper"],
        rows,
    )


def values_per_state_table(result: RobotResult) -> Table:
    """#Q-values per #state under every pair of readings, beside the paper's 7 vs 3."""
    alternatives = result.alternatives()
    rows = []
    for q in readings.Q_VALUE_READINGS:
        for s in readings.STATE_READINGS:
            cells = [f"#Q-values `{q}` / #states `{s}`"]
            for condition, model in CELLS:
                cell = alternatives.get(condition, {}).get(model)
                cells.append(
                    f"{cell['q_values'][q] / max(cell['states'][s], 1e-9):.2f}"
                    if cell
                    else NO_VALUE
                )
            rows.append(cells)
    paper = [
        f"{PAPER_TABLE_ONE[c][m]['q_values'] / PAPER_TABLE_ONE[c][m]['states']:.2f}"
        for c, m in CELLS
    ]
    rows.append(['paper ("7 actions per state" with guidance, 3 without)', *paper])
    return Table(
        "Q-values per state",
        ["readings", *[f"{c} {m.upper()}" for c, m in CELLS]],
        rows,
    )


def robot_convergence_table(result: RobotResult) -> Table:
    """Section V's minutes to convergence under every reading, beside the paper's words."""
    minutes = result.minutes_to_convergence()
    rows = []
    for reading in readings.CONVERGENCE_READINGS:
        mark = " (default)" if reading == readings.DEFAULT_CONVERGENCE_READING else ""
        cells = [f"{reading}{mark}"]
        for condition, model in CELLS:
            cell = minutes.get(condition, {}).get(model, {}).get(reading)
            if cell is None:
                cells.append(NO_VALUE)
                continue
            top = cell["max_minutes"]
            cells.append(f"{number(top, 1)} ({cell['converged_runs']}/{cell['runs']})")
        rows.append(cells)
    outcomes = result.outcome_counts()
    rows.append(
        [
            "runs on the intended greedy policy at the end",
            *[
                _on_policy_cell(outcomes[c][m]) if m in outcomes.get(c, {}) else NO_VALUE
                for c, m in CELLS
            ],
        ]
    )
    return Table(
        "Modelled minutes to convergence: max over converged runs (converged/runs)",
        [
            "reading",
            *[f"{c} {m.upper()} (paper: {PAPER_CONVERGED_MINUTES[(c, m)]})" for c, m in CELLS],
        ],
        rows,
    )


def convergence_readings_table(result: SimulationResult) -> Table:
    """The simulation's maximum steps to convergence under every reading, beside the paper's."""
    models = list(result.convergence)
    compared = [m for m in models if m in PAPER_MAX_STEPS]
    rows = []
    for reading in readings.CONVERGENCE_READINGS:
        mark = " (chosen)" if reading == result.config.convergence else ""
        cells = [f"{reading}{mark}"]
        errors = []
        for model in models:
            values = result.convergence[model][reading]
            converged = ~np.isnan(values)
            top = float(np.max(values[converged])) if converged.any() else float("nan")
            cells.append(f"{number(top)} ({int(converged.sum())}/{len(values)})")
            if model in PAPER_MAX_STEPS and top > 0:
                errors.append(abs(np.log(top / PAPER_MAX_STEPS[model])))
        # Only where every model the paper measured has a maximum to compare.
        cells.append(
            f"{np.mean(errors):.2f}" if compared and len(errors) == len(compared) else NO_VALUE
        )
        rows.append(cells)
    return Table(
        "Maximum steps to convergence under every reading (converged/runs)",
        [
            "reading",
            *[f"{m} (paper {PAPER_MAX_STEPS[m]})" if m in PAPER_MAX_STEPS else m for m in models],
            "mean abs log ratio to the paper's maxima",
        ],
        rows,
    )


def direction_checks(result: RobotResult) -> list[tuple[str, str, bool, float, float]]:
    """For each condition and Table I row: does SVFB vs FB go the paper's way?

    Returns (condition, row, same direction, ours SVFB - FB, paper SVFB - FB).
    """
    ours = result.table()
    checks: list[tuple[str, str, bool, float, float]] = []
    for condition in CONDITIONS:
        if condition not in ours:
            continue
        for row in ALL_ROWS:
            paper = PAPER_TABLE_ONE[condition]["svfb"][row] - PAPER_TABLE_ONE[condition]["fb"][row]
            mine = ours[condition]["svfb"][row] - ours[condition]["fb"][row]
            checks.append((condition, row, bool(np.sign(paper) == np.sign(mine)), mine, paper))
    return checks


def reversals(result: RobotResult) -> list[str]:
    """Every row, under every reading, whose SVFB - FB goes against the paper's, with the reason."""
    lines = []
    for condition in CONDITIONS:
        if condition not in result.table_runs:
            continue
        svfb, fb = result.table_runs[condition]["svfb"], result.table_runs[condition]["fb"]
        variants: list[tuple[str, str | None, np.ndarray, np.ndarray]] = [
            (row, None, svfb.rows[row], fb.rows[row]) for row in ALL_ROWS
        ]
        for name in readings.STATE_READINGS:
            if name != readings.DEFAULT_STATE_READING:
                variants.append(("states", name, svfb.states[name], fb.states[name]))
        for name in readings.Q_VALUE_READINGS:
            if name != readings.DEFAULT_Q_VALUE_READING:
                variants.append(("q_values", name, svfb.q_values[name], fb.q_values[name]))
        for row, reading, a, b in variants:
            paper = PAPER_TABLE_ONE[condition]["svfb"][row] - PAPER_TABLE_ONE[condition]["fb"][row]
            diff = np.asarray(a, float) - np.asarray(b, float)  # paired: same orders and seeds
            mine = float(diff.mean())
            if np.sign(mine) == np.sign(paper):
                continue
            label = MODELLED_TABLE_ONE_LABELS[row] + (f" (reading `{reading}`)" if reading else "")
            standard_error = float(diff.std(ddof=1) / np.sqrt(len(diff))) if len(diff) > 1 else 0.0
            if (row, reading) in KNOWN_REVERSALS:
                why = KNOWN_REVERSALS[(row, reading)]
            elif abs(mine) <= 2 * standard_error:
                why = (
                    f"noise: the paired difference is within two standard errors"
                    f" ({standard_error:.1f}) of zero over {len(diff)} runs"
                )
            else:
                why = "no cause identified"
            lines.append(
                f"- {condition}, {label}: SVFB - FB ours {mine:+.1f}, paper {paper:+.0f}. Why: {why}."
            )
    return lines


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
