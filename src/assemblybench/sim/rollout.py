"""Roll out predicted assembly steps in Newton, the paper's protocol.

One step = the parts of earlier steps fixed at their (predicted) final poses,
and the moving part placed at the first pose of its predicted trajectory. For
each of the T - 1 intervals the moving part's velocity is *set* to the finite
difference of the trajectory,

    v_k = (c_{k+1} - c_k) / dt,   w_k = log(R_{k+1} R_k^T) / dt   (world frame),

with c the centre of mass in the world, and the simulator runs ``dt``; contacts
may stop or deflect the part, and the next interval starts from wherever it
ended (the commanded velocity is not corrected for the deviation). The pose at
the end of each interval is recorded (k = 0 is the start pose).

Solver: ``SolverXPBD`` (contacts as position constraints, ``mu = 0``), chosen
over ``SolverSemiImplicit`` with the paper's ``ke = 1e5``, ``kd = 1000`` (at
the scaled units) on correctness and speed. On a 28 mm peg / 30 mm hole and
the AutoMate 00007 plug (CPU, 60 substeps), both insert the straight and the
0.5 mm-offset peg and the true plug path; but a peg 5 mm off axis, which must
rest on the block's top face (45 mm short), ended 46.7 mm short with XPBD and
5.2 mm short with SemiImplicit (penalty forces pushed it into the hole), and
the plug 5 mm off axis ended 13.3 mm short with XPBD and 2.2 mm short with
SemiImplicit (pressed through the socket's rim). SemiImplicit also took 2-7x
longer per rollout (11-37 s against 5-6 s). Newton's
body velocity ``body_qd`` is (linear velocity of the centre of mass, angular
velocity), both world frame; ``body_q`` is the pose of the body's frame. Our
canonical frames have their origin at the centre of mass, so the two coincide,
but the conversion below handles any offset ``model.body_com``. The
penalty solver ``SolverSemiImplicit`` with the paper's ``ke``/``kd`` is
selectable (``solver: semi_implicit``) for comparison; see ``bench.py``.

Inertia: with the part's true inertia tensor, a free body given a constant
angular velocity about a non-principal axis precesses (Newton integrates the
gyroscopic term), so even a collision-free rotation drifted 0.24 degrees per
interval from the command (2.6 degrees over a 90-degree turn of a 2 x 4 x 8 cm
box). With ``isotropic_inertia`` (default) the moving part's inertia is
replaced by trace(I)/3 times the identity (same mass, same mean rotational
inertia), which makes free motion follow the command exactly; only how a
collision turns the part changes.

Units: coordinates are multiplied by ``unit_length * scale`` (the assembly's
longest side becomes ``unit_length`` = 10) before simulation and divided after.

Substeps: a rollout runs ``substeps`` substeps per interval unless a vertex of
the moving part would move more than ``max_substep_motion`` in one substep on
some interval; then every interval of that rollout gets the smallest multiple
of ``substeps`` that keeps it below the limit. Time and commanded velocities
are unchanged (only the integration is finer), and a rollout's substep count
depends only on its own trajectory, so a world gives the same result alone or
in a batch.

Blow-ups (non-finite pose, a pose far outside the scene, or an interval's
motion far beyond what was commanded) end the rollout: the remaining poses
repeat the last finite one and ``blown_up`` is set with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from ..geometry.transforms import pose_to_matrix, quat_normalize
from .collision_mesh import collision_mesh
from .config import SimConfig, resolve_device


@dataclass
class RolloutTask:
    """One assembly step to execute."""

    fixed_meshes: list[trimesh.Trimesh]  # canonical frames, metres
    fixed_poses: np.ndarray  # (F, 7)
    moving_mesh: trimesh.Trimesh  # canonical frame, metres
    trajectory: np.ndarray  # (T, 7) predicted poses, world frame, metres
    scale: float  # metres -> normalised units (assembly's longest side = 1)
    key: tuple = ()  # caller's identifier, carried into the result


@dataclass
class RolloutResult:
    executed: np.ndarray  # (T, 7) poses, k = 0 is the start pose
    contact: np.ndarray  # (T,) bool; contact[k] for the interval ending at k (contact[0] = False)
    blown_up: bool
    reason: str | None
    substeps: int  # substeps per interval actually used
    collision_hausdorff: float  # metres, largest decimation error among the scene's meshes
    key: tuple = ()
    info: dict = field(default_factory=dict)


# ---------------------------------------------------------------- kinematics


def _pose_R_t(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    M = pose_to_matrix(np.asarray(poses, float))
    return M[..., :3, :3], M[..., :3, 3]


def commanded_velocities(trajectory: np.ndarray, dt: float, com_local: np.ndarray) -> np.ndarray:
    """(T-1, 6) [v_com, omega] world frame for each interval of a (T, 7) trajectory."""
    R, t = _pose_R_t(trajectory)
    com = t + R @ com_local
    v = (com[1:] - com[:-1]) / dt
    rel = Rotation.from_matrix(np.einsum("kij,klj->kil", R[1:], R[:-1]))  # R_{k+1} R_k^T
    w = rel.as_rotvec() / dt
    return np.concatenate([v, w], axis=1)


def vertex_motion(points: np.ndarray, trajectory: np.ndarray) -> np.ndarray:
    """(T-1,) largest displacement of any of `points` (canonical frame) over each interval."""
    R, t = _pose_R_t(trajectory)
    world = np.einsum("kij,nj->kni", R, points) + t[:, None, :]
    return np.linalg.norm(world[1:] - world[:-1], axis=-1).max(axis=1)


def substeps_for(points_sim: np.ndarray, trajectory_sim: np.ndarray, config: SimConfig) -> int:
    """Smallest multiple of ``config.substeps`` keeping per-substep vertex motion under the limit."""
    if len(trajectory_sim) < 2:
        return config.substeps
    worst = float(vertex_motion(points_sim, trajectory_sim).max())
    factor = max(1, int(np.ceil(worst / (config.substeps * config.max_substep_motion))))
    return config.substeps * factor


def _to_newton_transform(pose: np.ndarray):
    import warp as wp

    q = quat_normalize(pose[:4])
    return wp.transform(wp.vec3(*pose[4:7]), wp.quat(q[1], q[2], q[3], q[0]))


def _body_q_to_pose(body_q: np.ndarray) -> np.ndarray:
    """Newton's (px, py, pz, qx, qy, qz, qw) -> our (qw, qx, qy, qz, tx, ty, tz)."""
    body_q = np.asarray(body_q, float)
    return np.concatenate([body_q[..., 6:7], body_q[..., 3:6], body_q[..., :3]], axis=-1)


def scaled_pose(pose: np.ndarray, factor: float) -> np.ndarray:
    out = np.array(pose, float, copy=True)
    out[..., 4:] *= factor
    return out


# ---------------------------------------------------------------- Newton scene


def shape_config(config: SimConfig):
    import newton

    return newton.ModelBuilder.ShapeConfig(
        density=config.density,
        ke=config.ke,
        kd=config.kd,
        kf=config.effective_kf,
        ka=config.ka,
        mu=config.effective_mu,
        restitution=config.restitution,
        margin=config.thickness,
        gap=config.gap,
    )


class _MeshBank:
    """newton.Mesh objects shared by every world that uses the same (mesh, scale)."""

    def __init__(self, config: SimConfig):
        self.config = config
        self.meshes: dict = {}
        self.hausdorff: dict = {}

    def get(self, mesh: trimesh.Trimesh, factor: float):
        import newton

        cm = collision_mesh(mesh, self.config.max_triangles, self.config.max_decimation_error)
        key = (id(cm), float(factor))
        if key not in self.meshes:
            self.meshes[key] = newton.Mesh(
                (cm.vertices * factor).astype(np.float32), cm.faces.reshape(-1).astype(np.int32)
            )
        return self.meshes[key], cm


def make_solver(model, config: SimConfig):
    import newton

    if config.solver == "xpbd":
        return newton.solvers.SolverXPBD(model, iterations=config.xpbd_iterations)
    if config.solver == "semi_implicit":
        return newton.solvers.SolverSemiImplicit(model)
    raise ValueError(f"sim.solver: unknown solver {config.solver!r}; use 'xpbd' or 'semi_implicit'")


def _contact_kernel():
    import warp as wp

    @wp.kernel
    def mark_contacts(
        count: wp.array(dtype=wp.int32),
        shape0: wp.array(dtype=wp.int32),
        shape1: wp.array(dtype=wp.int32),
        point0: wp.array(dtype=wp.vec3),
        point1: wp.array(dtype=wp.vec3),
        normal: wp.array(dtype=wp.vec3),
        margin0: wp.array(dtype=wp.float32),
        margin1: wp.array(dtype=wp.float32),
        shape_body: wp.array(dtype=wp.int32),
        body_q: wp.array(dtype=wp.transform),
        tolerance: float,
        flags: wp.array(dtype=wp.int32),
    ):
        tid = wp.tid()
        if tid >= count[0]:
            return
        sa = shape0[tid]
        sb = shape1[tid]
        if sa < 0 or sb < 0:
            return
        ba = shape_body[sa]
        bb = shape_body[sb]
        xa = wp.transform_identity()
        xb = wp.transform_identity()
        if ba >= 0:
            xa = body_q[ba]
        if bb >= 0:
            xb = body_q[bb]
        pa = wp.transform_point(xa, point0[tid])
        pb = wp.transform_point(xb, point1[tid])
        d = wp.dot(normal[tid], pb - pa) - margin0[tid] - margin1[tid]
        if d < tolerance:
            if ba >= 0:
                flags[ba] = 1
            if bb >= 0:
                flags[bb] = 1

    return mark_contacts


_KERNELS: dict = {}


def mark_contacts_kernel():
    if "contacts" not in _KERNELS:
        _KERNELS["contacts"] = _contact_kernel()
    return _KERNELS["contacts"]


# ---------------------------------------------------------------- rollouts


def rollout(task: RolloutTask, config: SimConfig) -> RolloutResult:
    """One rollout in a model of its own."""
    return rollout_batch([task], config)[0]


def rollout_batch(
    tasks: list[RolloutTask], config: SimConfig, progress=None, cuda_graph: bool = False
) -> list[RolloutResult]:
    """Many independent rollouts; tasks with the same substep count share one Newton model
    (one world each, at most ``config.batch_size`` per model). Results are in task order.

    `progress`: optional callable(n_done) called after each model's rollouts finish.
    `cuda_graph`: on CUDA, replay each interval's kernels as a captured CUDA graph (no effect on CPU;
    off by default until GPU results with graphs have been compared with those without, see gpu_bench).
    """
    prepared = [_prepare(task, config) for task in tasks]
    results: list[RolloutResult | None] = [None] * len(tasks)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, p in enumerate(prepared):
        if p["error"] is not None:
            results[i] = _failed(tasks[i], p["error"])
            continue
        groups.setdefault((p["substeps"], p["T"]), []).append(i)
    for (n_sub, T), members in sorted(groups.items()):
        for start in range(0, len(members), config.batch_size):
            chunk = members[start : start + config.batch_size]
            for i, res in zip(chunk, _run_worlds([prepared[i] for i in chunk], n_sub, T, config, cuda_graph)):
                res.key = tasks[i].key
                results[i] = res
            if progress is not None:
                progress(len(chunk))
    return results  # type: ignore[return-value]


def _failed(task: RolloutTask, reason: str) -> RolloutResult:
    traj = np.asarray(task.trajectory, float)
    T = len(traj)
    executed = np.repeat(traj[:1], T, axis=0) if np.all(np.isfinite(traj[:1])) else np.full((T, 7), np.nan)
    return RolloutResult(executed, np.zeros(T, bool), True, reason, 0, 0.0, task.key)


def _prepare(task: RolloutTask, config: SimConfig) -> dict:
    traj = np.asarray(task.trajectory, float)
    if traj.ndim != 2 or traj.shape[1] != 7 or len(traj) < 1:
        return {"error": f"trajectory has shape {traj.shape}; expected (T, 7)"}
    if not np.all(np.isfinite(traj)) or not np.all(np.isfinite(task.fixed_poses)):
        return {"error": "non-finite pose in the prediction"}
    quats = np.concatenate([traj[:, :4], np.asarray(task.fixed_poses, float).reshape(-1, 7)[:, :4]])
    if np.any(np.linalg.norm(quats, axis=1) < 1e-6):
        return {"error": "zero quaternion in the prediction"}
    if not (np.isfinite(task.scale) and task.scale > 0):
        return {"error": f"assembly scale {task.scale} is not positive"}
    factor = config.unit_length * task.scale
    traj_sim = scaled_pose(traj, factor)
    traj_sim[:, :4] = quat_normalize(traj_sim[:, :4])
    moving = collision_mesh(task.moving_mesh, config.max_triangles, config.max_decimation_error)
    verts_sim = moving.vertices * factor
    # the scene's extent, for the "far outside" test
    pts = [verts_sim @ pose_to_matrix(p)[:3, :3].T + p[4:] for p in traj_sim[[0, -1]]]
    for mesh, pose in zip(task.fixed_meshes, np.asarray(task.fixed_poses, float)):
        radius = float(np.linalg.norm(mesh.vertices, axis=1).max()) * factor
        pts.append(scaled_pose(pose, factor)[4:] + radius * np.array([[-1.0, -1, -1], [1, 1, 1]]))
    allpts = np.concatenate(pts)
    centre = 0.5 * (allpts.min(0) + allpts.max(0))
    size = float(np.linalg.norm(allpts.max(0) - allpts.min(0)))
    part_size = float(np.linalg.norm(np.ptp(verts_sim, axis=0)))
    return {
        "error": None,
        "task": task,
        "factor": factor,
        "traj_sim": traj_sim,
        "T": len(traj),
        "substeps": substeps_for(verts_sim, traj_sim, config),
        "verts_sim": verts_sim,
        "commanded_motion": vertex_motion(verts_sim, traj_sim) if len(traj) > 1 else np.zeros(0),
        "scene_centre": centre,
        "scene_size": size,
        "part_size": part_size,
    }


def _build_model(prepared: list[dict], config: SimConfig, device: str):
    import newton

    builder = newton.ModelBuilder(gravity=(0.0, 0.0, -config.gravity))
    cfg = shape_config(config)
    bank = _MeshBank(config)
    bodies, hausdorff = [], []
    for p in prepared:
        task, f = p["task"], p["factor"]
        worst = 0.0
        builder.begin_world()
        for mesh, pose in zip(task.fixed_meshes, np.asarray(task.fixed_poses, float)):
            nm, cm = bank.get(mesh, f)
            worst = max(worst, cm.hausdorff)
            builder.add_shape_mesh(-1, xform=_to_newton_transform(scaled_pose(pose, f)), mesh=nm, cfg=cfg)
        body = builder.add_body(xform=_to_newton_transform(p["traj_sim"][0]))
        nm, cm = bank.get(task.moving_mesh, f)
        worst = max(worst, cm.hausdorff)
        builder.add_shape_mesh(body, mesh=nm, cfg=cfg)
        builder.end_world()
        bodies.append(body)
        hausdorff.append(worst)
    model = builder.finalize(device=device)
    if config.isotropic_inertia:
        make_inertia_isotropic(model, bodies)
    return model, np.array(bodies), hausdorff


def make_inertia_isotropic(model, bodies: list[int]) -> None:
    """Replace the inertia tensor I of `bodies` by trace(I)/3 * identity (and its inverse)."""
    inertia = model.body_inertia.numpy()
    inv = model.body_inv_inertia.numpy()
    for b in bodies:
        mean = float(np.trace(inertia[b])) / 3.0
        if mean > 0:
            inertia[b] = np.eye(3) * mean
            inv[b] = np.eye(3) / mean
    model.body_inertia.assign(inertia)
    model.body_inv_inertia.assign(inv)


def _run_worlds(
    prepared: list[dict], n_sub: int, T: int, config: SimConfig, cuda_graph: bool = False
) -> list[RolloutResult]:
    import newton
    import warp as wp

    device = resolve_device(config.device)
    model, bodies, hausdorff = _build_model(prepared, config, device)
    solver = make_solver(model, config)
    pipeline = newton.CollisionPipeline(model)
    contacts = pipeline.contacts()
    state0, state1 = model.state(), model.state()
    com_local = model.body_com.numpy()[bodies].astype(float)
    velocities = [
        commanded_velocities(p["traj_sim"], config.dt, com_local[w]) if T > 1 else np.zeros((0, 6))
        for w, p in enumerate(prepared)
    ]
    n_worlds = len(prepared)
    executed = np.zeros((n_worlds, T, 7))
    executed[:, 0] = np.stack([p["traj_sim"][0] for p in prepared])
    contact = np.zeros((n_worlds, T), bool)
    alive = np.ones(n_worlds, bool)
    reasons: list[str | None] = [None] * n_worlds
    flags = wp.zeros(model.body_count, dtype=wp.int32, device=device)
    kernel = mark_contacts_kernel()
    h = config.dt / n_sub
    tol = float(config.contact_tolerance)

    def interval(state0, state1):
        """`n_sub` substeps of one interval; returns the states swapped back (n_sub even: unchanged)."""
        for s in range(n_sub):
            state0.clear_forces()
            if s % config.collide_every == 0:
                pipeline.collide(state0, contacts)
            solver.step(state0, state1, None, contacts, h)
            state0, state1 = state1, state0
            wp.launch(
                kernel,
                dim=contacts.rigid_contact_max,
                inputs=[
                    contacts.rigid_contact_count,
                    contacts.rigid_contact_shape0,
                    contacts.rigid_contact_shape1,
                    contacts.rigid_contact_point0,
                    contacts.rigid_contact_point1,
                    contacts.rigid_contact_normal,
                    contacts.rigid_contact_margin0,
                    contacts.rigid_contact_margin1,
                    model.shape_body,
                    state0.body_q,
                    tol,
                    flags,
                ],
                device=device,
            )
        return state0, state1

    # On CUDA one interval's kernels are captured once as a graph and replayed: the same
    # kernels on the same buffers (an even substep count leaves the state buffers where they
    # started), without Python's per-launch cost. The host still sets velocities between intervals.
    use_graph = cuda_graph and wp.get_device(device).is_cuda and n_sub % 2 == 0
    graph, graph_error = None, None
    for k in range(T - 1):
        qd = state0.body_qd.numpy()
        q = state0.body_q.numpy()
        for w in range(n_worlds):
            b = bodies[w]
            if not alive[w]:
                qd[b] = 0.0
                continue
            v_com, omega = velocities[w][k, :3], velocities[w][k, 3:]
            qd[b, :3] = v_com
            qd[b, 3:] = omega
        state0.body_qd.assign(qd.astype(np.float32))
        flags.zero_()
        if graph is None and use_graph:
            try:
                with wp.ScopedCapture(device=device) as capture:
                    interval(state0, state1)
                graph = capture.graph
            except Exception as exc:  # noqa: BLE001 -- a step that cannot be captured runs eagerly
                use_graph, graph_error = False, f"{type(exc).__name__}: {exc}"
        if graph is not None:
            wp.capture_launch(graph)  # nothing ran during the capture: this runs interval k
        else:
            state0, state1 = interval(state0, state1)
        q = _body_q_to_pose(state0.body_q.numpy()[bodies])
        touched = flags.numpy()[bodies] > 0
        for w in range(n_worlds):
            if not alive[w]:
                executed[w, k + 1] = executed[w, k]
                continue
            executed[w, k + 1] = q[w]
            contact[w, k + 1] = touched[w]
            reason = _blowup_reason(prepared[w], executed[w, k], q[w], k, config)
            if reason is not None:
                alive[w] = False
                reasons[w] = reason
                executed[w, k + 1] = executed[w, k]  # keep the last sane pose
                # park the body: zero velocity and its last sane pose
                qq = state0.body_q.numpy()
                last = executed[w, k]
                qq[bodies[w]] = [*last[4:], last[1], last[2], last[3], last[0]]
                state0.body_q.assign(qq)

    results = []
    for w, p in enumerate(prepared):
        ex = executed[w].copy()
        ex[:, 4:] /= p["factor"]
        ex[:, :4] = quat_normalize(ex[:, :4])
        results.append(
            RolloutResult(
                executed=ex,
                contact=contact[w],
                blown_up=not alive[w],
                reason=reasons[w],
                substeps=n_sub,
                collision_hausdorff=hausdorff[w],
                info={"cuda_graph": graph is not None, **({"cuda_graph_error": graph_error} if graph_error else {})},
            )
        )
    return results


def _blowup_reason(p: dict, before: np.ndarray, after: np.ndarray, k: int, config: SimConfig) -> str | None:
    if not np.all(np.isfinite(after)):
        return f"non-finite pose after interval {k}"
    if np.linalg.norm(after[4:] - p["scene_centre"]) > config.blowup_far_factor * p["scene_size"]:
        return f"pose far outside the scene after interval {k}"
    moved = float(vertex_motion(p["verts_sim"], np.stack([before, after]))[0])
    allowed = config.blowup_jump_factor * p["commanded_motion"][k] + config.blowup_jump_slack * p["part_size"]
    if moved > allowed:
        return f"interval {k} moved {moved:.3g} sim units, commanded {p['commanded_motion'][k]:.3g}"
    return None
