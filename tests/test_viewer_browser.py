"""The viewer pages of the tiny workflow run, opened in headless Chromium (software WebGL): the
console stays free of errors, the canvas is drawn, and it changes between the first and the last
frame; the notebook's inline viewer works the same way. Slow: it reads the shared tiny run."""

from __future__ import annotations

import html
import io
import json
import re

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from assemblybench.report.browser import Browser
from assemblybench.report.viewer_index import read_index

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tiny_run):
    return tiny_run / "results" / "test"


@pytest.fixture(scope="module")
def browser():
    with Browser(width=1280, height=800) as b:
        yield b


def load(browser: Browser, url: str, frame: int) -> None:
    """A fresh load of `url` (about:blank first), ready once the viewer shows `frame`."""
    browser.open("about:blank")
    browser.open(url, ready=f"window.viewer && viewer.ready && viewer.frame === {frame}")


def canvas_png(browser: Browser) -> np.ndarray:
    rect = browser.evaluate("(() => { const r = document.getElementById('canvas').getBoundingClientRect();"
                            " return {x: r.x, y: r.y, width: r.width, height: r.height}; })()")
    assert rect["width"] > 300 and rect["height"] > 300, rect
    return np.asarray(Image.open(io.BytesIO(browser.screenshot(clip=rect))).convert("RGB"), dtype=np.int16)


def drawn_share(image: np.ndarray) -> float:
    """Share of pixels that are not the white background."""
    return float((np.abs(image - 255).max(axis=2) > 16).mean())


def chosen_page(run) -> dict:
    """The page with the most tracks (a simulated one when there is one), then the most parts."""
    index = read_index(run / "report" / "viewer")
    return max(index["pages"], key=lambda p: (len(p["tracks"]), p["n_parts"], p["assembly_id"]))


def test_every_test_assembly_has_a_small_page_linked_from_the_report(run):
    viewer = run / "report" / "viewer"
    index = read_index(viewer)
    assemblies = pd.read_parquet(run / "dataset" / "assemblies.parquet")
    test_ids = sorted(assemblies[assemblies.split == "test"].assembly_id)
    assert sorted(p["assembly_id"] for p in index["pages"]) == test_ids
    report = (run / "report" / "index.html").read_text()
    for page in index["pages"]:
        assert (viewer / page["page"]).stat().st_size == page["bytes"] < 500_000
        assert f'href="viewer/{page["page"]}"' in report
    assert (viewer / "three.viewer.min.js").exists() and (viewer / "LICENSE-three.txt").exists()
    assert any("sim" in p["tracks"] for p in index["pages"])  # the tiny run simulates its test split


def test_viewer_draws_and_animates_in_headless_chromium(run, browser):
    page = chosen_page(run)
    url = (run / "report" / "viewer" / page["page"]).as_uri()
    n = page["n_parts"]
    frames = None

    load(browser, url + "#frame=0", 0)
    frames = browser.evaluate("viewer.frames")
    assert frames == n * browser.evaluate("viewer.T")
    # frame 0: only the base part stands, in every track
    assert browser.evaluate("viewer.visibleParts()") == {t: 1 for t in page["tracks"]}
    first = canvas_png(browser)
    assert browser.evaluate("document.getElementById('diagram').complete && document.getElementById('diagram').naturalWidth") > 0

    load(browser, url + "#frame=last", frames - 1)
    assert browser.evaluate("viewer.visibleParts()") == {t: n for t in page["tracks"]}
    last = canvas_png(browser)
    steps = pd.read_parquet(run / "manuals" / "steps.parquet")
    text = steps[(steps.assembly_id == page["assembly_id"]) & (steps.step == n - 1)].text.iloc[0]
    assert browser.evaluate("document.getElementById('step-text').textContent") == text
    assert browser.evaluate("document.getElementById('frame-label').textContent").startswith(f"step {n} / {n}")

    # one track alone, from the URL
    load(browser, url + "#frame=last&tracks=gt", frames - 1)
    assert browser.evaluate("viewer.shown()") == ["gt"]
    assert browser.evaluate("viewer.visibleParts()") == {t: (n if t == "gt" else 0) for t in page["tracks"]}

    errors = browser.errors()
    assert not errors, [f"{e.source}: {e.text}" for e in errors]
    assert drawn_share(first) > 0.005 and drawn_share(last) > 0.005, (drawn_share(first), drawn_share(last))
    changed = float((np.abs(first - last).max(axis=2) > 24).mean())
    assert changed > 0.002, f"frame 0 and the last frame differ in only {changed:.4%} of the canvas"
    assert drawn_share(last) > drawn_share(first)  # every part is placed at the end


def test_notebook_shows_the_viewer_inline(run, browser, tmp_path, monkeypatch):
    from test_notebooks import _execute

    page = chosen_page(run)
    monkeypatch.setenv("ASSEMBLYBENCH_RESULTS", str(run))
    monkeypatch.setenv("ASSEMBLYBENCH_ASSEMBLY", page["assembly_id"])
    book = _execute("browse_assembly.ipynb")
    frames = [o["data"]["text/html"] for c in book.cells for o in c.get("outputs", []) if "text/html" in o.get("data", {})]
    inline = [f for f in frames if "<iframe srcdoc=" in f]
    assert len(inline) == 1
    srcdoc = html.unescape(re.search(r'srcdoc="(.*?)"', inline[0], re.S).group(1))
    assert "<script src=" not in srcdoc  # three.js inside the page
    data = json.loads(re.search(r'id="viewer-data">(.*?)</script>', srcdoc, re.S).group(1).replace("<\\/", "</"))
    assert data["assembly"]["id"] == page["assembly_id"] and [t["key"] for t in data["tracks"]] == page["tracks"]
    standalone = tmp_path / "inline.html"
    standalone.write_text(srcdoc)
    errors_before = len(browser.errors())
    load(browser, standalone.as_uri() + "#frame=last", page["n_parts"] * data["T"] - 1)
    assert drawn_share(canvas_png(browser)) > 0.005
    assert len(browser.errors()) == errors_before, [e.text for e in browser.errors()]
