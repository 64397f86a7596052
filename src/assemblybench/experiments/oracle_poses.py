"""Each part's true final pose with a variant's own approach (an experiment).

How do a model's trajectories fare in simulation where its final poses are right?
Every predicted step keeps its part and its approach, and its final pose becomes
the part's true one:

* ``predicted``: the predicted motion relative to the predicted final pose is
  carried onto the true final pose, at every time step (the same translation
  from the final pose, the same turn about the part's centre of mass;
  ``metrics.start_clearance.carried_start``);
* ``heuristic``: the paper's heuristic path (``baselines.heuristic``) from the
  true final poses, for a variant that predicts final poses only, computed on
  all of each part's points in the dataset.

With ``offset`` r > 0, every final pose but the first step's (the base) is the
true one translated by r times the assembly's longest side in a direction drawn
for that (assembly, step) from ``seed``, before the approach is carried onto it
or the heuristic path is computed from it: how precise must final poses be for
the simulator to accept them?

Meant for the GT-order setting, where step s places the part the truth places
at step s; the output is a predictions table for the simulate stage.
"""

from __future__ import annotations

import zlib

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..baselines.heuristic import heuristic_trajectories
from ..io import schema
from ..io.dataset import Dataset
from ..metrics.start_clearance import carried_start

APPROACHES = ("predicted", "heuristic")


def carried_onto(trajectory: np.ndarray, true_final: np.ndarray) -> np.ndarray:
    """(T, 7) `trajectory` moved so that it ends at `true_final`, its motion relative to its own
    last pose unchanged."""
    return np.stack([carried_start(pose, trajectory[-1], true_final) for pose in trajectory])


def offset_directions(assembly_id: str, n_steps: int, seed: int) -> np.ndarray:
    """(n_steps, 3) unit vectors, uniform on the sphere, the same for an assembly whatever else is drawn."""
    rng = np.random.default_rng([seed, zlib.crc32(assembly_id.encode())])
    v = rng.normal(size=(n_steps, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def onto_true_final(predictions: pd.DataFrame, dataset: Dataset, approach: str, offset: float = 0.0,
                    seed: int = 0) -> pd.DataFrame:
    """`predictions` (GT order) with every final pose the true one (displaced by `offset`, a share
    of the assembly size, after the first step) and the approach of `approach`."""
    if approach not in APPROACHES:
        raise ValueError(f"approach {approach!r}: choose one of {APPROACHES}")
    if not offset >= 0:
        raise ValueError(f"offset {offset}: a share of the assembly size, 0 or more")
    if set(predictions.setting) - {"gt_order"}:
        raise ValueError("oracle final poses need the gt_order setting, where each step places the true part of that step")
    frames = []
    groups = predictions.sort_values(["variant", "assembly_id", "step", "k"]).groupby(["variant", "assembly_id"], sort=True)
    for (_, aid), rows in tqdm(groups, total=groups.ngroups, desc="true final poses", unit="assembly"):
        record = dataset.load(aid, meshes=False)
        where = {pid: i for i, pid in enumerate(record.part_ids)}
        steps = [r for _, r in rows.groupby("step", sort=True)]
        order = [r.part_id.iloc[0] for r in steps]
        unknown = sorted(set(order) - set(where))
        if unknown:
            raise ValueError(f"predicted parts {unknown} are not in assembly {aid}; predict with this dataset")
        true_final = np.stack([record.trajectories[where[pid], -1] for pid in order])
        if offset > 0:
            true_final[1:, 4:] += offset / record.scale * offset_directions(aid, len(order), seed)[1:]
        if approach == "heuristic":
            stationary = np.arange(len(order)) == 0  # the part placed first is the base
            paths = heuristic_trajectories(true_final, [record.points[where[pid]] for pid in order],
                                           len(steps[0]), stationary=stationary)
        else:
            paths = [carried_onto(r[schema.POSE_COLUMNS].to_numpy(float), final) for r, final in zip(steps, true_final)]
        for r, path in zip(steps, paths):
            r = r.copy()
            r[schema.POSE_COLUMNS] = path
            frames.append(r)
    return pd.concat(frames).reset_index(drop=True)[schema.PREDICTIONS.names]
