"""The paper's figures: Fig. 5 (probability of converging before n steps, drawn by
:func:`svfb.report.convergence.plot_convergence`) and Fig. 6 (guidance and negative
feedback over time)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

# A Figure of its own, not pyplot: pyplot keeps figures alive until closed and costs
# a fifth of a second to import; PNG files are written by the Agg renderer either way.
from matplotlib.figure import Figure

Curve = tuple[np.ndarray, np.ndarray, np.ndarray]
"""x values, cumulative guidance, cumulative negative feedback (means over runs)."""


def plot_fig6(
    panels: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    path: Path,
    x_label: str = "step",
) -> Path:
    """Cumulative guidance (blue) and negative feedback (red) by step, one panel per condition.

    Args:
        panels: condition -> model -> (cumulative guidance, cumulative negative feedback),
            each indexed by step. Solid lines are SVFB, dashed lines any other model.
        path: where to write the PNG.
        x_label: what the x axis counts.
    """
    by_step = {
        condition: {
            model: (np.arange(1, len(guidance) + 1), guidance, negative)
            for model, (guidance, negative) in models.items()
        }
        for condition, models in panels.items()
    }
    return plot_fig6_rows({x_label: by_step}, path)


def plot_fig6_rows(
    rows: Mapping[str, Mapping[str, Mapping[str, Curve]]],
    path: Path,
) -> Path:
    """Fig. 6 with one row of panels per x axis (e.g. modelled minutes, then steps).

    Args:
        rows: x-axis label -> condition -> model -> (x, cumulative guidance, cumulative
            negative feedback). Solid lines are SVFB, dashed lines any other model.
        path: where to write the PNG.
    """
    n_columns = max(len(panels) for panels in rows.values())
    fig = Figure(figsize=(5.2 * n_columns, 3.8 * len(rows)), dpi=120)
    axes = fig.subplots(len(rows), n_columns, squeeze=False)
    for axes_row, (x_label, panels) in zip(axes, rows.items(), strict=True):
        for ax, (condition, models) in zip(axes_row, panels.items(), strict=False):
            for model, (x, guidance, negative) in models.items():
                style = "-" if model == "svfb" else "--"
                if np.any(guidance):  # a feedback-only learner gets none: no flat line at zero
                    ax.plot(x, guidance, style, color="#1f77b4", lw=2, label=f"{model}: guidance")
                ax.plot(
                    x, negative, style, color="#d62728", lw=2, label=f"{model}: negative feedback"
                )
            ax.set_title(f"{condition} state space")
            ax.set_xlabel(x_label)
            ax.set_ylabel("cumulative count (mean over runs)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    return path
