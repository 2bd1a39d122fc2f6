"""``svfb run``: an experiment end to end at a tiny budget, and one-line errors for bad input."""

import json

import pytest

from svfb.cli import main
from svfb.learners import LEARNERS
from svfb.tasks.specs import parse_task_kwargs


def test_runs_taxi_end_to_end(tmp_path, capsys):
    out = tmp_path / "taxi"
    status = main(
        [
            "run",
            "--task",
            "gymnasium:Taxi-v4",
            "--learner",
            "svfb",
            "fb",
            "--runs",
            "6",
            "--trials",
            "40",
            "--seed",
            "2",
            "--out",
            str(out),
        ]
    )
    assert status == 0
    written = json.loads((out / "run.json").read_text())
    assert written["config"]["task"] == "gymnasium:Taxi-v4"
    assert written["config"]["runs"] == 6 and written["config"]["seed"] == 2
    assert written["task"]["states"] == 500
    for learner in ("svfb", "fb"):
        runs = written[learner]
        for key in ("steps_to_convergence", "teaching_signals", "feedback", "guidance"):
            assert len(runs[key]) == 6
        converged = [v is not None for v in runs["steps_to_convergence"]]
        assert runs["converged"] == sum(converged)
        assert [v is not None for v in runs["teaching_signals"]] == converged
    assert all(g == 0 for g in written["fb"]["guidance"] if g is not None)
    assert (out / "convergence.png").read_bytes()[:4] == b"\x89PNG"
    printed = capsys.readouterr().out
    assert "median" in printed and "IQM" in printed and "converged" in printed


def test_a_run_that_runs_out_of_trials_is_reported_unconverged(tmp_path, capsys):
    # One trial of FrozenLake with feedback only: the first trial is all but never correct.
    out = tmp_path / "short"
    assert (
        main(
            [
                "run",
                "--task",
                "gymnasium:FrozenLake-v1",
                "--task-kwargs",
                "is_slippery=false",
                "--learner",
                "fb",
                "--runs",
                "4",
                "--trials",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    written = json.loads((out / "run.json").read_text())
    assert written["config"]["task_kwargs"] == {"is_slippery": False}
    assert written["task"]["name"] == "FrozenLake-v1(is_slippery=False)"
    assert written["fb"]["steps_to_convergence"] == [None] * 4
    assert "did not converge within 1 trials" in capsys.readouterr().out


@pytest.mark.parametrize("learner", sorted(LEARNERS))
def test_every_learner_runs(tmp_path, learner):
    out = tmp_path / learner
    assert (
        main(
            [
                "run",
                "--task",
                "sorting:small",
                "--learner",
                learner,
                "--runs",
                "2",
                "--trials",
                "5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    written = json.loads((out / "run.json").read_text())
    assert len(written[learner]["steps_to_convergence"]) == 2


def test_sorting_with_picture(tmp_path):
    assert (
        main(
            [
                "run",
                "--task",
                "sorting:large-picture",
                "--runs",
                "2",
                "--trials",
                "10",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    written = json.loads((tmp_path / "run.json").read_text())
    assert written["task"]["name"] == "sorting-large-picture" and written["task"]["actions"] == 9


def test_task_kwargs_values():
    assert parse_task_kwargs(
        ["is_slippery=false", "map_name=8x8", "rainy_probability=0.9", "n=3"]
    ) == {
        "is_slippery": False,
        "map_name": "8x8",
        "rainy_probability": 0.9,
        "n": 3,
    }


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--task", "gymnasium:NoSuchEnv-v0"], "unknown or unusable Gymnasium environment"),
        (["--task", "gymnasium:CartPole-v1"], "not finite"),
        (["--task", "gymnasium:svfb/Sorting-v0"], "has no transition model P"),
        (
            ["--task", "gymnasium:FrozenLake-v1", "--task-kwargs", "is_slippery"],
            "expected NAME=VALUE",
        ),
        (
            ["--task", "gymnasium:FrozenLake-v1", "--task-kwargs", "slippery=no"],
            "bad environment arguments",
        ),
        (["--task", "sorting:medium"], "unknown sorting variant"),
        (
            ["--task", "Taxi-v4"],
            "--task must be sorting:VARIANT, gymnasium:ENV_ID or python:MODULE:FUNCTION",
        ),
        (["--learner", "nobody"], "unknown learner 'nobody'"),
        (["--runs", "0"], "--runs must be a positive integer"),
    ],
)
def test_bad_input_gives_one_line(tmp_path, capsys, flags, message):
    assert main(["run", "--trials", "1", "--out", str(tmp_path), *flags]) == 2
    error = capsys.readouterr().err.strip()
    assert message in error
    assert error.startswith("svfb run: error:") and "\n" not in error


def test_help_documents_every_flag(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["run", "--help"])
    assert exited.value.code == 0
    text = capsys.readouterr().out
    for flag in (
        "--task",
        "--task-kwargs",
        "--learner",
        "--runs",
        "--trials",
        "--seed",
        "--time-limit",
        "--out",
    ):
        assert flag in text
    assert "is_slippery=false" in text
