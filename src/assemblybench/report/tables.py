"""Writing result tables for people: Markdown (README, report), LaTeX (papers), CSV."""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def _cell(value) -> str:
    if isinstance(value, float):
        return "" if pd.isna(value) else f"{value:.4g}"
    return "" if value is None else str(value)


def to_markdown(frame: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table (no extra dependency)."""
    header = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = ["| " + " | ".join(_cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows]) + "\n"


def to_latex(frame: pd.DataFrame, caption: str = "") -> str:
    """A booktabs LaTeX table."""
    def esc(s: str) -> str:
        return (s.replace("&", r"\&").replace("%", r"\%").replace("_", r"\_").replace("#", r"\#")
                .replace("\u2020", r"\textdagger{}"))

    cols = "l" + "r" * (len(frame.columns) - 1)
    lines = [r"\begin{table}[htbp]", r"\centering", rf"\caption{{{esc(caption)}}}", rf"\begin{{tabular}}{{{cols}}}",
             r"\toprule", " & ".join(esc(str(c)) for c in frame.columns) + r" \\", r"\midrule"]
    lines += [" & ".join(esc(_cell(v)) for v in row) + r" \\" for row in frame.itertuples(index=False)]
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_tables(frame: pd.DataFrame, markdown: str | Path, csv: str | Path | None = None,
                 latex: str | Path | None = None, title: str = "", caption: str = "") -> None:
    """Write one table in each requested format; `caption` follows the title in the LaTeX caption only
    (the report and README put their captions beside the Markdown)."""
    markdown = Path(markdown)
    markdown.parent.mkdir(parents=True, exist_ok=True)
    markdown.write_text((f"### {title}\n\n" if title else "") + to_markdown(frame))
    if csv is not None:
        frame.to_csv(csv, index=False)
    if latex is not None:
        Path(latex).write_text(to_latex(frame, ". ".join(c for c in (title, caption) if c)))
