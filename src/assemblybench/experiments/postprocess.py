"""Physics post-processing of the paper's appendix ("Physics-aware or physics-in-the-loop?"): every
predicted final pose is handed to ``sim.postprocess.resolve_interpenetrations`` and
the static PA / SR are measured before and after.
"""

from __future__ import annotations

import logging
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..io import schema
from ..io.dataset import Dataset
from ..metrics.config import MetricsConfig
from ..metrics.evaluate import ground_truth, in_subset, part_trajectories, simulated_subset
from ..metrics.evaluation import evaluate_assembly, metric_rows
from ..metrics.units import place
from ..sim.config import SimConfig
from . import EXPERIMENT_METRICS, aggregate_value

log = logging.getLogger(__name__)


def postprocess_final_poses(meshes: list, final_poses: np.ndarray, scale: float, config) -> np.ndarray:
    """(N, 7) final poses after resolving interpenetrations; parts with a NaN pose stay NaN
    and are left out of the simulation (they have no predicted place)."""
    from ..sim.postprocess import resolve_interpenetrations

    final_poses = np.asarray(final_poses, float)
    have = np.isfinite(final_poses).all(axis=1)
    out = np.full_like(final_poses, np.nan)
    if have.sum() == 0:
        return out
    if have.sum() == 1:  # nothing to collide with
        out[have] = final_poses[have]
        return out
    out[have] = resolve_interpenetrations([m for m, h in zip(meshes, have) if h], final_poses[have], config, scale=scale)
    return out


def postprocess_rows(before: pd.DataFrame, after: pd.DataFrame, n_moved_parts: int, mean_shift: float,
                     n_failed_assemblies: int = 0) -> pd.DataFrame:
    """(metric, value, n) rows: pa/sr before and after from two METRICS tables (static metrics),
    the share of parts the post-processing moved, their mean point shift (normalised units) and
    the share of assemblies whose post-processing blew up (their parts count as wrong after)."""
    n_asm = int(aggregate_value(before, "n_assemblies"))
    n_parts = int(aggregate_value(before, "n_parts"))
    rows = [
        {"metric": "pa_before", "value": aggregate_value(before, "pa"), "n": n_asm},
        {"metric": "pa_after", "value": aggregate_value(after, "pa"), "n": n_asm},
        {"metric": "sr_before", "value": aggregate_value(before, "sr"), "n": n_asm},
        {"metric": "sr_after", "value": aggregate_value(after, "sr"), "n": n_asm},
        {"metric": "moved_share", "value": n_moved_parts / n_parts if n_parts else float("nan"), "n": n_parts},
        {"metric": "mean_shift_moved", "value": mean_shift, "n": n_moved_parts},
        {"metric": "failed_share", "value": n_failed_assemblies / n_asm if n_asm else float("nan"), "n": n_asm},
    ]
    return pd.DataFrame(rows, columns=EXPERIMENT_METRICS.names)


def _resolve_job(job) -> tuple[np.ndarray, str | None]:
    """Post-processed (N, 7) final poses of one assembly, or NaN poses and the reason it failed."""
    root, aid, part_ids, final, scale, config = job
    record = Dataset(root).load(aid)
    meshes = dict(zip(record.part_ids, record.meshes))
    try:
        return postprocess_final_poses([meshes[p] for p in part_ids], final, scale, config), None
    except FloatingPointError as err:  # the simulator blew up: the parts have no post-processed place
        return np.full_like(np.asarray(final, float), np.nan), f"{aid}: {err}"


def mean_point_shift(points: np.ndarray, before: np.ndarray, after: np.ndarray, scale: float) -> np.ndarray:
    """(N,) mean displacement of each part's points (normalised units) between two (N, 7) poses."""
    shift = np.linalg.norm(place(points, after) - place(points, before), axis=-1).mean(axis=1)
    return scale * shift


def postprocess_table(dataset_root: str | Path, predictions: pd.DataFrame, variant: str, setting: str,
                      sim_cfg: SimConfig, cfg: MetricsConfig, seed: int, predictions_path: str = "",
                      moved_tolerance: float = 1e-4) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(metric, value, n) rows of PA / SR before and after post-processing, and the new final poses.

    Before: the evaluate stage's static metrics of the predictions. After: the
    same with every predicted final pose (k = T-1) replaced by its
    post-processed pose. A part moved by the post-processing when its points
    shift by more than `moved_tolerance` normalised units on average. Both over
    the simulated subset when ``sim_cfg.max_assemblies`` > 0 (it runs Newton on
    every assembly, as the simulate stage does).
    """
    dataset = Dataset(dataset_root)
    gts = in_subset(ground_truth(dataset, cfg.split), simulated_subset(dataset, sim_cfg, seed))
    pred = predictions[(predictions.variant == variant) & (predictions.setting == setting)]
    if pred.empty:
        raise ValueError(f"{predictions_path}: no predictions of {variant}/{setting}; run the predict stage for it")
    by_asm = dict(tuple(pred.groupby("assembly_id")))
    inputs = []
    for gt in gts:
        poses, steps, fails = part_trajectories(gt, by_asm.get(gt.assembly_id), "prediction", predictions_path, f"postprocess:{variant}/{setting}")
        for f in fails:
            log.info("%s/%s: %s", f["assembly_id"], f["part_id"], f["reason"])
        inputs.append((gt, poses, steps))
    jobs = [(str(dataset_root), gt.assembly_id, gt.part_ids, poses[:, -1], gt.scale, sim_cfg) for gt, poses, _ in inputs]
    bar = tqdm(total=len(jobs), desc=f"post-process {variant}/{setting}", unit="assembly")
    if sim_cfg.workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(sim_cfg.workers) as pool:
            resolved = []
            for r in pool.map(_resolve_job, jobs):
                resolved.append(r)
                bar.update(1)
    else:
        resolved = []
        for job in jobs:
            resolved.append(_resolve_job(job))
            bar.update(1)
    bar.close()
    reasons = [reason for _, reason in resolved if reason is not None]
    for reason in reasons:
        log.warning("post-processing failed, its parts count as wrong after: %s", reason)
    before, after, shifts, pose_rows = [], [], [], []
    T = None
    for (gt, poses, steps), (final, _) in zip(inputs, resolved):
        T = poses.shape[1]
        moved = poses.copy()
        moved[:, -1] = final
        pred_steps = steps if setting == "standard" else None
        before.append(evaluate_assembly(gt, poses, pred_steps, cfg))
        after.append(evaluate_assembly(gt, moved, pred_steps, cfg))
        have = np.isfinite(final).all(axis=1)
        shifts.append(mean_point_shift(gt.points[have], poses[have, -1], final[have], gt.scale) if have.any() else np.zeros(0))
        for i in np.flatnonzero(have):
            pose_rows.append({"variant": f"{variant}_postprocessed", "setting": setting, "assembly_id": gt.assembly_id,
                              "step": int(steps[i]), "k": T - 1, "part_id": gt.part_ids[i],
                              **dict(zip(schema.POSE_COLUMNS, map(float, final[i])))})
    shift = np.concatenate(shifts) if shifts else np.zeros(0)
    moved_parts = shift > moved_tolerance
    table = postprocess_rows(metric_rows(before, cfg, variant, setting, seed), metric_rows(after, cfg, variant, setting, seed),
                             int(moved_parts.sum()), float(shift[moved_parts].mean()) if moved_parts.any() else 0.0,
                             len(reasons))
    return table, pd.DataFrame(pose_rows, columns=schema.PREDICTIONS.names)
