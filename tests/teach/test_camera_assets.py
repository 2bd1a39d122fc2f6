"""The vendored MediaPipe files: the pinned versions, their licence, and all of them in the wheel."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path, PurePosixPath

import pytest

PACKAGE = Path(__file__).parents[2] / "src" / "svfb"
VENDOR = PACKAGE / "teach" / "static" / "vendor" / "mediapipe"
PINNED = {"face_mesh": "0.4.1633559619", "hands": "0.4.1675469240"}


@pytest.mark.parametrize("name", list(PINNED))
def test_the_vendored_packages_are_the_pinned_versions(name):
    meta = json.loads((VENDOR / name / "package.json").read_text())
    assert meta["name"] == f"@mediapipe/{name}"
    assert meta["version"] == PINNED[name]
    assert meta["license"] == "Apache-2.0"
    readme = (VENDOR / "README.md").read_text()
    assert f"`@mediapipe/{name}` | {PINNED[name]}" in readme
    for kind in (".js", ".wasm", ".data", ".binarypb"):
        assert any(p.suffix == kind for p in (VENDOR / name).iterdir()), kind


def test_the_licence_is_apache_2():
    text = (VENDOR / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text


def test_package_data_covers_every_static_file():
    """setuptools' globs do not descend into folders: each folder needs its own line."""
    config = tomllib.loads((PACKAGE.parents[1] / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["svfb"]
    static = [p for p in (PACKAGE / "teach" / "static").rglob("*") if p.is_file()]
    assert len(static) > 30
    for path in static:
        relative = PurePosixPath(path.relative_to(PACKAGE).as_posix())
        if "__pycache__" in relative.parts:
            continue
        assert any(
            relative.match(p) and len(relative.parts) == len(PurePosixPath(p).parts)
            for p in patterns
        ), relative
