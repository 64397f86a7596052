import numpy as np
import pandas as pd
from PIL import Image

from assemblybench.io import schema
from assemblybench.manuals.page import manual_sheet


def test_sheet_shows_each_step_diagram_in_reading_order(tmp_path):
    rows = []
    for step, shade in enumerate((0, 128)):
        rel = f"diagrams/a/224/step_{step:02d}.png"
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        Image.new("RGB", (224, 224), (shade, shade, shade)).save(tmp_path / rel)
        rows.append({"assembly_id": "a", "step": step, "part_id": f"p{step}", "category": "translational",
                     "text": f"Place part {step}.", "diagram_path": rel, "segmentation_path": None, "flag": None})
    schema.write_table(pd.DataFrame(rows), tmp_path / "steps.parquet", schema.STEPS)
    manual_sheet(tmp_path, "a", tmp_path / "sheet.png", columns=2, width=200)
    sheet = np.asarray(Image.open(tmp_path / "sheet.png").convert("L"))
    assert sheet.shape == (280, 400)
    assert sheet[140, 100] == 0 and sheet[140, 300] == 128  # step 1's diagram left, step 2's right
