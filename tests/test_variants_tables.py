"""The default's variants table is the paper's with one loss weight changed, and says so."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]


def _table(name: str) -> pd.DataFrame:
    return pd.read_csv(REPO / "config" / name, sep="\t", dtype=str, keep_default_na=False).set_index("name")


def test_the_default_differs_from_the_paper_only_in_lambda_sr():
    paper, default = _table("variants.tsv"), _table("variants_default.tsv")
    # the paper's lambda_SR = 1 row is the default's main model; its own weight (20) becomes a row
    assert list(default.index) == [("lambda_sr_20" if v == "lambda_sr_1" else v) for v in paper.index]
    for name, row in default.drop(index="lambda_sr_20").iterrows():
        ref = paper.loc[name]
        other = [c for c in paper.columns if c not in ("lambda_sr", "description") and row[c] != ref[c]]
        assert not other, f"{name}: {other} differ from config/variants.tsv"
        assert row.lambda_sr == ("1" if ref.lambda_sr == "20" else ref.lambda_sr)
    assert default.loc["lambda_sr_20"].drop(["description"]).equals(paper.loc["assemblydyno"].drop(["description"]))


def test_each_config_names_its_table():
    for config, table in {"config.yaml": "config/variants_default.tsv", "paper.yaml": "config/variants.tsv",
                          "gpu.yaml": "config/variants.tsv"}.items():
        assert yaml.safe_load((REPO / "config" / config).read_text())["variants"] == table
