"""Everything ``svfb reproduce`` writes: figures, JSON and ``report.md``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from svfb import readings
from svfb.metrics import summarize
from svfb.report.convergence import plot_convergence
from svfb.report.figures import plot_fig6_rows
from svfb.report.output import write_json, write_text
from svfb.report.paper_tables import (
    Table,
    convergence_readings_table,
    definitions_table,
    direction_checks,
    number,
    ordering_checks,
    reductions_table,
    reversals,
    robot_convergence_table,
    robot_table,
    simulation_tables,
    values_per_state_table,
)
from svfb.studies.base import study_json
from svfb.studies.paper import (
    MODELLED_TABLE_ONE_LABELS,
    PAPER_MAX_STEPS,
    RobotProtocolStudy,
    RobotResult,
    SimulationResult,
    SimulationStudy,
)
from svfb.teacher_time import paper_time_fit_statement


def simulation_figure(sim: SimulationResult, out: Path) -> Path:
    """Fig. 5: the probability of converging before n steps, beside the paper's maxima."""
    notes = {}
    for model in sim.metrics:
        counts = sim.outcome_counts(model)
        if counts.on_policy is not None:
            notes[model] = f"{counts.on_policy}/{counts.runs} on the intended policy"
    return plot_convergence(
        {m: v.steps_to_convergence for m, v in sim.metrics.items()},
        out / "fig5.png",
        title="Probability to converge before n steps\n(large, no TakePicture;"
        f" convergence reading `{sim.config.convergence}`)",
        paper_max=PAPER_MAX_STEPS,
        notes=notes,
    )


def robot_figure(robot: RobotResult, out: Path) -> Path:
    """Fig. 6: cumulative guidance and negative feedback against modelled minutes (as the
    paper draws it), and below against the protocol's steps."""
    by_minute, by_step = {}, {}
    for condition, models in robot.curves.items():
        by_minute[condition] = {
            m: (c.minutes, c.guidance_by_minute, c.negative_feedback_by_minute)
            for m, c in models.items()
        }
        by_step[condition] = {
            m: (
                np.arange(1, len(c.guidance_by_step) + 1),
                c.guidance_by_step,
                c.negative_feedback_by_step,
            )
            for m, c in models.items()
        }
    return plot_fig6_rows(
        {"training time (min, modelled)": by_minute, "step": by_step}, out / "fig6.png"
    )


def write_reproduction(
    sim: SimulationResult, robot: RobotResult, out: Path, seconds: float
) -> list[Path]:
    """Write fig5.png, fig6.png, simulation.json, robot.json and report.md into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    fig5 = simulation_figure(sim, out)
    fig6 = robot_figure(robot, out)
    write_json(out / "simulation.json", study_json(SimulationStudy, sim))
    write_json(out / "robot.json", study_json(RobotProtocolStudy, robot))
    report = write_text(out / "report.md", render_report(sim, robot, seconds))
    return [fig5, fig6, out / "simulation.json", out / "robot.json", report]


def simulation_section(sim: SimulationResult) -> list[str]:
    """The report's Section IV part: Fig. 5, its tables and the paper's orderings."""
    parts = [
        "## Simulation (Section IV, Fig. 5)",
        "",
        "Large state space, no TakePicture, each trial's object drawn uniformly from the six;"
        " feedback on every step, guidance the first time each state is met.",
        "",
        "![Fig. 5](fig5.png)",
        "",
    ]
    parts += [
        f"Convergence reading: `{sim.config.convergence}` (`--convergence`). A trial is done"
        " right under it when: "
        + readings.CONVERGENCE_DEFINITIONS[sim.config.convergence]
        + ". A run has converged after its last trial not done right; a run whose last trial is not done right never converged (null in"
        " simulation.json, +inf in the medians).",
        "",
    ]
    for table in simulation_tables(sim):
        parts += [f"### {table.title}", "", table.markdown(), ""]
    parts += [
        "### Every convergence reading against the paper's maxima",
        "",
        "What each reading counts as a trial done right:",
        "",
        *[
            f"- `{name}`: {definition}"
            for name, definition in readings.CONVERGENCE_DEFINITIONS.items()
        ],
        "",
        convergence_readings_table(sim).markdown(),
        "",
        f"Default `{readings.DEFAULT_CONVERGENCE_READING}`: decided from the paper's words"
        " and the task specification before any number was compared (`docs/decisions.md`):"
        " a run that still makes a wrong action in a later trial has not converged. The other"
        " readings are for comparison only; none was chosen by its closeness to the paper's"
        " numbers.",
        "",
    ]
    parts += ["### The paper's orderings", ""]
    for claim, held, numbers in ordering_checks(sim):
        parts.append(f"- {'held' if held else 'did NOT hold'}: {claim} ({numbers})")
    return parts


def robot_section(robot: RobotResult) -> list[str]:
    """The report's Section V part: Fig. 6, Table I and the direction of every row."""
    parts = [
        "## Robot protocol (Section V, Table I, Fig. 6)",
        "",
        "TakePicture included, both conditions; the six objects in four random orders fixed"
        " beforehand (the same for both models), each presented twice (small) or three times"
        " (large); feedback on every step; guidance when the robot recalls no signal for a state"
        " or the wrong one. The paper's teacher was a person and ours is perfect, so our counts"
        " are lower; the question is whether every row keeps the paper's direction.",
        "",
        "![Fig. 6](fig6.png)",
        "",
        "Fig. 6 is drawn against modelled minutes as the paper draws it against minutes (top"
        " row); the bottom row is the same curves against steps. "
        + paper_time_fit_statement()
        + " (`docs/reproduction-notes.md`).",
        "",
        f"### {robot_table(robot).title}",
        "",
        robot_table(robot).markdown(),
        "",
    ]
    for table in (definitions_table(robot), reductions_table(robot), values_per_state_table(robot)):
        parts += [f"### {table.title}", "", table.markdown(), ""]
    convergence = robot_convergence_table(robot)
    parts += [
        f"### {convergence.title}",
        "",
        'Section V: "the feedback-only model converged after at most 36 minutes, while the'
        " model with guidance converged within 17 minutes. In the large state space however,"
        " the feedback-only model did not completely converge after an hour of training, while"
        ' the model with guidance converged after at most 24 minutes." The minutes are'
        f" counted under `{readings.DEFAULT_CONVERGENCE_READING}`, the reading of Fig. 5 too;"
        " the other readings are shown for comparison (with at most three presentations of"
        " each object, `settled-path` takes a run's last trial as its own reference and calls"
        " almost every run converged).",
        "",
        convergence.markdown(),
        "",
        "### Does SVFB vs FB go the paper's way in every row?",
        "",
    ]
    for condition, row, same, mine, paper in direction_checks(robot):
        verdict = "same direction" if same else "DIFFERENT direction"
        parts.append(
            f"- {condition}, {MODELLED_TABLE_ONE_LABELS[row]}: {verdict} (SVFB - FB: ours {mine:+.1f}, paper {paper:+.0f})"
        )
    against = reversals(robot)
    parts += ["", "Rows against the paper's direction, under every reading, and why:", ""]
    parts += against or ["- none, under any reading"]
    return parts


def robot_tables(robot: RobotResult, compact: bool = False) -> list[Table]:
    """The robot protocol's tables, in the order the terminal shows them (``compact``: Table I
    with ours and the paper's in one cell)."""
    return [
        robot_table(robot, compact=compact),
        reductions_table(robot),
        values_per_state_table(robot),
        robot_convergence_table(robot),
    ]


def render_report(sim: SimulationResult, robot: RobotResult, seconds: float) -> str:
    s = sim.config
    parts = [
        "# svfb reproduce: the paper's results, simulated",
        "",
        f"Seed {s.seed}; simulation: {s.runs} runs x {s.trials} trials per model; robot protocol:"
        f" 4 presentation orders x {robot.config.replicates} runs per model and condition."
        f" Simulated in {seconds:.1f} s.",
        "",
        *simulation_section(sim),
        "",
        *robot_section(robot),
    ]
    parts += ["", "## Where our numbers differ from the paper's, and why", ""]
    parts += differences(sim, robot)
    parts += [
        "",
        "## Decisions",
        "",
        "Where the paper and the task specification are silent, the choices made are listed in"
        " `docs/decisions.md` of the project.",
        "",
    ]
    return "\n".join(parts)


QLEARNING_CANDIDATES = (
    " What the paper may have done differently, each measured at the paper's setting (100"
    " runs, seed 0, `python benchmarks/qlearning_convergence.py`; `docs/reproduction-notes.md`)."
    " More trials: 84/100 converged at 400 trials, 86/100 at 800, 83/100 at 2000, and 32/100"
    " on the intended policy at every length, as at 200. Slower exploration decay: ε lowered"
    " 0.0001 a step, 87/100 converged, 33/100 on the policy; 0.00001 a step, 60/100 and 35/100."
    " ε 0.3: 80/100 and 34/100. Other discounts do worse (γ 0.9: 72/100 and 14/100; γ 0.99:"
    " 60/100 and 4/100), and so do values starting at 0 (44/100 and 0/100). Only the readings"
    " that accept wrong actions (`correct-placement`, `first-intended-trial`, `settled-path`)"
    " call every run converged. No setting we tried reproduces the paper's claim."
)


def differences(sim: SimulationResult, robot: RobotResult) -> list[str]:
    """Plain statements of where we differ, with the numbers, and the causes we found."""
    lines = []
    for model, m in sim.metrics.items():
        summary = summarize(m.steps_to_convergence)
        paper = PAPER_MAX_STEPS.get(model)
        if paper is None:
            continue
        outcomes = sim.outcome_counts(model)
        off_policy = (
            f" {outcomes.runs - outcomes.on_policy} of {outcomes.runs} runs end off the intended"
            " greedy policy from some start."
            if outcomes.on_policy is not None and outcomes.on_policy < outcomes.runs
            else ""
        )
        if summary.n_converged < summary.n:
            lines.append(
                f"- **{model}: ours differs from the paper.** The paper has every run converge, in"
                f" at most {paper} steps; {summary.n - summary.n_converged} of {summary.n} of ours"
                f" had not converged (reading `{sim.config.convergence}`) after"
                f" {sim.config.trials} trials."
                + (
                    f" Its median is {number(summary.median)} steps."
                    if np.isfinite(summary.median)
                    else " Its median is infinite: fewer than half its runs converged."
                )
                + off_policy
                + (QLEARNING_CANDIDATES if model == "q-learning" else "")
            )
        elif not 0.75 * paper <= summary.maximum <= 1.25 * paper:
            side = "below" if summary.maximum < paper else "above"
            lines.append(
                f"- **{model}**: our maximum, {number(summary.maximum)} steps, is {side} the paper's {paper}"
                f" (median {number(summary.median)})." + off_policy
            )
        elif off_policy:
            lines.append(f"- **{model}**:" + off_policy)
    per_state = {
        (condition, model): row["q_values"] / max(row["states"], 1e-9)
        for condition, models in robot.table().items()
        for model, row in models.items()
    }
    short = [
        f"{row[0]} ({condition}: {ours} against {paper})"
        for row in reductions_table(robot).rows
        for condition, ours, paper in (("small", row[1], row[2]), ("large", row[3], row[4]))
        if ours.endswith("%") and float(ours[:-1]) < float(paper[:-1]) - 5
    ]
    if short:
        lines.append(
            "- **Table I, sizes rather than directions**: SVFB's reduction against FB falls more"
            " than 5 points short of the paper's in "
            + "; ".join(short)
            + ". Our simulated teacher never errs and every count is below the paper's; the"
            " direction holds (`docs/reproduction-notes.md`)."
        )
    lines += [
        "",
        "Causes we identified:",
        "",
        "- The maximum over 100 runs is an extreme statistic: with another seed it moves by tens"
        " of percent (compare `svfb reproduce --seed 1`). Medians and IQMs, with their intervals,"
        " are the stable figures.",
        "- Q-learning and SVRL learn from the goal-based reward alone, and ε reaches 0 after 100"
        " steps; from then on only the optimistic initial values (0.5, above the discounted value"
        " of every path) make them explore. A run that undervalued the intended action in some"
        " state early on keeps a path one step longer (typically an idle hand moved on the way)"
        " and never tries the intended action again, so its trials through that state stay"
        " incorrect. Under `every-action-intended` such runs do not converge however many"
        " trials they get; `settled-path` counts them converged once that longer path has"
        " stopped changing: see `docs/reproduction-notes.md`.",
        "- The paper gives SVRL only its settings. We implement the reading of the task"
        " specification (Algorithm 1 with the goal-based reward and bootstrapped updates).",
        "- Table I's #Q-values per #state (default readings): "
        + (
            "SVFB learns more values than FB, as the paper says"
            if all(
                per_state[(c, "svfb")] > per_state[(c, "fb")]
                for c in ("small", "large")
                if (c, "fb") in per_state
            )
            else "SVFB does not always learn more values than FB, unlike the paper"
        )
        + "".join(
            f"; {c}: {per_state[(c, 'svfb')]:.1f} against {per_state[(c, 'fb')]:.1f}"
            for c in ("small", "large")
            if (c, "svfb") in per_state and (c, "fb") in per_state
        )
        + " (the paper: 7 against 3). With a perfect teacher FB meets many more states than"
        " SVFB, so its total can be the larger one. Our simulated teacher never errs, so every"
        " count in Table I is lower than with the paper's human teacher.",
    ]
    return lines
