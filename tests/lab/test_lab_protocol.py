"""The protocol file: the example reads; every problem is one line naming its key and line."""

from __future__ import annotations

import subprocess
import sys

import pytest
from lab_protocols import EXAMPLE, SMALL_STUDY

from svfb.lab.protocol import ProtocolError, load_protocol, parse_protocol
from svfb.lab.toml_positions import key_lines, line_of
from svfb.studies.paper import PRESENTATIONS, presentation_orders


def test_the_example_is_the_papers_design():
    protocol = load_protocol(EXAMPLE)
    assert [(c.learner, c.state_space, c.take_picture) for c in protocol.conditions] == [
        ("svfb", "small", True),
        ("fb", "small", True),
        ("svfb", "large", True),
        ("fb", "large", True),
    ]
    assert [list(o) for o in protocol.orders] == presentation_orders(0)
    assert protocol.presentations == PRESENTATIONS
    assert protocol.design == "within"
    large = protocol.condition("fb-large")
    assert protocol.schedule(large, 1) == presentation_orders(0)[1] * 3
    assert set(protocol.questionnaires) == {"nasa-tlx", "teaching", "sus"}


def test_key_lines_skip_strings_arrays_and_comments():
    text = '''# [not] a table
[study]
name = "x"  # [comment]
text = """
[fake]
fake = 1
"""
orders = [
  [1, 2],
]

[[conditions]]
id = "a"
[[conditions]]
"quoted" = 2
[conditions.inner]
z = 1
'''
    lines = key_lines(text)
    assert lines[("study",)] == 2
    assert lines[("study", "name")] == 3
    assert lines[("study", "text")] == 4
    assert ("fake",) not in lines and ("study", "fake") not in lines
    assert lines[("study", "orders")] == 8
    assert lines[("conditions", 0, "id")] == 13
    assert lines[("conditions", 1, "quoted")] == 15
    assert lines[("conditions", 1, "inner", "z")] == 17
    # A key that is not written (a default) is placed at its table.
    assert line_of(lines, ("conditions", 1, "learner")) == 14


def _error(text: str) -> str:
    with pytest.raises(ProtocolError) as caught:
        parse_protocol(text, "p.toml")
    message = str(caught.value)
    assert "\n" not in message
    return message


def _line(text: str, needle: str, occurrence: int = 1) -> int:
    seen = 0
    for number, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            seen += 1
            if seen == occurrence:
                return number
    raise AssertionError(needle)


@pytest.mark.parametrize(
    ("old", "new", "key", "needle", "occurrence"),
    [
        (
            'learner = "fb"',
            'learner = "preprogrammed"',
            "conditions[1].learner",
            'learner = "preprogrammed"',
            1,
        ),
        ('learner = "svfb"', "learner = 3", "conditions[0].learner", "learner = 3", 1),
        ('kind = "within"', 'kind = "crossover"', "design.kind", 'kind = "crossover"', 1),
        ("gestures = 10", "gestures = 99", "study.gestures", "gestures = 99", 1),
        ("seed = 3", "seed = 3\ncolour = 1", "study.colour", "colour = 1", 1),
        ('id = "fb"', 'id = "svfb"', "conditions[1].id", 'id = "svfb"', 2),
        ("[5, 4, 3, 2, 1, 0]", "[5, 4, 3, 2, 1, 1]", "presentation.orders", "orders =", 1),
        (
            "per_object = { small = 1 }",
            "per_object = { large = 1 }",
            "presentation.per_object",
            "per_object",
            1,
        ),
        (
            '"nasa-tlx", "ease"',
            '"nasa-tlx", "effort"',
            "questionnaires.after_each_condition",
            "after_each",
            1,
        ),
        ("points = 5", "points = 1", "likert[0].points", "points = 1", 1),
        ('text = "You agree to take part."', 'text = "  "', "consent.text", 'text = "  "', 1),
        # A blank anchor or title would leave part of the participant's page unlabelled.
        (
            "points = 5",
            'points = 5\nanchors = ["Never", " "]',
            "likert[0].anchors",
            "anchors =",
            1,
        ),
        ('id = "ease"', 'id = "ease"\ntitle = ""', "likert[0].title", 'title = ""', 1),
        ('name = "small-study"', 'name = "small-study"\ntitle = " "', "study.title", "title =", 1),
        (
            'state_space = "small"\n\n[[conditions]]\nid = "fb"',
            'task = "gymnasium:Taxi-v3"\n\n[[conditions]]\nid = "fb"',
            "conditions[0].task",
            "gymnasium",
            1,
        ),
    ],
)
def test_each_error_names_its_key_and_line(old, new, key, needle, occurrence):
    assert old in SMALL_STUDY
    text = SMALL_STUDY.replace(old, new, 1)
    message = _error(text)
    assert message.startswith(f"p.toml:{_line(text, needle, occurrence)}: {key}: "), message


def test_a_missing_table_or_key_is_named():
    text = SMALL_STUDY.replace('[consent]\ntext = "You agree to take part."\n', "")
    assert _error(text) == "p.toml:1: missing key 'consent'"
    text = SMALL_STUDY.replace('learner = "fb"\n', "")
    assert (
        _error(text)
        == f"p.toml:{_line(text, '[[conditions]]', 2)}: conditions[1]: missing key 'learner'"
    )


def test_toml_syntax_errors_give_their_line():
    text = SMALL_STUDY.replace("seed = 3", "seed = = 3")
    message = _error(text)
    assert message.startswith(f"p.toml:{_line(text, 'seed = = 3')}: not valid TOML: ")


def test_task_spec_sets_the_state_space():
    text = SMALL_STUDY.replace('state_space = "small"', 'task = "sorting:large-picture"', 1)
    text = text.replace("per_object = { small = 1 }", "per_object = { small = 1, large = 2 }")
    condition = parse_protocol(text).conditions[0]
    assert (condition.state_space, condition.take_picture) == ("large", True)


def test_svfb_lab_check_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL_STUDY.replace('learner = "fb"', 'learner = "preprogrammed"'))
    for path in (bad, tmp_path / "missing.toml", tmp_path):
        done = subprocess.run(
            [sys.executable, "-m", "svfb.cli", "lab", "check", str(path)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 2
        assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
        assert done.stderr.startswith("svfb lab: error: ")
    ok = subprocess.run(
        [sys.executable, "-m", "svfb.cli", "lab", "check", str(EXAMPLE)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0 and "4 conditions" in ok.stdout
