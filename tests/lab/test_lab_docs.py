"""docs/lab.md shows the participant's page: its images exist, and each one the screenshot
script makes of the participant's page is shown."""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_docs_lab_shows_the_participants_page():
    text = (DOCS / "lab.md").read_text()
    shown = re.findall(r"!\[[^\]]*\]\((images/[^)]+)\)", text)
    assert shown and all((DOCS / image).is_file() for image in shown), shown
    script = (DOCS / "make_lab_screenshots.py").read_text()
    # The script names the consent and questionnaire images by their step, the teaching one whole.
    made = {f"images/lab-participant-{name}.png" for name in ("consent", "questionnaire")}
    made |= {f"images/{name}" for name in re.findall(r'IMAGES / "(lab-[a-z-]+\.png)"', script)}
    assert 'f"lab-participant-{name}.png"' in script
    assert "images/lab-participant-teaching.png" in made
    assert made <= set(shown), made - set(shown)


def test_docs_lab_shows_what_svfb_lab_check_prints_for_the_examples(capsys, monkeypatch):
    """Each `$ svfb lab check examples/...` in docs/lab.md is followed by the line it prints."""
    from svfb.cli import main

    text = (DOCS / "lab.md").read_text()
    shown = re.findall(r"^\$ svfb lab check (examples/\S+)\n(.*)$", text, flags=re.MULTILINE)
    assert len(shown) == 2, shown
    monkeypatch.chdir(DOCS.parent)  # the doc's paths are the repository's
    for protocol, printed in shown:
        assert main(["lab", "check", protocol]) == 0
        assert capsys.readouterr().out.strip() == printed
