"""The headless-Chromium driver reads what a page logs, and a viewer page of the hand-built results
folder marks a blown-up rollout and follows its URL (one browser for the module, a few seconds)."""

from __future__ import annotations

import pytest

from assemblybench.report.browser import Browser, BrowserError, find_chromium
from assemblybench.report.viewer import write_viewers
from test_viewer import results, sources  # noqa: F401  (the module fixture with a blown-up rollout)


@pytest.fixture(scope="module")
def browser():
    with Browser(width=1000, height=700, timeout_s=30) as b:
        yield b


def test_console_errors_and_uncaught_exceptions_are_read(browser, tmp_path):
    page = tmp_path / "bad.html"
    page.write_text("<script>console.warn('careful'); console.error('broken', 42);"
                    "setTimeout(() => { window.done = true; throw new Error('boom'); }, 0);</script>")
    before = len(browser.console)
    browser.open(page.as_uri(), ready="window.done === true")
    seen = [(e.level, e.source, e.text) for e in browser.console[before:]]
    assert ("warning", "console", "careful") in seen and ("error", "console", "broken 42") in seen
    assert any(level == "error" and source == "exception" and "boom" in text for level, source, text in seen)
    with pytest.raises(BrowserError, match="did not get ready"):
        _short_wait(browser)


def _short_wait(browser: Browser) -> None:
    timeout, browser.timeout_s = browser.timeout_s, 0.5
    try:
        browser.wait_for("window.never === true")
    finally:
        browser.timeout_s = timeout


def test_a_missing_chromium_is_named_with_its_fix(monkeypatch):
    monkeypatch.setenv("CHROMIUM", "/nonexistent/chromium")
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(BrowserError, match="apt-get install chromium"):
        find_chromium()


def test_viewer_page_marks_the_blown_up_rollout_and_follows_its_url(results, browser, tmp_path):  # noqa: F811
    out = tmp_path / "viewer"
    write_viewers(sources(results), ["asm_a"], out, progress=False)
    before = len(browser.errors())
    browser.open((out / "asm_a.html").as_uri() + "#step=3&tracks=gt,sim", ready="window.viewer && viewer.ready")
    assert browser.evaluate("viewer.frame") == 2 * browser.evaluate("viewer.T")  # the first frame of step 3
    assert browser.evaluate("viewer.shown()") == ["gt", "sim"]
    cells = browser.evaluate("[...document.querySelectorAll('#parts tbody tr')].map(r => [r.cells[5].textContent,"
                             " r.cells[5].title, r.className])")
    assert cells[2][0].startswith("\u2715 failed") and "8.76 sim units" in cells[2][1]
    assert [c[2] for c in cells] == ["", "", "current"]  # the current step's row is highlighted
    assert browser.evaluate("document.getElementById('step-text').textContent") == "Attach block 2."
    # the slider moves the timeline: the step's text follows
    browser.evaluate("(() => { const s = document.getElementById('frame'); s.value = '0';"
                     " s.dispatchEvent(new Event('input')); })()")
    assert browser.evaluate("document.getElementById('step-text').textContent") == "Attach block 0."
    assert browser.evaluate("location.hash") == "#frame=0&tracks=gt,sim"  # a link to what is shown
    assert len(browser.errors()) == before, [e.text for e in browser.errors()]
