"""Draw docs/images/lab-participant-*.png: a participant's page of ``svfb lab serve``.

Run from the repository root: ``.venv/bin/python docs/make_lab_screenshots.py``. A study
of examples/people-study.toml, with the paper's robot screen chosen for every condition
(``transparency = "robot-screen"``), is made in a temporary folder; participants join and
consent through the lab's own database, one is taught through the practice round and
their first condition by the simulated participant, another through the practice round
only, and then the real server is started on that database and the participants' pages
are photographed in Debian's Chromium: at the consent, at the NASA-TLX questions after
the first part (a slider moved, the others not yet), and teaching their first part (the
console in its frame, with the robot's action shown and the robot's screen beside it).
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
    protocol = folder / PROTOCOL.name
    protocol.write_text(
        PROTOCOL.read_text().replace("[study]\n", '[study]\ntransparency = "robot-screen"\n', 1)
    )
    study = StudyDatabase(db, load_protocol(protocol))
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
    teaching = study.enroll("p-teaching")
    study.record_consent(teaching.participant, True)
    answer_due(study, teaching.participant, rng)
    reference = study.start_condition(teaching.participant, PRACTICE)
    teach_condition(study, teaching.participant, reference, gestures, rng, SimulatedParticipant())
    study.finish_condition(teaching.participant, PRACTICE)
    study.close()
    with LabServerProcess(protocol, db) as server, sync_playwright() as playwright:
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
        page.set_viewport_size({"width": 1280, "height": 1000})
        page.goto(f"{server.url}/p/{teaching.participant}/?token={teaching.token}")
        photograph_teaching(page)
        browser.close()
    return 0


def photograph_teaching(page) -> None:
    """The first part begun, its object placed and the robot's first action on the table."""
    page.wait_for_selector("body[data-step=start]")
    page.click("#begin")
    page.wait_for_selector("body[data-step=teaching]")
    handle = page.wait_for_selector("#console")
    frame = handle.content_frame() if handle is not None else None
    assert frame is not None
    frame.wait_for_selector("#guide[open]")
    frame.click("#close-guide")
    frame.wait_for_selector("body[data-role=teacher][data-busy=false]")
    following = page.get_attribute("#next-object", "data-next")
    frame.click(f"#objects button[data-object='{following}']")
    frame.wait_for_selector("body[data-phase=guidance][data-busy=false]")
    frame.click("#act-now")
    frame.wait_for_selector("body[data-phase=feedback][data-busy=false]")
    # The study page learns of the placement when it next asks the server: wait for it to
    # announce the second presentation, so the picture shows one moment throughout.
    page.wait_for_function(
        "document.getElementById('next-object').textContent.includes('presentation 2 of')",
        timeout=30_000,
    )
    page.wait_for_timeout(600)  # the hands' move (a CSS transition) has ended
    page.evaluate("document.getElementById('console').style.height = '880px'")
    out = IMAGES / "lab-participant-teaching.png"
    page.screenshot(path=str(out), full_page=True)
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
