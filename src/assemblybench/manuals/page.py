"""One self-contained HTML page per manual: the steps in order, each with its
number, its diagram and its instruction; a parts list up front."""

from __future__ import annotations

from html import escape

STYLE = """
body { font-family: Helvetica, Arial, sans-serif; max-width: 1100px; margin: 2em auto; color: #111; }
h1 { font-size: 1.3em; font-weight: normal; letter-spacing: 0.05em; }
.parts { display: flex; flex-wrap: wrap; gap: 0.5em 2em; margin-bottom: 2em; font-size: 0.95em; }
.steps { display: grid; grid-template-columns: repeat(auto-fill, minmax(320px, 1fr)); gap: 1.5em; }
.step { border: 1px solid #ccc; padding: 0.8em; }
.step .number { font-size: 2.2em; font-weight: bold; }
.step img { width: 100%; image-rendering: auto; }
.step p { margin: 0.4em 0 0 0; line-height: 1.35; }
.flag { color: #a00; font-size: 0.85em; }
"""


def manual_page(title: str, parts: list[tuple[str, int]], steps: list[dict]) -> str:
    """HTML text. `parts`: (name, count) in order of first use; `steps`: dicts with
    number, image (path relative to the page, or None), text, flag (or None)."""
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{escape(title)}</h1>",
        '<div class="parts">' + "".join(f"<span>{count} &times; {escape(name)}</span>" for name, count in parts) + "</div>",
        '<div class="steps">',
    ]
    for s in steps:
        img = f'<img src="{escape(s["image"])}" alt="step {s["number"]}">' if s.get("image") else "<div>(no diagram)</div>"
        flag = f'<p class="flag">{escape(s["flag"])}</p>' if s.get("flag") else ""
        out.append(f'<div class="step"><div class="number">{s["number"]}</div>{img}<p>{escape(s["text"] or "")}</p>{flag}</div>')
    out += ["</div>", "</body></html>", ""]
    return "\n".join(out)


def manual_sheet(manuals_dir, assembly_id: str, out_png, columns: int = 3, max_steps: int = 9, width: int = 360) -> None:
    """A printed-manual picture of one assembly: its step diagrams in a grid, each with
    its number and text, read from the manuals stage's outputs (steps.parquet, PNGs)."""
    import textwrap
    from pathlib import Path

    from PIL import Image, ImageDraw, ImageFont

    from ..io import schema

    manuals_dir = Path(manuals_dir)
    steps = schema.read_table(manuals_dir / "steps.parquet", schema.STEPS)
    steps = steps[steps.assembly_id == assembly_id].sort_values("step").head(max_steps)
    if steps.empty:
        raise ValueError(f"{manuals_dir / 'steps.parquet'}: no steps for {assembly_id}")
    font = ImageFont.load_default(size=15)
    big = ImageFont.load_default(size=28)
    cell_h = width + 80
    rows = -(-len(steps) // columns)
    sheet = Image.new("RGB", (columns * width, rows * cell_h), "white")
    draw = ImageDraw.Draw(sheet)
    for i, step in enumerate(steps.itertuples()):
        x, y = (i % columns) * width, (i // columns) * cell_h
        diagram = str(step.diagram_path).replace("/224/", "/512/")
        path = manuals_dir / diagram if (manuals_dir / diagram).exists() else manuals_dir / str(step.diagram_path)
        if path.exists():
            sheet.paste(Image.open(path).convert("RGB").resize((width - 20, width - 20)), (x + 10, y + 40))
        draw.text((x + 12, y + 4), f"{step.step + 1}", fill="black", font=big)
        for j, line in enumerate(textwrap.wrap(str(step.text or ""), 44)[:3]):
            draw.text((x + 12, y + width + 22 + 17 * j), line, fill="black", font=font)
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out_png)
