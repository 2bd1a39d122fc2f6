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


def _loaded_after(statement: str, modules: tuple[str, ...]) -> list[str]:
    code = f"import sys; {statement}; print(','.join(m for m in {modules!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return [m for m in done.stdout.strip().split(",") if m]


def test_import_svfb_loads_nothing_heavy():
    # SciPy is installed with svfb; numba imports it as soon as numba is imported, so
    # `import svfb` must not import numba either.
    heavy = ("fastapi", "uvicorn", "starlette", "matplotlib", "scipy", "pyarrow", "minari")
    assert _loaded_after("import svfb", (*heavy, "numba")) == []


def test_the_public_names_and_the_env_are_there_after_import_svfb():
    code = (
        "import gymnasium, svfb; "
        "env = gymnasium.make('svfb/Sorting-v0'); env.reset(seed=0); "
        "print(svfb.simulate.__name__, svfb.make_learner('svfb').name)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["simulate", "svfb"]


def test_compiled_code_is_cached_in_the_folder_keyed_by_the_source():
    code = (
        "import numba, svfb.engine; from svfb.compiled import _cache_root; "
        "print(numba.config.CACHE_DIR.startswith(str(_cache_root())))"
    )
    env = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_CACHE_DIR"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert done.stdout.strip() == "True"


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


def test_tasks_import_nothing_above_them():
    """Tasks are the bottom layer, with the world step they define (``svfb.world``): they
    may import each other, the error family and the compiled helpers, nothing else."""
    import ast
    import pathlib

    import svfb

    root = pathlib.Path(svfb.__file__).parent
    allowed = ("svfb.tasks", "svfb.world", "svfb.errors", "svfb.compiled")
    layer = [*sorted((root / "tasks").glob("*.py")), root / "world.py"]
    assert len(layer) > 5
    for path in layer:
        for node in ast.walk(ast.parse(path.read_text())):  # lazy imports in functions too
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == "svfb":
                imported = [f"svfb.{alias.name}" for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported = [node.module]
            elif isinstance(node, ast.Import):
                imported = [alias.name for alias in node.names]
            else:
                continue
            for name in imported:
                if name == "svfb" or name.startswith("svfb."):
                    assert name.startswith(allowed), f"{path.name} imports {name}"
