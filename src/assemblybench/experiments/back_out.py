"""Back an intersecting commanded start out along its own approach (an experiment).

The paper's protocol starts a rollout at the first pose of the predicted
trajectory, among the parts of earlier steps at their predicted final poses. A
start that intersects them is pushed out by contact at once and the rollout
mostly blows up, so the simulated metrics of an imprecise model count its
intersecting starts before anything else. This experiment asks what is left
when the start alone is repaired: each start closer than `margin` to an earlier
part (FCL on the exact meshes, ``metrics.start_clearance.gap``) is moved along
the part's own approach, u = (first position - final position) / its length
(+z where the part hardly moves), by the first multiple of `step` that clears
the margin (at most `max_distance`). The shift d fades linearly to 0 over the
trajectory, so the final pose and the approach's direction stay as predicted:

    t_k' = t_k + (1 - k / (T - 1)) d u,   q_k' = q_k,   k = 0..T-1

Lengths are normalised units (the assembly's longest side = 1). Earlier parts
stand at the predicted final poses, as in ``sim.tasks.assembly_tasks``; the part
placed first has nothing to clear. The simulator and the metrics are the
default's: the result is a predictions table for the simulate stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import pandas as pd
from tqdm import tqdm

from ..baselines.fcl_scene import bvh_model, fcl_transform
from ..io import schema
from ..io.dataset import Dataset
from ..metrics.start_clearance import gap

UP = np.array([0.0, 0.0, 1.0])
MOVES = ["variant", "setting", "assembly_id", "step", "part_id", "start_gap", "moved_by", "cleared"]


@dataclass(frozen=True)
class BackOut:
    margin: float = 0.01  # the clearance a start needs, share of the assembly's longest side
    step: float = 0.02  # the search's increment
    max_distance: float = 1.0  # the farthest a start is moved

    def __post_init__(self):
        if not (0 <= self.margin and 0 < self.step <= self.max_distance):
            raise ValueError(f"back-out settings {self}: need margin >= 0 and 0 < step <= max_distance")


def approach_direction(trajectory: np.ndarray, scale: float) -> np.ndarray:
    """Unit vector from the final position to the first one; +z where they are within 0.1 %."""
    offset = trajectory[0, 4:] - trajectory[-1, 4:]
    length = np.linalg.norm(offset)
    return offset / length if length * scale > 1e-3 else UP


def shifted(trajectory: np.ndarray, distance: float, direction: np.ndarray) -> np.ndarray:
    """The trajectory with its start moved by `distance` along `direction`, fading to 0 at the end."""
    fade = 1.0 - np.arange(len(trajectory)) / max(len(trajectory) - 1, 1)
    out = trajectory.copy()
    out[:, 4:] += fade[:, None] * distance * direction[None]
    return out


def clearance(model: fcl.BVHModel, pose: np.ndarray, placed: list[fcl.CollisionObject], scale: float) -> float:
    """Normalised distance of the part `model` at `pose` to the nearest placed part; 0 where it
    touches or intersects one."""
    moving = fcl.CollisionObject(model, fcl_transform(pose))
    return scale * min(gap(moving, other) for other in placed)


def back_out_assembly(rows: pd.DataFrame, meshes: dict, scale: float, settings: BackOut) -> tuple[pd.DataFrame, list[dict]]:
    """One (variant, setting, assembly)'s prediction rows with every intersecting start backed
    out, and one MOVES record per step that has earlier parts to clear."""
    models = {pid: bvh_model(meshes[pid]) for pid in rows.part_id.unique()}
    placed: list[fcl.CollisionObject] = []
    frames, moves = [], []
    for step, r in rows.sort_values(["step", "k"]).groupby("step", sort=True):
        r = r.copy()
        part_id = r.part_id.iloc[0]
        trajectory = r[schema.POSE_COLUMNS].to_numpy(float)
        usable = bool(np.isfinite(trajectory).all())
        if placed and usable:
            before = after = clearance(models[part_id], trajectory[0], placed, scale)
            moved_by = 0.0
            if before < settings.margin:
                direction = approach_direction(trajectory, scale)
                n_steps = int(np.floor(settings.max_distance / settings.step + 1e-9))
                for j in range(1, n_steps + 1):  # the first multiple of the step that clears the margin
                    moved_by = j * settings.step
                    candidate = shifted(trajectory, moved_by / scale, direction)
                    after = clearance(models[part_id], candidate[0], placed, scale)
                    if after >= settings.margin:
                        break
                trajectory = candidate
                r[schema.POSE_COLUMNS] = trajectory
            moves.append({"variant": r.variant.iloc[0], "setting": r.setting.iloc[0], "assembly_id": r.assembly_id.iloc[0],
                          "step": int(step), "part_id": part_id, "start_gap": before, "moved_by": moved_by,
                          "cleared": bool(after >= settings.margin)})
        frames.append(r)
        if usable:
            placed.append(fcl.CollisionObject(models[part_id], fcl_transform(trajectory[-1])))
    return pd.concat(frames), moves


def back_out_predictions(predictions: pd.DataFrame, dataset: Dataset, settings: BackOut) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every (variant, setting, assembly) of `predictions` backed out: (PREDICTIONS, MOVES)."""
    frames, moves = [], []
    groups = predictions.groupby(["variant", "setting", "assembly_id"], sort=True)
    for (_, _, aid), rows in tqdm(groups, total=groups.ngroups, desc="back out starts", unit="assembly"):
        record = dataset.load(aid)
        unknown = sorted(set(rows.part_id) - set(record.part_ids))
        if unknown:
            raise ValueError(f"predicted parts {unknown} are not in assembly {aid}; predict with this dataset")
        frame, assembly_moves = back_out_assembly(rows, dict(zip(record.part_ids, record.meshes)), record.scale, settings)
        frames.append(frame)
        moves += assembly_moves
    out = pd.concat(frames).sort_values(["variant", "setting", "assembly_id", "step", "k"]).reset_index(drop=True)
    return out[schema.PREDICTIONS.names], pd.DataFrame(moves, columns=MOVES)
