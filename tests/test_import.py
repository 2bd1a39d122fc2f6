"""The core stays light: importing svfb loads neither the web stack nor plotting, and is quick."""

from __future__ import annotations

import subprocess
import sys


def test_import_svfb_loads_no_web_stack_or_plotting():
    code = (
        "import sys, svfb, svfb.engine, svfb.metrics, svfb.session, svfb.studies, svfb.tasks.specs;"
        "heavy = [m for m in ('fastapi', 'uvicorn', 'starlette', 'matplotlib', 'rich', 'tyro') if m in sys.modules];"
        "print(','.join(heavy))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""


def test_core_modules_never_import_the_layers_above():
    import pathlib
    import re

    import svfb

    root = pathlib.Path(svfb.__file__).parent
    for path in root.rglob("*.py"):
        layer = path.relative_to(root).parts[0]
        if layer in ("cli", "teach", "report", "lab"):
            continue
        text = path.read_text()
        for above in ("svfb.cli", "svfb.teach", "svfb.report", "matplotlib", "fastapi"):
            pattern = rf"^\s*(from|import) {re.escape(above)}\b"
            assert not re.search(pattern, text, re.MULTILINE), f"{path} imports {above}"
