"""Two runs of the tiny workflow give the same tables: a change of structure must not change results."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from test_workflow import run_tiny

# wall times measured by the run itself: the only columns allowed to differ between two runs (nothing
# computed from them is: the classical success shares are of check and expansion budgets, not of seconds)
TIMING_COLUMNS = {"plan_time_s", "time_s"}


def tables(root: Path) -> dict[str, pd.DataFrame]:
    """Every Parquet table of a run (the simulation chunks included), by its path under results/."""
    return {p.relative_to(root).as_posix(): pd.read_parquet(p) for p in sorted(root.rglob("*.parquet"))}


def differences(a: dict[str, pd.DataFrame], b: dict[str, pd.DataFrame]) -> list[str]:
    """What differs between two runs' tables, timing columns left out."""
    out = []
    if set(a) != set(b):
        out.append(f"tables only in one run: {sorted(set(a) ^ set(b))}")
    for name in sorted(set(a) & set(b)):
        x, y = (t.drop(columns=[c for c in t.columns if c in TIMING_COLUMNS]) for t in (a[name], b[name]))
        try:
            pd.testing.assert_frame_equal(x, y, check_exact=True)
        except AssertionError as err:
            out.append(f"{name}: {str(err).splitlines()[0]}")
    return out


@pytest.mark.slow
def test_two_runs_of_the_tiny_workflow_give_identical_tables(tiny_run, tmp_path):
    first = tables(tiny_run / "results")
    second = tables(run_tiny(tmp_path) / "results")
    assert len(first) > 100  # the dataset, manuals, predictions, rollouts, metrics and report tables
    assert differences(first, second) == []
