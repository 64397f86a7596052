"""Sanity baselines: final poses without a model, to show what learning adds.

Both predict in the models' target frame (normalised, manual frame: ``models.data``),
so they face the same task as the learned models:

* ``origin_identity``: every part at the centre of the normalised assembly, its
  canonical frame unrotated (pose (1, 0, 0, 0, 0, 0, 0)).
* ``mean_pose``: each part at the mean final pose, over the training split, of the
  parts with the same family and kind; where no training part has that kind, of the
  parts of the same family at the same step; then of any part at that step; then
  the origin. The mean rotation is the principal eigenvector of sum q q^T
  (Markley's quaternion average, blind to the sign of q).

Their trajectories are the heuristic of ``baselines.heuristic``, as for the
pose-only models.
"""

from __future__ import annotations

from collections import defaultdict
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..models.data import Sample

BASELINES = ("origin_identity", "mean_pose")
IDENTITY_POSE = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def mean_rotation(quaternions: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions -> their average (w >= 0)."""
    q = np.asarray(quaternions, float)
    _, vectors = np.linalg.eigh(q.T @ q)
    mean = vectors[:, -1]
    return mean if mean[0] >= 0 else -mean


def mean_pose(poses: np.ndarray) -> np.ndarray:
    """(n, 7) poses -> (7,) mean translation and average rotation."""
    poses = np.asarray(poses, float)
    return np.concatenate([mean_rotation(poses[:, :4]), poses[:, 4:].mean(axis=0)])


class MeanPoseTable:
    """Mean normalised final poses of the training parts, by (family, kind), (family, step) and step."""

    def __init__(self, train: list[Sample]):
        if not train:
            raise ValueError("mean_pose baseline: no training assemblies to average over")
        groups: dict[tuple, list[np.ndarray]] = defaultdict(list)
        for sample in train:
            finals = sample.trajectories[:, -1].double().numpy()
            kinds = sample.kinds or [None] * sample.n_parts
            for step, (pose, kind) in enumerate(zip(finals, kinds)):
                if kind is not None:
                    groups[("kind", sample.family, kind)].append(pose)
                groups[("family_step", sample.family, step)].append(pose)
                groups[("step", step)].append(pose)
        self.means = {key: mean_pose(np.stack(poses)) for key, poses in groups.items()}

    def pose(self, family: str, kind: str | None, step: int) -> np.ndarray:
        for key in (("kind", family, kind), ("family_step", family, step), ("step", step)):
            if key in self.means:
                return self.means[key]
        return IDENTITY_POSE


def baseline_final_poses(kind: str, sample: Sample, step_of_part: np.ndarray,
                         table: MeanPoseTable | None = None) -> np.ndarray:
    """(N, 7) normalised final poses of the sample's parts (stored order) given the step of each."""
    if kind == "origin_identity":
        return np.repeat(IDENTITY_POSE[None], sample.n_parts, axis=0)
    if kind == "mean_pose":
        if table is None:
            raise ValueError("mean_pose baseline needs the training split's MeanPoseTable")
        kinds = sample.kinds or [None] * sample.n_parts
        return np.stack([table.pose(sample.family, kinds[p], int(step_of_part[p])) for p in range(sample.n_parts)])
    raise ValueError(f"unknown baseline {kind!r}; known: {list(BASELINES)}")
