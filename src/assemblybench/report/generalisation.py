"""Fit versus generalisation, and the data-scaling curve, from METRICS tables.

* ``fit_table``: static PA, SR and SCD (GT-order setting) of each variant on the
  training split beside the test split, with percentile-bootstrap intervals of
  PA over assemblies: how much of what a model fits carries over.
* ``scaling_table``: the same metrics for models trained on nested subsets of one
  training split (``train.n_train``), evaluated on the fixed test split, with the quartiles
  of the final positions' error (how precise the poses are, beside PA's pass or fail);
  ``scaling_display`` and ``scaling_caption`` show it to people (the README, the report page).
* ``split_table``: the same metrics of each variant on one split (the validation
  split, where the default's choices are made).

All read the aggregate rows (no assembly, part, step, k or category) for the
point values and the per-assembly ``pa`` rows for the intervals; ``final_position_error``
reads the last frame's per-frame ``trans_err_pred_q*`` rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics.stats import bootstrap_interval

SUMMARY = ("pa", "sr", "scd")
# the fit and validation tables' optional columns, shown once measured: summarise's key, the column's name
# (after "train" / "test" in the fit table)
OPTIONAL_COLUMNS = (("start_intersects", "starts inside placed parts (%)"),
                    ("start_intersects_approach", "predicted approach from the true pose inside (%)"),
                    ("approach_reach", "approach reach 50% (% of true)"),
                    ("final_error_q50", "final position error 50% (% of size)"))


def final_position_error(metrics: pd.DataFrame, setting: str = "gt_order") -> dict[str, float]:
    """Quartiles over parts of the distance from each predicted final position to the true one, as a
    share of the assembly's longest side (identical parts matched as for PA): the last frame's
    ``trans_err_pred_q*`` rows. PA's threshold cannot tell 1 % from 7 % (a pure translation by d
    has a chamfer distance of at most 2 d^2, under 0.01 up to d = 7.1 %), while the simulator needs
    a part within a few percent of home to assemble; NaN where the rows are absent."""
    m = metrics[(metrics.setting == setting) & metrics.k.notna() & metrics.assembly_id.isna()
                & metrics.metric.str.startswith("trans_err_pred_q")]
    last_frame = m[m.k == m.k.max()]
    last = dict(zip(last_frame.metric, last_frame.value))
    return {f"final_error_q{q}": float(last.get(f"trans_err_pred_q{q}", np.nan)) for q in (25, 50, 75)}


def summarise(metrics: pd.DataFrame, setting: str = "gt_order", level: float = 0.95, n_resamples: int = 1000,
              seed: int = 0) -> dict[str, float]:
    """PA, SR, SCD of one METRICS table in `setting`, with a bootstrap interval of PA and the assembly count;
    where measured (NaN otherwise) the share of starts inside placed parts (``metrics.start_clearance``),
    the share of predicted approaches that, started from the true final pose, intersect the true assembly
    (``start_intersects_approach``), the median reach of the predicted approach (``approach_reach``) and
    the quartiles of the final positions' error (``final_position_error``)."""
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
            "approach_reach": float(values.get("approach_reach_q50", np.nan)), **final_position_error(metrics, setting)}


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
    (columns n_train, variant, setting, pa, sr, scd, pa_lo, pa_hi, n_assemblies, start_intersects,
    ..., final_error_q25, final_error_q50, final_error_q75, ci_level: the interval's level)."""
    level = kw.get("level", 0.95)
    rows = [{"n_train": n, "variant": v, "setting": "gt_order", **summarise(m, **kw), "ci_level": level} for n, v, m in runs]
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
    return [(key, name) for key, name in OPTIONAL_COLUMNS if key in table and table[key].notna().any()]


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


def scaling_caption(frame: pd.DataFrame) -> str:
    """What the data-scaling rows are over: the test assemblies, the nested training subsets, the steps."""
    tested = f"the {int(frame.n_assemblies.max())} test assemblies" if "n_assemblies" in frame else "the test split"
    return (f"The `scaling` target: models trained on nested subsets of the training split, the same number of "
            f"optimiser steps at every size (`scaling.steps`), static metrics on {tested} in the GT-order setting; "
            f"PA's interval is a {_level_text(frame)} percentile bootstrap over assemblies. Final position error: the distance of "
            f"each part's predicted final position from its true one as a share of the assembly's longest side.")


def _level_text(frame: pd.DataFrame) -> str:
    """The PA interval's level as written in the captions ("95 %"); tables written before the
    column existed were made at the default 0.95."""
    level = float(frame.ci_level.iloc[0]) if "ci_level" in frame and len(frame) else 0.95
    return f"{100 * level:g} %"


def scaling_display(frame: pd.DataFrame) -> pd.DataFrame:
    """tables/data_scaling.csv for people: PA / SR in %, SCD x 1e3, PA's interval, the final position
    error's quartiles and the baselines where given."""
    def percent(values) -> list[str]:
        return [percent_cell(v) for v in values]

    out = pd.DataFrame({"training assemblies": frame.n_train, "Model": frame.variant})
    if "setting" in frame:
        out["Setting"] = frame.setting
    out["PA (%)"] = percent(frame.pa)
    if {"pa_lo", "pa_hi"} <= set(frame.columns):
        out[f"PA {_level_text(frame)} CI"] = [f"[{lo}, {hi}]" for lo, hi in zip(percent(frame.pa_lo), percent(frame.pa_hi))]
    out["SR (%)"] = percent(frame.sr)
    out["SCD (1e-3)"] = [f"{1e3 * v:.2f}" for v in frame.scd]
    if "start_intersects" in frame and frame.start_intersects.notna().any():
        out["starts inside placed parts (%)"] = percent(frame.start_intersects)
    if "final_error_q50" in frame and frame.final_error_q50.notna().any():
        out["final position error, median [IQR] (% of size)"] = [
            percent_cell(m, lo, hi) for m, lo, hi in zip(*(frame[f"final_error_q{q}"] for q in (50, 25, 75)))]
    # pa_<baseline>: the no-model reference a row should beat
    for column in (c for c in frame.columns if c.startswith("pa_") and c not in ("pa_lo", "pa_hi")):
        out[f"{column[3:]} PA (%)"] = percent(frame[column])
    return out


def scaling_figure(table: pd.DataFrame, baselines: dict[str, float], path_stem: Path) -> list[Path]:
    """Test PA (with its interval) and SCD against the number of training assemblies, log x;
    the sanity baselines' test PA as horizontal lines; where measured, a panel with the share of
    starts inside placed parts and one with the final positions' error (median, interquartile
    band, log y, the seated tolerance as a line). Writes <stem>.png and .pdf."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..metrics.evaluation import SEATED_TOLERANCE

    optional = {"starts": "start_intersects", "error": "final_error_q50"}  # a panel where its column was measured
    panels = ["pa", "scd"] + [p for p, column in optional.items() if column in table and table[column].notna().any()]
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels) + 1, 3.4))
    ax = dict(zip(panels, axes))
    for variant, rows in table.groupby("variant"):
        rows = rows.sort_values("n_train")
        line = ax["pa"].plot(rows.n_train, 100 * rows.pa, marker="o", label=variant)[0]
        colour = line.get_color()
        ax["pa"].fill_between(rows.n_train, 100 * rows.pa_lo, 100 * rows.pa_hi, color=colour, alpha=0.15)
        ax["scd"].plot(rows.n_train, 1e3 * rows.scd, marker="o", label=variant, color=colour)
        if "starts" in ax:
            ax["starts"].plot(rows.n_train, 100 * rows.start_intersects, marker="o", label=variant, color=colour)
        if "error" in ax:
            ax["error"].plot(rows.n_train, 100 * rows.final_error_q50, marker="o", label=variant, color=colour)
            ax["error"].fill_between(rows.n_train, 100 * rows.final_error_q25, 100 * rows.final_error_q75, color=colour,
                                     alpha=0.15)
    for (name, pa), style in zip(sorted(baselines.items()), ("--", ":", "-.")):
        ax["pa"].axhline(100 * pa, color="grey", linestyle=style, label=f"{name} (no model)")
    if "error" in ax:
        ax["error"].axhline(100 * SEATED_TOLERANCE, color="grey", linestyle=":", label=f"seated tolerance ({100 * SEATED_TOLERANCE:g} %)")
        ax["error"].set_yscale("log")  # the error falls by a factor per doubling of the data
        ax["error"].set_yticks([1, 3, 10, 30], ["1", "3", "10", "30"])
        ax["error"].yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax["error"].legend(fontsize=7)
    sizes = sorted(table.n_train.unique())
    labels = {"pa": "test PA (%), GT order", "scd": "test SCD (1e-3), GT order", "starts": "starts inside placed parts (%)",
              "error": "final position error (% of size),\nmedian and interquartile band"}
    for name, axis in ax.items():
        axis.set_xscale("log")
        axis.set_xticks(sizes, [str(n) for n in sizes])  # the sizes run, not powers of ten
        axis.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        axis.set_xlabel("training assemblies")
        axis.set_ylabel(labels[name])
        axis.grid(alpha=0.3)
    if "starts" in ax:
        ax["starts"].set_ylim(0, 100)
    ax["pa"].legend(fontsize=7)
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
