"""The command line's two kinds of failure: a user's mistake is one line and exit status 2;
a bug keeps its traceback.

Every bad input below used to reach the user only through a blanket ``except
(ValueError, OSError)``; each now raises a :class:`svfb.errors.UserError` of its own.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

import svfb.cli
import svfb.report.session_report
import svfb.studies.cost
import svfb.tasks.specs
from svfb.cli import CommandError, main
from svfb.cli.args import tyro_message
from svfb.errors import UserError
from svfb.teach.store import EventStore


def one_line_error(capsys, argv: list[str], command: str) -> str:
    assert main(argv) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"svfb {command}: error:"), error
    assert "\n" not in error and "Traceback" not in error
    return error


def test_command_error_is_a_user_error_and_the_only_one():
    import svfb.errors
    import svfb.teach.live

    assert issubclass(CommandError, UserError)
    assert svfb.errors.CommandError is CommandError is svfb.teach.live.CommandError


@pytest.mark.parametrize("argv", [[], ["lab"]])
def test_no_command_prints_the_usage_and_exits_2(capsys, argv):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("usage: svfb ")


@pytest.mark.parametrize("argv", [["--help"], ["lab", "--help"]])
def test_help_prints_the_usage_and_exits_0(capsys, argv):
    assert main(argv) == 0
    assert capsys.readouterr().out.startswith("usage: svfb ")


def test_a_number_flag_takes_none_where_it_may_be_none(tmp_path):
    # int | None: the integer rule refuses "None", and tyro takes it as None.
    argv = ["run", "--task", "sorting:small", "--time-limit", "None", "--runs", "1"]
    assert main([*argv, "--trials", "2", "--out", str(tmp_path)]) == 0


def test_the_command_line_uses_no_private_part_of_tyro():
    cli = Path(svfb.cli.__file__).parent
    sources = {path.name: path.read_text() for path in cli.glob("*.py")}
    assert not [name for name, text in sources.items() if "tyro._" in text]


@pytest.mark.parametrize(
    ("printed", "message"),
    [
        (
            "╭─ Value error ───╮\n│ Error parsing --runs: expected an integer │\n"
            "│ ─────────────── │\n│ Argument helptext: │\n╰─────────────────╯\n",
            "--runs: expected an integer",
        ),
        (
            " Invalid choice \n ---------- \n  invalid choice 'c'  \n  for '--mode'  \n"
            "  ----------\n  For full helptext, run svfb study --help  \n",
            "invalid choice 'c' for '--mode'",
        ),
        ("", ""),
    ],
)
def test_the_message_is_taken_out_of_tyros_box(printed, message):
    assert tyro_message(printed) == message


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--runs", "many"], "--runs: expected an integer, got 'many'"),
        (["run", "--runs=many"], "--runs: expected an integer, got 'many'"),
        (["run", "--runs"], "Missing value for argument '--runs'"),
        (["run", "--no-such-flag"], "Unrecognized options: --no-such-flag"),
        (["report"], "Missing from svfb report: INT The session to report"),
        (["study"], "Missing from svfb study: {simulation,robot-protocol,"),
        (["study", "cost", "--figures", "maybe"], "Unrecognized options: maybe"),
        (["study", "nope"], "unknown study 'nope'; choose from simulation, robot-protocol"),
        (["run", "--task", "python:no_such_module_here:make"], "cannot import"),
        (["run", "--task", "python:json:no_function"], "there is no function 'no_function'"),
        (["run", "--task", "python:json:dumps"], "bad task arguments"),
        (["run", "--task", "wat:x"], "unknown task kind 'wat'"),
        (["run", "--task", "sorting:small", "--task-kwargs", "objects=x"], "unknown task argument"),
        (
            ["run", "--task", "sorting:large", "--task-kwargs", "swapped_rule=yes"],
            "swapped_rule must be true or false",
        ),
        (
            ["run", "--task", "sorting:large", "--task-kwargs", "time_limit=true"],
            "time_limit must be an integer",
        ),
        (["reproduce", "--models", "svfb", "sarsa"], "unknown model 'sarsa'"),
    ],
)
def test_bad_flags_are_one_line(capsys, tmp_path, argv, message):
    error = one_line_error(capsys, [*argv, "--out", str(tmp_path)], argv[0])
    assert message in error


def test_a_results_file_that_cannot_be_written_is_one_line(capsys, tmp_path):
    (tmp_path / "cost.json").mkdir()  # a folder where the study's JSON goes
    argv = ["study", "cost", "--runs", "1", "--trials", "2", "--no-figures", "--out", str(tmp_path)]
    error = one_line_error(capsys, argv, "study")
    assert "cannot write the results into" in error


@pytest.fixture
def store_path(tmp_path):
    path = tmp_path / "teaching.db"
    store = EventStore(path)
    store.create_session({"learner": "svfb", "condition": "small"})  # 1: no steps
    store.create_session({"learner": "svfb", "condition": "huge"})  # 2: bad settings
    store.create_session({"learner": "svfb", "condition": "small"})  # 3: not JSON
    store.close()
    db = sqlite3.connect(path)
    db.execute("UPDATE events SET payload = '{not json' WHERE session = 3")
    db.commit()
    db.close()
    return path


@pytest.mark.parametrize(
    ("session", "message"),
    [
        ("2", "stored settings are unusable"),
        ("3", "not JSON"),
        ("9", "no session 9"),
    ],
)
def test_report_on_a_bad_store_is_one_line(capsys, tmp_path, store_path, session, message):
    argv = ["report", session, "--db", str(store_path), "--out", str(tmp_path / "out")]
    assert message in one_line_error(capsys, argv, "report")


def test_a_session_without_steps_reports_zeros(tmp_path, store_path):
    out = tmp_path / "out"
    assert main(["report", "1", "--db", str(store_path), "--out", str(out)]) == 0
    assert "| #steps | 0 | 135 |" in (out / "report.md").read_text()


def test_report_on_a_file_that_is_no_database(capsys, tmp_path):
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"\x00garbage" * 100)
    error = one_line_error(capsys, ["report", "1", "--db", str(junk)], "report")
    assert "not a usable SQLite database" in error


@pytest.mark.parametrize("bug", [RuntimeError, ValueError, OSError])
def test_a_bug_in_run_keeps_its_traceback(monkeypatch, tmp_path, bug):
    def broken(*args, **kwargs):
        raise bug("injected bug")

    monkeypatch.setattr(svfb.tasks.specs, "load_task_spec", broken)
    with pytest.raises(bug, match="injected bug"):
        main(["run", "--task", "sorting:small", "--runs", "1", "--out", str(tmp_path)])


@pytest.mark.parametrize("bug", [RuntimeError, ValueError])
def test_a_bug_in_a_study_keeps_its_traceback(monkeypatch, tmp_path, bug):
    def broken(*args, **kwargs):
        raise bug("injected bug")

    monkeypatch.setattr(svfb.studies.cost.CostStudy, "analyse", broken)
    argv = ["study", "cost", "--runs", "1", "--trials", "2", "--no-figures", "--out", str(tmp_path)]
    with pytest.raises(bug, match="injected bug"):
        main(argv)


def test_a_bug_in_the_session_report_keeps_its_traceback(monkeypatch, tmp_path, store_path):
    def broken(*args, **kwargs):
        raise ValueError("injected bug")

    monkeypatch.setattr(svfb.report.session_report, "session_table", broken)
    with pytest.raises(ValueError, match="injected bug"):
        main(["report", "1", "--db", str(store_path), "--out", str(tmp_path / "out")])


def test_a_task_function_that_raises_is_one_line(capsys, tmp_path):
    # The user's own task code failing is bad input, as a failing import of it is.
    task_file = tmp_path / "broken_task.py"
    task_file.write_text("def build():\n    raise ValueError('no such room')\n")
    argv = ["run", "--task", f"module:{task_file}:build", "--out", str(tmp_path / "out")]
    error = one_line_error(capsys, argv, "run")
    assert "building the task raised ValueError: no such room" in error


@pytest.mark.parametrize("flag", ["--signal-delay", "--reading-delay"])
@pytest.mark.parametrize("value", ["nan", "inf", "-1"])
def test_lab_simulate_refuses_delays_that_are_not_seconds(capsys, tmp_path, flag, value):
    protocol = Path(__file__).parents[1] / "examples" / "paper-study.toml"
    db = tmp_path / "study.db"
    argv = ["lab", "simulate", str(protocol), "--db", str(db), flag, value]
    error = one_line_error(capsys, argv, "lab")
    assert f"{flag} must be a number of seconds" in error
    assert not db.exists()


@pytest.mark.parametrize("flag", ["--wrong-feedback", "--missing-guidance", "--wrong-guidance"])
@pytest.mark.parametrize("value", ["nan", "2", "-0.1"])
def test_lab_simulate_names_the_flag_of_a_slip_that_is_not_a_probability(
    capsys, tmp_path, flag, value
):
    protocol = Path(__file__).parents[1] / "examples" / "paper-study.toml"
    db = tmp_path / "study.db"
    argv = ["lab", "simulate", str(protocol), "--db", str(db), flag, value]
    error = one_line_error(capsys, argv, "lab")
    assert f"{flag} must be a probability from 0 to 1" in error
    assert not db.exists()
