"""Is each moving part's first commanded pose clear of the parts placed before it?

A rollout (``sim.rollout``) starts the moving part at the first pose of its
trajectory, among the parts of earlier steps fixed at their final poses. A start
that intersects them is no motion the simulator can execute: contact pushes the
part out at once, mostly far beyond its command, and the rollout is flagged as
blown up. The true trajectories start clear, since the planner's disassembly
ends once the part is free; a predicted start is clear only where it and the
earlier parts' final poses are accurate to within that clearance. The gap
tells a rollout that failed at its start from one that failed on its way.

Gap, normalised units (the assembly's longest side = 1): the smallest distance
between the moving part's mesh at its start pose and the mesh of any earlier
part at its final pose, 0 where their triangles touch or intersect: such a
start intersects. No depth is given for those: FCL's penetration depths of
triangle meshes are not depths (two unit cubes touching face to face report
1.0). FCL tests surfaces, so a part wholly inside another reads as clear.

A predicted start can intersect because its approach (the motion from the final
pose back to the start) is short or aimed wrong, or because the final poses it
starts from are off. ``decomposed_start_gaps`` tells the two apart: the
predicted approach carried to the true final pose among the true assembly, and
the true approach carried to the predicted final pose among the predicted one.
"""

from __future__ import annotations

from collections.abc import Sequence

import fcl
import numpy as np
import trimesh

from ..baselines.fcl_scene import bvh_model, fcl_transform
from ..geometry.transforms import quat_multiply, quat_normalize


def gap(moving: fcl.CollisionObject, fixed: fcl.CollisionObject) -> float:
    """Distance between two posed meshes; 0 where they touch or intersect."""
    if fcl.collide(moving, fixed, fcl.CollisionRequest(), fcl.CollisionResult()):
        return 0.0
    distance = fcl.DistanceResult()
    fcl.distance(moving, fixed, fcl.DistanceRequest(), distance)
    return float(distance.min_distance)


def start_gaps(meshes: Sequence[trimesh.Trimesh], trajectories: np.ndarray, steps: np.ndarray, scale: float) -> np.ndarray:
    """(N,) gap of each part's first pose to the parts of earlier steps at their last poses.

    meshes in each part's canonical frame, trajectories (N, T, 7) in metres
    (world frame), steps (N,) the step at which each part is placed (NaN: not
    placed), scale metres -> normalised units. NaN for a part without finite
    poses and for the part placed first (nothing to collide with).
    """
    trajectories = np.asarray(trajectories, float)
    steps = np.asarray(steps, float)
    if not (len(meshes) == len(trajectories) == len(steps)):
        raise ValueError(f"{len(meshes)} meshes, {len(trajectories)} trajectories and {len(steps)} steps; one each per part")
    usable = np.flatnonzero(np.isfinite(trajectories).all(axis=(1, 2)) & np.isfinite(steps))
    models = {i: bvh_model(meshes[i]) for i in usable}
    gaps = np.full(len(meshes), np.nan)
    for i in usable:
        earlier = [j for j in usable if steps[j] < steps[i]]
        if not earlier:
            continue
        moving = fcl.CollisionObject(models[i], fcl_transform(trajectories[i, 0]))
        gaps[i] = scale * min(gap(moving, fcl.CollisionObject(models[j], fcl_transform(trajectories[j, -1])))
                              for j in earlier)
    return gaps


def carried_start(start: np.ndarray, final: np.ndarray, onto: np.ndarray) -> np.ndarray:
    """The start a part gets when the motion from `final` back to `start` (7-vectors, world
    frame) is carried to the pose `onto`: the same translation, and the same rotation about
    the part's own origin (its centre of mass)."""
    start, final, onto = (np.asarray(x, float) for x in (start, final, onto))
    conj = final[:4] * np.array([1.0, -1.0, -1.0, -1.0])
    turn = quat_multiply(start[:4], conj)  # the world-frame rotation from final to start
    return np.concatenate([quat_normalize(quat_multiply(turn, onto[:4])), onto[4:] + start[4:] - final[4:]])


def decomposed_start_gaps(meshes: Sequence[trimesh.Trimesh], predicted: np.ndarray, steps: np.ndarray,
                          true: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(N,) start gaps of two counterfactual starts (``start_gaps``'s arguments; `true` the (N, T, 7)
    true trajectories in true step order):

    * approach: each part's predicted approach started from its true final pose, the parts of
      earlier true steps at their true final poses: does the predicted motion clear the true
      assembly?
    * pose: the true approach started from the predicted final pose, the parts of earlier
      predicted steps at their predicted final poses: do the predicted poses leave room for the
      true motion?

    A part without finite predicted poses is NaN in both (as in ``start_gaps``).
    """
    predicted, true = np.asarray(predicted, float), np.asarray(true, float)
    usable = np.isfinite(predicted).all(axis=(1, 2))
    approach = true[:, [0, -1]].copy()  # every part stands in the true assembly, predicted or not
    pose = np.full((len(true), 2, 7), np.nan)
    for i in np.flatnonzero(usable):
        approach[i, 0] = carried_start(predicted[i, 0], predicted[i, -1], true[i, -1])
        pose[i] = [carried_start(true[i, 0], true[i, -1], predicted[i, -1]), predicted[i, -1]]
    approach_gaps = start_gaps(meshes, approach, np.arange(len(true), dtype=float), scale)
    approach_gaps[~usable] = np.nan
    return approach_gaps, start_gaps(meshes, pose, steps, scale)
