"""The raw-signals study's ``report.md`` and PNG figures (matplotlib)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from svfb.report.cells import NO_VALUE, convergence_number, stored_median_with_ci
from svfb.signals.drawing_teacher import DrawingNoise, DrawingTeacher
from svfb.signals.shapes import SHAPE_NAMES
from svfb.studies.base import study_json
from svfb.studies.raw_signals import (
    POSES,
    ConditionResult,
    RawSignalsConfig,
    RawSignalsResult,
    RawSignalsStudy,
    pose_groundings,
    run_with_progress,
)

_COLOURS = {
    "clustering": "#ff7f0e",
    "feedback": "#2ca02c",
    "feedback-denoised": "#9467bd",
    "symbolic": "#1f77b4",
    "fb": "#d62728",
}
_LABELS = {
    "clustering": "SVFB, online clustering",
    "feedback": "SVFB, feedback-informed grounding",
    "feedback-denoised": "SVFB, feedback-informed grounding of denoised strokes",
    "symbolic": "symbolic SVFB (upper bound)",
    "fb": "FB (lower bound)",
    POSES + "clustering": "SVFB, hand poses, online clustering",
    POSES + "feedback": "SVFB, hand poses, feedback-informed grounding",
}


def _number(value: float | None, digits: int = 0) -> str:
    """A ratio or score, not a count to convergence: None is a value that does not exist."""
    return convergence_number(value, digits)


def _median_ci(summary: dict) -> str:
    """A stored summary of steps or signals to convergence (None: not converged)."""
    return stored_median_with_ci(summary)


def _share(summary: dict) -> str:
    return f"{100 * summary['mean']:.1f}%"


def _quality(c: ConditionResult) -> str:
    if c.condition == "symbolic":
        return "exact"
    if c.quality is None:
        return NO_VALUE
    return f"{100 * c.quality:.1f}% / {100 * (c.quality_many or 0):.1f}%"


def _grounded(result: RawSignalsResult, name: str) -> list[ConditionResult]:
    return sorted(
        (c for c in result.conditions if c.condition == name), key=lambda c: c.noise or 0.0
    )


def plot_against_quality(result: RawSignalsResult, measure: str, path: Path) -> Path:
    """Median (95% CI) of ``measure`` ("steps" or "teaching_signals") per noise level."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    levels = sorted(result.quality)
    for name in result.config.groundings:
        conditions = _grounded(result, name)
        x = np.array([c.noise for c in conditions], float)
        y = [
            np.nan if c.__dict__[measure]["median"] is None else c.__dict__[measure]["median"]
            for c in conditions
        ]
        ci = np.array(
            [
                [np.nan if v is None else v for v in c.__dict__[measure]["median_ci95"]]
                for c in conditions
            ]
        )
        ax.plot(x, y, "o-", color=_COLOURS[name], label=_LABELS[name])
        ax.fill_between(x, ci[:, 0], ci[:, 1], color=_COLOURS[name], alpha=0.2)
    for name in ("symbolic", "fb"):
        value = result.condition(name).__dict__[measure]["median"]
        if value is not None:
            ax.axhline(value, color=_COLOURS[name], ls="--", label=_LABELS[name])
    ax.set_xticks(levels)
    ax.set_xticklabels(
        [f"{level:g}\n{100 * result.quality[level]['accuracy_many']:.0f}%" for level in levels],
        fontsize=8,
    )
    ax.set_xlabel("drawing-noise level / signal quality (1-NN accuracy, 50 strokes per action)")
    ax.set_ylabel(
        "steps to convergence (median)" if measure == "steps" else "teaching signals (median)"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_grounding_quality(result: RawSignalsResult, path: Path) -> Path:
    """As strokes accumulate: the adjusted Rand index against true meanings (top) and
    gestures found against shapes used (bottom), one line per noise level."""
    groundings = result.config.groundings
    fig, axes = plt.subplots(
        2, len(groundings), figsize=(5.6 * len(groundings), 7.4), dpi=120, squeeze=False
    )
    levels = sorted(result.quality)
    cmap = plt.get_cmap("viridis")
    for column, name in enumerate(groundings):
        top, bottom = axes[0, column], axes[1, column]
        for i, c in enumerate(_grounded(result, name)):
            colour = cmap(i / max(1, len(levels) - 1))
            label = f"noise {c.noise:g} ({100 * (c.quality or 0):.0f}%)"
            strokes = sorted(c.ari_by_strokes)
            top.plot(
                strokes,
                [c.ari_by_strokes[k] for k in strokes],
                "o-",
                color=colour,
                ms=3,
                label=label,
            )
            strokes = sorted(c.gestures_by_strokes)
            found = [c.gestures_by_strokes[k][0] for k in strokes]
            used = [c.gestures_by_strokes[k][1] for k in strokes]
            bottom.plot(strokes, found, "o-", color=colour, ms=3, label=label)
            bottom.plot(strokes, used, ":", color=colour, lw=1)
        top.set_title(_LABELS[name], fontsize=10)
        top.set_ylabel("adjusted Rand index vs true meanings (mean)")
        top.set_ylim(-0.05, 1.05)
        bottom.set_ylabel("gestures found (solid) / shapes used (dotted), mean")
        for ax in (top, bottom):
            ax.set_xlabel("strokes read")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_stroke_gallery(path: Path, levels: tuple[float, ...] = (0.0, 1.0, 2.0, 4.0)) -> Path:
    """Every shape of the library as the simulated teacher draws it at a few noise levels."""
    names = SHAPE_NAMES
    fig, axes = plt.subplots(
        len(levels), len(names), figsize=(len(names) * 0.9, len(levels) * 1.0), dpi=100
    )
    for row, level in enumerate(levels):
        teacher = DrawingTeacher(1, np.random.default_rng(row), DrawingNoise().at_level(level))
        for col, name in enumerate(names):
            ax = axes[row, col]
            stroke = teacher.draw(name)
            ax.plot(stroke.points[:, 0], stroke.points[:, 1], "-", color="#333", lw=1)
            ax.plot(*stroke.points[0], "o", color="#2ca02c", ms=2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(name, fontsize=5)
            if col == 0:
                ax.set_ylabel(f"noise {level:g}", fontsize=6)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def report_text(result: RawSignalsResult) -> str:
    """The study's ``report.md`` (without its figure links)."""
    config = result.config
    symbolic, fb = result.condition("symbolic"), result.condition("fb")
    lines = [
        "# Raw guidance signals: SVFB taught with drawn strokes",
        "",
        f"Large sorting condition without TakePicture, {config.runs} runs x {config.trials} trials, "
        f"seed {config.seed}; the teacher guides the first time each state is met and gives "
        "perfect feedback. Medians with 95% bootstrap CIs; runs that did not converge count as "
        "infinite. Steps are to strict convergence (every action of every later trial intended); "
        "*settled* steps forgive an incorrect trial with no other in the 20 trials before it (one "
        "late misread alone does not decide them); *correct* is the mean share of a run's trials "
        "done right.",
        "",
        f"The Python-stepped runner with exact glyphs reproduces the engine's symbolic SVFB runs "
        f"step for step ({config.check_runs} runs checked): **{'yes' if result.runner_matches_engine else 'NO'}**.",
        "",
        "## Steps and teaching signals to convergence",
        "",
        f"| condition | noise | signal quality ({config.quality_strokes_per_action} / "
        f"{config.quality_many_strokes_per_action} per action) | converged | steps | settled steps "
        "| correct trials | teaching signals | gestures found / used | final ARI |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in result.conditions:
        quality = _quality(c)
        gestures = (
            NO_VALUE
            if c.gestures_found is None
            else f"{c.gestures_found:.1f} / {c.gestures_used:.1f}"
        )
        noise = NO_VALUE if c.noise is None else f"{c.noise:g}"
        if c.matched_noise is not None:
            noise += f" (matches drawing {c.matched_noise:g})"
        lines.append(
            f"| {_LABELS[c.condition]} | {noise} | {quality} "
            f"| {100 * c.converged_share:.0f}% | {_median_ci(c.steps)} | {_median_ci(c.settled_steps)} "
            f"| {_share(c.correct_share)} | {_median_ci(c.teaching_signals)} "
            f"| {gestures} | {_number(c.final_ari, 3)} |"
        )
    lines += [
        "",
        f"## Targets at the default noise ({config.default_noise:g})",
        "",
        f"Noise {config.default_noise:g} is where drawing is realistic: 1-NN accuracy "
        f"{_percent(result, config.default_noise, 'accuracy_many')} with "
        f"{config.quality_many_strokes_per_action} strokes per action, "
        f"{_percent(result, config.default_noise, 'accuracy')} with "
        f"{config.quality_strokes_per_action}. At noise {config.sloppy_noise:g} "
        f"({_percent(result, config.sloppy_noise, 'accuracy_many')} / "
        f"{_percent(result, config.sloppy_noise, 'accuracy')}) a grounding should still need "
        "fewer teaching signals than FB.",
        "",
    ]
    if "accuracy_many_denoised" in result.quality[config.default_noise]:
        lines += [
            "Compared as the denoised grounding compares strokes (smoothed along 4% of their length), "
            f"the same sessions give {_percent(result, config.default_noise, 'accuracy_many_denoised')}"
            f" / {_percent(result, config.default_noise, 'accuracy_denoised')} at noise "
            f"{config.default_noise:g} and "
            f"{_percent(result, config.sloppy_noise, 'accuracy_many_denoised')} / "
            f"{_percent(result, config.sloppy_noise, 'accuracy_denoised')} at "
            f"{config.sloppy_noise:g}: the quality columns use the default comparison.",
            "",
        ]
    for name, verdict in result.targets.items():
        steps_ratio = verdict["steps_ratio_to_symbolic"]
        signals_ratio = verdict["signals_ratio_to_fb"]
        lines.append(
            f"- {_LABELS[name]}: every run converges: **{'yes' if verdict['every_run_converges'] else 'no'}**; "
            f"median steps {_number(steps_ratio, 2)}x symbolic (target <= 1.5): "
            f"**{'met' if verdict['steps_within_1.5x_symbolic'] else 'not met'}**; "
            f"median teaching signals {_number(signals_ratio, 2)}x FB's (target <= 0.5): "
            f"**{'met' if verdict['signals_at_most_half_fb'] else 'not met'}**; "
            f"at noise {verdict['sloppy']['noise']:g}, teaching signals "
            f"{_number(verdict['sloppy']['signals_ratio_to_fb'], 2)}x FB's (target < 1): "
            f"**{'met' if verdict['sloppy']['fewer_signals_than_fb'] else 'not met'}**"
            + (
                f" (posing noise {verdict['pose_noise']:g} and {verdict['sloppy_pose_noise']:g},"
                " matched to these drawing levels)."
                if "pose_noise" in verdict
                else "."
            )
        )
    lines += _pose_section(result)
    lines += [
        "",
        f"Symbolic SVFB: {_median_ci(symbolic.steps)} steps, {_median_ci(symbolic.teaching_signals)} "
        f"teaching signals. FB: {_median_ci(fb.steps)} steps, {_median_ci(fb.teaching_signals)} teaching signals.",
        "",
        "## Where each grounding breaks down",
        "",
        "A grounding holds at a level where every run converges, its median steps stay within "
        "1.5x symbolic SVFB's and its median teaching signals within half of FB's.",
        "",
    ]
    for name, verdict in result.breakdown.items():
        holds, breaks, no_better = (
            verdict["holds_up_to"],
            verdict["breaks_at"],
            verdict["no_better_than_fb_at"],
        )
        text = f"- {_LABELS[name]}: "
        text += (
            "holds at no level; "
            if holds is None
            else f"holds up to noise {holds['noise']:g} (quality {100 * holds['quality']:.1f}%); "
        )
        text += (
            "never breaks in the sweep"
            if breaks is None
            else f"breaks at noise {breaks['noise']:g} (quality {100 * breaks['quality']:.1f}%: "
            f"{', '.join(breaks['fails'])})"
        )
        text += (
            "; it needs as many teaching signals as FB from noise "
            f"{no_better['noise']:g} (quality {100 * no_better['quality']:.1f}%) on."
            if no_better is not None
            else "; it needs fewer teaching signals than FB at every level."
        )
        lines.append(text)
    lines += [
        "",
        "Signal quality is Grizou's measure: the leave-one-out accuracy of a nearest-neighbour "
        "classifier given the true meanings, over "
        f"{config.quality_sessions} simulated sessions of {config.quality_strokes_per_action} "
        "strokes per action (about what one run draws), and over "
        f"{config.quality_many_sessions} of {config.quality_many_strokes_per_action}. "
        "He found no task learnt below 60% and fast learning above 90%.",
        "",
        f"Study time: {result.seconds:.1f} s.",
        "",
    ]
    return "\n".join(lines)


def _pose_section(result: RawSignalsResult) -> list[str]:
    """Hand poses beside strokes, level by level, at matched signal quality."""
    config = result.config
    if not config.hand_poses:
        return []
    lines = [
        "",
        "## Hand poses beside strokes, at matched signal quality",
        "",
        "The posing teacher's hand poses (one or two hands, 21 landmarks each) at the posing "
        "noise whose signal quality, by the same estimator (leave-one-out 1-NN accuracy, "
        f"{config.quality_sessions} sessions of {config.quality_strokes_per_action} signals "
        f"per action), is nearest each drawing level's; searched over posing levels "
        f"{min(config.pose_levels):g} to {max(config.pose_levels):g}. Each kind has its "
        "thresholds by one rule (the strokes' quantiles of between-meaning distances at "
        "level-1 noise, svfb.signals.thresholds): for poses clustering "
        f"{config.pose_clustering_threshold:g}, feedback reading "
        f"{config.pose_feedback_threshold:g}, merge {config.pose_merge_threshold:g}, widest "
        f"reading {config.pose_max_threshold:g} (strokes {config.clustering_threshold:g}, "
        f"{config.feedback_threshold:g}, {config.merge_threshold:g}, 1.2). "
        "Medians with 95% bootstrap CIs.",
        "",
        "| drawing noise | stroke quality | posing noise | pose quality | grounding "
        "| steps: strokes / poses | teaching signals: strokes / poses | final ARI: strokes / poses |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for noise, match in sorted(result.pose_matches.items()):
        for name in pose_groundings(config):
            stroke, pose = result.condition(name, noise), result.matched(name, noise)
            lines.append(
                f"| {noise:g} | {100 * match['stroke_quality']:.1f}% | {match['pose_noise']:g} "
                f"| {100 * match['pose_quality']:.1f}% | {name} "
                f"| {_median_ci(stroke.steps)} / {_median_ci(pose.steps)} "
                f"| {_median_ci(stroke.teaching_signals)} / {_median_ci(pose.teaching_signals)} "
                f"| {_number(stroke.final_ari, 3)} / {_number(pose.final_ari, 3)} |"
            )
    return lines


def _percent(result: RawSignalsResult, noise: float, key: str) -> str:
    return f"{100 * result.quality[noise][key]:.1f}%"


def figures_of(result: RawSignalsResult, out: Path) -> list[Path]:
    """The study's PNG figures, written into ``out``."""
    return [
        plot_against_quality(result, "steps", out / "steps-vs-quality.png"),
        plot_against_quality(result, "teaching_signals", out / "signals-vs-quality.png"),
        plot_grounding_quality(result, out / "grounding-quality.png"),
        plot_stroke_gallery(out / "stroke-gallery.png"),
    ]


def write_report(result: RawSignalsResult, out: Path, figures: bool = True) -> Path:
    """Write ``raw-signals.json``, the PNG figures and ``report.md`` into ``out``; returns report.md."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "raw-signals.json").write_text(json.dumps(study_json(RawSignalsStudy, result), indent=1))
    text = report_text(result)
    if figures:
        paths = figures_of(result, out)
        text += "\n## Figures\n\n" + "\n".join(f"![{p.stem}]({p.name})" for p in paths) + "\n"
    path = out / "report.md"
    path.write_text(text)
    return path


def run_and_report(config: RawSignalsConfig, out: Path, figures: bool = True) -> Path:
    """The whole of ``svfb study raw-signals``: run with a progress bar, then write the report."""
    return write_report(run_with_progress(config), out, figures)
