"""Physics post-processing of predicted final poses (the paper's appendix on
"physics-aware or physics-in-the-loop"): every part is placed at its predicted
final pose as a free body with zero velocity, and the simulator pushes
interpenetrating parts apart for ``resolve_steps`` substeps over ``resolve_dt``
seconds (XPBD resolves penetrations as position constraints; nothing else
moves the parts since gravity is 0 and the velocities start at 0). Velocities
are zeroed after every substep, so parts only separate and never drift.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..geometry.transforms import quat_normalize
from .config import SimConfig, resolve_device
from .rollout import _body_q_to_pose, _MeshBank, _to_newton_transform, make_solver, scaled_pose, shape_config


def resolve_interpenetrations(
    meshes: list[trimesh.Trimesh], poses: np.ndarray, config: SimConfig, scale: float | None = None
) -> np.ndarray:
    """(N, 7) poses after the simulator has pushed overlapping parts apart.

    `meshes` are canonical-frame part meshes (metres), `poses` their (N, 7)
    predicted final poses; `scale` (metres -> normalised units) defaults to
    1 / the longest side of the posed assembly's bounding box.
    """
    import newton

    poses = np.asarray(poses, float)
    if len(meshes) != len(poses):
        raise ValueError(f"{len(meshes)} meshes but {len(poses)} poses")
    if not np.all(np.isfinite(poses)):
        raise ValueError("non-finite predicted pose; cannot post-process")
    if scale is None:
        from ..geometry.transforms import pose_to_matrix

        posed = [m.copy().apply_transform(pose_to_matrix(p)) for m, p in zip(meshes, poses)]
        scale = 1.0 / float(np.max(np.ptp(trimesh.util.concatenate(posed).bounds, axis=0)))
    f = config.unit_length * scale
    device = resolve_device(config.device)
    builder = newton.ModelBuilder(gravity=(0.0, 0.0, 0.0))
    cfg = shape_config(config)
    bank = _MeshBank(config, device)
    bodies = []
    for mesh, pose in zip(meshes, poses):
        body = builder.add_body(xform=_to_newton_transform(scaled_pose(pose, f)))
        builder.add_shape_mesh(body, mesh=bank.get(mesh, f)[0], cfg=cfg)
        bodies.append(body)
    model = builder.finalize(device=device)
    solver = make_solver(model, config)
    pipeline = newton.CollisionPipeline(model, deterministic=config.deterministic_contacts)
    contacts = pipeline.contacts()
    s0, s1 = model.state(), model.state()
    h = config.resolve_dt / config.resolve_steps
    for step in range(config.resolve_steps):
        s0.clear_forces()
        if step % config.collide_every == 0:
            pipeline.collide(s0, contacts)
        solver.step(s0, s1, None, contacts, h)
        s0, s1 = s1, s0
        s0.body_qd.zero_()
    out = _body_q_to_pose(s0.body_q.numpy()[bodies])
    out[:, 4:] /= f
    out[:, :4] = quat_normalize(out[:, :4])
    if not np.all(np.isfinite(out)):
        raise FloatingPointError("interpenetration post-processing produced non-finite poses")
    return out
