"""The console's page in Chromium: ES modules only, the session's mode page module, no errors.

Every console message, page error and failed response is collected from the first load
(favicon included) through a step taught with the keyboard.
"""

from __future__ import annotations

import re
import urllib.request
from pathlib import Path

import pytest
from conftest import CHROMIUM, Server, have_chromium
from test_browser import CHROMIUM_ARGS, TIMEOUT_MS, settle

import svfb.lab
import svfb.teach

needs_chromium = pytest.mark.skipif(
    not have_chromium(), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
)

PAGE_MODULES = {"palette": "palette.js", "strokes": "stroke_pad.js", "camera": "camera/page.js"}

ESCAPES = """async () => {
  const { html } = await import("/static/dom.js");
  const inner = html`<b>${"kept"}</b>`;
  return html`<i title="${'"><img src=x>'}">${"<script>&'"}${inner}${[1, "<", inner]}${null}</i>`.text;
}"""


@pytest.mark.parametrize("mode", list(PAGE_MODULES))
@pytest.mark.browser
@needs_chromium
def test_the_page_loads_as_modules_with_no_console_error(tmp_path, mode):
    from playwright.sync_api import sync_playwright

    flags = ("--db", str(tmp_path / "t.db"), "--signals", mode, "--pace", "teacher")
    server = Server(*flags, "--condition", "small", "--resume", "no", "--seed", "2")
    problems: list[str] = []
    loaded: list[str] = []
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True
            )
            page = browser.new_page()
            page.on(
                "console",
                lambda m: (
                    problems.append(f"console {m.type}: {m.text}")
                    if m.type in ("error", "warning")
                    else None
                ),
            )
            page.on("pageerror", lambda error: problems.append(f"page error: {error}"))
            page.on("requestfailed", lambda r: problems.append(f"failed: {r.url}"))
            page.on(
                "response",
                lambda r: problems.append(f"{r.status}: {r.url}") if r.status >= 400 else None,
            )
            page.on("response", lambda r: loaded.append(r.url))
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_selector("body[data-role=teacher][data-busy=false]", timeout=TIMEOUT_MS)
            assert page.evaluate("document.body.dataset.signals") == mode

            # Modules only, and no page state on window.
            assert (
                page.evaluate("document.querySelectorAll('script:not([type=module])').length") == 0
            )
            assert page.evaluate("typeof window.strokePad + typeof window.svfbConsole") == (
                "undefinedundefined"
            )
            pages = {
                name for name in PAGE_MODULES.values() if any(u.endswith(name) for u in loaded)
            }
            # console.js takes the gesture keys from the palette's module in every mode.
            expected = {PAGE_MODULES[mode], "palette.js"}
            assert pages == expected
            if mode == "strokes":
                assert page.is_visible("#stroke-pad")
            else:
                assert page.locator("#stroke-pad").count() == 0
            if mode == "camera":  # off until clicked: no tracker loaded, no video
                assert page.is_visible("#camera-start") and page.is_hidden("#camera-indicator")
                assert not any("/vendor/" in u for u in loaded)
                assert page.locator("#palette button").count() == 0

            # One step with the keyboard: every panel is drawn again, still without errors.
            page.keyboard.press("Escape")  # the first-run guide
            page.click("#objects button[data-object='0']")
            settle(page)
            page.keyboard.press(" " if mode == "camera" else "1")  # act unguided: no palette
            settle(page)
            assert page.evaluate("document.getElementById('phase').dataset.phase") == "feedback"
            page.keyboard.press("y")
            settle(page)
            assert page.inner_text("#c-steps") == "1"

            # The one escaping helper: values escaped in text and attributes, markup kept.
            assert page.evaluate(ESCAPES) == (
                '<i title="&quot;&gt;&lt;img src=x&gt;">&lt;script&gt;&amp;&#39;'
                "<b>kept</b>1&lt;<b>kept</b></i>"
            )
            browser.close()
    finally:
        server.stop()
    assert problems == []
    origin = f"http://127.0.0.1:{server.port}/"
    assert loaded and all(u.startswith(origin) for u in loaded), loaded


def test_the_favicon_is_served(tmp_path):
    server = Server("--db", str(tmp_path / "t.db"), "--resume", "no")
    try:
        for path in ("/static/favicon.svg", "/favicon.ico"):
            url = f"http://127.0.0.1:{server.port}{path}"
            with urllib.request.urlopen(url, timeout=10) as response:
                assert response.status == 200
                assert response.headers["Content-Type"].startswith("image/svg+xml")
                assert response.read().startswith(b"<svg")
    finally:
        server.stop()


def test_every_page_module_is_type_checked_and_only_the_dom_module_writes_markup():
    static = Path(svfb.teach.__file__).parent / "static"
    lab = Path(svfb.lab.__file__).parent / "static"
    modules = sorted([*static.glob("*.js"), *lab.glob("*.js")])
    assert {m.name for m in modules} >= {"console.js", "dom.js", "palette.js", "participant.js"}
    pages = ("index.html", "participant.html")
    for page in (*(static / p for p in pages), lab / "participant.html", lab / "admin.html"):
        assert re.search(r"<script(?! type=\"module\")", page.read_text()) is None, page.name
    for module in modules:
        text = module.read_text()
        assert text.startswith("// @ts-check\n"), module.name
        writes_markup = re.search(r"innerHTML|outerHTML|insertAdjacentHTML|document\.write", text)
        assert (writes_markup is not None) == (module.name == "dom.js"), module.name
    for page in pages:  # the researcher's console and the participant's: one module
        assert '<script type="module" src="/static/console.js">' in (static / page).read_text()
