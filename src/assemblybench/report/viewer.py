"""The 3D viewer pages of a run: ``report/viewer/<assembly_id>.html``, one per assembly of a split.

Each page is one HTML file carrying its data (``viewer_data``: meshes, poses, the manual's
diagrams and texts) and its script (``viewer_assets/viewer.js``); three.js, vendored in
``vendor/`` (see ``vendor/update_three.sh``), is copied once beside the pages with its
licence and loaded as a classic script, which a page opened from ``file://`` may do
(ES modules it may not). Nothing is fetched from the network. ``page_html(...,
inline_three=True)`` puts three.js inside the page instead, for a page shown on its own
(the notebook's inline view).

``index.json`` lists the pages (the report's index links them, ``viewer_index``).
"""

from __future__ import annotations

import json
import logging
import re
import shutil
from html import escape
from pathlib import Path

from tqdm import tqdm

from .viewer_data import ViewerData, ViewerSources
from .viewer_index import INDEX_NAME, write_index

log = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
VENDOR = HERE / "vendor"
ASSETS = HERE / "viewer_assets"
THREE_FILE = "three.viewer.min.js"
THREE_LICENSE = "LICENSE-three.txt"


def three_source() -> str:
    path = VENDOR / THREE_FILE
    if not path.exists():
        raise FileNotFoundError(f"{path}: the vendored three.js is missing; run {VENDOR / 'update_three.sh'}")
    return path.read_text(encoding="utf-8")


def three_version() -> str:
    """The vendored three.js version, from the banner update_three.sh writes."""
    with open(VENDOR / THREE_FILE, encoding="utf-8") as f:
        match = re.match(r"/\* three\.js (\S+)", f.readline())
    return match.group(1) if match else "unknown"


def _script_safe(text: str) -> str:
    # nothing inside a <script> may close it
    return text.replace("</", "<\\/")


def page_html(data: dict, *, inline_three: bool = False, index_href: str = "../index.html") -> str:
    """The page of one assembly's data (``ViewerData.assembly``)."""
    template = (ASSETS / "viewer.html").read_text(encoding="utf-8")
    a = data["assembly"]
    title = f"{a['id']}: {data['variant']} ({data['setting']}) against the ground truth"
    three = (f"<script>{_script_safe(three_source())}</script>" if inline_three
             else f'<script src="{THREE_FILE}"></script>')
    parts = {
        "{{TITLE}}": escape(title),
        "{{STYLE}}": (ASSETS / "viewer.css").read_text(encoding="utf-8"),
        "{{INDEX}}": escape(index_href),
        "{{DATA}}": _script_safe(json.dumps(data, separators=(",", ":"), allow_nan=False)),
        "{{THREE}}": three,
        "{{SCRIPT}}": _script_safe((ASSETS / "viewer.js").read_text(encoding="utf-8")),
    }
    # one pass, so text inside the data can never be taken for a placeholder
    return re.sub("|".join(map(re.escape, parts)), lambda m: parts[m.group(0)], template)


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def write_viewers(sources: ViewerSources, ids: list[str], out_dir: str | Path, progress: bool = True) -> list[dict]:
    """A page for every assembly of `ids`, three.js and its licence, and index.json; returns the index entries."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(VENDOR / THREE_FILE, out_dir / THREE_FILE)
    shutil.copyfile(VENDOR / THREE_LICENSE, out_dir / THREE_LICENSE)
    viewer = ViewerData(sources)
    entries = []
    for aid in tqdm(ids, desc="viewer pages", unit="page", disable=not progress):
        data = viewer.assembly(aid)
        html = page_html(data)
        page = out_dir / f"{aid}.html"
        _write_text(page, html)
        sim = next((t for t in data["tracks"] if t["key"] == "sim"), None)
        entries.append({
            "assembly_id": aid, "family": data["assembly"]["family"], "n_parts": data["assembly"]["n_parts"],
            "page": page.name, "bytes": len(html.encode("utf-8")), "tracks": [t["key"] for t in data["tracks"]],
            "failed_parts": sum(p.get("failed", False) for p in sim["parts"]) if sim else None,
            "metrics": {k: v for k, v in data["metrics"].items() if k in ("pa", "sim_pa")},
            "display_error_m": data["display"]["max_error_m"], "display_error_rel": data["display"]["max_error_rel"],
            "faces": sum(m["n_faces"] for m in data["meshes"]),
            "faces_original": sum(m["n_faces_original"] for m in data["meshes"]),
        })
    write_index(out_dir / INDEX_NAME, entries, variant=sources.variant, setting=sources.setting,
                three=three_version(), max_faces=sources.max_faces, tolerance_rel=sources.max_error)
    if entries:
        sizes = [e["bytes"] for e in entries]
        log.info("%d viewer pages under %s: %.0f kB median, %.0f kB largest, %.0f kB in all (+ %.0f kB three.js); "
                 "largest display error %.4f mm (%.4f %% of its assembly's size)", len(entries), out_dir,
                 sorted(sizes)[len(sizes) // 2] / 1e3, max(sizes) / 1e3, sum(sizes) / 1e3,
                 (out_dir / THREE_FILE).stat().st_size / 1e3, 1e3 * max(e["display_error_m"] for e in entries),
                 100 * max(e["display_error_rel"] for e in entries))
    return entries
