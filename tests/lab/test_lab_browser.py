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

# What the participant's console shows, read as a person reads it: the phase, the table
# (as its data attributes mirror it) and the robot's action. No state number is on the page.
READ_CONSOLE = """() => {
  const table = document.getElementById("table").dataset;
  return {
    phase: document.body.dataset.phase,
    world: table.object ? [table.leftHand, table.rightHand, table.location, +table.object,
                           table.photographed === "true"] : null,
    action: +document.getElementById("robot-action").dataset.action,
  };
}"""

# Any of the researcher's panels or words, anywhere in a document (hidden parts too).
RESEARCHER_PARTS = """() => {
  const ids = ["heatmap", "chart", "chart-panel", "beliefs", "transparency", "counters",
               "pace-form", "summary", "summary-table", "new-session-form", "perceived",
               "random-object", "palette-note", "beliefs-note", "stroke-gestures-panel", "learned"];
  const text = document.documentElement.textContent;
  const words = [/\\bS?VFB\\b/i, /\\bFB\\b/, /Teaching Model/i, /Table I\\b/, /\\brandom\\b/i,
                 /\\blearner\\b/i, /believes/i, /state number/i, /Cumulative/,
                 /\\bpace\\b(?! of the task)/i];  // NASA-TLX's own item asks of the task's pace
  return [...ids.filter((id) => document.getElementById(id)),
          ...words.filter((w) => w.test(text)).map(String)];
}"""


def no_researcher_panel(page, frame=None) -> None:
    """Neither the study page nor its console (where one is open) holds a researcher's panel or word."""
    for document in (page, frame) if frame is not None else (page,):
        assert document.evaluate(RESEARCHER_PARTS) == [], document.url


def at_step(page, step: str) -> None:
    """Wait for the study page's ``step``; then the page holds none of the researcher's panels."""
    page.wait_for_selector(f"body[data-step={step}]")
    no_researcher_panel(page)


def state_of_world(task, world) -> int:
    """The perceived state of the table the page shows (left, right, location, object, photo)."""
    for w in range(task.n_worlds):
        d = task.decode_world(w)
        if (d.left_hand, d.right_hand, d.location, d.object_index, d.photographed) == tuple(world):
            return int(task.observation[w])
    raise AssertionError(f"no world of the task looks like {world}")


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


def teach_in_the_frame(
    page, intended, strokes: int = 0, guide: list | None = None, undo: bool = False
) -> None:
    """Present the objects the page names, let the robot act, nod or shake; end the session.

    The first ``strokes`` guidance phases get a stroke drawn on the pad (a drawn condition).
    The console's guide, open as the condition starts, is read into ``guide`` (if given);
    with ``undo`` the first feedback is taken back once (the page says so) and given again.
    At every step neither page holds any of the researcher's panels.
    """
    task = make_sorting_task(condition="small", take_picture=True)
    page.wait_for_selector("body[data-step=teaching]", timeout=TIMEOUT_MS)
    frame = page.wait_for_selector("#console", timeout=TIMEOUT_MS).content_frame()
    assert frame is not None
    frame.wait_for_selector("body[data-role=teacher][data-busy=false]", timeout=TIMEOUT_MS)
    frame.wait_for_selector("#guide[open]", timeout=TIMEOUT_MS)  # opens as each condition starts
    if guide is not None:
        guide.append(
            {
                "instructions": frame.inner_text("#guide-instructions"),
                "guidance": frame.inner_text("#guide-guidance")
                if frame.is_visible("#guide-guidance")
                else None,
                "sorting": frame.is_visible("#guide-sorting"),
                "robot_screen": frame.evaluate("!document.getElementById('robot-screen').hidden"),
            }
        )
    no_researcher_panel(page, frame)
    frame.click("#close-guide")
    acted_in = None  # the state the robot acted in, from the table before its action
    for _ in range(MAX_CLICKS):
        frame.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_MS)
        no_researcher_panel(page, frame)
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
            continue
        if seen["phase"] == "guidance":
            acted_in = state_of_world(task, seen["world"])
        if seen["phase"] == "guidance" and strokes > 0:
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
            assert acted_in is not None
            right = seen["action"] == int(intended[acted_in])
            frame.click("#nod" if right else "#shake")
            if undo:
                undo = False
                frame.wait_for_selector("body[data-busy=false]", timeout=TIMEOUT_MS)
                frame.click("#undo")
                frame.wait_for_function(
                    "() => document.getElementById('message').textContent.startsWith('Undone')",
                    timeout=TIMEOUT_MS,
                )
                assert "feedback was taken back" in frame.inner_text("#message")
                frame.wait_for_selector("body[data-phase=feedback]", timeout=TIMEOUT_MS)
                continue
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
    at_step(page, "questionnaire")
    seen = {
        "part": page.inner_text("#questionnaire-part"),
        "title": page.inner_text("#questionnaire-title"),
        "anchors": [a.inner_text() for a in page.query_selector_all("#questionnaire-form .anchor")],
        "note": page.inner_text("#questionnaire-note"),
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
    # The palette condition shows the paper's robot screen; the others show nothing of it.
    protocol_file.write_text(
        PEOPLE_STUDY.replace('id = "palette"\n', 'id = "palette"\ntransparency = "robot-screen"\n')
    )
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
            # A console error does not name the URL that failed: each answer is kept too.
            failed: list[str] = []
            page.on(
                "response",
                lambda r: failed.append(f"{r.status} {r.url}") if r.status >= 400 else None,
            )
            page.goto(f"{server.url}/favicon.ico")  # what a browser asks for before the page
            page.goto(f"{server.url}/join?PROLIFIC_PID=w-17")
            assert page.query_selector("body[data-step=join]") is not None  # a GET enrols no one
            no_researcher_panel(page)
            page.click("#join")
            at_step(page, "consent")
            assert page.inner_text("#where") == ""  # no part has begun
            link = page.inner_text("#link")
            assert "/p/" in link and "token=" in link  # the personal link, shown to keep
            page.click("#agree")

            at_step(page, "questionnaire")
            assert page.inner_text("#questionnaire-part") == "Before you start"
            assert "every item marked required" in page.inner_text("#questionnaire-note")
            page.fill("input[name=age]", "34")
            page.check("input[name=check][value=often]")
            submit(page, {"title": page.inner_text("#questionnaire-title")})

            at_step(page, "start")
            assert "Teach the robot to sort." in page.inner_text("#instructions-text")
            assert "nothing in it counts" in page.inner_text("#condition-instructions")
            page.click("#begin")
            page.wait_for_selector("body[data-step=teaching]")
            assert "Practice round" in page.inner_text("#teaching-title")
            assert page.inner_text("#where") == "practice round"  # not "part 1 of 2"
            guides: list = []
            teach_in_the_frame(page, intended, guide=guides)

            seen = []
            for part in (1, 2):
                at_step(page, "start")
                assert page.inner_text("#instructions-text") == ""  # said once, before practice
                instruction_text = page.inner_text("#condition-instructions")
                strokes = 3 if "Draw a stroke" in instruction_text else 0
                page.click("#begin")
                page.wait_for_selector("body[data-step=teaching]")
                assert page.inner_text("#teaching-title") == f"Part {part} of 2"
                assert page.inner_text("#where") == f"part {part} of 2"
                teach_in_the_frame(page, intended, strokes, guide=guides, undo=not strokes)
                seen.append((instruction_text, answer_scales(page), answer_scales(page)))
            sus = answer_scales(page)
            at_step(page, "questionnaire")
            page.fill("textarea[name=remarks]", '=HYPERLINK("x")')
            submit(page, {"title": page.inner_text("#questionnaire-title")})
            at_step(page, "done")
            code = page.inner_text("#code")
            debrief = page.inner_text("#debrief")
            browser.close()
    assert failed == [] and not [e for e in errors if "Failed to load" in e]  # no favicon 404
    # Each condition's own instructions as it starts; every questionnaire names its part.
    instruction_texts = sorted(text for text, _, _ in seen)
    assert any("palette" in t for t in instruction_texts)
    assert any("Draw a stroke" in t for t in instruction_texts)
    for number, (_, tlx, ease) in enumerate(seen, start=1):
        assert tlx["part"].startswith(f"About part {number} of 2")
        assert tlx["anchors"][:2] == ["Very low", "Very high"]
        assert "Perfect" in tlx["anchors"] and "Failure" in tlx["anchors"]
        assert ease["anchors"][:2] == ["Strongly disagree", "Strongly agree"]
    # A scale marks no item required: each of its items is.
    assert {sus["note"], *(s["note"] for _, tlx, ease in seen for s in (tlx, ease))} == {
        "Please answer every item; nothing is filled in for you."
    }
    assert sus["part"] == "About the whole study"
    assert sus["anchors"][:2] == ["Strongly disagree", "Strongly agree"]
    assert "two ways of showing" in debrief
    # The console's guide opened as each part started, with that part's own instructions,
    # the sorting rules (a sorting task), and how this part's signals guide the robot.
    practice, *parts = guides
    assert practice["instructions"].startswith("A practice round")
    assert practice["guidance"] is None  # the practice learner takes no guidance
    for guide, (text, _, _) in zip(parts, seen, strict=True):
        assert guide["instructions"] == text and guide["sorting"]
        drawn = "Draw a stroke" in text
        assert ("draw one stroke" in guide["guidance"]) == drawn
        assert ("gesture symbol" in guide["guidance"]) == (not drawn)
        assert guide["robot_screen"] == (not drawn)  # as the protocol chose, per condition
    assert not practice["robot_screen"]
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


def test_a_participant_who_declines_is_not_offered_a_link_to_come_back(tmp_path):
    from playwright.sync_api import sync_playwright

    protocol_file = tmp_path / "small-study.toml"
    protocol_file.write_text(SMALL_STUDY)
    with LabServerProcess(protocol_file, tmp_path / "study.db") as server:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page()
            page.set_default_timeout(TIMEOUT_MS)
            page.goto(f"{server.url}/join")
            page.click("#join")
            at_step(page, "consent")
            assert page.is_visible("#personal-link")  # kept, to come back to the study
            page.click("#decline")
            at_step(page, "declined")
            assert "chose not to take part" in page.inner_text("#declined")
            assert not page.is_visible("#personal-link")  # nothing to come back to
            page.reload()  # the link in the address bar shows the same
            at_step(page, "declined")
            assert not page.is_visible("#personal-link")
            browser.close()
