"""Data-quality flags, the export's manifest, spreadsheet-safe CSV cells, form answers, completions per row."""

from __future__ import annotations

import csv
import json

import numpy as np
from lab_protocols import PEOPLE_STUDY, SMALL_STUDY

from svfb.lab.database import ConditionSession, Participant, StudyDatabase
from svfb.lab.export import export_study, spreadsheet_safe
from svfb.lab.protocol import parse_protocol
from svfb.lab.quality import session_quality, straight_lined
from svfb.lab.simulated import fill_study
from svfb.report.lab_report import write_lab_report
from svfb.teach.store import Event


def event(seq: int, time: float, kind: str, **payload) -> Event:
    return Event(1, seq, time, kind, payload)


def test_session_flags_by_hand():
    protocol = parse_protocol(SMALL_STUDY)
    condition = protocol.conditions[0]
    participant = Participant("p", 0, 0.0, 0, ("svfb", "fb"), 0, "teaching", 0, None)
    # Scheduled: order 0, objects 0..5. Presented: 0, then 3 and a random 4 (two deviations).
    events = [
        event(0, 100.0, "settings"),
        event(1, 100.0, "open"),
        event(2, 110.0, "object", object=0, random=False),
        event(3, 200.0, "act"),  # 90 s of silence: idle
        event(4, 205.0, "feedback", value=1),
        event(5, 900.0, "open"),  # the server was away: not the participant's silence
        event(6, 930.0, "object", object=3, random=False),
        event(7, 935.0, "object", object=4, random=True),
    ]
    reference = ConditionSession("p", 0, "svfb", 1, 100.0, None)
    quality = session_quality(protocol, participant, reference, condition, events)
    assert quality.duration_minutes == (935.0 - 100.0) / 60.0
    assert quality.idle_minutes == 90.0 / 60.0
    assert quality.longest_silence_minutes == 90.0 / 60.0
    assert (quality.presentations, quality.scheduled) == (3, 6)
    assert quality.schedule_deviations == 2 and quality.random_presentations == 1
    assert not quality.time_limit_reached


def test_straight_lining_needs_three_items():
    assert straight_lined({"a": 3, "b": 3, "c": 3})
    assert not straight_lined({"a": 3, "b": 3})
    assert not straight_lined({"a": 3, "b": 3, "c": 4})


def test_spreadsheet_formulas_are_made_inert():
    for cell in ("=1+1", "+A1", "-A1-B1", "@SUM(A1)", "\t=x", "\r=x"):
        assert spreadsheet_safe(cell) == "'" + cell
    for cell in ("plain", "", 5, -3, None, 2.5):
        assert spreadsheet_safe(cell) == cell


def test_the_export_has_flags_responses_and_a_manifest(tmp_path):
    study = StudyDatabase(tmp_path / "people.db", parse_protocol(PEOPLE_STUDY))
    try:
        ids = fill_study(study, 2, seed=4)
        out = tmp_path / "export"
        written, counts = export_study(study, out)
    finally:
        study.close()
    assert out / "manifest.json" in written
    held = json.loads((out / "manifest.json").read_text())
    assert sorted(p["id"] for p in held["participants"]) == sorted(ids)
    assert held["tables"]["participant_conditions"] == counts["participant_conditions"] == 4
    with open(out / "participant_conditions.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert {"duration_minutes", "idle_minutes", "schedule_deviations", "straight_lined"} <= set(
        rows[0]
    )
    assert {r["schedule_deviations"] for r in rows} == {"0"}  # the schedule, followed
    assert {r["presentations"] for r in rows} == {"6"}
    with open(out / "responses.csv", newline="") as handle:
        responses = list(csv.DictReader(handle))
    assert {(r["form"], r["when"]) for r in responses} >= {("about-you", "start")}
    with open(out / "participants.csv", newline="") as handle:
        people = list(csv.DictReader(handle))
    assert {p["attention_checks_failed"] for p in people} == {""}  # they read it


def test_a_formula_typed_into_a_form_is_inert_in_the_csv_and_kept_in_parquet(tmp_path):
    import pyarrow.parquet as pq

    study = StudyDatabase(tmp_path / "people.db", parse_protocol(PEOPLE_STUDY))
    try:
        pid = study.enroll("f").participant
        study.record_consent(pid, True)
        study.record_answers(pid, "about-you", {"age": 40, "check": "never"}, "@start")
        out = tmp_path / "export"
        export_study(study, out)
        # The attention check answered otherwise is flagged, not refused.
        with open(out / "participants.csv", newline="") as handle:
            (person,) = list(csv.DictReader(handle))
        assert person["attention_checks_failed"] == "check"
        pid2 = study.enroll("-A1-B1").participant  # an id a spreadsheet would compute
        export_study(study, out)
    finally:
        study.close()
    cells = (out / "participants.csv").read_text()
    assert "'-A1-B1" in cells and '"-A1-B1"' not in cells
    assert pid2 in pq.read_table(out / "participants.parquet").column("participant").to_pylist()


def test_the_analysis_reports_completions_per_row(tmp_path, small_protocol):
    study = StudyDatabase(tmp_path / "s.db", small_protocol)
    try:
        fill_study(study, 3, seed=5)
        study.record_consent(study.enroll("no").participant, False)
        write_lab_report(study, tmp_path / "report")
    finally:
        study.close()
    analysis = json.loads((tmp_path / "report" / "analysis.json").read_text())
    assert [(r["completed"], r["declined"]) for r in analysis["completions_per_row"]] == [
        (2, 0),
        (1, 1),
    ]
    report = (tmp_path / "report" / "report.md").read_text()
    assert "## Completions per row" in report and "| 2 | fb, svfb | 1 | 0 | 1 | 0 |" in report
    assert np.isfinite(analysis["completions_per_row"][0]["completed"])
