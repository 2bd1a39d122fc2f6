"""Robustness study: every teacher imperfection at five levels, with every learner.

The paper did not verify robustness to sparse and inconsistent teaching signals, nor
several signals for one action or one signal for several actions (Section VII).
"""

from __future__ import annotations

from dataclasses import replace

from svfb.engine import Experiment
from svfb.learners import make_learner
from svfb.studies.beyond import (
    EVERY_LEARNER,
    Cell,
    StudySettings,
    convergence_summary,
    median_with_ci,
)
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig

IMPERFECTIONS: dict[str, tuple] = {
    "wrong_feedback": (0.0, 0.05, 0.1, 0.2, 0.3),
    "missing_feedback": (0.0, 0.1, 0.2, 0.4, 0.6),
    "feedback_decay": (1.0, 0.998, 0.995, 0.99, 0.98),
    "wrong_guidance": (0.0, 0.1, 0.2, 0.3, 0.5),
    "missing_guidance": (0.0, 0.1, 0.2, 0.4, 0.6),
    "synonyms": (1, 2, 3, 4, 5),
    "shared_signal": (0, 1, 2, 3, 4),
    "late_feedback": (0, 1, 2, 3, 4),
}
"""Each imperfection's five levels; the first is the perfect teacher."""

DESCRIPTIONS = {
    "wrong_feedback": "probability that a feedback's sign is flipped",
    "missing_feedback": "probability that a step gets no feedback",
    "feedback_decay": "a tiring teacher: feedback rate × this per trial",
    "wrong_guidance": "probability that a signal names another action",
    "missing_guidance": "probability that a new state is left unguided",
    "synonyms": "signals per action, picked at random",
    "shared_signal": "signals that each stand for two actions",
    "late_feedback": "steps by which feedback lands late",
}


def cells(settings: StudySettings) -> list[Cell]:
    task = make_sorting_task()
    out = []
    for imperfection, levels in IMPERFECTIONS.items():
        for level in levels:
            teacher = replace(TeacherConfig(), **{imperfection: level})
            for learner in EVERY_LEARNER:
                experiment = Experiment(
                    task, make_learner(learner), teacher, n_trials=settings.trials
                )
                out.append(Cell((imperfection, level, learner), experiment))
    return out


def analyse(settings: StudySettings, measured: dict) -> dict:
    table = {}
    # Cells were made level by level, so each learner's rows come in the levels' order.
    for (imperfection, _level, learner), m in measured.items():
        entry = table.setdefault(
            imperfection, {"levels": list(IMPERFECTIONS[imperfection]), "learners": {}}
        )
        entry["learners"].setdefault(learner, []).append(
            convergence_summary(m.metrics, settings.seed)
        )
    return {"learners": list(EVERY_LEARNER), "imperfections": table, "descriptions": DESCRIPTIONS}


def report(data: dict) -> str:
    lines = ["# Robustness to an imperfect teacher", ""]
    s = data["settings"]
    lines += [
        f"Large condition without TakePicture, {s['runs']} runs × {s['trials']} trials per cell, seed {s['seed']}.",
        "Steps and teaching signals are medians to convergence with 95% bootstrap CIs; a run that",
        "did not converge counts as infinite, so a median is '—' when half the runs or more did not.",
        "FB also stands for tabular TAMER, which is the same learner under γ = 0. Q-learning gets no",
        "teaching signals and SVRL no feedback, so only the imperfections they can notice change them.",
        "",
    ]
    verdicts = []
    for imperfection, entry in data["imperfections"].items():
        levels = entry["levels"]
        lines += [f"## {imperfection}", "", f"Level: {data['descriptions'][imperfection]}.", ""]
        lines += [
            "| learner | " + " | ".join(str(v) for v in levels) + " |",
            "|---|" + "---|" * len(levels),
        ]
        for learner, rows in entry["learners"].items():
            cells_ = [
                f"{r['converged_share']:.0%} · {median_with_ci(r['steps'])} · {median_with_ci(r['teaching_signals'])}"
                for r in rows
            ]
            lines.append(f"| {learner} | " + " | ".join(cells_) + " |")
        lines += [
            "",
            "Each cell: share converged · median steps [95% CI] · median teaching signals [95% CI].",
            "",
        ]
        svfb_rows, fb_rows = entry["learners"].get("svfb"), entry["learners"].get("fb")
        if svfb_rows and fb_rows:
            worst_s, worst_f = svfb_rows[-1], fb_rows[-1]
            if _signals(worst_s) == _signals(worst_f) == float("inf"):
                # No median to compare: most runs of both failed; compare how many converged.
                better = worst_s["converged_share"] > worst_f["converged_share"]
                verdict = (
                    "neither converged in most runs; SVFB converged in more of them"
                    if better
                    else "neither converged in most runs, and SVFB did not converge in more of them"
                )
            else:
                better = _signals(worst_s) < _signals(worst_f)
                verdict = (
                    f"SVFB's advantage in teaching signals {'held' if better else 'did not hold'}"
                )
            verdicts.append(
                f"- **{imperfection}** at {levels[-1]}: SVFB converged in {worst_s['converged_share']:.0%} of runs "
                f"(median {median_with_ci(worst_s['teaching_signals'])} signals), FB in {worst_f['converged_share']:.0%} "
                f"({median_with_ci(worst_f['teaching_signals'])}): {verdict}."
            )
    lines += ["## Where the paper's advantage held", "", *verdicts, ""]
    return "\n".join(lines)


def _signals(row: dict) -> float:
    value = row["teaching_signals"]["median"]
    return float("inf") if value is None else value
