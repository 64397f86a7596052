"""``report/viewer/index.json``: the list of viewer pages, written by the viewer stage and read by
the report page to link them. Light (no trimesh): the report page imports it."""

from __future__ import annotations

import json
import os
from pathlib import Path

INDEX_NAME = "index.json"


def write_index(path: str | Path, pages: list[dict], **about) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps({**about, "pages": pages}, indent=1, sort_keys=True) + "\n")
    tmp.replace(path)


def read_index(viewer_dir: str | Path) -> dict:
    """The index of a viewer folder; FileNotFoundError naming the fix when it is absent."""
    path = Path(viewer_dir) / INDEX_NAME
    if not path.exists():
        raise FileNotFoundError(f"{path}: no viewer index; build the viewer pages first "
                                "(`assemblybench viewer`, or snakemake's report_viewer rule)")
    about = json.loads(path.read_text())
    if not isinstance(about.get("pages"), list):
        raise ValueError(f"{path}: not a viewer index (no 'pages' list); rebuild the viewer pages")
    return about


def viewer_links(viewer_dir: str | Path, page_dir: str | Path) -> list[dict]:
    """One row per viewer page, its href relative to `page_dir` (the report page's folder)."""
    about = read_index(viewer_dir)
    rows = []
    for entry in about["pages"]:
        href = os.path.relpath(Path(viewer_dir) / entry["page"], page_dir)
        rows.append({**entry, "href": Path(href).as_posix(), "variant": about.get("variant"),
                     "setting": about.get("setting")})
    return rows
