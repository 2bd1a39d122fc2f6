"""Wrong-feedback study: the intended action is punished the first time it is taken in each state.

The paper's claim (Section VI): with feedback alone a punished optimal action waits
until every other action has been tried and punished in that state; with SVFB the
guidance-action value is shared by many states, so one wrong feedback weighs less and
is corrected sooner. Recovery cost = steps and signals to convergence under this
teacher minus under the perfect one.
"""

from __future__ import annotations

from svfb.engine import Experiment
from svfb.learners import make_learner
from svfb.studies.beyond import (
    FEEDBACK_LEARNERS,
    Cell,
    StudySettings,
    convergence_summary,
    median_with_ci,
    number,
)
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig

TEACHERS = {"perfect": TeacherConfig(), "punished": TeacherConfig(punish_first_correct=True)}


def cells(settings: StudySettings) -> list[Cell]:
    task = make_sorting_task()
    return [
        Cell(
            (name, learner),
            Experiment(task, make_learner(learner), teacher, n_trials=settings.trials),
        )
        for name, teacher in TEACHERS.items()
        for learner in FEEDBACK_LEARNERS
    ]


def analyse(settings: StudySettings, measured: dict) -> dict:
    out = {"learners": {}}
    for learner in FEEDBACK_LEARNERS:
        perfect = convergence_summary(measured[("perfect", learner)].metrics, settings.seed)
        punished = convergence_summary(measured[("punished", learner)].metrics, settings.seed)
        out["learners"][learner] = {
            "perfect": perfect,
            "punished": punished,
            "extra_steps": _minus(punished["steps"]["median"], perfect["steps"]["median"]),
            "extra_signals": _minus(
                punished["teaching_signals"]["median"], perfect["teaching_signals"]["median"]
            ),
        }
    return out


def _minus(x, y):
    return None if x is None or y is None else x - y


def report(data: dict) -> str:
    s = data["settings"]
    lines = [
        "# Correcting wrong feedback",
        "",
        f"Large condition without TakePicture, {s['runs']} runs × {s['trials']} trials. The teacher punishes the "
        "intended action the first time it is taken in each state, then teaches correctly.",
        "",
        "| learner | converged (perfect / punished) | steps, perfect | steps, punished | extra steps | signals, perfect | signals, punished | extra signals |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for learner, r in data["learners"].items():
        p, q = r["perfect"], r["punished"]
        lines.append(
            f"| {learner} | {p['converged_share']:.0%} / {q['converged_share']:.0%} | {median_with_ci(p['steps'])} | "
            f"{median_with_ci(q['steps'])} | {number(r['extra_steps'])} | {median_with_ci(p['teaching_signals'])} | "
            f"{median_with_ci(q['teaching_signals'])} | {number(r['extra_signals'])} |"
        )
    sv, fb = data["learners"].get("svfb"), data["learners"].get("fb")
    lines += ["", "## The paper's claim", ""]
    if sv and fb:
        es, ef = sv["extra_signals"], fb["extra_signals"]
        held = es is not None and (ef is None or es < ef)
        lines.append(
            f"- SVFB needed {number(es)} extra teaching signals ({number(sv['extra_steps'])} extra steps) to recover, "
            f"FB {number(ef)} ({number(fb['extra_steps'])} steps): the claim that SVFB corrects wrong feedback more "
            f"easily {'held' if held else 'did not hold'}."
        )
        rel_s = _share(sv)
        rel_f = _share(fb)
        lines.append(
            f"- Relative to each learner's own perfect-teacher cost: SVFB +{number(rel_s, 0)}%, FB +{number(rel_f, 0)}%."
        )
    lines.append("")
    return "\n".join(lines)


def _share(r):
    base = r["perfect"]["teaching_signals"]["median"]
    return None if r["extra_signals"] is None or not base else 100.0 * r["extra_signals"] / base
