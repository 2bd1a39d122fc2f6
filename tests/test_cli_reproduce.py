"""``svfb reproduce`` end to end at a tiny budget, and its answers to bad arguments."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from svfb.cli import main


def svfb(*args, **kwargs):
    return subprocess.run(
        [sys.executable, "-m", "svfb.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        **kwargs,
    )


def test_reproduce_smoke(tmp_path):
    out = tmp_path / "results"
    done = svfb("reproduce", "--runs", "5", "--out", str(out))
    assert done.returncode == 0, done.stderr
    for name in ("fig5.png", "fig6.png", "simulation.json", "robot.json", "report.md"):
        assert (out / name).stat().st_size > 0, name
    simulation = json.loads((out / "simulation.json").read_text())
    for model in ("svfb", "fb", "q-learning", "svrl"):
        for key in ("steps_to_convergence", "teaching_signals", "feedback", "guidance"):
            assert len(simulation[model][key]) == 5
    robot = json.loads((out / "robot.json").read_text())
    rows = {
        "training_time_minutes",
        "steps",
        "feedback",
        "negative_feedback",
        "guidance",
        "states",
        "undesired_states",
        "steps_in_undesired_states",
        "q_values",
    }
    for condition in ("small", "large"):
        for model in ("svfb", "fb"):
            assert set(robot["conditions"][condition][model]) == rows
            readings = robot["readings"][condition][model]
            assert set(readings["states"]) == {"acted-in", "perceived"}
            assert set(readings["q_values"]) == {"moved", "written"}
            assert len(robot["minutes_to_convergence"][condition][model]) == 5
    assert simulation["setup"]["convergence"] == "every-action-intended"
    assert robot["setup"]["readings"]["convergence"] == "every-action-intended"
    assert len(simulation["svfb"]["steps_to_convergence_by_reading"]) == 5
    # Every model says how many runs converged and how many end on the intended policy.
    for model in ("svfb", "fb", "q-learning", "svrl"):
        counts = simulation[model]
        converged = sum(v is not None for v in counts["steps_to_convergence"])
        assert counts["converged_runs"] == converged and counts["runs"] == 5
        assert 0 <= counts["on_intended_policy_runs"] <= 5
        assert counts["on_intended_policy_runs"] == counts["off_policy_states"].count(0)
        assert f"simulation, {model}: {converged}/5 converged" in " ".join(done.stdout.split())
    for condition in ("small", "large"):
        for model in ("svfb", "fb"):
            assert robot["run_outcomes"][condition][model]["runs"] == 8  # 4 orders x 2
    report = (out / "report.md").read_text()
    for section in (
        "## Simulation",
        "## Robot protocol",
        "![Fig. 5](fig5.png)",
        "![Fig. 6](fig6.png)",
        "paper: max",
        "Where our numbers differ",
        "| training time (min, modelled) |",
        "Every convergence reading against the paper's maxima",
        "SVFB's reduction against FB",
        "Q-values per state",
        "Modelled minutes to convergence",
        "on the intended policy at the end",
        "runs on the intended greedy policy at the end",
        "Rows against the paper's direction",
        "Every minute of a simulated run is modelled, not measured",
    ):
        assert section in report
    assert "Table I" in done.stdout and "Done in" in done.stdout
    printed = " ".join(done.stdout.split())  # the terminal wraps long lines at spaces
    assert "Every minute of a simulated run is modelled, not measured" in printed


def test_reproduce_is_deterministic(tmp_path):
    for name in ("a", "b"):
        assert main(["reproduce", "--runs", "3", "--seed", "9", "--out", str(tmp_path / name)]) == 0
    for name in ("simulation.json", "robot.json"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()


@pytest.mark.parametrize(
    "args,message",
    [
        (["--runs", "-3"], "--runs must be a positive integer"),
        (["--runs", "many"], "--runs: expected an integer, got 'many'"),
        (["--seed", "-1"], "--seed"),
        (["--bogus"], "Unrecognized options: --bogus"),
        (["--models", "svfb", "sarsa"], "unknown model 'sarsa'"),
        (["--convergence", "soon"], "invalid choice 'soon' for argument '--convergence'"),
        (["--convergence"], "--convergence"),
    ],
)
def test_reproduce_bad_arguments_give_one_line(args, message, tmp_path):
    done = svfb("reproduce", *args, "--out", str(tmp_path))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in done.stderr


def test_reproduce_unwritable_out():
    # Nothing, not even root, can create a folder in /proc.
    done = svfb("reproduce", "--runs", "1", "--out", "/proc/svfb-results")
    assert done.returncode == 2
    assert (
        len(done.stderr.strip().splitlines()) == 1
        and "cannot write to output folder" in done.stderr
    )


def test_reproduce_out_is_a_file(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = svfb("reproduce", "--runs", "1", "--out", str(blocker / "results"))
    assert done.returncode == 2
    assert (
        len(done.stderr.strip().splitlines()) == 1
        and "cannot write to output folder" in done.stderr
    )


def test_unknown_command_and_help():
    done = svfb("frobnicate")
    assert done.returncode == 2 and "unknown command" in done.stderr
    top = svfb("--help")
    assert top.returncode == 0 and "reproduce" in top.stdout
    sub = svfb("reproduce", "--help")
    assert sub.returncode == 0
    for flag in (
        "--out",
        "--runs",
        "--seed",
        "--trials",
        "--convergence",
        "settled-path",
        "every-action-intended (default)",
    ):
        assert flag in sub.stdout


def test_reproduce_convergence_flag_picks_the_reading(tmp_path):
    out = tmp_path / "intended"
    argv = ["reproduce", "--runs", "2", "--trials", "20", "--models", "fb", "svfb"]
    assert main([*argv, "--convergence", "settled-path", "--out", str(out)]) == 0
    simulation = json.loads((out / "simulation.json").read_text())
    assert simulation["setup"]["convergence"] == "settled-path"
    for model in ("fb", "svfb"):
        by_reading = simulation[model]["steps_to_convergence_by_reading"]
        assert simulation[model]["steps_to_convergence"] == by_reading["settled-path"]
    assert "Convergence reading: `settled-path`" in (out / "report.md").read_text()
