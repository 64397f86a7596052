"""Breakdowns for the appendix tables and figures.

- ``by_category``: per trajectory category (stationary, translational,
  rotational, insertion, insert+rotate), pooled over the parts of that
  category: mACD and mFCD (medians of ACD / FCD, +inf for failed parts) and
  PA = share of the category's parts that are correct (static and simulated).
- ``by_step_count``: per bin of the number of steps (= parts) of an assembly,
  the mean of per-assembly PA with a percentile-bootstrap interval and the
  SR share with a Wilson interval (see ``stats``).
- ``per_frame_bands``: the 25 / 50 / 75 % quantiles over parts of the
  translation error at each trajectory frame k.
- ``text_effect``: per part, d = CD_ablation - CD_full of the static part
  chamfer, binned by CD_ablation on log-spaced bins; the median d per bin
  (the appendix figure plots it against CD_ablation).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .stats import bootstrap_interval, quantiles, wilson_interval

CATEGORIES = ("stationary", "translational", "rotational", "insertion", "insert+rotate")


def by_category(categories: np.ndarray, acd: np.ndarray | None, fcd: np.ndarray | None, static_correct: np.ndarray, sim_correct: np.ndarray | None) -> pd.DataFrame:
    """One row per category present: n_parts, macd, mfcd, pa, sim_pa (NaN where not simulated)."""
    categories = np.asarray(categories)
    unknown = sorted(set(categories) - set(CATEGORIES))
    if unknown:
        raise ValueError(f"unknown trajectory categories {unknown}; expected one of {CATEGORIES}")
    rows = []
    for cat in CATEGORIES:
        sel = categories == cat
        if not sel.any():
            continue
        rows.append(
            {
                "category": cat,
                "n_parts": int(sel.sum()),
                "macd": quantiles(acd[sel], [0.5])[0] if acd is not None else np.nan,
                "mfcd": quantiles(fcd[sel], [0.5])[0] if fcd is not None else np.nan,
                "pa": float(np.mean(static_correct[sel])),
                "sim_pa": float(np.mean(sim_correct[sel])) if sim_correct is not None else np.nan,
            }
        )
    return pd.DataFrame(rows)


def step_bins(n_steps: np.ndarray, edges: list[int]) -> np.ndarray:
    """Lower edge of the bin [e_i, e_i+1) holding each count; the last bin is open."""
    edges = np.asarray(sorted(edges))
    n_steps = np.asarray(n_steps)
    if (n_steps < edges[0]).any():
        raise ValueError(f"assemblies with fewer steps ({n_steps.min()}) than the first bin edge {edges[0]}")
    return edges[np.searchsorted(edges, n_steps, side="right") - 1]


def by_step_count(n_steps: np.ndarray, pa: np.ndarray, sr: np.ndarray, edges: list[int], level: float = 0.95, n_resamples: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Rows per step bin: bin, n, pa, pa_lo, pa_hi (bootstrap), sr, sr_lo, sr_hi (Wilson)."""
    bins = step_bins(n_steps, edges)
    pa, sr = np.asarray(pa, float), np.asarray(sr, float)
    rows = []
    for b in np.unique(bins):
        sel = bins == b
        k, n = int(sr[sel].sum()), int(sel.sum())
        pa_lo, pa_hi = bootstrap_interval(pa[sel], level, n_resamples, seed)
        sr_lo, sr_hi = wilson_interval(k, n, level)
        rows.append({"bin": int(b), "n": n, "pa": float(pa[sel].mean()), "pa_lo": pa_lo, "pa_hi": pa_hi, "sr": k / n, "sr_lo": sr_lo, "sr_hi": sr_hi})
    return pd.DataFrame(rows)


def per_frame_bands(errors: np.ndarray, qs=(0.25, 0.5, 0.75)) -> np.ndarray:
    """(M, T) errors of M parts -> (len(qs), T) quantiles per frame, ignoring NaN (missing parts)."""
    errors = np.asarray(errors, float)
    out = np.full((len(qs), errors.shape[1]), np.nan)
    for k in range(errors.shape[1]):
        col = errors[:, k]
        col = col[~np.isnan(col)]
        out[:, k] = quantiles(col, qs)
    return out


def text_effect(cd_full: pd.Series, cd_ablation: pd.Series, n_bins: int = 10) -> pd.DataFrame:
    """Median of CD_ablation - CD_full per log-spaced bin of CD_ablation.

    Both series are indexed by (assembly_id, part_id); only parts present and
    finite in both count. Returns bin_lo, bin_hi, bin_centre (geometric),
    n, median_diff, median_rel_diff ((CD_ablation - CD_full) / CD_ablation).
    """
    both = pd.concat({"full": cd_full, "ablation": cd_ablation}, axis=1, join="inner")
    both = both[np.isfinite(both.full) & np.isfinite(both.ablation) & (both.ablation > 0)]
    if both.empty:
        return pd.DataFrame(columns=["bin_lo", "bin_hi", "bin_centre", "n", "median_diff", "median_rel_diff"])
    lo, hi = np.log10(both.ablation.min()), np.log10(both.ablation.max())
    edges = np.logspace(lo, hi if hi > lo else lo + 1e-9, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, both.ablation, side="right") - 1, 0, n_bins - 1)
    diff = both.ablation - both.full
    rows = []
    for b in range(n_bins):
        sel = idx == b
        if not sel.any():
            continue
        rows.append(
            {
                "bin_lo": edges[b],
                "bin_hi": edges[b + 1],
                "bin_centre": float(np.sqrt(edges[b] * edges[b + 1])),
                "n": int(sel.sum()),
                "median_diff": float(np.median(diff[sel])),
                "median_rel_diff": float(np.median(diff[sel] / both.ablation[sel])),
            }
        )
    return pd.DataFrame(rows)
