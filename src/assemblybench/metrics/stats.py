"""Summaries of metric values: quantiles with infinite values, confidence intervals.

- ``quantiles``: numpy's default (linear) definition, q-th value at position
  q (n - 1) of the sorted values, interpolated between neighbours; a +inf
  neighbour with a non-zero weight gives +inf (failed parts stay failures).
- ``wilson_interval`` for a share of successes k / n (SR of a bin of
  assemblies): p~ = (p + z^2 / 2n) / (1 + z^2 / n),
  half width = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n).
- ``bootstrap_interval`` for a mean of per-assembly values (PA of a bin):
  percentile bootstrap, resampling assemblies with replacement, seeded.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import norm


def quantiles(values: np.ndarray, qs=(0.25, 0.5, 0.75)) -> np.ndarray:
    """Linear-interpolation quantiles that keep +inf values; NaN for no values."""
    v = np.sort(np.asarray(values, float).ravel())
    if np.isnan(v).any():
        raise ValueError("quantiles of values with NaN; mark failures as +inf instead")
    if len(v) == 0:
        return np.full(len(qs), np.nan)
    out = []
    for q in qs:
        pos = q * (len(v) - 1)
        lo, hi = int(np.floor(pos)), int(np.ceil(pos))
        frac = pos - lo
        if frac == 0 or v[lo] == v[hi]:
            out.append(v[lo])
        else:
            out.append(v[lo] + frac * (v[hi] - v[lo]))
    return np.array(out)


def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial share (module docstring)."""
    if n <= 0:
        return float("nan"), float("nan")
    z = norm.ppf(0.5 + level / 2)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


def bootstrap_interval(values: np.ndarray, level: float = 0.95, n_resamples: int = 1000, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of `values`."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, len(values), size=(n_resamples, len(values)))].mean(axis=1)
    alpha = (1 - level) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return float(lo), float(hi)
