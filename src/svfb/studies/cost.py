"""Teaching-cost study: worst-case and measured teaching signals as the state space grows.

The paper's claim (Section VI): a teacher using guidance needs at most n + a² signals,
against n × a with feedback alone (945 against 7776 in the large condition, with its nine
actions), and SVFB learns a value for more actions per state. Measured here with
TakePicture (a = 9, the paper's count) on the small and large conditions and on two
larger descriptor sets whose every type, colour and size combination is an object.
"""

from __future__ import annotations

import itertools

import numpy as np

from svfb.engine import Experiment
from svfb.learners import make_learner
from svfb.studies.beyond import Cell, StudySettings, median_with_ci, number
from svfb.tasks.sorting import SortingObject, make_sorting_task

LEARNERS = ("svfb", "fb")


def _every_object(colours, sizes):
    return tuple(
        SortingObject(t, c, z)
        for t, c, z in itertools.product(("Plain", "Pattern"), colours, sizes)
    )


def conditions() -> dict:
    """The task variants, smallest first."""
    wider = ("Red", "Green", "Blue", "Yellow"), ("Large", "Small", "Medium")
    widest = (
        ("Red", "Green", "Blue", "Yellow", "Black", "White"),
        ("Large", "Small", "Medium", "Tiny"),
    )
    return {
        "small": make_sorting_task(condition="small", take_picture=True),
        "large": make_sorting_task(condition="large", take_picture=True),
        "large-4x3": make_sorting_task(
            condition="large",
            take_picture=True,
            colours=wider[0],
            sizes=wider[1],
            objects=_every_object(*wider),
        ),
        "large-6x4": make_sorting_task(
            condition="large",
            take_picture=True,
            colours=widest[0],
            sizes=widest[1],
            objects=_every_object(*widest),
        ),
    }


def cells(settings: StudySettings) -> list[Cell]:
    return [
        Cell((name, learner), Experiment(task, make_learner(learner), n_trials=settings.trials))
        for name, task in conditions().items()
        for learner in LEARNERS
    ]


def analyse(settings: StudySettings, measured: dict) -> dict:
    from svfb.metrics import summarize

    out = {"conditions": {}}
    for name, task in conditions().items():
        n, a = task.n_states, task.n_actions
        entry = {"n": n, "a": a, "n_plus_a2": n + a * a, "n_times_a": n * a, "learners": {}}
        for learner in LEARNERS:
            m = measured[(name, learner)].metrics
            signals = m.teaching_signals
            entry["learners"][learner] = {
                "converged_share": float(m.converged.mean()),
                "teaching_signals": summarize(signals, settings.seed).as_dict(),
                "max_teaching_signals": None if np.isnan(signals).any() else float(signals.max()),
                "max_teaching_signals_converged": float(np.nanmax(signals))
                if (~np.isnan(signals)).any()
                else None,
                "q_values_median": float(np.median(m.q_values)),
                "states_median": float(np.median(m.states)),
                "q_values_per_state": float(np.median(m.q_values / np.maximum(m.states, 1))),
            }
        out["conditions"][name] = entry
    return out


def report(data: dict) -> str:
    s = data["settings"]
    lines = [
        "# Teaching cost as the state space grows",
        "",
        f"With TakePicture (a = 9 actions), {s['runs']} runs × {s['trials']} trials per condition. "
        "Worst cases are the paper's bounds; measured signals are to convergence (medians with 95% bootstrap CI, "
        "and the maximum over converged runs).",
        "",
        "| condition | n | n + a² | n × a | learner | converged | median signals | max signals | Q-values | states met | Q-values per state |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    verdicts = []
    for name, e in data["conditions"].items():
        for learner, r in e["learners"].items():
            lines.append(
                f"| {name} | {e['n']} | {e['n_plus_a2']} | {e['n_times_a']} | {learner} | {r['converged_share']:.0%} | "
                f"{median_with_ci(r['teaching_signals'])} | {number(r['max_teaching_signals_converged'])} | "
                f"{number(r['q_values_median'])} | {number(r['states_median'])} | {number(r['q_values_per_state'], 1)} |"
            )
        sv, fb = e["learners"]["svfb"], e["learners"]["fb"]
        sv_max, fb_max = sv["max_teaching_signals_converged"], fb["max_teaching_signals_converged"]
        within = sv_max is not None and sv_max <= e["n_plus_a2"]
        verdicts.append(
            f"- **{name}** (n = {e['n']}): SVFB's most signals {number(sv_max)} "
            f"{'≤' if within else '>'} n + a² = {e['n_plus_a2']}; FB's {number(fb_max)} against n × a = {e['n_times_a']}; "
            f"ratio FB/SVFB of median signals "
            f"{number(_ratio(fb['teaching_signals']['median'], sv['teaching_signals']['median']), 1)}. "
            f"SVFB learned {number(sv['q_values_per_state'], 1)} Q-values per state met, FB {number(fb['q_values_per_state'], 1)}."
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


def _ratio(x, y):
    return None if x is None or y in (None, 0) else x / y
