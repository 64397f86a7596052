"""Training samples: one assembly's tensors in the manual's normalised frame, and padded batches.

Normalisation (``to_normalised`` / ``to_world``): metres are multiplied by the
assembly's ``scale`` (longest assembled side = 1), the world frame is moved so
that the centre of the assembled bounding box is the origin, and turned by the
manual frame's rotation M (``manuals.cameras.manual_frame``: about the up axis
by minus the manual camera's azimuth):

    p_n = M (p - c) s,   t_n = M (t - c) s,   q_n = m * q;   back: t = M^T t_n / s + c,  q = m^-1 * q_n

with m the quaternion of M. Why the turn: the manual's cameras are 90 degrees
apart about the up axis, so an assembly and its quarter turn give the same
diagrams, text (left/right are the camera's) and canonical point clouds; only
coordinates relative to the manual's camera are determined by the inputs.
Metrics and simulation take world poses (``to_world``).

c, s and M describe the assembly's frame and its manual (like the metrics'
normalisation), not its parts' poses, so they are given to the model at test
time as well.
"""

from __future__ import annotations

import logging
import zlib
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from ..features import token_pca
from ..features.cache import cache_path, load_cached
from ..geometry.transforms import apply_pose, quat_multiply, quat_normalize, quat_to_matrix
from ..io.dataset import AssemblyRecord, Dataset

log = logging.getLogger(__name__)


@dataclass
class Sample:
    assembly_id: str
    part_ids: list[str]  # step order
    points: torch.Tensor  # (N, P, 3) canonical frame, normalised units
    trajectories: torch.Tensor  # (N, T, 7) normalised
    groups: torch.Tensor  # (N,)
    image: torch.Tensor  # (N, K, C)
    text: torch.Tensor  # (N, E)
    visible: torch.Tensor  # (N,) bool
    centre: np.ndarray  # (3,) metres
    scale: float
    frame: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))  # (4,) world -> manual turn
    family: str = ""  # the generator family ("" for imports), for the mean-pose baseline
    kinds: list[str | None] | None = None  # generator part kinds, step order

    @property
    def n_parts(self) -> int:
        return len(self.part_ids)

    def canonical_points_metres(self) -> np.ndarray:
        """(N, P, 3) the parts' canonical points in metres (for the heuristic trajectory)."""
        return self.points.double().numpy() / self.scale


def assembled_centre(record: AssemblyRecord) -> np.ndarray:
    world = np.concatenate([apply_pose(p, pts) for p, pts in zip(record.final_poses(), record.points)])
    return 0.5 * (world.min(axis=0) + world.max(axis=0))


IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _conjugate(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def to_normalised(poses: np.ndarray, centre: np.ndarray, scale: float, frame: np.ndarray = IDENTITY) -> np.ndarray:
    """(..., 7) world poses (metres) -> the manual's normalised frame."""
    out = np.array(poses, dtype=float, copy=True)
    out[..., :4] = quat_normalize(quat_multiply(np.broadcast_to(frame, out[..., :4].shape), out[..., :4]))
    out[..., 4:] = ((out[..., 4:] - centre) * scale) @ quat_to_matrix(frame).T
    return out


def to_world(poses: np.ndarray, centre: np.ndarray, scale: float, frame: np.ndarray = IDENTITY) -> np.ndarray:
    """Inverse of ``to_normalised`` (quaternions normalised on the way)."""
    out = np.array(poses, dtype=float, copy=True)
    q = quat_normalize(out[..., :4])
    out[..., :4] = quat_normalize(quat_multiply(np.broadcast_to(_conjugate(frame), q.shape), q))
    out[..., 4:] = (out[..., 4:] @ quat_to_matrix(frame)) / scale + centre
    return out


def make_sample(record: AssemblyRecord, features: dict, n_points: int, seed: int, masked: bool,
                family: str = "") -> Sample:
    if features["part_ids"] != record.part_ids:
        raise ValueError(f"{record.assembly_id}: cached features list parts {features['part_ids']} but the dataset has "
                         f"{record.part_ids}; rerun the features stage")
    if features.get("manual_frame") is None:
        raise ValueError(f"{record.assembly_id}: cached features carry no manual frame (an older cache); "
                         "rerun the features stage")
    frame = np.asarray(features["manual_frame"], dtype=float)
    rng = np.random.default_rng([seed, zlib.crc32(record.assembly_id.encode())])
    P = record.points.shape[1]
    idx = rng.permutation(P)[:n_points] if P >= n_points else rng.choice(P, n_points, replace=True)
    centre = assembled_centre(record)
    return Sample(
        assembly_id=record.assembly_id,
        part_ids=list(record.part_ids),
        points=torch.tensor(record.points[:, idx] * record.scale, dtype=torch.float32),
        trajectories=torch.tensor(to_normalised(record.trajectories, centre, record.scale, frame), dtype=torch.float32),
        groups=torch.as_tensor(np.asarray(record.group_ids, dtype=np.int64)),
        image=features["image_masked" if masked else "image"],
        text=features["text"],
        visible=features["visible_masked" if masked else "visible"],
        centre=centre,
        scale=record.scale,
        frame=frame,
        family=family,
        kinds=list(record.kinds),
    )


def load_samples(dataset: Dataset, features_dir, split: str, n_points: int, seed: int, masked: bool,
                 max_parts: int | None = None, max_assemblies: int = 0) -> list[Sample]:
    """The split's samples (with `max_assemblies` > 0 a seeded subset of that many, the one the
    evaluate stage scores: ``metrics.max_assemblies``); an assembly with more than `max_parts`
    parts (``model.max_parts``) is left out with a warning naming it (``oversized``), never cut to fit."""
    from ..sim.config import subset_ids  # the one seeded-subset rule (simulation and evaluation share it)

    samples = []
    family = dataset.assemblies.set_index("assembly_id")["family"]
    projection = token_pca.load(features_dir)
    for a in tqdm(subset_ids(dataset.ids(split), max_assemblies, seed), desc=f"load {split}", unit="assembly", leave=False):
        record = dataset.load(a, meshes=False)
        if max_parts is not None and record.n_parts > max_parts:
            log.warning("%s", oversized(a, record.n_parts, max_parts))
            continue
        fam = family.get(a)
        features = load_cached(features_dir, a)
        if projection is not None:  # the tokens' leading principal components (features.pca_channels)
            key, shown = ("image_masked", "visible_masked") if masked else ("image", "visible")
            features = {**features, key: token_pca.project(projection, features[key], features[shown],
                                                           cache_path(features_dir, a))}
        samples.append(make_sample(record, features, n_points, seed, masked, "" if pd.isna(fam) else str(fam)))
    return samples


def nested_subset(samples: list[Sample], n: int, seed: int) -> list[Sample]:
    """The first `n` samples of a seeded shuffle (all when n <= 0 or n >= len): subsets for
    growing n are nested, so a data-scaling curve adds data without swapping any."""
    if n <= 0 or n >= len(samples):
        return samples
    order = np.random.default_rng([seed, 7]).permutation(len(samples))
    return [samples[i] for i in sorted(order[:n])]


def oversized(assembly_id: str, n_parts: int, max_parts: int) -> str:
    return (f"{assembly_id}: {n_parts} parts exceed model.max_parts = {max_parts}; skipped (raise model.max_parts "
            f"to include it; without a prediction it counts as failed)")


def collate(samples: list[Sample], device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """Pad to the largest N of the batch; ``mask`` (B, N) marks real parts/steps."""
    B, N = len(samples), max(s.n_parts for s in samples)
    P = samples[0].points.shape[1]
    T = samples[0].trajectories.shape[1]
    K, C = samples[0].image.shape[1:]
    E = samples[0].text.shape[1]
    batch = {
        "points": torch.zeros(B, N, P, 3),
        "trajectories": torch.zeros(B, N, T, 7),
        "groups": torch.full((B, N), -1, dtype=torch.long),
        "image": torch.zeros(B, N, K, C),  # float32 once here, not every forward
        "text": torch.zeros(B, N, E),
        "visible": torch.zeros(B, N, dtype=torch.bool),
        "mask": torch.zeros(B, N, dtype=torch.bool),
    }
    batch["trajectories"][..., 0] = 1.0  # identity quaternion in the padding
    for b, s in enumerate(samples):
        n = s.n_parts
        batch["points"][b, :n] = s.points
        batch["trajectories"][b, :n] = s.trajectories
        batch["groups"][b, :n] = s.groups
        batch["image"][b, :n] = s.image
        batch["text"][b, :n] = s.text
        batch["visible"][b, :n] = s.visible
        batch["mask"][b, :n] = True
    return {k: v.to(device) for k, v in batch.items()}
