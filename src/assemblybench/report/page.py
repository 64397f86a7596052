"""The report: one self-contained HTML page with every table and figure.

Figures are embedded as base64 PNG, so the page can be mailed or archived on
its own; only the links to the manual and 3D viewer pages are relative (to the page's folder).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from html import escape
from pathlib import Path

import pandas as pd

STYLE = """
body { font-family: Helvetica, Arial, sans-serif; max-width: 1250px; margin: 2em auto; color: #111; line-height: 1.4; }
h1 { font-weight: normal; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.82em; margin: 0.8em 0; }
th, td { border-bottom: 1px solid #e3e3e3; padding: 0.25em 0.6em; text-align: right; white-space: nowrap; }
th { background: #f4f4f4; } td:first-child, th:first-child, td:nth-child(2) { text-align: left; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption, .note { color: #555; font-size: 0.9em; }
.scroll { overflow-x: auto; }
"""


@dataclass
class Section:
    """A titled table or figure with a caption."""

    title: str
    caption: str = ""
    table: pd.DataFrame | None = None
    figure: Path | None = None  # a PNG
    note: str = ""  # text shown under the table or figure


def _table_html(frame: pd.DataFrame) -> str:
    return '<div class="scroll">' + frame.to_html(index=False, escape=True, border=0, na_rep="") + "</div>"


def _figure_html(path: Path, title: str) -> str:
    if not Path(path).exists():
        return f'<p class="note">figure {escape(Path(path).name)} was not made</p>'
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{escape(title)}">'


TRACK_NAMES = {"gt": "true", "pred": "predicted", "sim": "simulated"}


def _percent(value) -> str:
    return "" if value is None else f"{100 * value:.1f}"


def viewers_html(viewers: list[dict]) -> str:
    """The table linking every 3D viewer page (rows of ``viewer_index.viewer_links``)."""
    if not viewers:
        return '<p class="note">no viewer pages were built (no assembly in report.viewer_split)</p>'
    head = viewers[0]
    out = [f'<p class="note">Each page animates the parts of one assembly along the true trajectories, '
           f'{escape(str(head.get("variant")))}\'s predicted ones ({escape(str(head.get("setting")))} setting) and their '
           "Newton rollouts, beside the manual's diagram and text of each step, from the manual's camera. "
           "The pages work offline; three.js is in the same folder.</p>",
           '<div class="scroll"><table><thead><tr><th>assembly</th><th>family</th><th>parts</th><th>tracks</th>'
           "<th>PA (%)</th><th>sim PA (%)</th><th>failed rollouts</th><th>page (kB)</th></tr></thead><tbody>"]
    for v in viewers:
        metrics = v.get("metrics") or {}
        failed = "" if v.get("failed_parts") is None else str(v["failed_parts"])
        tracks = ", ".join(TRACK_NAMES.get(t, t) for t in v.get("tracks", []))
        out.append(f'<tr><td><a href="{escape(v["href"])}">{escape(v["assembly_id"])}</a></td><td>{escape(v["family"])}</td>'
                   f'<td>{v["n_parts"]}</td><td>{escape(tracks)}</td><td>{_percent(metrics.get("pa"))}</td>'
                   f'<td>{_percent(metrics.get("sim_pa"))}</td><td>{failed}</td><td>{v["bytes"] / 1e3:.0f}</td></tr>')
    out.append("</tbody></table></div>")
    return "\n".join(out)


def report_page(title: str, intro: str, sections: list[Section], manual_links: list[tuple[str, str]],
                viewers: list[dict] | None = None) -> str:
    """HTML text. `manual_links`: (label, href relative to the page); `viewers`: the 3D viewer pages, None if not built."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>",
           f"<h1>{escape(title)}</h1>", f'<p class="note">{escape(intro)}</p>']
    toc = [f'<li><a href="#s{i}">{escape(s.title)}</a></li>' for i, s in enumerate(sections)]
    if viewers is not None:
        toc.append('<li><a href="#viewers">3D viewers: true, predicted and simulated assembly</a></li>')
    out.append("<ul>" + "".join(toc) + "</ul>")
    for i, s in enumerate(sections):
        out.append(f'<h2 id="s{i}">{escape(s.title)}</h2>')
        if s.caption:
            out.append(f'<p class="note">{escape(s.caption)}</p>')
        if s.table is not None:
            out.append(_table_html(s.table))
        if s.figure is not None:
            out.append(f"<figure>{_figure_html(s.figure, s.title)}</figure>")
        if s.note:
            out.append(f'<p class="note">{escape(s.note)}</p>')
    if viewers is not None:
        out.append('<h2 id="viewers">3D viewers: true, predicted and simulated assembly</h2>')
        out.append(viewers_html(viewers))
    out.append('<h2 id="manuals">Manuals</h2>')
    if manual_links:
        out.append("<ul>" + "".join(f'<li><a href="{escape(href)}">{escape(label)}</a></li>' for label, href in manual_links) + "</ul>")
    else:
        out.append('<p class="note">no manual pages found</p>')
    out += ["</body></html>", ""]
    return "\n".join(out)


def write_page(path: str | Path, html: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(html)
    tmp.replace(path)
