"""Relearning study: the sorting rule swaps mid-run (Plain to z3, Pattern to z1).

The paper's claim (Section VI): once the Teaching Model has learned what the signals
mean, relearning takes only the new guidance signals, one per state (n), while
feedback alone restarts from scratch (n × a). The teacher's signals keep their
meanings; it guides again each state whose intended action changed.
"""

from __future__ import annotations

import numpy as np

from svfb.engine import Experiment
from svfb.learners import make_learner
from svfb.metrics import run_metrics, summarize_many, trials_between
from svfb.studies.beyond import FEEDBACK_LEARNERS, Cell, StudySettings, median_with_ci, number
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import TeacherConfig, plan_intended_actions


def cells(settings: StudySettings) -> list[Cell]:
    task, swapped = make_sorting_task(), make_sorting_task(swapped_rule=True)
    switch = max(1, settings.trials // 2)
    return [
        Cell(
            (learner,),
            Experiment(
                task,
                make_learner(learner),
                TeacherConfig(),
                n_trials=settings.trials,
                changed_task=swapped,
                switch_trial=switch,
            ),
            keep_record=True,
        )
        for learner in FEEDBACK_LEARNERS
    ]


def analyse(settings: StudySettings, measured: dict) -> dict:
    task, swapped = make_sorting_task(), make_sorting_task(swapped_rule=True)
    changed = plan_intended_actions(task) != plan_intended_actions(swapped)
    switch = max(1, settings.trials // 2)
    out = {"switch_trial": switch, "n_actions": task.n_actions, "learners": {}}
    for (learner,), m in measured.items():
        before = run_metrics(trials_between(m.record, 0, switch), task.undesired)
        after_record = trials_between(m.record, switch)
        after = run_metrics(after_record, task.undesired)
        runs = np.repeat(np.arange(after_record.n_runs), np.diff(after_record.run_offsets))
        pairs = np.unique(runs * task.n_states + after_record.state)
        states_met = np.bincount(pairs // task.n_states, minlength=after_record.n_runs)
        changed_met = np.bincount(
            pairs // task.n_states,
            weights=changed[pairs % task.n_states],
            minlength=after_record.n_runs,
        )
        summaries = summarize_many(
            {
                "steps": after.steps_to_convergence,
                "teaching_signals": after.teaching_signals,
                "guidance": after.guidance,
                "feedback": after.feedback,
            },
            settings.seed,
        )
        out["learners"][learner] = {
            "converged_before_share": float(before.converged.mean()),
            "converged_after_share": float(after.converged.mean()),
            **{name: summary.as_dict() for name, summary in summaries.items()},
            "states_met_after_median": float(np.median(states_met)),
            "changed_states_met_after_median": float(np.median(changed_met)),
        }
    return out


def report(data: dict) -> str:
    a = data["n_actions"]
    s = data["settings"]
    lines = [
        "# Relearning a changed task",
        "",
        f"Large condition without TakePicture, {s['runs']} runs × {s['trials']} trials; from trial "
        f"{data['switch_trial']} Plain objects belong in z3 and Pattern ones in z1. Counts run from the switch "
        "to reconvergence (medians, 95% bootstrap CI; '—' when half the runs or more did not reconverge).",
        "",
        "| learner | converged before | reconverged | steps | teaching signals | guidance | feedback | states met after | of them changed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for learner, r in data["learners"].items():
        lines.append(
            f"| {learner} | {r['converged_before_share']:.0%} | {r['converged_after_share']:.0%} | {median_with_ci(r['steps'])} | "
            f"{median_with_ci(r['teaching_signals'])} | {median_with_ci(r['guidance'])} | {median_with_ci(r['feedback'])} | "
            f"{number(r['states_met_after_median'])} | {number(r['changed_states_met_after_median'])} |"
        )
    lines += ["", "## The paper's claim", ""]
    svfb, fb = data["learners"].get("svfb"), data["learners"].get("fb")
    if svfb and fb:
        n = svfb["states_met_after_median"]
        g = svfb["guidance"]["median"]
        fbs = fb["teaching_signals"]["median"]
        lines.append(
            f"- SVFB: n = {number(n)} states were met after the switch ({number(svfb['changed_states_met_after_median'])} "
            f"with a new intended action); SVFB took {number(g)} guidance signals, "
            f"{'within' if g is not None and g <= n else 'more than'} n, as claimed — but also "
            f"{number(svfb['feedback']['median'])} feedback signals, which the claim leaves out: "
            f"{number(svfb['teaching_signals']['median'])} signals in all."
        )
        bound = fb["states_met_after_median"] * a
        lines.append(
            f"- FB: {number(fbs)} feedback signals to relearn, against n × a = {number(bound)} for the states it met: "
            f"{'below the worst case, as a worst case allows' if fbs is not None and fbs <= bound else 'at or above the worst case'}."
        )
        sv = svfb["teaching_signals"]["median"]
        held = sv is not None and (fbs is None or sv < fbs)
        lines.append(
            f"- SVFB relearned with {'fewer' if held else 'no fewer'} teaching signals than FB: "
            f"the claim {'held' if held else 'did not hold'}."
        )
    lines.append("")
    return "\n".join(lines)
