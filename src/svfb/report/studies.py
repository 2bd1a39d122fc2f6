"""Figures of the studies beyond the paper (matplotlib, Agg), drawn from each study's JSON data."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _median(summary: dict) -> float:
    value = summary["median"]
    return float("nan") if value is None else value


def _error(summary: dict) -> tuple[float, float]:
    m = _median(summary)
    low, high = summary["median_ci95"]
    return (m - low if low is not None else 0.0, high - m if high is not None else 0.0)


def robustness_figures(data: dict, out: Path) -> list[Path]:
    """One figure per imperfection: share converged and median steps, one curve per learner."""
    paths = []
    for imperfection, entry in data["imperfections"].items():
        levels = entry["levels"]
        x = list(range(len(levels)))
        fig, (top, bottom) = plt.subplots(1, 2, figsize=(10, 4))
        for learner, rows in entry["learners"].items():
            top.plot(x, [r["converged_share"] for r in rows], marker="o", label=learner)
            medians = [_median(r["steps"]) for r in rows]
            errors = list(zip(*[_error(r["steps"]) for r in rows], strict=True))
            bottom.errorbar(x, medians, yerr=errors, marker="o", capsize=3, label=learner)
        for ax in (top, bottom):
            ax.set_xticks(x, [str(v) for v in levels])
            ax.set_xlabel(data["descriptions"][imperfection])
        top.set_ylabel("share of runs converged")
        bottom.set_ylabel("median steps to convergence (95% CI)")
        bottom.set_yscale("symlog")
        top.legend(fontsize=8)
        fig.suptitle(f"Robustness: {imperfection}")
        fig.tight_layout()
        path = out / f"robustness-{imperfection}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


def _bars(labels, groups: dict[str, list], ylabel: str, title: str, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / max(len(groups), 1)
    for i, (name, values) in enumerate(groups.items()):
        ax.bar([j + i * width for j in range(len(labels))], values, width, label=name)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(labels))], labels, rotation=20)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def relearning_figures(data: dict, out: Path) -> list[Path]:
    learners = list(data["learners"])
    groups = {
        "guidance": [_median(data["learners"][n]["guidance"]) for n in learners],
        "feedback": [_median(data["learners"][n]["feedback"]) for n in learners],
    }
    return [
        _bars(
            learners,
            groups,
            "median signals to reconverge",
            "Relearning after the rule swaps",
            out / "relearning.png",
        )
    ]


def cost_figures(data: dict, out: Path) -> list[Path]:
    conditions = data["conditions"]
    n = [c["n"] for c in conditions.values()]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(
        n, [c["n_plus_a2"] for c in conditions.values()], "--", label="n + a² (SVFB worst case)"
    )
    ax.plot(n, [c["n_times_a"] for c in conditions.values()], ":", label="n × a (FB worst case)")
    for learner in ("svfb", "fb"):
        ax.plot(
            n,
            [
                c["learners"][learner]["max_teaching_signals_converged"] or float("nan")
                for c in conditions.values()
            ],
            marker="o",
            label=f"{learner}: most signals measured",
        )
    ax.set_xlabel("states n")
    ax.set_ylabel("teaching signals")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title("Teaching cost as the state space grows")
    fig.tight_layout()
    path = out / "cost.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


def wrong_feedback_figures(data: dict, out: Path) -> list[Path]:
    learners = list(data["learners"])
    groups = {
        "perfect teacher": [
            _median(data["learners"][n]["perfect"]["teaching_signals"]) for n in learners
        ],
        "first correct action punished": [
            _median(data["learners"][n]["punished"]["teaching_signals"]) for n in learners
        ],
    }
    return [
        _bars(
            learners,
            groups,
            "median teaching signals to convergence",
            "Correcting wrong feedback",
            out / "wrong-feedback.png",
        )
    ]


FIGURES = {
    "robustness": robustness_figures,
    "relearning": relearning_figures,
    "cost": cost_figures,
    "wrong-feedback": wrong_feedback_figures,
}


def study_figures(data: dict, out: Path) -> list[Path]:
    """Write the figures of a study's data into ``out``; return their paths."""
    return FIGURES[data["study"]](data, out)
