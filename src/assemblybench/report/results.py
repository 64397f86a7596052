"""Reading the evaluated METRICS tables back, and the units the report shows them in.

A METRICS table holds raw values (``metrics.evaluation``): chamfer distances
in normalised units and PA / SR as shares. The report shows chamfer x 1e3 and
shares x 100, as the paper does; ``display_value`` is the one place that scaling
happens.

Row kinds of one (variant, setting) table, by which key columns are filled:
aggregate (none), per category (category only), per step bin (step only,
``*_by_n_steps*`` metrics), per frame (k only), per assembly (assembly_id,
no part_id) and per part (assembly_id and part_id).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..io import schema

SETTINGS = ("standard", "gt_order")

# metric name -> factor to the paper's units
_CHAMFER = ("scd", "acd", "fcd", "macd", "mfcd", "part_cd")
_SHARE = ("pa", "sr", "sim_pa", "sim_sr", "seated_pa", "seated_sr",
          "start_intersects", "start_intersects_approach", "start_intersects_pose", "sim_start_intersects",
          "sim_failed_intersecting_start", "sim_failed_clear_start")
_PERCENT_OF_SIZE = ("seat_dist", "start_gap")  # normalised lengths shown in % of the assembly's longest side
_PERCENT_OF_TRUE = ("approach_reach",)  # shares of the true approach (metrics.approach)


def display_scale(metric: str) -> float:
    """1e3 for chamfer distances, 100 for PA / SR and other shares, for seat distances and
    start gaps (% of the assembly's longest side) and for the approach reach (% of the true
    approach), 1 otherwise (KD, cosines, counts)."""
    if metric.startswith(_CHAMFER):
        return 1e3
    if metric in _SHARE or metric.startswith(_PERCENT_OF_SIZE + _PERCENT_OF_TRUE) or metric.startswith(tuple(s + "_by_n_steps" for s in _SHARE)):
        return 100.0
    return 1.0


def display_value(metric: str, value: float | None) -> float:
    """A raw METRICS value in the paper's units (NaN stays NaN, None becomes NaN)."""
    if value is None or pd.isna(value):
        return float("nan")
    return float(value) * display_scale(metric)


def metrics_path(metrics_dir: str | Path, variant: str, setting: str) -> Path:
    return Path(metrics_dir) / variant / f"{setting}.parquet"


def load_metrics(metrics_dir: str | Path, variants: list[str], settings=SETTINGS) -> dict[tuple[str, str], pd.DataFrame]:
    """The METRICS table of every (variant, setting) that was run; absent ones are left out.

    A table that exists but holds another variant or setting is an error: its
    numbers would land in the wrong row.
    """
    out = {}
    for variant in variants:
        for setting in settings:
            path = metrics_path(metrics_dir, variant, setting)
            if not path.exists():
                continue
            frame = schema.read_table(path, schema.METRICS)
            found = sorted(set(zip(frame.variant, frame.setting)))
            if found and found != [(variant, setting)]:
                raise ValueError(f"{path}: holds {found}, expected only ({variant!r}, {setting!r}); re-run evaluate for this variant")
            out[(variant, setting)] = frame
    return out


def _keys_null(frame: pd.DataFrame, *filled: str) -> pd.Series:
    keys = ("assembly_id", "part_id", "step", "k", "category")
    mask = pd.Series(True, index=frame.index)
    for key in keys:
        mask &= frame[key].notna() if key in filled else frame[key].isna()
    return mask


def aggregate(frame: pd.DataFrame) -> dict[str, float]:
    """metric -> raw value of the aggregate rows."""
    rows = frame[_keys_null(frame)]
    return dict(zip(rows.metric, rows.value.astype(float)))


def by_category(frame: pd.DataFrame) -> pd.DataFrame:
    """Per-category rows as a (category x metric) frame of raw values."""
    rows = frame[_keys_null(frame, "category")]
    return rows.pivot_table(index="category", columns="metric", values="value", aggfunc="first")


def by_step_bin(frame: pd.DataFrame) -> pd.DataFrame:
    """Per step-bin rows as a (bin lower edge x metric) frame of raw values, sorted by bin."""
    rows = frame[_keys_null(frame, "step")]
    return rows.pivot_table(index="step", columns="metric", values="value", aggfunc="first").sort_index()


def by_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """Per trajectory-frame rows as a (k x metric) frame of raw values, sorted by k."""
    rows = frame[_keys_null(frame, "k")]
    return rows.pivot_table(index="k", columns="metric", values="value", aggfunc="first").sort_index()


def per_assembly(frame: pd.DataFrame, metric: str) -> pd.Series:
    """Raw per-assembly values of `metric`, indexed by assembly_id."""
    rows = frame[(frame.metric == metric) & _keys_null(frame, "assembly_id")]
    return rows.set_index("assembly_id").value.astype(float)


def per_part(frame: pd.DataFrame, metric: str) -> pd.Series:
    """Raw per-part values of `metric`, indexed by (assembly_id, part_id)."""
    rows = frame[(frame.metric == metric) & frame.assembly_id.notna() & frame.part_id.notna()]
    return rows.set_index(["assembly_id", "part_id"]).value.astype(float)


def bin_labels(edges: list[int] | np.ndarray) -> list[str]:
    """Readable labels of step bins given their sorted lower edges: "2", "8-9", ">=17"."""
    edges = [int(e) for e in edges]
    labels = []
    for i, lo in enumerate(edges):
        if i + 1 == len(edges):
            labels.append(f">={lo}" if len(edges) > 1 else str(lo))
        else:
            hi = edges[i + 1] - 1
            labels.append(str(lo) if hi <= lo else f"{lo}-{hi}")
    return labels
