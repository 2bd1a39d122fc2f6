"""What ``svfb study NAME`` writes beside the JSON: each study's report.md and PNG figures.

Each study names its :class:`StudyRenderer` here (``Study.renderer``, e.g.
``"svfb.report.studies:COST"``), and the renderer names the study it renders back, so the
two cannot drift apart (:func:`renderer_of`). Figures use matplotlib's Agg backend.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from svfb.metrics import Summary
from svfb.report import cells, late_feedback, raw_signals
from svfb.report.cells import NOT_CONVERGED, convergence_number
from svfb.report.paper_report import (
    robot_figure,
    robot_section,
    simulation_figure,
    simulation_section,
)
from svfb.studies.base import ConvergenceSummary, Study, finite_or_none
from svfb.studies.cost import CostResult, CostStudy
from svfb.studies.late_feedback import LateFeedbackStudy
from svfb.studies.paper import (
    RobotProtocolStudy,
    RobotResult,
    SimulationResult,
    SimulationStudy,
)
from svfb.studies.raw_signals import RawSignalsStudy
from svfb.studies.relearning import Relearned, RelearningResult, RelearningStudy
from svfb.studies.robustness import RobustnessResult, RobustnessStudy
from svfb.studies.wrong_feedback import (
    Recovery,
    WrongFeedbackResult,
    WrongFeedbackStudy,
)


@dataclass(frozen=True)
class StudyRenderer:
    """How one study's result is shown: its markdown, and the figures it writes into a folder."""

    study: type[Study]
    """The study whose results it renders (the one whose ``renderer`` names it)."""
    markdown: Callable[[Any], str]
    figures: Callable[[Any, Path], list[Path]]


def number(value: float | None, digits: int = 0) -> str:
    """A number for a report (see :func:`svfb.report.cells.convergence_number`)."""
    return convergence_number(None if value is None else float(value), digits)


def median_with_ci(summary: Summary) -> str:
    """The median over runs and its 95% CI (:func:`svfb.report.cells.median_with_ci`)."""
    return cells.median_with_ci(summary.median, summary.median_ci)


def _median(summary: Summary) -> float:
    return summary.median if np.isfinite(summary.median) else float("nan")


def _error(summary: Summary) -> tuple[float, float]:
    m = _median(summary)
    low, high = summary.median_ci
    return (
        m - low if np.isfinite(low) else 0.0,
        high - m if np.isfinite(high) else 0.0,
    )


def _bars(
    labels: Sequence[str], groups: dict[str, list[float]], ylabel: str, title: str, path: Path
) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / max(len(groups), 1)
    for i, (name, values) in enumerate(groups.items()):
        ax.bar([j + i * width for j in range(len(labels))], values, width, label=name)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(labels))], labels, rotation=20)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# --- the paper's two studies -----------------------------------------------------------


def simulation_markdown(result: SimulationResult) -> str:
    s = result.config
    header = [
        "# The paper's simulation",
        "",
        f"Seed {s.seed}; {s.runs} runs x {s.trials} trials per model.",
        "",
    ]
    return "\n".join([*header, *simulation_section(result), ""])


def robot_markdown(result: RobotResult) -> str:
    header = [
        "# The paper's robot protocol, simulated",
        "",
        f"Seed {result.config.seed}; 4 presentation orders x {result.config.replicates} runs"
        " per model and condition.",
        "",
    ]
    return "\n".join([*header, *robot_section(result), ""])


# --- robustness ------------------------------------------------------------------------


def robustness_markdown(result: RobustnessResult) -> str:
    lines = ["# Robustness to an imperfect teacher", ""]
    s = result.settings
    lines += [
        f"Large condition without TakePicture, {s.runs} runs × {s.trials} trials per cell, seed {s.seed}.",
        "Steps and teaching signals are medians to convergence with 95% bootstrap CIs; a run that",
        f"did not converge counts as infinite, so a median is '{NOT_CONVERGED}' when half the runs or more did not.",
        "FB also stands for tabular TAMER, the same learner under γ = 0 but for TAMER's credit window,",
        "which only late or wrong feedback brings into play (the late-feedback study measures it).",
        "Q-learning gets no teaching signals and SVRL no feedback, so only the imperfections they",
        "can notice change them.",
        "",
    ]
    verdicts = []
    for imperfection, sweep in result.imperfections.items():
        levels = sweep.levels
        lines += [f"## {imperfection}", "", f"Level: {sweep.description}.", ""]
        lines += [
            "| learner | " + " | ".join(str(v) for v in levels) + " |",
            "|---|" + "---|" * len(levels),
        ]
        for learner, rows in sweep.learners.items():
            cells = [
                f"{r.converged_share:.0%} · {median_with_ci(r.steps)} · {median_with_ci(r.teaching_signals)}"
                for r in rows
            ]
            lines.append(f"| {learner} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Each cell: share converged · median steps [95% CI] · median teaching signals [95% CI].",
            "",
        ]
        svfb_rows, fb_rows = sweep.learners.get("svfb"), sweep.learners.get("fb")
        if svfb_rows and fb_rows:
            verdicts.append(
                _robustness_verdict(imperfection, levels[-1], svfb_rows[-1], fb_rows[-1])
            )
    lines += ["## Where the paper's advantage held", "", *verdicts, ""]
    return "\n".join(lines)


def _robustness_verdict(
    imperfection: str, level: float, svfb: ConvergenceSummary, fb: ConvergenceSummary
) -> str:
    s_signals, f_signals = svfb.teaching_signals.median, fb.teaching_signals.median
    if not np.isfinite(s_signals) and not np.isfinite(f_signals):
        # No median to compare: most runs of both failed; compare how many converged.
        verdict = (
            "neither converged in most runs; SVFB converged in more of them"
            if svfb.converged_share > fb.converged_share
            else "neither converged in most runs, and SVFB did not converge in more of them"
        )
    else:
        held = s_signals < f_signals
        verdict = f"SVFB's advantage in teaching signals {'held' if held else 'did not hold'}"
    return (
        f"- **{imperfection}** at {level}: SVFB converged in {svfb.converged_share:.0%} of runs "
        f"(median {median_with_ci(svfb.teaching_signals)} signals), FB in {fb.converged_share:.0%} "
        f"({median_with_ci(fb.teaching_signals)}): {verdict}."
    )


def robustness_figures(result: RobustnessResult, out: Path) -> list[Path]:
    """One figure per imperfection: share converged and median steps, one curve per learner."""
    paths = []
    for imperfection, sweep in result.imperfections.items():
        x = list(range(len(sweep.levels)))
        fig, (top, bottom) = plt.subplots(1, 2, figsize=(10, 4))
        for learner, rows in sweep.learners.items():
            top.plot(x, [r.converged_share for r in rows], marker="o", label=learner)
            medians = [_median(r.steps) for r in rows]
            errors = list(zip(*[_error(r.steps) for r in rows], strict=True))
            bottom.errorbar(x, medians, yerr=errors, marker="o", capsize=3, label=learner)
        for ax in (top, bottom):
            ax.set_xticks(x, [str(v) for v in sweep.levels])
            ax.set_xlabel(sweep.description)
        top.set_ylabel("share of runs converged")
        bottom.set_ylabel("median steps to convergence (95% CI)")
        bottom.set_yscale("symlog")
        top.legend(fontsize=8)
        fig.suptitle(f"Robustness: {imperfection}")
        fig.tight_layout()
        path = out / f"robustness-{imperfection}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


# --- relearning ------------------------------------------------------------------------


def relearning_markdown(result: RelearningResult) -> str:
    a = result.n_actions
    s = result.settings
    lines = [
        "# Relearning a changed task",
        "",
        f"Large condition without TakePicture, {s.runs} runs × {s.trials} trials; from trial "
        f"{result.switch_trial} Plain objects belong in z3 and Pattern ones in z1. Counts run from the switch "
        "to reconvergence (medians, 95% bootstrap CI; "
        f"'{NOT_CONVERGED}' when half the runs or more did not reconverge).",
        "",
        "| learner | converged before | reconverged | steps | teaching signals | guidance | feedback | states met after | of them changed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for learner, r in result.learners.items():
        lines.append(
            f"| {learner} | {r.converged_before_share:.0%} | {r.converged_after_share:.0%} | {median_with_ci(r.steps)} | "
            f"{median_with_ci(r.teaching_signals)} | {median_with_ci(r.guidance)} | {median_with_ci(r.feedback)} | "
            f"{number(r.states_met_after_median)} | {number(r.changed_states_met_after_median)} |"
        )
    lines += ["", "## The paper's claim", ""]
    svfb, fb = result.learners.get("svfb"), result.learners.get("fb")
    if svfb and fb:
        lines += _relearning_claims(svfb, fb, a)
    lines.append("")
    return "\n".join(lines)


def _relearning_claims(svfb: Relearned, fb: Relearned, a: int) -> list[str]:
    n = svfb.states_met_after_median
    g = finite_or_none(svfb.guidance.median)
    fbs = finite_or_none(fb.teaching_signals.median)
    bound = fb.states_met_after_median * a
    sv = finite_or_none(svfb.teaching_signals.median)
    held = sv is not None and (fbs is None or sv < fbs)
    return [
        f"- SVFB: n = {number(n)} states were met after the switch ({number(svfb.changed_states_met_after_median)} "
        f"with a new intended action); SVFB took {number(g)} guidance signals, "
        f"{'within' if g is not None and g <= n else 'more than'} n, as claimed — but also "
        f"{number(svfb.feedback.median)} feedback signals, which the claim leaves out: "
        f"{number(sv)} signals in all.",
        f"- FB: {number(fbs)} feedback signals to relearn, against n × a = {number(bound)} for the states it met: "
        f"{'below the worst case, as a worst case allows' if fbs is not None and fbs <= bound else 'at or above the worst case'}.",
        f"- SVFB relearned with {'fewer' if held else 'no fewer'} teaching signals than FB: "
        f"the claim {'held' if held else 'did not hold'}.",
    ]


def relearning_figures(result: RelearningResult, out: Path) -> list[Path]:
    learners = list(result.learners)
    groups = {
        "guidance": [_median(result.learners[n].guidance) for n in learners],
        "feedback": [_median(result.learners[n].feedback) for n in learners],
    }
    return [
        _bars(
            learners,
            groups,
            "median signals to reconverge",
            "Relearning after the rule swaps",
            out / "relearning.png",
        )
    ]


# --- cost ------------------------------------------------------------------------------


def cost_markdown(result: CostResult) -> str:
    s = result.settings
    lines = [
        "# Teaching cost as the state space grows",
        "",
        f"With TakePicture (a = 9 actions), {s.runs} runs × {s.trials} trials per condition. "
        "Worst cases are the paper's bounds; measured signals are to convergence (medians with 95% bootstrap CI, "
        "and the maximum over converged runs).",
        "",
        "| condition | n | n + a² | n × a | learner | converged | median signals | max signals | Q-values | states met | Q-values per state |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    verdicts = []
    for name, e in result.conditions.items():
        for learner, r in e.learners.items():
            lines.append(
                f"| {name} | {e.n} | {e.n_plus_a2} | {e.n_times_a} | {learner} | {r.converged_share:.0%} | "
                f"{median_with_ci(r.teaching_signals)} | {number(r.max_teaching_signals_converged)} | "
                f"{number(r.q_values_median)} | {number(r.states_median)} | {number(r.q_values_per_state, 1)} |"
            )
        sv, fb = e.learners["svfb"], e.learners["fb"]
        sv_max, fb_max = sv.max_teaching_signals_converged, fb.max_teaching_signals_converged
        within = sv_max is not None and sv_max <= e.n_plus_a2
        ratio = _ratio(
            finite_or_none(fb.teaching_signals.median), finite_or_none(sv.teaching_signals.median)
        )
        verdicts.append(
            f"- **{name}** (n = {e.n}): SVFB's most signals {number(sv_max)} "
            f"{'≤' if within else '>'} n + a² = {e.n_plus_a2}; FB's {number(fb_max)} against n × a = {e.n_times_a}; "
            f"ratio FB/SVFB of median signals {number(ratio, 1)}. "
            f"SVFB learned {number(sv.q_values_per_state, 1)} Q-values per state met, FB {number(fb.q_values_per_state, 1)}."
        )
    lines += [
        "",
        "## The paper's claims",
        "",
        *verdicts,
        "",
        "The bounds count every state; a teacher meets only the states its objects reach, so the measured "
        "costs sit far below both bounds and grow with the states met, not with n.",
        "",
    ]
    return "\n".join(lines)


def _ratio(x: float | None, y: float | None) -> float | None:
    return None if x is None or y is None or y == 0 else x / y


def cost_figures(result: CostResult, out: Path) -> list[Path]:
    conditions = result.conditions
    n = [c.n for c in conditions.values()]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(n, [c.n_plus_a2 for c in conditions.values()], "--", label="n + a² (SVFB worst case)")
    ax.plot(n, [c.n_times_a for c in conditions.values()], ":", label="n × a (FB worst case)")
    for learner in ("svfb", "fb"):
        ax.plot(
            n,
            [
                c.learners[learner].max_teaching_signals_converged or float("nan")
                for c in conditions.values()
            ],
            marker="o",
            label=f"{learner}: most signals measured",
        )
    ax.set_xlabel("states n")
    ax.set_ylabel("teaching signals")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title("Teaching cost as the state space grows")
    fig.tight_layout()
    path = out / "cost.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


# --- wrong feedback --------------------------------------------------------------------


def wrong_feedback_markdown(result: WrongFeedbackResult) -> str:
    s = result.settings
    lines = [
        "# Correcting wrong feedback",
        "",
        f"Large condition without TakePicture, {s.runs} runs × {s.trials} trials. The teacher punishes the "
        "intended action the first time it is taken in each state, then teaches correctly.",
        "",
        "| learner | converged (perfect / punished) | steps, perfect | steps, punished | extra steps | signals, perfect | signals, punished | extra signals |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for learner, r in result.learners.items():
        p, q = r.perfect, r.punished
        lines.append(
            f"| {learner} | {p.converged_share:.0%} / {q.converged_share:.0%} | {median_with_ci(p.steps)} | "
            f"{median_with_ci(q.steps)} | {number(r.extra_steps)} | {median_with_ci(p.teaching_signals)} | "
            f"{median_with_ci(q.teaching_signals)} | {number(r.extra_signals)} |"
        )
    sv, fb = result.learners.get("svfb"), result.learners.get("fb")
    lines += ["", "## The paper's claim", ""]
    if sv and fb:
        es, ef = sv.extra_signals, fb.extra_signals
        held = es is not None and (ef is None or es < ef)
        lines.append(
            f"- SVFB needed {number(es)} extra teaching signals ({number(sv.extra_steps)} extra steps) to recover, "
            f"FB {number(ef)} ({number(fb.extra_steps)} steps): the claim that SVFB corrects wrong feedback more "
            f"easily {'held' if held else 'did not hold'}."
        )
        lines.append(
            f"- Relative to each learner's own perfect-teacher cost: SVFB +{number(_share(sv), 0)}%, "
            f"FB +{number(_share(fb), 0)}%."
        )
    lines.append("")
    return "\n".join(lines)


def _share(r: Recovery) -> float | None:
    base = finite_or_none(r.perfect.teaching_signals.median)
    extra = r.extra_signals
    return None if extra is None or not base else 100.0 * extra / base


def wrong_feedback_figures(result: WrongFeedbackResult, out: Path) -> list[Path]:
    learners = list(result.learners)
    groups = {
        "perfect teacher": [_median(result.learners[n].perfect.teaching_signals) for n in learners],
        "first correct action punished": [
            _median(result.learners[n].punished.teaching_signals) for n in learners
        ],
    }
    return [
        _bars(
            learners,
            groups,
            "median teaching signals to convergence",
            "Correcting wrong feedback",
            out / "wrong-feedback.png",
        )
    ]


SIMULATION = StudyRenderer(
    SimulationStudy, simulation_markdown, lambda r, out: [simulation_figure(r, out)]
)
ROBOT_PROTOCOL = StudyRenderer(
    RobotProtocolStudy, robot_markdown, lambda r, out: [robot_figure(r, out)]
)
ROBUSTNESS = StudyRenderer(RobustnessStudy, robustness_markdown, robustness_figures)
RELEARNING = StudyRenderer(RelearningStudy, relearning_markdown, relearning_figures)
COST = StudyRenderer(CostStudy, cost_markdown, cost_figures)
WRONG_FEEDBACK = StudyRenderer(WrongFeedbackStudy, wrong_feedback_markdown, wrong_feedback_figures)
RAW_SIGNALS = StudyRenderer(RawSignalsStudy, raw_signals.report_text, raw_signals.figures_of)
LATE_FEEDBACK = StudyRenderer(LateFeedbackStudy, late_feedback.markdown, late_feedback.figures)


def renderer_of(study: type[Study]) -> StudyRenderer:
    """The renderer ``study.renderer`` names; it must name ``study`` back."""
    where = getattr(study, "renderer", None)
    if not isinstance(where, str) or where.count(":") != 1:
        raise TypeError(f"{study.__name__}.renderer must be 'module:attribute', got {where!r}")
    module, attribute = where.split(":")
    renderer = getattr(importlib.import_module(module), attribute, None)
    if not isinstance(renderer, StudyRenderer):
        raise TypeError(f"{study.__name__}.renderer names {where}, which is no StudyRenderer")
    if renderer.study is not study:
        raise TypeError(
            f"{study.__name__}.renderer names {where}, the renderer of {renderer.study.__name__}"
        )
    return renderer


def render_study(study: type[Study], result: Any, out: Path, figures: bool = True) -> str:
    """The study's report.md text; with ``figures``, its PNGs are written into ``out`` and linked."""
    renderer = renderer_of(study)
    report = renderer.markdown(result)
    if figures:
        paths = renderer.figures(result, out)
        report += "\n## Figures\n\n" + "\n".join(f"![{p.stem}]({p.name})" for p in paths) + "\n"
    return report
