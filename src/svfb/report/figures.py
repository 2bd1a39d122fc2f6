"""The paper's figures: Fig. 5 (probability of converging before n steps, drawn by
:func:`svfb.report.convergence.plot_convergence`) and Fig. 6 (guidance and negative
feedback over time)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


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
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.2 * len(panels), 3.8), dpi=120, squeeze=False
    )
    for ax, (condition, models) in zip(axes[0], panels.items(), strict=True):
        for model, (guidance, negative) in models.items():
            style = "-" if model == "svfb" else "--"
            steps = np.arange(1, len(guidance) + 1)
            if np.any(guidance):  # a feedback-only learner gets none: no flat line at zero
                ax.plot(steps, guidance, style, color="#1f77b4", lw=2, label=f"{model}: guidance")
            ax.plot(
                steps, negative, style, color="#d62728", lw=2, label=f"{model}: negative feedback"
            )
        ax.set_title(f"{condition} state space")
        ax.set_xlabel(x_label)
        ax.set_ylabel("cumulative count (mean over runs)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
