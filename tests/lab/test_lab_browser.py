"""A real browser: one participant through consent, two conditions, the questionnaires and the completion code.

The server is ``svfb lab serve`` itself in a subprocess; the participant's page holds the
teaching console in a frame, and the test clicks through both as a person would.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from lab_protocols import SMALL_STUDY

from svfb.lab.database import StudyDatabase
from svfb.lab.remote import LabServerProcess
from svfb.tasks.sorting import make_sorting_task
from svfb.teacher import plan_intended_actions

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
TIMEOUT_MS = 15_000
MAX_CLICKS = 2_000  # a bound on each condition's loop

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not (CHROMIUM.exists() and shutil.which(str(CHROMIUM))),
        reason=f"{CHROMIUM} is not installed (apt-get install chromium)",
    ),
]

READ_CONSOLE = """() => ({
  phase: document.getElementById("phase").dataset.phase,
  state: +document.getElementById("perceived").dataset.state,
  action: +document.getElementById("chosen").dataset.action,
})"""


def teach_in_the_frame(page, intended) -> None:
    """Present the objects the page names, let the robot act, nod or shake; end the session."""
    page.wait_for_selector("body[data-step=teaching]", timeout=TIMEOUT_MS)
    frame = page.wait_for_selector("#console", timeout=TIMEOUT_MS).content_frame()
    assert frame is not None
    frame.wait_for_selector("body[data-role=teacher][data-busy=false]", timeout=TIMEOUT_MS)
    if frame.is_visible("#guide"):
        frame.click("#close-guide")
    for _ in range(MAX_CLICKS):
        frame.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_MS)
        seen = frame.evaluate(READ_CONSOLE)
        if seen["phase"] == "object":
            following = page.get_attribute("#next-object", "data-next")
            if following == "":
                frame.click("#end-session")
                frame.click("#confirm-end")
                return
            frame.click(f"#objects button[data-object='{following}']")
            # The study page learns of the placement from the server within a second.
            page.wait_for_function(
                "old => document.getElementById('next-object').dataset.next !== old",
                arg=following,
                timeout=TIMEOUT_MS,
            )
        elif seen["phase"] == "guidance":
            frame.click("#act-now")
        elif seen["phase"] == "feedback":
            right = seen["action"] == int(intended[seen["state"]])
            frame.click("#nod" if right else "#shake")
        else:
            raise AssertionError(f"unexpected console phase {seen['phase']!r}")
        message = frame.inner_text("#message")
        assert message in ("", "Reconnected.") or "saved" in message, message
    raise AssertionError("the condition did not end within its bound")


def answer_questionnaire(page) -> str:
    page.wait_for_selector("body[data-step=questionnaire]", timeout=TIMEOUT_MS)
    title = page.inner_text("#questionnaire-title")
    for field in page.query_selector_all("#questionnaire-form fieldset"):
        radio = field.query_selector("input[type=radio]")
        if radio is not None:
            radio.check()  # the lowest answer; a range keeps its middle value
    page.click("#submit-answers")
    page.wait_for_function(
        "old => document.getElementById('questionnaire').hidden || document.getElementById('questionnaire-title').textContent !== old",
        arg=title,
        timeout=TIMEOUT_MS,
    )
    return title


def test_one_participant_through_the_whole_study_in_a_browser(tmp_path):
    from playwright.sync_api import sync_playwright

    protocol_file = tmp_path / "small-study.toml"
    protocol_file.write_text(SMALL_STUDY)
    db = tmp_path / "study.db"
    intended = plan_intended_actions(make_sorting_task(condition="small", take_picture=True))
    with LabServerProcess(protocol_file, db) as server:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page(viewport={"width": 1440, "height": 1000})
            page.set_default_timeout(TIMEOUT_MS)
            page.goto(f"{server.url}/join")
            page.wait_for_selector("body[data-step=consent]")
            assert "You agree to take part." in page.inner_text("#consent-text")
            page.click("#agree")
            titles = []
            for part in range(2):
                page.wait_for_selector("body[data-step=start]")
                if part == 0:
                    assert "Teach the robot to sort." in page.inner_text("#instructions-text")
                page.click("#begin")
                teach_in_the_frame(page, intended)
                titles += [answer_questionnaire(page), answer_questionnaire(page)]
            titles.append(answer_questionnaire(page))
            page.wait_for_selector("body[data-step=done]")
            code = page.inner_text("#code")
            browser.close()
    assert titles == ["NASA-TLX (raw)", "ease", "NASA-TLX (raw)", "ease", titles[-1]]
    study = StudyDatabase(db)
    try:
        (participant,) = study.participants()
        assert participant.state == "completed" and participant.completion_code == code
        assert len(study.condition_sessions()) == 2
        assert len(study.answers()) == 2 * (6 + 2) + 10
    finally:
        study.close()
