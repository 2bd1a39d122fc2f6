"""Convergence curves: the probability that a run has converged before n steps, per model."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

# A Figure of its own, not pyplot: pyplot keeps figures alive until closed and costs
# a fifth of a second to import; PNG files are written by the Agg renderer either way.
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

MODEL_COLOURS = {"svfb": "#1f77b4", "fb": "#d62728", "svrl": "#2ca02c", "q-learning": "#9467bd"}


def convergence_cdf(steps_to_convergence: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The empirical P(converged within n steps) at each n of ``grid``.

    Args:
        steps_to_convergence: one value per run; NaN for a run that did not converge.
        grid: the step counts n to evaluate at.

    Returns:
        float ``[len(grid)]``. Runs that did not converge count in the denominator only,
        so the curve of a model with such runs never reaches 1.
    """
    values = np.asarray(steps_to_convergence, float)
    converged = np.sort(values[~np.isnan(values)])
    return np.searchsorted(converged, np.asarray(grid), side="right") / max(values.size, 1)


def plot_convergence(
    curves: Mapping[str, np.ndarray],
    path: Path | str,
    title: str = "Probability of converging before n steps",
    paper_max: Mapping[str, float] | None = None,
    notes: Mapping[str, str] | None = None,
) -> Path:
    """One step curve per model, on a log-scaled step axis, written as a PNG.

    Args:
        curves: model name -> each run's steps to convergence (NaN: did not converge).
        path: where to write the PNG.
        title: the figure's title.
        paper_max: optional model -> a reference maximum, drawn as a dotted vertical.
        notes: optional model -> a note added to its legend entry, after its count of
            runs converged.

    Returns:
        ``path``.
    """
    path = Path(path)
    arrays = {model: np.asarray(values, float) for model, values in curves.items()}
    converged = [v[~np.isnan(v)] for v in arrays.values()]
    top = max([float(v.max()) for v in converged if v.size] + [10.0])
    grid = np.unique(np.concatenate([np.arange(0, 11), np.geomspace(1, top * 1.5, 400).round()]))
    fig = Figure(figsize=(8.4, 4.0 + 0.22 * (len(arrays) + 1)), dpi=120)
    ax = fig.subplots()
    for i, (model, values) in enumerate(arrays.items()):
        colour = MODEL_COLOURS.get(model, f"C{(i + 4) % 10}")
        converged_runs = int(np.count_nonzero(~np.isnan(values)))
        label = f"{model}: {converged_runs}/{values.size} converged"
        if notes and model in notes:
            label += f", {notes[model]}"
        ax.step(grid, convergence_cdf(values, grid), where="post", label=label, color=colour, lw=2)
        if paper_max and model in paper_max:
            ax.axvline(paper_max[model], color=colour, ls=":", lw=1)
    ax.set_xscale("symlog", linthresh=10)
    ax.set_xlim(0, grid[-1])
    ax.set_xlabel("steps n (cumulated over trials)")
    ax.set_ylabel("P(converged before n steps)")
    ax.set_ylim(0, 1.02)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if paper_max:
        handles.append(Line2D([], [], color="grey", ls=":"))
        labels.append("paper's maximum")
    # Below the axes, off the curves: the entries are long (counts of runs).
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
