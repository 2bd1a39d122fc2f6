"""The paper's figures: Fig. 5 (probability of converging before n steps) and Fig. 6
(guidance and negative feedback over time)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MODEL_COLOURS = {
    "svfb": "#1f77b4", "fb": "#d62728", "svrl": "#2ca02c", "q-learning": "#9467bd",
}


def convergence_cdf(steps_to_convergence: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """P(a run converged within n steps) for each n of ``grid``.

    Runs that never converged (NaN) count in the denominator and never in the numerator,
    so a curve that stops below 1 shows them.
    """
    values = np.asarray(steps_to_convergence, float)
    finite = np.sort(values[~np.isnan(values)])
    return np.searchsorted(finite, grid, side="right") / max(len(values), 1)


def plot_convergence(
    steps_by_model: Mapping[str, np.ndarray],
    path: Path,
    title: str = "Probability to converge before n steps",
    paper_max: Mapping[str, float] | None = None,
) -> Path:
    """One cumulative curve per model (the paper's Fig. 5), log-scaled steps.

    Args:
        steps_by_model: per model, each run's steps to convergence (NaN: not converged).
        path: where to write the PNG.
        title: the figure's title.
        paper_max: optional per-model maxima the paper reports, drawn as dotted verticals.
    """
    finite = [v[~np.isnan(v)] for v in map(np.asarray, steps_by_model.values())]
    top = max([float(v.max()) for v in finite if v.size] + [10.0])
    grid = np.unique(np.concatenate([np.arange(0, 11), np.geomspace(1, top * 1.5, 400).round()]))
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for model, values in steps_by_model.items():
        colour = MODEL_COLOURS.get(model)
        ax.step(grid, convergence_cdf(np.asarray(values), grid), where="post", label=model, color=colour, lw=2)
        if paper_max and model in paper_max:
            ax.axvline(paper_max[model], color=colour, ls=":", lw=1)
    ax.set_xscale("symlog", linthresh=10)
    ax.set_xlim(0, grid[-1])
    ax.set_xlabel("steps n (cumulated over trials)")
    ax.set_ylabel("P(converged before n steps)")
    ax.set_ylim(0, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if paper_max:
        handles.append(plt.Line2D([], [], color="grey", ls=":"))
        labels.append("paper's maximum")
    ax.legend(handles, labels, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_fig6(
    panels: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    path: Path,
    x_label: str = "step",
) -> Path:
    """Cumulative guidance (blue) and negative feedback (red) over time, one panel per condition.

    Args:
        panels: condition -> model -> (cumulative guidance, cumulative negative feedback),
            each indexed by step. Solid lines are SVFB, dashed lines any other model.
        path: where to write the PNG.
        x_label: what the x axis counts.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 3.8), dpi=120, squeeze=False)
    for ax, (condition, models) in zip(axes[0], panels.items(), strict=True):
        for model, (guidance, negative) in models.items():
            style = "-" if model == "svfb" else "--"
            steps = np.arange(1, len(guidance) + 1)
            if np.any(guidance):  # a feedback-only learner gets none: no flat line at zero
                ax.plot(steps, guidance, style, color="#1f77b4", lw=2, label=f"{model}: guidance")
            ax.plot(steps, negative, style, color="#d62728", lw=2, label=f"{model}: negative feedback")
        ax.set_title(f"{condition} state space")
        ax.set_xlabel(x_label)
        ax.set_ylabel("cumulative count (mean over runs)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
