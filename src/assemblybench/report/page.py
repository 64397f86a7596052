"""The report: one self-contained HTML page with every table and figure.

Figures are embedded as base64 PNG, so the page can be mailed or archived on
its own; only the links to the manual pages are relative (to the page's folder).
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


def report_page(title: str, intro: str, sections: list[Section], manual_links: list[tuple[str, str]]) -> str:
    """HTML text. `manual_links`: (label, href relative to the page)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>",
           f"<h1>{escape(title)}</h1>", f'<p class="note">{escape(intro)}</p>']
    out.append("<ul>" + "".join(f'<li><a href="#s{i}">{escape(s.title)}</a></li>' for i, s in enumerate(sections)) + "</ul>")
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
