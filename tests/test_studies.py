"""Each study runs end to end at a small budget, and its report has every section."""

from __future__ import annotations

import json

import numpy as np
import pytest

import svfb.cli
from svfb.engine import Experiment, simulate
from svfb.learners import make_learner
from svfb.metrics import run_metrics
from svfb.record import trials_between
from svfb.report.studies import StudyRenderer, renderer_of
from svfb.studies import STUDIES, StudySettings, study_json
from svfb.studies.base import CellStudy, StudyResult
from svfb.tasks.sorting import make_sorting_task

SMALL = StudySettings(runs=4, trials=30, seed=1)


def test_svfb_study_command_writes_json_figures_and_report(tmp_path):
    assert (
        svfb.cli.main(
            ["study", "wrong-feedback", "--runs", "3", "--trials", "20", "--out", str(tmp_path)]
        )
        == 0
    )
    data = json.loads((tmp_path / "wrong-feedback.json").read_text())
    assert set(data["learners"]) >= {
        "svfb",
        "fb",
        "advise",
        "advise-guided",
        "coach",
        "preprogrammed",
    }
    report = (tmp_path / "report.md").read_text()
    assert "## The paper's claim" in report and "## Figures" in report
    assert (tmp_path / "wrong-feedback.png").stat().st_size > 0


@pytest.mark.parametrize(
    "argv",
    [
        ["study", "nope"],
        ["study", "cost", "--runs", "-1"],
        ["study", "cost", "--out", "/proc/no/such"],
    ],
)
def test_svfb_study_user_errors_are_one_line(argv, capsys):
    assert svfb.cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("svfb study: error:") and "\n" not in err


@pytest.mark.parametrize(
    "name, sections",
    [
        ("relearning", ["# Relearning", "## The paper's claim", "| svfb |", "| fb |"]),
        ("cost", ["# Teaching cost", "## The paper's claims", "| large | 864 | 945 | 7776 |"]),
        ("wrong-feedback", ["# Correcting wrong feedback", "## The paper's claim", "| coach |"]),
    ],
)
def test_study_reports_have_every_section(name, sections):
    result = STUDIES[name](SMALL).run()
    report = renderer_of(STUDIES[name]).markdown(result)
    for section in sections:
        assert section in report


def test_robustness_covers_every_imperfection_and_learner():
    from svfb.studies.robustness import IMPERFECTIONS

    result = STUDIES["robustness"](StudySettings(runs=2, trials=10)).run()
    data = result.to_json()
    assert set(data["imperfections"]) == set(IMPERFECTIONS)
    for entry in data["imperfections"].values():
        assert len(entry["levels"]) == 5
        assert all(len(rows) == 5 for rows in entry["learners"].values())
        # Every learner of the project, peers and goal-reward learners included (TAMER is FB).
        expected = {
            "svfb",
            "fb",
            "advise",
            "advise-guided",
            "coach",
            "preprogrammed",
            "svrl",
            "q-learning",
        }
        assert set(entry["learners"]) == expected
    report = renderer_of(STUDIES["robustness"]).markdown(result)
    for imperfection in IMPERFECTIONS:
        assert f"## {imperfection}" in report
    assert "## Where the paper's advantage held" in report


def test_trials_between_counts_from_the_first_trial_kept():
    task = make_sorting_task()
    record = simulate(Experiment(task, make_learner("fb"), n_trials=40), 3, seed=2)
    whole = run_metrics(record)
    tail = trials_between(record, 20)
    assert tail.n_trials == 20 and tail.trial.min() == 0
    np.testing.assert_array_equal(tail.state, record.state[record.trial >= 20])
    # Converged before trial 20 means the tail converged at once.
    early = whole.converged & (
        whole.steps_to_convergence
        <= np.diff(record.run_offsets) - tail.run_offsets[1:] + tail.run_offsets[:-1]
    )
    assert np.all(run_metrics(tail).steps_to_convergence[early] == 0)


@pytest.mark.parametrize("name", list(STUDIES))
def test_every_registered_study_names_a_renderer_that_names_it_back(name):
    study = STUDIES[name]
    assert study.name == name
    assert renderer_of(study).study is study


def test_a_renderer_bound_to_another_study_is_refused():
    class Misbound(CellStudy):
        name = "misbound"
        summary = "a study whose renderer is another's"
        renderer = "svfb.report.studies:COST"

    with pytest.raises(TypeError, match="the renderer of CostStudy"):
        renderer_of(Misbound)
    Misbound.renderer = "svfb.report.studies:number"
    with pytest.raises(TypeError, match="no StudyRenderer"):
        renderer_of(Misbound)
    assert isinstance(renderer_of(STUDIES["cost"]), StudyRenderer)


def test_the_study_name_is_stamped_on_the_json_not_kept_by_the_result():
    class Result:
        def to_json(self) -> dict[str, object]:
            return {"study": "its own"}

    result: StudyResult = Result()
    with pytest.raises(ValueError, match="'study' key of its own"):
        study_json(STUDIES["cost"], result)


def test_studies_take_learners_by_their_flags():
    feedback = ("svfb", "fb", "advise", "advise-guided", "coach", "preprogrammed")
    assert STUDIES["relearning"].learners() == feedback
    assert STUDIES["wrong-feedback"].learners() == feedback
    # Those taught by feedback first; TAMER is FB's code under another name, so FB stands for it.
    assert STUDIES["robustness"].learners() == (*feedback, "svrl", "q-learning")
    assert all(not STUDIES[n].learners() for n in ("simulation", "robot-protocol", "cost"))


@pytest.mark.parametrize("name", list(STUDIES))
def test_every_study_runs_from_a_budget_and_counts_its_runs(name, tmp_path):
    study = STUDIES[name].from_budget(runs=2, trials=4, seed=3)
    finished = []
    result = study.run(progress=finished.append)
    assert sum(finished) == study.total_runs() > 0
    data = json.loads(json.dumps(study_json(STUDIES[name], result)))
    assert data["study"] == name and "study" not in result.to_json()
    renderer = renderer_of(STUDIES[name])
    assert renderer.markdown(result).startswith("# ")
    paths = renderer.figures(result, tmp_path)
    assert paths and all(p.parent == tmp_path and p.stat().st_size > 0 for p in paths)
