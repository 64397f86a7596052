"""Inference on the test split in two settings, written as the PREDICTIONS table.

* ``standard``: the order model assigns each part a step (Hungarian on its
  scores), then the trajectory model predicts poses given that order. A part
  put at the wrong step is written at that step with its own part_id.
* ``gt_order``: the trajectory model gets the true order.

Pose-only models (``predict_trajectory`` false, ManualPA) predict the final
pose; their trajectory is the heuristic of ``baselines.heuristic``. The sanity
baselines (``baselines.sanity``) need no model: their final poses are fixed or
averaged over the training split, with the heuristic trajectory; in the
standard setting their order is a seeded random permutation. Poses are
written in metres, world frame (see ``models.data`` for the normalisation).
Parts are shuffled (seeded) before the order model so that ties can never
recover the stored order.
"""

from __future__ import annotations

import logging
import zlib

import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from ..baselines.heuristic import heuristic_trajectories
from ..baselines.sanity import MeanPoseTable, baseline_final_poses
from ..io import schema
from .data import Sample, collate, to_world
from .matching import hungarian_order

log = logging.getLogger(__name__)
SETTINGS = ("standard", "gt_order")


@torch.no_grad()
def predict_order(order_model, sample: Sample, seed: int, device="cpu") -> np.ndarray:
    """(N,) predicted step of each part (parts in the sample's stored order)."""
    n = sample.n_parts
    shuffle = np.random.default_rng([seed, zlib.crc32(sample.assembly_id.encode()), 1]).permutation(n)
    batch = collate([sample], device)
    batch["points"] = batch["points"][:, torch.as_tensor(shuffle)]
    batch["groups"] = batch["groups"][:, torch.as_tensor(shuffle)]
    scores = order_model.scores(order_model(batch), batch["mask"])[0].cpu().numpy()
    step_shuffled = hungarian_order(scores)  # step of shuffled part i
    step = np.empty(n, dtype=np.int64)
    step[shuffle] = step_shuffled
    return step


@torch.no_grad()
def predict_poses(trajectory_model, sample: Sample, step_of_part: np.ndarray, n_times: int, device="cpu") -> np.ndarray:
    """(N, T, 7) world-frame trajectories (metres) of the parts in stored order."""
    batch = collate([sample], device)
    out = trajectory_model(batch, torch.as_tensor(step_of_part, device=device)[None])[0].cpu().numpy()
    poses = to_world(out, sample.centre, sample.scale, sample.frame)
    if poses.shape[1] == n_times:
        return poses
    return heuristic_path(poses[:, -1], sample, step_of_part, n_times)


def heuristic_path(final_world: np.ndarray, sample: Sample, step_of_part: np.ndarray, n_times: int) -> np.ndarray:
    """Pose-only prediction: the heuristic path to each final pose; the part placed first is the stationary base."""
    return heuristic_trajectories(final_world, sample.canonical_points_metres(), n_times, stationary=step_of_part == 0)


def random_order(sample: Sample, seed: int) -> np.ndarray:
    """(N,) a seeded random step for each part: the sanity baselines' order in the standard setting."""
    return np.random.default_rng([seed, zlib.crc32(sample.assembly_id.encode()), 2]).permutation(sample.n_parts)


def prediction_rows(variant: str, setting: str, sample: Sample, step_of_part: np.ndarray, poses: np.ndarray) -> pd.DataFrame:
    n, T = poses.shape[:2]
    part_of_step = np.argsort(step_of_part)
    rows = []
    for step, part in enumerate(part_of_step):
        if not np.isfinite(poses[part]).all():
            log.warning("%s/%s/%s: non-finite pose for part %s", variant, setting, sample.assembly_id, sample.part_ids[part])
        for k in range(T):
            rows.append((variant, setting, sample.assembly_id, step, k, sample.part_ids[part], *poses[part, k]))
    return pd.DataFrame(rows, columns=schema.PREDICTIONS.names)


def predict_variant(variant: str, order_model, trajectory_model, samples: list[Sample], seed: int, device="cpu") -> pd.DataFrame:
    frames = []
    for sample in tqdm(samples, desc=f"predict {variant}", unit="assembly"):
        T = sample.trajectories.shape[1]
        gt = np.arange(sample.n_parts)
        predicted = predict_order(order_model, sample, seed, device)
        for setting, order in (("standard", predicted), ("gt_order", gt)):
            poses = predict_poses(trajectory_model, sample, order, T, device)
            frames.append(prediction_rows(variant, setting, sample, order, poses))
    return _table(variant, frames)


def predict_baseline(variant: str, kind: str, samples: list[Sample], train: list[Sample], seed: int) -> pd.DataFrame:
    """PREDICTIONS of a sanity baseline (``baselines.sanity``) in both settings."""
    table = MeanPoseTable(train) if kind == "mean_pose" else None
    frames = []
    for sample in tqdm(samples, desc=f"predict {variant}", unit="assembly"):
        T = sample.trajectories.shape[1]
        for setting, order in (("standard", random_order(sample, seed)), ("gt_order", np.arange(sample.n_parts))):
            final = to_world(baseline_final_poses(kind, sample, order, table), sample.centre, sample.scale, sample.frame)
            frames.append(prediction_rows(variant, setting, sample, order, heuristic_path(final, sample, order, T)))
    return _table(variant, frames)


def _table(variant: str, frames: list[pd.DataFrame]) -> pd.DataFrame:
    if not frames:
        raise ValueError(f"variant {variant}: no test assemblies to predict")
    table = pd.concat(frames, ignore_index=True)
    return table.astype({"step": "int32", "k": "int32"})
