"""Ordering metric: Kendall's tau (variant b) between true and predicted steps.

For the N parts of an assembly with true steps s_i and predicted steps s^_i,

    tau_b = (n_c - n_d) / sqrt((n_0 - n_1) (n_0 - n_2))

with n_c / n_d the concordant / discordant pairs, n_0 = N (N - 1) / 2 and
n_1, n_2 the pairs tied in s and in s^ (scipy.stats.kendalltau, as
torchmetrics' ``kendall_rank_corrcoef`` used by Manual-PA). KD is the mean of
tau_b over assemblies.

Edge cases, by design:
- N = 2: tau_b is +1 (same order) or -1 (swapped).
- A part with no prediction takes a step after every predicted one (ties
  among such parts), so a missing part lowers tau instead of vanishing.
- Constant predictions (every part at one step, e.g. nothing predicted) make
  the denominator 0; scipy returns NaN, which we report as 0.0: an order that
  says nothing is scored as no correlation rather than dropped from the mean.
- Identical parts (one group id) are interchangeable: before tau, the group's
  true steps are handed out to its members in their predicted order, so
  predicting screw B where screw A goes is not a discordance.
  Without group ids (``kd_plain``) each part keeps its own true step: the
  plain tau of Manual-PA, in which such a swap is a discordance. The report
  shows both, since grouping raises the number.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import kendalltau


def match_identical_steps(gt_steps: np.ndarray, pred_steps: np.ndarray, group_ids: np.ndarray) -> np.ndarray:
    """True steps with each group's steps reassigned to its members in predicted order.

    Inside a group, the member predicted earliest gets the group's earliest
    true step, and so on (ties in prediction keep the true order).
    """
    gt = np.asarray(gt_steps, float).copy()
    pred = np.asarray(pred_steps, float)
    group_ids = np.asarray(group_ids)
    for g in np.unique(group_ids):
        members = np.flatnonzero(group_ids == g)
        if len(members) < 2:
            continue
        by_pred = members[np.lexsort((gt[members], pred[members]))]
        gt[by_pred] = np.sort(gt[members])
    return gt


def kendall_tau(gt_steps: np.ndarray, pred_steps: np.ndarray, group_ids: np.ndarray | None = None) -> float:
    """tau_b between true and predicted steps of one assembly's parts (module docstring).

    NaN in `pred_steps` marks a part with no prediction (ranked last, tied).
    """
    gt = np.asarray(gt_steps, float)
    pred = np.asarray(pred_steps, float).copy()
    if gt.shape != pred.shape or gt.ndim != 1:
        raise ValueError(f"true and predicted steps must be 1-D of one length, got {gt.shape} and {pred.shape}")
    if len(gt) < 2:
        raise ValueError(f"Kendall's tau needs at least 2 parts, got {len(gt)}")
    missing = ~np.isfinite(pred)
    if missing.any():
        pred[missing] = (np.nanmax(pred) + 1) if (~missing).any() else 0.0
    if group_ids is not None:
        gt = match_identical_steps(gt, pred, group_ids)
    tau = kendalltau(gt, pred, variant="b").statistic
    return 0.0 if not np.isfinite(tau) else float(tau)
