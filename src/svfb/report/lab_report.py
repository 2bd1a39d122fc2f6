"""The report of a study with people, as ``svfb lab analyze`` writes it: report.md, analysis.json
and the figures (Fig. 6 by step and by teaching time, the questionnaires' scores).

The numbers come from :mod:`svfb.lab.analysis`; this module only draws and writes them.
Figures use a Figure of their own and the Agg renderer, as the other reports do.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

# A Figure of its own, not pyplot: pyplot keeps figures alive until closed; PNG files are
# written by the Agg renderer either way.
from matplotlib.figure import Figure

from svfb.lab.analysis import (
    Analysis,
    Comparison,
    analyze,
    fig6_curves,
    questionnaire_scores,
)
from svfb.lab.database import StudyDatabase
from svfb.lab.export import METRIC_COLUMNS
from svfb.lab.outcomes import TaughtCondition, taught_conditions
from svfb.lab.protocol import Condition
from svfb.report.output import write_json, write_text
from svfb.studies.paper import PAPER_TABLE_ONE, TABLE_ONE_LABELS

LABELS = {**TABLE_ONE_LABELS, "teaching_signals": "#teaching signals (feedback + guidance)"}


def write_lab_report(
    database: StudyDatabase, out: Path, taught: list[TaughtCondition] | None = None
) -> list[Path]:
    """Write ``report.md``, ``analysis.json`` and the figures into ``out``; return their paths."""
    taught = taught_conditions(database) if taught is None else taught
    analysis = analyze(database, taught)
    out.mkdir(parents=True, exist_ok=True)
    conditions = list(database.protocol.conditions)
    figures = [
        plot_fig6(taught, conditions, "steps", out / "fig6-steps.png"),
        plot_fig6(taught, conditions, "minutes", out / "fig6-minutes.png"),
    ]
    questionnaire_figure = plot_questionnaires(database, out / "questionnaires.png")
    if questionnaire_figure is not None:
        figures.append(questionnaire_figure)
    rows = database.row_counts()
    results = write_json(out / "analysis.json", {**analysis.to_json(), "completions_per_row": rows})
    text = lab_markdown(database, analysis, questionnaire_figure is not None)
    report = write_text(
        out / "report.md", text + "\n" + "\n".join(completions_section(database, rows)) + "\n"
    )
    return [report, results, *figures]


def plot_fig6(
    taught: list[TaughtCondition], conditions: list[Condition], clock: str, path: Path
) -> Path:
    """Cumulative guidance and negative feedback, mean across participants, one panel per condition.

    ``clock`` is ``"steps"`` or ``"minutes"`` (:func:`svfb.lab.analysis.fig6_curves`).
    """
    columns = max(1, len(conditions))
    figure = Figure(figsize=(3.2 * columns, 3.0), dpi=120)
    axes = figure.subplots(1, columns, sharey=True, squeeze=False)
    for axis, condition in zip(axes[0], conditions, strict=False):
        x, guidance, negative = fig6_curves(taught, condition.id, clock)
        axis.plot(x, guidance, color="tab:blue", label="guidance")
        axis.plot(x, negative, color="tab:red", label="negative feedback")
        axis.set_title(condition.id)
        axis.set_xlabel("step" if clock == "steps" else "teaching time (min)")
        axis.grid(alpha=0.3)
    axes[0][0].set_ylabel("cumulative count (mean)")
    axes[0][0].legend(loc="upper left", fontsize=8)
    figure.tight_layout()
    return _save_figure(figure, path)


def plot_questionnaires(database: StudyDatabase, path: Path) -> Path | None:
    """Box plots of each after-condition questionnaire's scores, per condition (None: there are none)."""
    protocol = database.protocol
    names = protocol.after_each_condition
    if not names:
        return None
    scores = questionnaire_scores(database)
    figure = Figure(figsize=(4.0 * len(names), 3.2), dpi=120)
    axes = figure.subplots(1, len(names), squeeze=False)
    for axis, q in zip(axes[0], names, strict=False):
        data = [
            list(scores.get(q, {}).get(condition.id, {}).values())
            for condition in protocol.conditions
        ]
        axis.boxplot(data)
        axis.set_xticks(range(1, len(data) + 1), [c.id for c in protocol.conditions], rotation=30)
        axis.set_title(protocol.questionnaires[q].title)
        axis.grid(alpha=0.3, axis="y")
    figure.tight_layout()
    return _save_figure(figure, path)


def _save_figure(figure: Figure, path: Path) -> Path:
    # Written beside, then moved: a reader never sees half a PNG.
    temporary = path.with_name(f"{path.name}.tmp")
    figure.savefig(temporary, dpi=120, format="png")
    temporary.replace(path)
    return path


def completions_per_row_lines(design: str, rows: list[dict[str, Any]]) -> list[str]:
    """The balance the analysis rests on: who completed each row (or group), and who did not."""
    word = "row of the Latin square" if design == "within" else "group"
    lines = [
        "| " + word + " | conditions | completed | under way | declined | timed out |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['row'] + 1} | {', '.join(row['conditions'])} | {row['completed']} | "
            f"{row['under_way']} | {row['declined']} | {row['timed_out']} |"
        )
    return lines


def completions_section(database: StudyDatabase, rows: list[dict[str, Any]]) -> list[str]:
    design = database.protocol.design
    withdrawals = len(database.withdrawals())
    return [
        "## Completions per row" if design == "within" else "## Completions per group",
        "",
        "Declines, timeouts and withdrawals free their row for the next participant, so "
        f"the balance is among those who completed. Withdrawals so far: {withdrawals}.",
        "",
        *completions_per_row_lines(design, rows),
    ]


def lab_markdown(database: StudyDatabase, analysis: Analysis, with_figure: bool) -> str:
    protocol = database.protocol
    lines = [
        f"# {protocol.title}",
        "",
        f"Study `{protocol.name}`, {protocol.design}-subject design; "
        f"{analysis.participants} participants enrolled, {analysis.completed} completed. "
        "Each value below is one per participant x condition (a condition session taught to its "
        "end); conditions are summarised across participants.",
        "",
    ]
    if analysis.sessions_left_out:
        lines += [
            f"{analysis.sessions_left_out} condition session(s) started but not finished are left out.",
            "",
        ]
    lines += [
        "## Table I per condition",
        "",
        "Mean / median across participants, with the mean's 95% bootstrap CI; the paper's "
        "value (one teacher, mean of four experiments) in brackets where the paper has the cell.",
        "",
    ]
    groups: dict[str, list[Condition]] = {}  # one table per task
    for c in analysis.conditions:
        groups.setdefault("the sorting task" if c.sorting else f"`{c.task}`", []).append(c)
    for name, conditions in groups.items():
        if len(groups) > 1:
            lines += [f"### {name}", ""]
        lines += _table_one(analysis, conditions)
        lines.append("")
    lines.pop()
    lines += ["", "## Paired comparisons" if protocol.design == "within" else "## Comparisons", ""]
    if analysis.comparisons:
        lines += _comparison_table(analysis.comparisons, protocol.design == "within")
    else:
        lines.append("No two conditions differ in their learner alone, so none are compared.")
    lines += [
        "",
        "## Fig. 6 per condition",
        "",
        "Cumulative guidance (blue) and negative feedback (red), mean across participants, "
        "by step and by teaching time (the events' clock, pauses without a server left out).",
        "",
        "![Fig. 6 by step](fig6-steps.png)",
        "",
        "![Fig. 6 by teaching time](fig6-minutes.png)",
        "",
        "## Questionnaires",
        "",
    ]
    for q, rows in analysis.questionnaires.items():
        title = protocol.questionnaires[q].title
        lines += [f"**{title}** (`{q}`): mean / median [95% CI of the mean], n", ""]
        lines += ["| | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
        lines.append(
            "| score | "
            + " | ".join(
                f"{d.mean:.1f} / {d.median:.1f} [{d.mean_ci[0]:.1f}, {d.mean_ci[1]:.1f}], {d.n}"
                if d.n
                else "-"
                for d in rows.values()
            )
            + " |"
        )
        lines.append("")
    if analysis.questionnaire_comparisons:
        lines += _comparison_table(analysis.questionnaire_comparisons, protocol.design == "within")
        lines.append("")
    if with_figure:
        lines += ["![questionnaire scores](questionnaires.png)", ""]
    if not any(c.sorting for c in protocol.conditions):
        return "\n".join(lines)  # the paper's Table I is of the sorting task only
    lines += [
        "## The paper's Table I",
        "",
        "One teacher (an author), four experiments per cell, TakePicture on.",
        "",
        "| | small SVFB | small FB | large SVFB | large FB |",
        "|---|---|---|---|---|",
    ]
    for metric, label in TABLE_ONE_LABELS.items():
        cells = [
            str(PAPER_TABLE_ONE[space][learner][metric])
            for space in ("small", "large")
            for learner in ("svfb", "fb")
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)


def _comparison_table(comparisons: list[Comparison], paired: bool) -> list[str]:
    test = "Wilcoxon signed-rank W" if paired else "Mann-Whitney U"
    lines = [
        f"| measure | first - second | n | {test} | p | p computed by | p (Holm) |"
        " rank-biserial r [95% CI] | mean difference [95% CI] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in comparisons:
        label = LABELS.get(c.metric, c.metric)
        low, high = c.rank_biserial_ci
        lines.append(
            f"| {label} | {c.first} - {c.second} | {c.n} | {_number(c.statistic, 1)} | "
            f"{_number(c.p_value, 4)} | {c.method} | {_number(c.p_holm, 4)} | "
            f"{_number(c.rank_biserial, 2)} [{_number(low, 2)}, {_number(high, 2)}] | "
            f"{_number(c.difference, 1)} [{_number(c.difference_ci[0], 1)}, {_number(c.difference_ci[1], 1)}] |"
        )
    return lines


UNDESIRED_ROWS = ("undesired_states", "steps_in_undesired_states")


def _table_one(analysis: Analysis, conditions: list[Condition]) -> list[str]:
    """Table I's rows for ``conditions``, one column each."""
    lines: list[str] = []
    header = "| | " + " | ".join(c.id for c in conditions) + " |"
    lines += [header, "|---|" + "---|" * len(conditions)]
    lines.append(
        "| participants | "
        + " | ".join(str(analysis.table[c.id]["steps"].n) for c in conditions)
        + " |"
    )
    undesired = any(analysis.undesired.get(c.id, c.sorting) for c in conditions)
    for metric in METRIC_COLUMNS:
        if metric in UNDESIRED_ROWS and not undesired:
            continue  # rows of states the task does not define
        cells = []
        for c in conditions:
            d = analysis.table[c.id][metric]
            paper = _paper_value(c, metric)
            decimals = 1 if metric == "training_time_minutes" else 0
            cell = (
                f"{d.mean:.{decimals}f} / {d.median:.{decimals}f} "
                f"[{d.mean_ci[0]:.{decimals}f}, {d.mean_ci[1]:.{decimals}f}]"
                if d.n
                else "-"
            )
            if paper is not None:
                cell += f" ({paper})"
            cells.append(cell)
        lines.append(f"| {LABELS[metric]} | " + " | ".join(cells) + " |")
    return lines


def _paper_value(condition: Condition, metric: str) -> float | None:
    if not condition.sorting or not condition.take_picture or metric not in TABLE_ONE_LABELS:
        return None
    paper = PAPER_TABLE_ONE[condition.state_space].get(condition.learner)  # svfb and fb only
    return None if paper is None else paper[metric]


def _number(value: float, decimals: int) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{decimals}f}"
