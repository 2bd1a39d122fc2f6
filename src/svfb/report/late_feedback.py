"""The late-feedback study's report.md and figure."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from svfb.metrics import Summary
from svfb.report.cells import NOT_CONVERGED, median_with_ci, stored_convergence_number
from svfb.studies.late_feedback import CREDITS, LEARNERS, Delay, LateFeedbackResult


def _steps(summary: Summary) -> str:
    return median_with_ci(summary.median, summary.median_ci)


def _lands(delay: Delay) -> str:
    if delay.unit != "seconds (timed pace)":
        return f"{delay.late_steps} late"
    parts = [
        ("refused" if k < 0 else f"{k} late") + f" {share:.0%}"
        for k, share in sorted(delay.landings.items())
        if share > 0
    ]
    return ", ".join(parts)


def _value(delay: Delay) -> str:
    return f"{delay.value:g} s" if delay.unit.startswith("seconds") else f"{delay.value:g}"


def markdown(result: LateFeedbackResult) -> str:
    s = result.settings
    t: dict[str, Any] = result.targets
    lines = [
        "# Late feedback",
        "",
        f"Large condition without TakePicture, {s.runs} runs × {s.trials} trials, seed {s.seed}. "
        "Converged: every action of every later trial intended (the strict reading). "
        "*none*: feedback is about the action it lands on (the paper); *auto*: the learner works "
        "out the teacher's delay from the feedback (a credit window of 4 steps).",
        "",
        "| delay | lands | " + " | ".join(f"{n} {c}" for n in LEARNERS for c in CREDITS) + " |",
        "|---|---|" + "---|" * (len(LEARNERS) * len(CREDITS)),
    ]
    for delay in _delays(result):
        cells = []
        for learner in LEARNERS:
            for credit in CREDITS:
                row = result.row(delay.unit, delay.value, learner, credit).summary
                cells.append(f"{row.converged_share:.0%}, {_steps(row.steps)}")
        unit = delay.unit if delay.unit != "steps" else "steps late"
        lines.append(f"| {unit} {_value(delay)} | {_lands(delay)} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Each cell: the share of runs converged, and the median steps to convergence with its 95% "
        f"bootstrap CI ('{NOT_CONVERGED}' where fewer than half converged). Seconds under the time model "
        "become steps at its seconds per step; in the timed pace each nod is followed "
        "event by event, and the simulated teacher has the most common delay, the other nods "
        "missing. 'on time, erring': 10% of feedback has the wrong sign.",
        "",
        "## Targets",
        "",
        f"- SVFB with auto credit converged in {t['svfb_auto_converged_1_late']} of {t['runs']} runs one "
        f"step late and {t['svfb_auto_converged_2_late']} two steps late (target: at least 90%): "
        f"{'met' if t['converges_in_90_percent'] else 'not met'}.",
        "- On time with a consistent teacher, auto took "
        + ("exactly the steps of" if t["on_time_identical_to_none"] else "other steps than")
        + " the paper's rule, run for run.",
        "- On time with 10% wrong feedback: median steps "
        f"{stored_convergence_number(t['erring_median_steps']['auto'])} (auto) against "
        f"{stored_convergence_number(t['erring_median_steps']['none'])} (none); their 95% CIs "
        + ("overlap (within noise)." if t["erring_within_noise"] else "do not overlap."),
        "",
    ]
    return "\n".join(lines)


def _delays(result: LateFeedbackResult) -> list[Delay]:
    seen: dict[tuple[str, float], Delay] = {}
    for row in result.rows:
        seen.setdefault((row.delay.unit, row.delay.value), row.delay)
    return list(seen.values())


def figures(result: LateFeedbackResult, out: Path) -> list[Path]:
    steps = [d for d in _delays(result) if d.unit == "steps"]
    x = [d.value for d in steps]
    fig, ax = plt.subplots(figsize=(7, 4))
    for learner, colour in zip(LEARNERS, ("tab:blue", "tab:red", "tab:green"), strict=True):
        for credit, style in zip(CREDITS, ("--", "-"), strict=True):
            shares = [result.row("steps", v, learner, credit).summary.converged_share for v in x]
            ax.plot(x, shares, style, color=colour, marker="o", label=f"{learner}, {credit}")
    ax.set_xlabel("feedback delay (steps)")
    ax.set_ylabel("share of runs converged (strict)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xticks(x)
    ax.set_title("Late feedback: the paper's credit (dashed) and auto credit (solid)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "late-feedback.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]
