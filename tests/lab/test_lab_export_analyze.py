"""Export and analysis of a study filled by simulated participants, checked against the rows."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from lab_protocols import SMALL_STUDY

from svfb.lab.analysis import (
    analyze,
    comparable_pairs,
    holm,
    independent_comparison,
    matched_pairs_rank_biserial,
)
from svfb.lab.database import StudyDatabase
from svfb.lab.errors import MissingExtraError
from svfb.lab.export import export_study, minari_episodes, study_tables
from svfb.lab.outcomes import taught_conditions
from svfb.lab.protocol import parse_protocol
from svfb.lab.simulated import fill_study
from svfb.report.lab_report import write_lab_report


def test_tables_have_one_row_per_step_signal_item_and_condition(filled_study):
    database, ids = filled_study
    taught = taught_conditions(database)
    tables = study_tables(database, taught)
    steps = sum(len(t.steps) for t in taught)
    assert len(taught) == 4 * 2
    assert len(tables["steps"]["step"]) == steps
    guidance = sum(s.guidance >= 0 for t in taught for s in t.steps)
    feedback = sum(s.feedback != 0 for t in taught for s in t.steps)
    assert len(tables["signals"]["kind"]) == guidance + feedback
    assert len(tables["answers"]["item"]) == 4 * (2 * (6 + 2) + 10)
    rows = tables["participant_conditions"]
    assert len(rows["participant"]) == 8 and set(rows["participant"]) == set(ids)
    for t, count in zip(taught, rows["steps"], strict=True):
        assert count == len(t.steps) == t.metrics.total_steps[0]
    assert tables["participants"]["completed"] == [True] * 4


def test_csv_and_parquet_hold_the_same_rows(filled_study, tmp_path):
    import pyarrow.parquet as pq

    database, _ = filled_study
    written, counts = export_study(database, tmp_path / "out")
    assert len(written) == 13  # six tables in two formats, and the manifest
    assert not list((tmp_path / "out").glob(".*partial"))
    for name, count in counts.items():
        with open(tmp_path / "out" / f"{name}.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
        table = pq.read_table(tmp_path / "out" / f"{name}.parquet")
        assert len(rows) == table.num_rows == count
    steps = pq.read_table(tmp_path / "out" / "steps.parquet").to_pydict()
    with open(tmp_path / "out" / "steps.csv", newline="") as handle:
        first = next(csv.DictReader(handle))
    assert first["participant"] == steps["participant"][0]
    assert int(first["action"]) == steps["action"][0]


def test_minari_datasets_load_back_one_episode_per_trial(filled_study, tmp_path, monkeypatch):
    pytest.importorskip("minari")
    import minari

    database, _ = filled_study
    export_study(database, tmp_path / "out", minari=True)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "out" / "minari"))
    taught = [t for t in taught_conditions(database) if t.condition.id == "svfb"]
    dataset = minari.load_dataset("svfb/small-study-svfb-v0")
    assert dataset.total_episodes == sum(len({s.trial for s in t.steps}) for t in taught)
    assert dataset.total_steps == sum(len(t.steps) for t in taught)
    episode = next(iter(dataset.iterate_episodes()))
    expected = minari_episodes(taught[0])[0]
    assert episode.actions.tolist() == expected["actions"]
    assert episode.observations.tolist() == expected["observations"]
    assert episode.rewards.tolist() == expected["rewards"]
    assert episode.infos["guidance"].tolist() == expected["infos"]["guidance"]


def test_rank_biserial_by_hand():
    # Differences 3, -1, 2, 0: the zero is dropped; ranks of 3, 1, 2 are 3, 1, 2.
    first, second = np.array([5, 1, 4, 2]), np.array([2, 2, 2, 2])
    assert matched_pairs_rank_biserial(first, second) == pytest.approx((3 + 2 - 1) / 6)
    assert matched_pairs_rank_biserial(second, second) == 0.0


def test_analysis_tests_the_participants_values(filled_study):
    from scipy.stats import wilcoxon

    database, _ = filled_study
    taught = taught_conditions(database)
    analysis = analyze(database, taught)
    assert [(a.id, b.id) for a, b in comparable_pairs(list(database.protocol.conditions))] == [
        ("svfb", "fb")
    ]
    steps = {(t.participant.id, t.condition.id): float(len(t.steps)) for t in taught if t.finished}
    people = sorted({p for p, _ in steps})
    svfb = np.array([steps[(p, "svfb")] for p in people])
    fb = np.array([steps[(p, "fb")] for p in people])
    assert analysis.table["svfb"]["steps"].mean == pytest.approx(svfb.mean())
    assert analysis.table["fb"]["steps"].median == pytest.approx(np.median(fb))
    low, high = analysis.table["svfb"]["steps"].mean_ci
    assert svfb.min() <= low <= svfb.mean() <= high <= svfb.max()
    comparison = next(c for c in analysis.comparisons if c.metric == "steps")
    expected = wilcoxon(svfb, fb)
    assert comparison.n == 4
    assert comparison.statistic == pytest.approx(expected.statistic)
    assert comparison.p_value == pytest.approx(expected.pvalue)
    assert comparison.difference == pytest.approx((svfb - fb).mean())
    assert comparison.rank_biserial == pytest.approx(matched_pairs_rank_biserial(svfb, fb))
    assert set(analysis.questionnaires) == {"nasa-tlx", "ease", "sus"}
    assert analysis.questionnaires["sus"]["end of study"].n == 4


def test_the_report_and_figures(filled_study, tmp_path):
    database, _ = filled_study
    written = write_lab_report(database, tmp_path / "report")
    names = {p.name for p in written}
    assert names == {
        "report.md",
        "analysis.json",
        "fig6-steps.png",
        "fig6-minutes.png",
        "questionnaires.png",
    }
    report = (tmp_path / "report" / "report.md").read_text()
    assert "## Table I per condition" in report and "## The paper's Table I" in report
    assert "Wilcoxon signed-rank" in report
    assert "| #steps | 135 | 235 | 166 | 470 |" in report
    results = json.loads((tmp_path / "report" / "analysis.json").read_text())
    assert results["participants"] == 4 and results["completed"] == 4
    for figure in ("fig6-steps.png", "fig6-minutes.png", "questionnaires.png"):
        assert (tmp_path / "report" / figure).read_bytes()[:4] == b"\x89PNG"


def test_svfb_lab_export_and_analyze(filled_study, tmp_path):
    database, _ = filled_study
    for action in ("export", "analyze"):
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "svfb.cli",
                "lab",
                action,
                "--db",
                str(database.path),
                "--out",
                str(tmp_path / action),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stderr
        assert done.stdout.startswith(f"svfb lab {action}: ")
    assert (tmp_path / "export" / "steps.parquet").exists()
    assert (tmp_path / "analyze" / "report.md").exists()
    for action in ("export", "analyze"):
        out = tmp_path / f"refused-{action}"
        bad = subprocess.run(
            [
                sys.executable,
                "-m",
                "svfb.cli",
                "lab",
                action,
                "--db",
                str(tmp_path / "no.db"),
                "--out",
                str(out),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1
        assert not out.exists() and not (tmp_path / "no.db").exists()


def test_minari_without_its_extra_is_a_one_line_error(filled_study, tmp_path, monkeypatch):
    database, _ = filled_study
    monkeypatch.setitem(sys.modules, "minari", None)
    with pytest.raises(MissingExtraError, match=r"^--minari needs the 'lab' extra"):
        export_study(database, tmp_path / "out", minari=True)


def test_mann_whitney_and_its_rank_biserial_by_hand():
    # Every value of the first group is below every value of the second: U = 0, r = -1.
    comparison = independent_comparison(
        "steps", ("a", "b"), np.array([1, 2, 3]), np.array([4, 5]), 0
    )
    assert comparison.statistic == 0.0 and comparison.rank_biserial == -1.0
    assert comparison.difference == pytest.approx(2 - 4.5)
    assert not comparison.paired and comparison.n == 5


def test_a_between_subject_study_is_compared_between_groups(tmp_path):
    text = SMALL_STUDY.replace('kind = "within"', 'kind = "between"')
    database = StudyDatabase(tmp_path / "between.db", parse_protocol(text))
    fill_study(database, 4, seed=2)
    assert sorted(p.conditions for p in database.participants()) == [("fb",)] * 2 + [("svfb",)] * 2
    analysis = analyze(database)
    steps = next(c for c in analysis.comparisons if c.metric == "steps")
    assert not steps.paired and steps.n == 4
    assert analysis.table["svfb"]["steps"].n == analysis.table["fb"]["steps"].n == 2
    database.close()


def test_holm_by_hand():
    # Sorted 0.01, 0.02, 0.04 times 3, 2, 1: 0.03, 0.04, 0.04 (kept monotone).
    assert holm([0.04, 0.01, float("nan"), 0.02]) == pytest.approx(
        [0.04, 0.03, float("nan"), 0.04], nan_ok=True
    )
    assert holm([0.5, 0.9]) == [1.0, 1.0]
