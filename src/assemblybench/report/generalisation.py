"""Fit versus generalisation, and the data-scaling curve, from METRICS tables.

* ``fit_table``: static PA, SR and SCD (GT-order setting) of each variant on the
  training split beside the test split, with percentile-bootstrap intervals of
  PA over assemblies: how much of what a model fits carries over.
* ``scaling_table``: the same metrics for models trained on nested subsets of one
  training split (``train.n_train``), evaluated on the fixed test split.
* ``split_table``: the same metrics of each variant on one split (the validation
  split, where the default's choices are made).

All read the aggregate rows (no assembly, part, step, k or category) for the
point values and the per-assembly ``pa`` rows for the intervals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics.stats import bootstrap_interval

SUMMARY = ("pa", "sr", "scd")
# the fit table's optional column pairs: summarise's key, the column's name after "train" / "test"
FIT_START_COLUMNS = (("start_intersects", "starts inside placed parts (%)"),
                     ("start_intersects_approach", "predicted approach from the true pose inside (%)"),
                     ("approach_reach", "approach reach 50% (% of true)"))


def summarise(metrics: pd.DataFrame, setting: str = "gt_order", level: float = 0.95, n_resamples: int = 1000,
              seed: int = 0) -> dict[str, float]:
    """PA, SR, SCD of one METRICS table in `setting`, with a bootstrap interval of PA and the assembly count;
    where measured (NaN otherwise) the share of starts inside placed parts (``metrics.start_clearance``),
    the share of predicted approaches that, started from the true final pose, intersect the true assembly
    (``start_intersects_approach``), and the median reach of the predicted approach (``approach_reach``)."""
    m = metrics[metrics.setting == setting]
    if m.empty:
        raise ValueError(f"no {setting} rows in the metrics table")
    agg = m[m.assembly_id.isna() & m.part_id.isna() & m.step.isna() & m.k.isna() & m.category.isna()]
    values = dict(zip(agg.metric, agg.value))
    missing = [k for k in SUMMARY if k not in values]
    if missing:
        raise ValueError(f"the metrics table has no aggregate {missing} rows")
    per_assembly = m[m.assembly_id.notna() & m.part_id.isna() & m.step.isna() & (m.metric == "pa")].value.to_numpy()
    lo, hi = bootstrap_interval(per_assembly, level, n_resamples, seed) if len(per_assembly) else (np.nan, np.nan)
    return {**{k: float(values[k]) for k in SUMMARY}, "pa_lo": lo, "pa_hi": hi, "n_assemblies": len(per_assembly),
            "start_intersects": float(values.get("start_intersects", np.nan)),
            "start_intersects_approach": float(values.get("start_intersects_approach", np.nan)),
            "approach_reach": float(values.get("approach_reach_q50", np.nan))}


def fit_table(train: dict[str, pd.DataFrame], test: dict[str, pd.DataFrame], **kw) -> pd.DataFrame:
    """One row per (variant, split): the GT-order metrics of `train[v]` and `test[v]` (METRICS tables)."""
    rows = []
    for variant in test:
        for split, tables in (("train", train), ("test", test)):
            if variant in tables:
                rows.append({"variant": variant, "split": split, **summarise(tables[variant], **kw)})
    return pd.DataFrame(rows)


def scaling_table(runs: list[tuple[int, str, pd.DataFrame]], **kw) -> pd.DataFrame:
    """``runs``: (n_train, variant, METRICS of its test predictions) -> the data_scaling table
    (columns n_train, variant, setting, pa, sr, scd, pa_lo, pa_hi, n_assemblies, start_intersects)."""
    rows = [{"n_train": n, "variant": v, "setting": "gt_order", **summarise(m, **kw)} for n, v, m in runs]
    return pd.DataFrame(rows).sort_values(["variant", "n_train"], ignore_index=True)


def percent_cell(value: float, lo: float | None = None, hi: float | None = None) -> str:
    if not np.isfinite(value):
        return "-"
    cell = f"{100 * value:.1f}"
    return cell + (f" [{100 * lo:.1f}, {100 * hi:.1f}]" if lo is not None and np.isfinite(lo) else "")


def _cell(r, key: str) -> str:
    """One cell of a summarise row: PA with its interval, SCD x 1e3, any other share in %."""
    if r is None:
        return "not run"
    if key == "pa":
        return percent_cell(r.pa, r.pa_lo, r.pa_hi)
    return f"{1e3 * r.scd:.2f}" if key == "scd" else percent_cell(getattr(r, key))


def _measured(table: pd.DataFrame) -> list[tuple[str, str]]:
    return [(key, name) for key, name in FIT_START_COLUMNS if key in table and table[key].notna().any()]


def fit_markdown(table: pd.DataFrame, level: float = 0.95) -> str:
    """Train beside test per variant: PA with its interval, SR, SCD x 1e3, and each of the start and
    approach measures (``summarise``) that was measured."""
    measured = _measured(table)
    header = (f"| Model | train PA (%) [{level:.0%} CI] | test PA (%) [{level:.0%} CI] | train SR (%) | test SR (%) | "
              "train SCD (1e-3) | test SCD (1e-3) |")
    header += "".join(f" train {name} | test {name} |" for _, name in measured)
    lines = [header, "|---" * (7 + 2 * len(measured)) + "|"]
    for variant, rows in table.groupby("variant", sort=False):
        by = {r.split: r for r in rows.itertuples()}
        tr, te = by.get("train"), by.get("test")
        keys = ["pa", "sr", "scd", *(key for key, _ in measured)]
        lines.append(f"| {variant} |" + "".join(f" {_cell(tr, k)} | {_cell(te, k)} |" for k in keys))
    return "\n".join(lines) + "\n"


def split_table(tables: dict[str, pd.DataFrame], **kw) -> pd.DataFrame:
    """One row per variant: the GT-order metrics (``summarise``) of its METRICS table on one split."""
    return pd.DataFrame([{"variant": variant, **summarise(metrics, **kw)} for variant, metrics in tables.items()])


def split_markdown(table: pd.DataFrame, level: float = 0.95) -> str:
    """One split per variant: PA with its interval, SR, SCD x 1e3 and the start and approach measures
    that were measured."""
    measured = _measured(table)
    header = f"| Model | PA (%) [{level:.0%} CI] | SR (%) | SCD (1e-3) |" + "".join(f" {name} |" for _, name in measured)
    lines = [header, "|---" * (4 + len(measured)) + "|"]
    keys = ["pa", "sr", "scd", *(key for key, _ in measured)]
    for r in table.itertuples():
        lines.append(f"| {r.variant} |" + "".join(f" {_cell(r, k)} |" for k in keys))
    return "\n".join(lines) + "\n"


def scaling_figure(table: pd.DataFrame, baselines: dict[str, float], path_stem: Path) -> list[Path]:
    """Test PA (with its interval) and SCD against the number of training assemblies, log x;
    the sanity baselines' test PA as horizontal lines; where it was measured, a third panel with
    the share of starts inside placed parts. Writes <stem>.png and .pdf."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    starts = "start_intersects" in table and table.start_intersects.notna().any()
    fig, axes = plt.subplots(1, 3 if starts else 2, figsize=(13 if starts else 9, 3.4))
    ax_pa, ax_scd = axes[0], axes[1]
    for variant, rows in table.groupby("variant"):
        rows = rows.sort_values("n_train")
        line = ax_pa.plot(rows.n_train, 100 * rows.pa, marker="o", label=variant)[0]
        ax_pa.fill_between(rows.n_train, 100 * rows.pa_lo, 100 * rows.pa_hi, color=line.get_color(), alpha=0.15)
        ax_scd.plot(rows.n_train, 1e3 * rows.scd, marker="o", label=variant, color=line.get_color())
        if starts:
            axes[2].plot(rows.n_train, 100 * rows.start_intersects, marker="o", label=variant, color=line.get_color())
    for (name, pa), style in zip(sorted(baselines.items()), ("--", ":", "-.")):
        ax_pa.axhline(100 * pa, color="grey", linestyle=style, label=f"{name} (no model)")
    sizes = sorted(table.n_train.unique())
    labels = ["test PA (%), GT order", "test SCD (1e-3), GT order", "starts inside placed parts (%)"]
    for ax, label in zip(axes, labels):
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])  # the sizes run, not powers of ten
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("training assemblies")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if starts:
        axes[2].set_ylim(0, 100)
    ax_pa.legend(fontsize=7)
    fig.tight_layout()
    return write_figure(fig, path_stem)


def write_figure(fig, path_stem: Path) -> list[Path]:
    """<stem>.png (150 dpi) and <stem>.pdf of `fig`, which is then closed."""
    import matplotlib.pyplot as plt

    out = [path_stem.with_suffix(".png"), path_stem.with_suffix(".pdf")]
    path_stem.parent.mkdir(parents=True, exist_ok=True)
    for p in out:
        fig.savefig(p, dpi=150)
    plt.close(fig)
    return out
