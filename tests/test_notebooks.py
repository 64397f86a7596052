"""The notebooks run top to bottom on a tiny hand-built results folder."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from test_report_fixtures import write_results

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def _execute(name: str) -> nbformat.NotebookNode:
    book = nbformat.read(NOTEBOOKS / name, as_version=4)
    NotebookClient(book, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    return book


def _text(book) -> str:
    out = []
    for cell in book.cells:
        for o in cell.get("outputs", []):
            out.append(o.get("text", ""))
            out += [str(v) for k, v in o.get("data", {}).items() if k == "text/plain"]
    return "\n".join(out)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return write_results(tmp_path_factory.mktemp("notebooks") / "results")


@pytest.mark.slow
def test_pa_vs_steps_notebook(results, tmp_path, monkeypatch):
    monkeypatch.setenv("ASSEMBLYBENCH_RESULTS", str(results))
    monkeypatch.setenv("ASSEMBLYBENCH_NOTEBOOK_OUT", str(tmp_path))
    book = _execute("pa_vs_steps.ipynb")
    text = _text(book)
    assert "('assemblydyno', 'gt_order')" in text and "('manualpa', 'standard')" in text
    assert "0.71" in text  # AssemblyDyno's standard-setting PA of the fixture
    assert (tmp_path / "steps_pa_sr.png").exists() and (tmp_path / "steps_pa_sr.pdf").exists()
    images = [o for c in book.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) == 1  # the redrawn figure


@pytest.mark.slow
def test_browse_assembly_notebook(results, monkeypatch):
    monkeypatch.setenv("ASSEMBLYBENCH_RESULTS", str(results))
    monkeypatch.setenv("ASSEMBLYBENCH_ASSEMBLY", "asm_b")
    book = _execute("browse_assembly.ipynb")
    text = _text(book)
    assert "asm_b 3 parts; 2 test assemblies with predictions of assemblydyno gt_order" in text
    assert "Attach block 2." in text  # the manual's step text
    images = [o for c in book.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) == 2  # diagrams, trajectories
