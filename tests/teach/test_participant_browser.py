"""A real browser on ``svfb teach --participant``: the participant's page of a stroke session
with the paper's robot screen, as a participant draws, is refused, undoes and loses the
connection; no researcher panel at any point, and axe finds no serious violation.
"""

from __future__ import annotations

import pytest
from conftest import CHROMIUM, Server, have_chromium
from test_browser import CHROMIUM_ARGS, TIMEOUT_MS, audit, settle

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
    ),
]

INSTRUCTIONS = "Sort every object; tell the robot when it is right."

# The researcher's panels and words, anywhere in the document (hidden parts too).
RESEARCHER_PARTS = """() => {
  const ids = ["heatmap", "chart", "chart-panel", "beliefs", "transparency", "counters",
               "pace-form", "summary", "new-session-form", "perceived", "random-object",
               "palette-note", "beliefs-note", "stroke-gestures-panel", "learned"];
  const text = document.documentElement.textContent;
  const words = [/\\bS?VFB\\b/i, /Teaching Model/i, /Table I\\b/, /\\brandom\\b/i, /\\blearner\\b/i,
                 /believes/i, /state number/i, /\\bpace\\b/i, /press a gesture symbol/i];
  return [...ids.filter((id) => document.getElementById(id)),
          ...words.filter((w) => w.test(text)).map(String)];
}"""


def stroke(page, moves: int) -> None:
    """A stroke on the pad with the mouse: ``moves`` steps to the right (0: a click)."""
    box = page.locator("#stroke-pad").bounding_box()
    assert box is not None
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 0.2 * box["width"], y)
    page.mouse.down()
    for step in range(1, moves + 1):
        page.mouse.move(box["x"] + (0.2 + 0.03 * step) * box["width"], y + 2 * step)
    page.mouse.up()


def test_a_participants_stroke_page_with_the_robot_screen(tmp_path):
    from playwright.sync_api import sync_playwright

    flags = ("--db", str(tmp_path / "t.db"), "--condition", "small", "--pace", "teacher")
    flags += ("--signals", "strokes", "--grounding", "clustering", "--resume", "no")
    flags += ("--participant", "--transparency", "robot-screen", "--instructions", INSTRUCTIONS)
    server = Server(*flags)
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.set_default_timeout(TIMEOUT_MS)
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]")

            # The guide opens with the instructions and the stroke pad's words.
            page.wait_for_selector("#guide[open]")
            assert page.inner_text("#guide-instructions") == INSTRUCTIONS
            assert "draw one stroke on the pad" in page.inner_text("#guide-guidance")
            assert page.evaluate(RESEARCHER_PARTS) == []
            assert audit(page) == []
            page.click("#close-guide")
            assert page.is_visible("#robot-screen") and page.is_visible("#stroke-pad")
            assert audit(page) == []

            # Out of turn the pad takes nothing and says why.
            stroke(page, 10)
            assert "only when it is about to act" in page.inner_text("#message")
            assert page.get_attribute("#pad-ink", "points") == ""

            page.click("#objects button[data-object='0']")
            settle(page)
            assert page.inner_text("#table-moment") == "Now."
            assert "not yet photographed" in (page.text_content("#object-label") or "")
            # The object's label is drawn above the hands, so a held object keeps it.
            assert page.evaluate("document.querySelector('#table > g:last-of-type').id") == (
                "label-layer"
            )

            # A refused stroke (a click: one point) leaves the pad, and the page says why.
            stroke(page, 0)
            page.wait_for_function(
                "() => document.getElementById('stroke-reading').textContent.startsWith('That stroke was not taken')",
                timeout=TIMEOUT_MS,
            )
            assert "at least" in page.inner_text("#stroke-reading")
            assert page.get_attribute("#pad-ink", "points") == ""
            assert page.evaluate("document.body.dataset.phase") == "guidance"

            stroke(page, 20)
            page.wait_for_selector("body[data-phase=feedback][data-busy=false]")
            assert "Read as" in page.inner_text("#stroke-reading")  # the robot's screen says so
            assert page.inner_text("#table-moment") == "Now: after the robot's action."
            assert page.inner_text("#perceived-moment").startswith("When it chose its action")
            assert page.inner_text("#chosen") != "–"
            assert page.evaluate(RESEARCHER_PARTS) == []

            page.click("#nod")
            settle(page)
            page.click("#undo")
            page.wait_for_function(
                "() => document.getElementById('message').textContent.startsWith('Undone')",
                timeout=TIMEOUT_MS,
            )
            assert "feedback was taken back" in page.inner_text("#message")
            page.wait_for_selector("body[data-phase=feedback][data-busy=false]")
            assert page.evaluate(RESEARCHER_PARTS) == []

            # The connection drops: every control is off and the page says so.
            server.stop()
            page.wait_for_selector("body[data-role=disconnected]", timeout=TIMEOUT_MS)
            assert page.is_visible("#disconnected")
            for control in ("#nod", "#shake", "#no-feedback", "#undo", "#act-now"):
                assert page.is_disabled(control), control
            assert "off" in (page.get_attribute("#stroke-pad", "class") or "")
            browser.close()
    finally:
        if server.process.poll() is None:
            server.stop()
