"""Writing result files whole: a reader (or a killed run) never leaves half a file behind."""

from __future__ import annotations

import json
from pathlib import Path


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to a temporary file beside ``path``, then move it into place."""
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(text)
    temporary.replace(path)
    return path


def write_json(path: Path, payload: object) -> Path:
    """``payload`` as indented JSON, written whole."""
    return write_text(path, json.dumps(payload, indent=1))
