"""The default's variants table is the paper's with two loss weights changed, and says so."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]

# weight -> (the paper's value, the default's) in every AssemblyDyno row that has the paper's
CHANGED = {"lambda_p": ("20", "1"), "lambda_sr": ("20", "1")}
# the default's sensitivity rows that put one weight back to the paper's value
PAPER_WEIGHT_ROWS = {"lambda_sr_20": "lambda_sr", "lambda_p_20": "lambda_p"}


def _table(name: str) -> pd.DataFrame:
    return pd.read_csv(REPO / "config" / name, sep="\t", dtype=str, keep_default_na=False).set_index("name")


def _default_weight(paper_row: pd.Series, column: str) -> str:
    """The default's value of `column` for a row of the paper's table."""
    old, new = CHANGED[column]
    return new if paper_row.model == "assemblydyno" and paper_row[column] == old else paper_row[column]


def test_the_default_differs_from_the_paper_only_in_lambda_p_and_lambda_sr():
    paper, default = _table("variants.tsv"), _table("variants_default.tsv")
    # the paper's lambda_SR = 1 row is the default's main model; its own weight (20) becomes a row
    expected = [("lambda_sr_20" if v == "lambda_sr_1" else v) for v in paper.index]
    assert [v for v in default.index if v != "lambda_p_20"] == expected
    for name, row in default.drop(index=list(PAPER_WEIGHT_ROWS)).iterrows():
        ref = paper.loc[name]
        other = [c for c in paper.columns if c not in (*CHANGED, "description") and row[c] != ref[c]]
        assert not other, f"{name}: {other} differ from config/variants.tsv"
        for column in CHANGED:
            assert row[column] == _default_weight(ref, column), f"{name}: {column}"
    main = default.loc["assemblydyno"].drop("description")
    for name, column in PAPER_WEIGHT_ROWS.items():
        row = default.loc[name].drop("description")
        assert row[column] == CHANGED[column][0]
        assert row.drop(column).equals(main.drop(column)), f"{name} differs from the main model in more than {column}"


def test_manualpa_keeps_its_own_losses():
    paper, default = _table("variants.tsv"), _table("variants_default.tsv")
    for name in default.index[default.model == "manualpa"]:
        assert default.loc[name].drop("description").equals(paper.loc[name].drop("description"))


def test_each_config_names_its_table():
    for config, table in {"config.yaml": "config/variants_default.tsv", "paper.yaml": "config/variants.tsv",
                          "gpu.yaml": "config/variants.tsv"}.items():
        assert yaml.safe_load((REPO / "config" / config).read_text())["variants"] == table
