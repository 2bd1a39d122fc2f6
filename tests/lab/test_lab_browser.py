"""A real browser: one participant through the join button, consent, a form, a practice round,
a palette and a drawn condition with their instructions, anchored questionnaires, the
debrief and the completion code.

The server is ``svfb lab serve`` itself in a subprocess; the participant's page holds the
teaching console in a frame, and the test clicks (and types) through both as a person would.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from lab_protocols import PEOPLE_STUDY, SMALL_STUDY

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


def draw_a_stroke(page, frame) -> None:
    """One stroke on the console's pad with the mouse: a line from left to right."""
    pad = frame.locator("#stroke-pad")
    pad.scroll_into_view_if_needed()
    box = pad.bounding_box()
    assert box is not None
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 0.2 * box["width"], y)
    page.mouse.down()
    for step in range(1, 21):
        page.mouse.move(box["x"] + (0.2 + 0.03 * step) * box["width"], y)
    page.mouse.up()


def teach_in_the_frame(page, intended, strokes: int = 0) -> None:
    """Present the objects the page names, let the robot act, nod or shake; end the session.

    The first ``strokes`` guidance phases get a stroke drawn on the pad (a drawn condition).
    """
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
        elif seen["phase"] == "guidance" and strokes > 0:
            strokes -= 1
            before = frame.get_attribute("#stroke-reading", "data-seq")
            draw_a_stroke(page, frame)
            frame.wait_for_function(
                "old => document.getElementById('stroke-reading').dataset.seq !== old"
                " || document.getElementById('message').textContent !== ''",
                arg=before,
                timeout=TIMEOUT_MS,
            )
            assert frame.get_attribute("#stroke-reading", "data-seq") != before, frame.inner_text(
                "#message"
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
            radio.check()  # the lowest answer
        slider = field.query_selector("input[type=range]")
        if slider is not None:
            slider.focus()
            page.keyboard.press("ArrowLeft")  # a slider answers only once moved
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
            page.click("#join")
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


def answer_scales(page) -> dict:
    """Answer the questionnaire on the page: sliders moved by keyboard, radios clicked.

    First it tries to go on with a slider untouched: the page says so and nothing is sent.
    """
    page.wait_for_selector("body[data-step=questionnaire]", timeout=TIMEOUT_MS)
    seen = {
        "part": page.inner_text("#questionnaire-part"),
        "title": page.inner_text("#questionnaire-title"),
        "anchors": [a.inner_text() for a in page.query_selector_all("#questionnaire-form .anchor")],
    }
    sliders = page.query_selector_all("#questionnaire-form input[type=range]")
    if sliders:
        page.click("#submit-answers")
        assert "not answered yet" in page.inner_text("#message")
        assert page.inner_text("#questionnaire-title") == seen["title"]  # still here
    for slider in sliders:
        slider.focus()
        page.keyboard.press("ArrowRight")  # from no answer to one, by keyboard
    for field in page.query_selector_all("#questionnaire-form fieldset"):
        radio = field.query_selector("input[type=radio]")
        if radio is not None:
            radio.check()
    return submit(page, seen)


def submit(page, seen: dict) -> dict:
    page.click("#submit-answers")
    page.wait_for_function(
        "old => document.getElementById('questionnaire').hidden"
        " || document.getElementById('questionnaire-title').textContent !== old",
        arg=seen["title"],
        timeout=TIMEOUT_MS,
    )
    return seen


def test_a_participant_through_a_study_with_people_in_a_browser(tmp_path):
    from playwright.sync_api import sync_playwright

    protocol_file = tmp_path / "people-study.toml"
    protocol_file.write_text(PEOPLE_STUDY)
    db = tmp_path / "study.db"
    intended = plan_intended_actions(make_sorting_task(condition="small", take_picture=True))
    errors: list[str] = []
    with LabServerProcess(protocol_file, db) as server:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page(viewport={"width": 1440, "height": 1000})
            page.set_default_timeout(TIMEOUT_MS)
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(f"{server.url}/join?PROLIFIC_PID=w-17")
            assert page.query_selector("body[data-step=join]") is not None  # a GET enrols no one
            page.click("#join")
            page.wait_for_selector("body[data-step=consent]")
            link = page.inner_text("#link")
            assert "/p/" in link and "token=" in link  # the personal link, shown to keep
            page.click("#agree")

            page.wait_for_selector("body[data-step=questionnaire]")
            assert page.inner_text("#questionnaire-part") == "Before you start"
            page.fill("input[name=age]", "34")
            page.check("input[name=check][value=often]")
            submit(page, {"title": page.inner_text("#questionnaire-title")})

            page.wait_for_selector("body[data-step=start]")
            assert "Teach the robot to sort." in page.inner_text("#instructions-text")
            assert "nothing in it counts" in page.inner_text("#condition-instructions")
            page.click("#begin")
            page.wait_for_selector("body[data-step=teaching]")
            assert "Practice round" in page.inner_text("#teaching-title")
            teach_in_the_frame(page, intended)

            seen = []
            for part in (1, 2):
                page.wait_for_selector("body[data-step=start]")
                assert page.inner_text("#instructions-text") == ""  # said once, before practice
                instruction_text = page.inner_text("#condition-instructions")
                strokes = 3 if "Draw a stroke" in instruction_text else 0
                page.click("#begin")
                page.wait_for_selector("body[data-step=teaching]")
                assert page.inner_text("#teaching-title") == f"Part {part} of 2"
                teach_in_the_frame(page, intended, strokes)
                seen.append((instruction_text, answer_scales(page), answer_scales(page)))
            sus = answer_scales(page)
            page.wait_for_selector("body[data-step=questionnaire]")
            page.fill("textarea[name=remarks]", '=HYPERLINK("x")')
            submit(page, {"title": page.inner_text("#questionnaire-title")})
            page.wait_for_selector("body[data-step=done]")
            code = page.inner_text("#code")
            debrief = page.inner_text("#debrief")
            browser.close()
    assert not [e for e in errors if "favicon" in e]
    # Each condition's own instructions as it starts; every questionnaire names its part.
    instruction_texts = sorted(text for text, _, _ in seen)
    assert any("palette" in t for t in instruction_texts)
    assert any("Draw a stroke" in t for t in instruction_texts)
    for number, (_, tlx, ease) in enumerate(seen, start=1):
        assert tlx["part"].startswith(f"About part {number} of 2")
        assert tlx["anchors"][:2] == ["Very low", "Very high"]
        assert "Perfect" in tlx["anchors"] and "Failure" in tlx["anchors"]
        assert ease["anchors"][:2] == ["Strongly disagree", "Strongly agree"]
    assert sus["part"] == "About the whole study"
    assert sus["anchors"][:2] == ["Strongly disagree", "Strongly agree"]
    assert "two ways of showing" in debrief
    study = StudyDatabase(db)
    try:
        (participant,) = study.participants()
        assert participant.state == "completed" and participant.completion_code == code
        assert participant.platform_id == "w-17"
        assert len(study.condition_sessions()) == 2  # the practice round is not counted
        tlx = [a.value for a in study.answers() if a.questionnaire == "nasa-tlx"]
        assert len(tlx) == 12 and set(tlx) == {55}  # untouched 50, one step right: 55
        responses = {(r.form, r.item): r.value for r in study.responses()}
        assert responses[("about-you", "age")] == "34"
        assert ("about-you", "hand") not in responses  # optional, left out: nothing stored
    finally:
        study.close()
