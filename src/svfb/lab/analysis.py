"""Across-participant analysis of a study: Table I per condition, paired tests, questionnaires, Fig. 6.

The numbers only: :mod:`svfb.report.lab_report` draws the figures and writes the markdown,
so the lab imports no plotting.

Each participant's condition session gives one value per metric (its Table I column).
Conditions are summarised by mean and median across participants, with a percentile
bootstrap CI of the mean. Conditions that differ only in their learner are compared:
within subjects with the Wilcoxon signed-rank test and the matched-pairs rank-biserial
correlation, between subjects with the Mann-Whitney U test and its rank-biserial
correlation; each with bootstrap CIs of the mean difference and of the rank-biserial
correlation, p-values exact where n is small or values tie (:mod:`svfb.lab.rank_tests`,
the method named beside each), and adjusted (Holm) over each table's comparisons.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from svfb.lab.database import AT_END, StudyDatabase
from svfb.lab.export import METRIC_COLUMNS
from svfb.lab.outcomes import TaughtCondition, taught_conditions
from svfb.lab.protocol import Condition
from svfb.lab.rank_tests import (
    independent_effect_ci,
    paired_effect_ci,
    rank_sum_test,
    signed_rank_test,
)
from svfb.stats import bootstrap_ci

N_RESAMPLES = 5000


@dataclass(frozen=True)
class Described:
    """A metric's values across participants."""

    n: int
    mean: float
    median: float
    mean_ci: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        return {
            "n": self.n,
            "mean": _clean(self.mean),
            "median": _clean(self.median),
            "mean_ci95": [_clean(self.mean_ci[0]), _clean(self.mean_ci[1])],
        }


@dataclass(frozen=True)
class Comparison:
    """One metric compared between two conditions."""

    metric: str
    first: str
    second: str
    paired: bool
    n: int  # pairs (paired) or participants in both groups together
    statistic: float  # W (signed-rank) or U (Mann-Whitney)
    p_value: float
    rank_biserial: float  # > 0: the first condition's values are larger
    difference: float  # mean of first - second
    difference_ci: tuple[float, float]
    p_holm: float = float("nan")  # Holm-adjusted over the comparisons of its table
    method: str = "none"  # how the p-value was computed (svfb.lab.rank_tests)
    rank_biserial_ci: tuple[float, float] = (float("nan"), float("nan"))  # 95% bootstrap

    def as_dict(self) -> dict[str, Any]:
        return {
            "metric": self.metric,
            "first": self.first,
            "second": self.second,
            "test": "wilcoxon signed-rank" if self.paired else "mann-whitney u",
            "n": self.n,
            "statistic": _clean(self.statistic),
            "p_value": _clean(self.p_value),
            "p_method": self.method,
            "p_holm": _clean(self.p_holm),
            "rank_biserial": _clean(self.rank_biserial),
            "rank_biserial_ci95": [
                _clean(self.rank_biserial_ci[0]),
                _clean(self.rank_biserial_ci[1]),
            ],
            "mean_difference": _clean(self.difference),
            "mean_difference_ci95": [_clean(self.difference_ci[0]), _clean(self.difference_ci[1])],
        }


@dataclass
class Analysis:
    conditions: list[Condition]
    participants: int
    completed: int
    table: dict[str, dict[str, Described]] = field(default_factory=dict)  # condition -> metric
    comparisons: list[Comparison] = field(default_factory=list)
    questionnaires: dict[str, dict[str, Described]] = field(default_factory=dict)
    questionnaire_comparisons: list[Comparison] = field(default_factory=list)
    sessions_left_out: int = 0  # conditions started but not finished
    # condition -> whether its task defines undesired states (Table I's sorting-only rows)
    undesired: dict[str, bool] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "participants": self.participants,
            "completed": self.completed,
            "sessions_left_out": self.sessions_left_out,
            "table_one": {
                c: {m: d.as_dict() for m, d in rows.items()} for c, rows in self.table.items()
            },
            "comparisons": [c.as_dict() for c in self.comparisons],
            "questionnaires": {
                q: {c: d.as_dict() for c, d in rows.items()}
                for q, rows in self.questionnaires.items()
            },
            "questionnaire_comparisons": [c.as_dict() for c in self.questionnaire_comparisons],
        }


def describe(values: np.ndarray, rng: np.random.Generator) -> Described:
    values = np.asarray(values, float)
    if values.size == 0:
        nan = float("nan")
        return Described(0, nan, nan, (nan, nan))
    return Described(
        int(values.size),
        float(values.mean()),
        float(np.median(values)),
        bootstrap_ci(values, np.mean, rng, N_RESAMPLES),
    )


def matched_pairs_rank_biserial(first: np.ndarray, second: np.ndarray) -> float:
    """``(R+ - R-) / (R+ + R-)`` over the ranks of the non-zero ``|first - second|``.

    Zero differences are dropped, as the Wilcoxon test drops them; 0 when all are zero.
    """
    from scipy.stats import rankdata

    d = np.asarray(first, float) - np.asarray(second, float)
    d = d[d != 0]
    if d.size == 0:
        return 0.0
    ranks = rankdata(np.abs(d))
    return float((ranks[d > 0].sum() - ranks[d < 0].sum()) / ranks.sum())


def paired_comparison(
    metric: str, names: tuple[str, str], first: np.ndarray, second: np.ndarray, seed: int
) -> Comparison:
    first, second = np.asarray(first, float), np.asarray(second, float)
    differences = first - second
    nan = float("nan")
    test = signed_rank_test(first, second, seed) if differences.size else None
    rng = np.random.default_rng(seed)
    return Comparison(
        metric,
        names[0],
        names[1],
        True,
        int(differences.size),
        test.statistic if test else nan,
        test.p_value if test else nan,
        matched_pairs_rank_biserial(first, second),
        float(differences.mean()) if differences.size else nan,
        bootstrap_ci(differences, np.mean, rng, N_RESAMPLES),
        method=test.method if test else "none: no pairs",
        rank_biserial_ci=paired_effect_ci(first, second, seed + 1),
    )


def independent_comparison(
    metric: str, names: tuple[str, str], first: np.ndarray, second: np.ndarray, seed: int
) -> Comparison:
    first, second = np.asarray(first, float), np.asarray(second, float)
    nan = float("nan")
    if first.size == 0 or second.size == 0:
        return Comparison(
            metric,
            *names,
            False,
            first.size + second.size,
            nan,
            nan,
            nan,
            nan,
            (nan, nan),
            method="none: a group is empty",
        )
    test = rank_sum_test(first, second, seed)
    rng = np.random.default_rng(seed)
    a = first[rng.integers(0, first.size, (N_RESAMPLES, first.size))].mean(axis=1)
    b = second[rng.integers(0, second.size, (N_RESAMPLES, second.size))].mean(axis=1)
    low, high = np.quantile(a - b, [0.025, 0.975])
    return Comparison(
        metric,
        names[0],
        names[1],
        False,
        int(first.size + second.size),
        test.statistic,
        test.p_value,
        2.0 * test.statistic / (first.size * second.size) - 1.0,
        float(first.mean() - second.mean()),
        (float(low), float(high)),
        method=test.method,
        rank_biserial_ci=independent_effect_ci(first, second, seed + 1),
    )


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjustment of a family of p-values (NaN entries are left out and stay NaN)."""
    finite = [i for i, p in enumerate(p_values) if np.isfinite(p)]
    order = sorted(finite, key=lambda i: p_values[i])
    adjusted = [float("nan")] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


def _with_holm(comparisons: list[Comparison]) -> list[Comparison]:
    adjusted = holm([c.p_value for c in comparisons])
    return [replace(c, p_holm=p) for c, p in zip(comparisons, adjusted, strict=True)]


def comparable_pairs(conditions: list[Condition]) -> list[tuple[Condition, Condition]]:
    """Pairs of conditions that differ in their learner and in nothing else."""
    pairs = []
    for i, a in enumerate(conditions):
        for b in conditions[i + 1 :]:
            same = (a.state_space, a.take_picture, a.signal, a.pace, a.task_key) == (
                b.state_space,
                b.take_picture,
                b.signal,
                b.pace,
                b.task_key,
            )
            if same and a.learner != b.learner:
                pairs.append((a, b))
    return pairs


END_OF_STUDY = "end of study"
"""The column of the questionnaires answered at the end, beside the conditions' columns."""


def questionnaire_scores(database: StudyDatabase) -> dict[str, dict[str, dict[str, float]]]:
    """questionnaire -> condition (or :data:`END_OF_STUDY`) -> participant -> score."""
    protocol = database.protocol
    grouped: dict[tuple[str, str, str], dict[str, int]] = {}
    for answer in database.answers():
        grouped.setdefault((answer.participant, answer.questionnaire, answer.condition), {})[
            answer.item
        ] = answer.value
    scores: dict[str, dict[str, dict[str, float]]] = {}
    for (pid, q, c), items in grouped.items():
        key = c if c != AT_END else END_OF_STUDY
        scores.setdefault(q, {}).setdefault(key, {})[pid] = protocol.questionnaires[q].score(items)
    return scores


def analyze(database: StudyDatabase, taught: list[TaughtCondition] | None = None) -> Analysis:
    protocol = database.protocol
    taught = taught_conditions(database) if taught is None else taught
    finished = [t for t in taught if t.finished]
    participants = database.participants()
    analysis = Analysis(
        conditions=list(protocol.conditions),
        participants=len(participants),
        completed=sum(p.completion_code is not None for p in participants),
        sessions_left_out=len(taught) - len(finished),
    )
    for condition in protocol.conditions:
        analysis.undesired[condition.id] = condition.sorting
    for t in taught:
        analysis.undesired[t.condition.id] = bool(t.task.undesired.any())
    seed = protocol.seed
    values: dict[str, dict[str, dict[str, float]]] = {}  # condition -> participant -> metric
    for t in finished:
        values.setdefault(t.condition.id, {})[t.participant.id] = t.table
    for k, condition in enumerate(protocol.conditions):
        rows = values.get(condition.id, {})
        analysis.table[condition.id] = {
            metric: describe(
                np.array([r[metric] for r in rows.values()]),
                np.random.default_rng([seed, k, j]),
            )
            for j, metric in enumerate(METRIC_COLUMNS)
        }
    scores = questionnaire_scores(database)
    for q in (*protocol.after_each_condition, *protocol.at_end):
        columns = [c.id for c in protocol.conditions] if q in protocol.after_each_condition else []
        if q in protocol.at_end:
            columns.append(END_OF_STUDY)
        analysis.questionnaires[q] = {
            c: describe(
                np.array(list(scores.get(q, {}).get(c, {}).values())),
                np.random.default_rng([seed, 99, j]),
            )
            for j, c in enumerate(columns)
        }
    within = protocol.design == "within"
    for n, (a, b) in enumerate(comparable_pairs(list(protocol.conditions))):
        sources: list[tuple[str, dict[str, dict[str, float]], dict[str, dict[str, float]]]] = [
            (m, values.get(a.id, {}), values.get(b.id, {})) for m in METRIC_COLUMNS
        ]
        for j, (metric, first, second) in enumerate(sources):
            analysis.comparisons.append(
                _compare(
                    metric, a.id, b.id, first, second, metric, within, seed * 1000 + n * 50 + j
                )
            )
        for j, q in enumerate(protocol.after_each_condition):
            first_scores = {p: {q: v} for p, v in scores.get(q, {}).get(a.id, {}).items()}
            second_scores = {p: {q: v} for p, v in scores.get(q, {}).get(b.id, {}).items()}
            analysis.questionnaire_comparisons.append(
                _compare(q, a.id, b.id, first_scores, second_scores, q, within, seed + 7 * j + n)
            )
    analysis.comparisons = _with_holm(analysis.comparisons)
    analysis.questionnaire_comparisons = _with_holm(analysis.questionnaire_comparisons)
    return analysis


def _compare(
    metric: str,
    a: str,
    b: str,
    first: dict[str, dict[str, float]],
    second: dict[str, dict[str, float]],
    key: str,
    within: bool,
    seed: int,
) -> Comparison:
    if within:
        both = sorted(set(first) & set(second))
        return paired_comparison(
            metric,
            (a, b),
            np.array([first[p][key] for p in both]),
            np.array([second[p][key] for p in both]),
            seed,
        )
    return independent_comparison(
        metric,
        (a, b),
        np.array([v[key] for v in first.values()]),
        np.array([v[key] for v in second.values()]),
        seed,
    )


# --- data behind the figures ---------------------------------------------------------


def fig6_curves(
    taught: list[TaughtCondition], condition: str, clock: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x, guidance, negative feedback)``: mean cumulative counts across participants.

    ``clock`` is ``"steps"`` or ``"minutes"`` (teaching time from the events' clock).
    """
    sessions = [t for t in taught if t.condition.id == condition and t.finished and t.steps]
    if not sessions:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    if clock == "steps":
        length = max(len(t.steps) for t in sessions)
        x = np.arange(1, length + 1, dtype=float)
    else:
        end = max(float(t.minutes_at_step[-1]) for t in sessions)
        x = np.linspace(0.0, end, 200)
    curves = []
    for flags in ("guidance", "negative"):
        table = np.zeros((len(sessions), len(x)))
        for row, t in enumerate(sessions):
            marks = np.array(
                [s.guidance >= 0 if flags == "guidance" else s.feedback < 0 for s in t.steps],
                float,
            )
            running = np.cumsum(marks)
            if clock == "steps":
                table[row, : len(running)] = running
                table[row, len(running) :] = running[-1]
            else:
                index = np.searchsorted(t.minutes_at_step, x, side="right") - 1
                table[row] = np.where(index >= 0, running[np.maximum(index, 0)], 0.0)
        curves.append(table.mean(axis=0))
    return x, curves[0], curves[1]


def _clean(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None
