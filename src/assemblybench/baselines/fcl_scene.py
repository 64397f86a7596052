"""Exact mesh-against-mesh collision of one moving part among fixed parts (python-fcl).

A classical motion planner asks one question many thousand times: does the
moving part, at pose (q, t), intersect any fixed part? Here every part is a
python-fcl ``BVHModel`` of its triangle mesh (an OBB tree), the fixed parts sit
in a ``DynamicAABBTreeCollisionManager`` at their fixed poses, and a query
moves the moving part's collision object and collides it with the manager.

There is no tolerance: two parts collide when any triangle of one intersects
any triangle of the other. (FCL tests surfaces, so a part wholly inside another
is not reported; a planner cannot get there from a free start without crossing
a surface at some checked state, provided its checking resolution is finer than
the walls, see ``classical.ClassicalConfig.resolution_rel``.)
"""

from __future__ import annotations

import fcl
import numpy as np
import trimesh


def bvh_model(mesh: trimesh.Trimesh) -> fcl.BVHModel:
    """An FCL bounding-volume hierarchy of `mesh`'s triangles (mesh frame)."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) == 0:
        raise ValueError("mesh has no triangles; an FCL model needs at least one")
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(vertices, faces)
    model.endModel()
    return model


def fcl_transform(pose: np.ndarray) -> fcl.Transform:
    """FCL transform of a pose (qw, qx, qy, qz, tx, ty, tz); the quaternion is normalised."""
    pose = np.asarray(pose, dtype=np.float64)
    q = pose[:4] / np.linalg.norm(pose[:4])
    return fcl.Transform(q, pose[4:7])


class MeshScene:
    """Fixed parts at fixed poses and one moving part whose pose is queried.

    `fixed` is a list of (BVH model, pose) pairs, `moving` the moving part's BVH
    model in its own (canonical) frame. ``in_collision(pose)`` is True when the
    moving part at `pose` intersects a fixed part.
    """

    def __init__(self, fixed: list[tuple[fcl.BVHModel, np.ndarray]], moving: fcl.BVHModel):
        self._fixed_objects = [fcl.CollisionObject(model, fcl_transform(pose)) for model, pose in fixed]
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if self._fixed_objects:
            self._manager.registerObjects(self._fixed_objects)
            self._manager.setup()
        self._moving = fcl.CollisionObject(moving, fcl.Transform())
        self._request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
        self.n_checks = 0

    @property
    def n_fixed(self) -> int:
        return len(self._fixed_objects)

    def in_collision_qt(self, q_wxyz, t) -> bool:
        """Collision test with the moving part at rotation `q_wxyz` (unit quaternion) and translation `t`."""
        self.n_checks += 1
        if not self._fixed_objects:
            return False
        self._moving.setTransform(fcl.Transform(np.asarray(q_wxyz, np.float64), np.asarray(t, np.float64)))
        data = fcl.CollisionData(request=self._request)
        self._manager.collide(self._moving, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def in_collision(self, pose: np.ndarray) -> bool:
        """Collision test with the moving part at `pose` (qw, qx, qy, qz, tx, ty, tz)."""
        pose = np.asarray(pose, dtype=np.float64)
        return self.in_collision_qt(pose[:4] / np.linalg.norm(pose[:4]), pose[4:7])
