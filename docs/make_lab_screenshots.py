"""Draw docs/images/lab-participant-*.png: a participant's page of ``svfb lab serve``.

Run from the repository root: ``.venv/bin/python docs/make_lab_screenshots.py``. A study
of examples/people-study.toml is made in a temporary folder; one participant joins and
consents through the lab's own database, is taught through the practice round and their
first condition by the simulated participant, and then the real server is started on
that database and the participant's page is photographed in Debian's Chromium at its
consent and at the NASA-TLX questions after the first part (a slider moved, the others
not yet).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from svfb.lab.database import PRACTICE, StudyDatabase
from svfb.lab.protocol import load_protocol
from svfb.lab.remote import LabServerProcess
from svfb.lab.simulated import SimulatedParticipant, answer_due, teach_condition

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "examples" / "people-study.toml"
IMAGES = ROOT / "docs" / "images"
CHROMIUM = "/usr/bin/chromium"


def main() -> int:
    from playwright.sync_api import sync_playwright

    folder = Path(tempfile.mkdtemp())
    db = folder / "study.db"
    study = StudyDatabase(db, load_protocol(PROTOCOL))
    rng = np.random.default_rng(0)
    consenting = study.enroll("p-consent")
    taught = study.enroll("p-taught")
    study.record_consent(taught.participant, True)
    answer_due(study, taught.participant, rng)
    gestures = rng.permutation(study.protocol.gestures)
    for position in (PRACTICE, 0):
        reference = study.start_condition(taught.participant, position)
        teach_condition(study, taught.participant, reference, gestures, rng, SimulatedParticipant())
        study.finish_condition(taught.participant, position)
    study.close()
    with LabServerProcess(PROTOCOL, db) as server, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1100, "height": 760})
        for enrollment, name in ((consenting, "consent"), (taught, "questionnaire")):
            page.goto(f"{server.url}/p/{enrollment.participant}/?token={enrollment.token}")
            page.wait_for_selector(f"body[data-step={name}]")
            if name == "questionnaire":
                slider = page.query_selector("#questionnaire-form input[type=range]")
                assert slider is not None
                slider.focus()
                for _ in range(3):
                    page.keyboard.press("ArrowLeft")
            out = IMAGES / f"lab-participant-{name}.png"
            page.screenshot(path=str(out), full_page=False)
            print(f"wrote {out.relative_to(ROOT)}")
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
