"""Importing svfb (and the lab's protocol and design) loads none of the lab's heavy dependencies."""

from __future__ import annotations

import subprocess
import sys
import types

import pytest

from svfb.lab.errors import MissingExtraError


def test_importing_svfb_loads_no_scipy_pyarrow_minari_or_pylsl():
    # numba itself imports the bare ``scipy`` package to check its version, when SciPy is
    # installed; what counts is that none of SciPy's subpackages is loaded.
    code = (
        "import sys, svfb, svfb.lab, svfb.lab.protocol, svfb.lab.design, svfb.lab.questionnaires;"
        "import svfb.lab.database, svfb.lab.lsl, svfb.cli.lab;"
        "heavy = [m for m in sys.modules if m.split('.')[0] in ('pyarrow', 'minari', 'pylsl', 'matplotlib')"
        " or m.startswith(('scipy.stats', 'scipy.special', 'scipy.sparse', 'scipy.linalg'))];"
        "print(','.join(heavy))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.strip() == ""


def test_the_marker_outlet_without_pylsl_is_a_one_line_error(monkeypatch):
    from svfb.lab.lsl import MarkerOutlet

    monkeypatch.setitem(sys.modules, "pylsl", None)
    with pytest.raises(MissingExtraError, match=r"^--lsl needs the 'lab' extra"):
        MarkerOutlet("study")


def test_the_marker_outlet_sends_each_event_as_json(monkeypatch):
    """A stand-in pylsl records what is pushed, so no network stream is opened."""
    from svfb.lab.lsl import MarkerOutlet

    pushed: list[list[str]] = []

    class StreamInfo:
        def __init__(self, **fields):
            self.fields = fields

        def name(self):
            return self.fields["name"]

    class StreamOutlet:
        def __init__(self, info):
            self.info = info

        def push_sample(self, sample):
            pushed.append(sample)

    fake = types.SimpleNamespace(
        StreamInfo=StreamInfo, StreamOutlet=StreamOutlet, IRREGULAR_RATE=0.0, cf_string=3
    )
    monkeypatch.setitem(sys.modules, "pylsl", fake)
    outlet = MarkerOutlet("paper-study")
    assert outlet.name == "svfb-lab-paper-study"
    marker = outlet.push("p-1", 4, "feedback", {"value": -1})
    assert pushed == [[marker]]
    assert marker == '{"kind": "feedback", "participant": "p-1", "session": 4, "value": -1}'


def test_the_lab_computes_and_the_report_draws():
    """No module of svfb.lab imports plotting or the report layer, not even inside a function;
    the analysis loads without matplotlib."""
    import ast
    import pathlib

    import svfb.lab

    root = pathlib.Path(svfb.lab.__file__).parent
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            for name in names:
                assert not name.startswith(("matplotlib", "svfb.report", "svfb.cli")), (
                    f"{path.name} imports {name}"
                )
    code = "import sys, svfb.lab.analysis; print('matplotlib' in sys.modules)"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.strip() == "False"
