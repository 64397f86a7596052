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
selectable (``sim.solver: semi_implicit``) for comparison; ``bench-rollouts``
(``bench/rollouts.py``) times whichever solver the config names.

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

Plausible motion: an interval that commands some vertex of the moving part to
move more than ``MAX_INTERVAL_MOTION`` (2) times the assembly's longest side is
not a motion an assembly step can mean (a planner path covers its whole exit in
T - 1 intervals); such a step is not simulated but recorded as failed, like a
NaN or zero-quaternion prediction. This also caps the substeps: at most
``max_substep_factor`` (17 with the defaults) times ``substeps`` per interval.

Blow-ups (non-finite pose, a pose far outside the scene, or an interval's
motion far beyond what was commanded) end the rollout: the remaining poses
repeat the last finite one and ``blown_up`` is set with the reason.

On the device: velocities, recording and blow-up tests run as warp kernels
(``world_kernels``), so a batch copies nothing to the host until it ends; on
CUDA one interval can be captured and replayed as a graph (``cuda_graph``).
Two things would make a world's result depend on the other worlds of its batch
(and so on ``batch_size`` and chunking): the order in which Newton reduces the
batch's contacts, which on contact-heavy steps amplifies into different
outcomes (fixed by its deterministic reduction, ``deterministic_contacts``), and
contacts dropped beyond the buffer's capacity (the peak count is tracked and a
batch that overflowed runs again with room for it).

Newton's limit on triangle pairs: with deterministic reduction one collision
pipeline holds at most ``TRIANGLE_PAIR_LIMIT`` (2**20 - 1) triangle pairs /
reduction candidates (reducer indices are packed into 20 bits); beyond that
Newton clips the buffer and mesh contacts may be dropped. ``rollout_batch``
therefore cuts a batch into models whose Newton estimate (128 per mesh pair,
``world_triangle_pairs``) stays at or under the limit (``plan_chunks``), runs
the models of one batch side by side (``plan_waves``; on CUDA each on its own
stream), and tracks each pipeline's reducer use after every collision pass: a
model whose reducer dropped candidates runs again as two halves.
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


# largest plausible vertex motion in one interval, in assembly lengths (longest sides); module docstring
MAX_INTERVAL_MOTION = 2.0


def max_substep_factor(config: SimConfig) -> int:
    """Largest substep multiple: what an interval of the largest plausible motion needs."""
    limit = MAX_INTERVAL_MOTION * config.unit_length
    return max(1, int(np.ceil(limit / (config.substeps * config.max_substep_motion))))


def substeps_for(points_sim: np.ndarray, trajectory_sim: np.ndarray, config: SimConfig) -> int:
    """Smallest multiple of ``config.substeps`` keeping per-substep vertex motion under the limit,
    capped at ``max_substep_factor`` (faster steps are failed by `_prepare` before they get here)."""
    if len(trajectory_sim) < 2:
        return config.substeps
    cap = max_substep_factor(config)
    worst = float(vertex_motion(points_sim, trajectory_sim).max())
    if not np.isfinite(worst):
        return config.substeps * cap
    factor = max(1, int(np.ceil(worst / (config.substeps * config.max_substep_motion))))
    return config.substeps * min(factor, cap)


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

    def __init__(self, config: SimConfig, device: str = "cpu"):
        import warp as wp

        self.config = config
        self.meshes: dict = {}
        # SDFs exist only on CUDA in Newton 1.8 (Mesh.build_sdf raises on the CPU)
        self.sdf_resolution = config.sdf_max_resolution if wp.get_device(device).is_cuda else 0
        self.device = device

    def get(self, mesh: trimesh.Trimesh, factor: float):
        import newton

        cm = collision_mesh(mesh, self.config.max_triangles, self.config.max_decimation_error)
        key = (id(cm), float(factor))
        if key not in self.meshes:
            nm = newton.Mesh((cm.vertices * factor).astype(np.float32), cm.faces.reshape(-1).astype(np.int32))
            if self.sdf_resolution:
                band = self.config.sdf_narrow_band
                nm.build_sdf(device=self.device, max_resolution=self.sdf_resolution, narrow_band_range=(-band, band), margin=band)
            self.meshes[key] = nm
        return self.meshes[key], cm


def make_solver(model, config: SimConfig):
    import newton

    if config.solver == "xpbd":
        return newton.solvers.SolverXPBD(model, iterations=config.xpbd_iterations)
    if config.solver == "semi_implicit":
        return newton.solvers.SolverSemiImplicit(model)
    raise ValueError(f"sim.solver: unknown solver {config.solver!r}; use 'xpbd' or 'semi_implicit'")


# ---------------------------------------------------------------- rollouts


def rollout(task: RolloutTask, config: SimConfig) -> RolloutResult:
    """One rollout in a model of its own."""
    return rollout_batch([task], config)[0]


# Newton 1.8's deterministic contact reduction packs reducer buffer indices into 20 bits
# (``geometry.contact_reduction_global.CONTACT_ID_BITS``): a pipeline may hold at most this many
# triangle pairs / reduction candidates. Above it Newton clips its buffer and mesh contacts may be dropped.
TRIANGLE_PAIR_LIMIT = (1 << 20) - 1
# Newton 1.8's budget of triangle pairs per mesh shape pair and its neighbour cap per shape
# (``sim.collide._TRIANGLE_PAIRS_PER_MESH_PAIR``, ``_TRIANGLE_PAIR_NEIGHBORS_PER_SHAPE``)
TRIANGLE_PAIRS_PER_MESH_PAIR = 128
TRIANGLE_PAIR_NEIGHBORS_PER_SHAPE = 6


def world_triangle_pairs(n_fixed: int) -> int:
    """Newton's triangle-pair estimate for one world of a step with `n_fixed` fixed parts.

    The routed mesh pairs are the moving part against each fixed part (pairs of two static
    shapes never reach the narrow phase), capped at 6 neighbours per participating shape over
    two, and each pair is budgeted 128 triangle pairs; a batch's estimate is the sum over its
    worlds (``newton._src.sim.collide._estimate_triangle_pair_details``)."""
    if n_fixed <= 0:
        return 0
    participants = n_fixed + 1
    pairs = min(n_fixed, (participants * TRIANGLE_PAIR_NEIGHBORS_PER_SHAPE + 1) // 2)
    return TRIANGLE_PAIRS_PER_MESH_PAIR * pairs


def plan_chunks(costs, batch_size: int, limit: int = TRIANGLE_PAIR_LIMIT) -> list[list[int]]:
    """Split positions 0..len(costs)-1, in order, into chunks of at most `batch_size` worlds whose
    summed cost stays at or below `limit`; a single world above the limit gets a chunk of its own
    (no split can help it; its overflow is then caught at run time)."""
    if batch_size < 1:
        raise ValueError(f"sim.batch_size = {batch_size}; expected at least 1")
    chunks: list[list[int]] = []
    current: list[int] = []
    total = 0
    for i, c in enumerate(costs):
        c = int(c)
        if current and (len(current) >= batch_size or total + c > limit):
            chunks.append(current)
            current, total = [], 0
        current.append(i)
        total += c
    if current:
        chunks.append(current)
    return chunks


def plan_waves(chunks: list[list[int]], batch_size: int) -> list[list[list[int]]]:
    """Consecutive chunks grouped into waves of at most `batch_size` worlds in all: a wave's
    models run side by side (on CUDA, each on its own stream), so a batch that the triangle-pair
    limit splits still keeps `batch_size` worlds in flight."""
    waves: list[list[list[int]]] = []
    current: list[list[int]] = []
    total = 0
    for chunk in chunks:
        if current and total + len(chunk) > batch_size:
            waves.append(current)
            current, total = [], 0
        current.append(chunk)
        total += len(chunk)
    if current:
        waves.append(current)
    return waves


def rollout_batch(
    tasks: list[RolloutTask], config: SimConfig, progress=None, cuda_graph: bool = False
) -> list[RolloutResult]:
    """Many independent rollouts; tasks with the same substep count share one Newton model
    (one world each, at most ``config.batch_size`` per model, and with deterministic contacts at
    most ``TRIANGLE_PAIR_LIMIT`` triangle pairs by Newton's estimate per model, see
    ``plan_chunks``). Results are in task order.

    `progress`: optional callable(n), called after each wave of models with the rollouts it finished.
    `cuda_graph`: on CUDA, replay each interval's kernels as a captured CUDA graph (no effect on CPU).
    Off by default: on an H200 a 512-world batch gave identical results with and without graphs and
    took 4.07 s with them against 3.56 s without (the capture costs more than the launches it saves,
    since the batch's time goes to building the model on the host; docs/gpu_bench_h200.md).
    """
    prepared = [_prepare(task, config) for task in tasks]
    results: list[RolloutResult | None] = [None] * len(tasks)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, p in enumerate(prepared):
        if p["error"] is not None:
            results[i] = _failed(tasks[i], p["error"])
            continue
        groups.setdefault((p["substeps"], p["T"]), []).append(i)
    limit = TRIANGLE_PAIR_LIMIT if config.deterministic_contacts else None
    for (n_sub, T), members in sorted(groups.items()):
        costs = [world_triangle_pairs(len(tasks[i].fixed_meshes)) for i in members]
        chunks = plan_chunks(costs, config.batch_size, limit if limit is not None else float("inf"))
        for wave in plan_waves(chunks, config.batch_size):
            wave_members = [[members[j] for j in chunk] for chunk in wave]
            outs = _run_wave([[prepared[i] for i in chunk] for chunk in wave_members], n_sub, T, config, cuda_graph)
            for chunk, out in zip(wave_members, outs):
                for i, res in zip(chunk, out):
                    res.key = tasks[i].key
                    results[i] = res
            if progress is not None:
                progress(sum(len(c) for c in wave_members))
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
    with np.errstate(over="ignore"):
        traj_sim = scaled_pose(traj, factor)
    traj_sim[:, :4] = quat_normalize(traj_sim[:, :4])
    if not np.all(np.isfinite(traj_sim)):  # finite in metres, overflows once scaled (1e308 m)
        return {"error": "predicted motion beyond a plausible range (the poses overflow in simulation units)"}
    moving = collision_mesh(task.moving_mesh, config.max_triangles, config.max_decimation_error)
    verts_sim = moving.vertices * factor
    with np.errstate(over="ignore", invalid="ignore"):
        commanded = vertex_motion(verts_sim, traj_sim) if len(traj) > 1 else np.zeros(0)
        implausible = ~(commanded <= MAX_INTERVAL_MOTION * config.unit_length)  # NaN and inf included
    if implausible.any():
        k = int(np.flatnonzero(implausible)[0])
        return {"error": f"predicted motion beyond a plausible range: interval {k} moves the part "
                         f"{commanded[k] / config.unit_length:.3g} assembly lengths (at most {MAX_INTERVAL_MOTION:g})"}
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
        "commanded_motion": commanded,
        "scene_centre": centre,
        "scene_size": size,
        "part_size": part_size,
    }


def _build_model(prepared: list[dict], config: SimConfig, device: str):
    import newton

    builder = newton.ModelBuilder(gravity=(0.0, 0.0, -config.gravity))
    cfg = shape_config(config)
    bank = _MeshBank(config, device)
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


class _Worlds:
    """One Newton model with a world per prepared task, its solver and collision pipeline, and the
    device arrays of its bookkeeping; `launch_interval` runs one interval (a graph replay on CUDA
    when `cuda_graph`), `finish` reads the results back. The whole rollout stays on the device."""

    def __init__(self, prepared: list[dict], n_sub: int, T: int, config: SimConfig, cuda_graph: bool = False,
                 contact_capacity: int | None = None):
        import newton
        import warp as wp

        from . import world_kernels as wk

        self.prepared, self.n_sub, self.T, self.config, self.cuda_graph = prepared, n_sub, T, config, cuda_graph
        device = self.device = resolve_device(config.device)
        model, bodies, self.hausdorff = _build_model(prepared, config, device)
        self.model = model
        solver = make_solver(model, config)
        if contact_capacity is None and config.contacts_per_world > 0:
            contact_capacity = config.contacts_per_world * len(prepared)
        # with deterministic reduction ask for the largest buffer Newton's packing allows; the batch was
        # sized so that Newton's own estimate stays under it (`plan_chunks`), and `finish` checks the use
        pipeline = newton.CollisionPipeline(
            model, rigid_contact_max=contact_capacity, deterministic=config.deterministic_contacts,
            max_triangle_pairs=TRIANGLE_PAIR_LIMIT if config.deterministic_contacts else None,
        )
        self.pipeline = pipeline
        contacts = self.contacts = pipeline.contacts()
        state0, state1 = model.state(), model.state()
        self.state0, self.state1 = state0, state1
        n_worlds = self.n_worlds = len(prepared)
        com_local = model.body_com.numpy()[bodies].astype(float)
        commanded = np.zeros((max(T - 1, 1), n_worlds, 6), np.float32)
        allowed = np.zeros((max(T - 1, 1), n_worlds), np.float32)
        for w, p in enumerate(prepared):
            if T > 1:
                commanded[:, w] = commanded_velocities(p["traj_sim"], config.dt, com_local[w])
                allowed[:, w] = config.blowup_jump_factor * p["commanded_motion"] + config.blowup_jump_slack * p["part_size"]
        verts, vert_start, vert_count, seen = [], [], [], {}
        for p in prepared:
            key = (id(p["task"].moving_mesh), p["factor"])
            if key not in seen:
                seen[key] = (sum(len(v) for v in verts), len(p["verts_sim"]))
                verts.append(p["verts_sim"])
            vert_start.append(seen[key][0])
            vert_count.append(seen[key][1])

        def dev(array, dtype):
            return wp.array(np.ascontiguousarray(array), dtype=dtype, device=device)

        history_np = np.zeros((T, n_worlds, 7), np.float32)
        history_np[0] = state0.body_q.numpy()[bodies]
        self.arrays = a = {
            "step": wp.zeros(1, dtype=wp.int32, device=device),
            "commanded": dev(commanded, wp.float32),
            "bodies": dev(bodies.astype(np.int32), wp.int32),
            "alive": dev(np.ones(n_worlds, np.int32), wp.int32),
            "flags": wp.zeros(model.body_count, dtype=wp.int32, device=device),
            "peak": wp.zeros(1, dtype=wp.int32, device=device),
            "reducer_peak": wp.zeros(4, dtype=wp.int32, device=device),
            "verts": dev(np.concatenate(verts).astype(np.float32), wp.vec3),
            "vert_start": dev(np.array(vert_start, np.int32), wp.int32),
            "vert_count": dev(np.array(vert_count, np.int32), wp.int32),
            "centre": dev(np.stack([p["scene_centre"] for p in prepared]).astype(np.float32), wp.vec3),
            "far_limit": dev(np.array([config.blowup_far_factor * p["scene_size"] for p in prepared], np.float32), wp.float32),
            "allowed": dev(allowed, wp.float32),
            "history": dev(history_np, wp.transform),
            "contact": wp.zeros((T, n_worlds), dtype=wp.int32, device=device),
            "fail_code": wp.zeros(n_worlds, dtype=wp.int32, device=device),
            "fail_step": wp.zeros(n_worlds, dtype=wp.int32, device=device),
            "fail_moved": wp.zeros(n_worlds, dtype=wp.float32, device=device),
        }
        # the narrow phase's counters of one collision pass (zero arrays where the pipeline has none)
        narrow = getattr(pipeline, "narrow_phase", None)
        reducer = getattr(narrow, "global_contact_reducer", None)
        zero = wp.zeros(1, dtype=wp.int32, device=device)
        self.reducer_capacity = int(reducer.capacity) if reducer is not None else 0
        tri = getattr(narrow, "triangle_pairs", None)
        self.triangle_pair_capacity = int(tri.shape[0]) if tri is not None else 0
        reducer_inputs = [
            reducer.contact_count if reducer is not None else zero,
            reducer.buffer_overflows if reducer is not None else zero,
            reducer.ht_insert_failures if reducer is not None else zero,
            getattr(narrow, "triangle_pairs_count", None) if getattr(narrow, "triangle_pairs_count", None) is not None else zero,
            a["reducer_peak"],
        ]
        kern = wk.kernels()
        h = config.dt / n_sub
        tol = float(config.contact_tolerance)

        def interval():
            """Interval `step`: velocities, `n_sub` substeps, record; the states end where they began
            when `n_sub` is even (what lets CUDA replay the interval as a graph)."""
            s0, s1 = self.state0, self.state1
            wp.launch(kern["set_velocities"], dim=n_worlds, inputs=[a["step"], a["commanded"], a["bodies"], a["alive"], s0.body_qd], device=device)
            for s in range(n_sub):
                s0.clear_forces()
                if s % config.collide_every == 0:
                    pipeline.collide(s0, contacts)
                    wp.launch(kern["track_reducer"], dim=1, inputs=reducer_inputs, device=device)
                solver.step(s0, s1, None, contacts, h)
                s0, s1 = s1, s0
                wp.launch(
                    kern["mark_contacts"],
                    dim=contacts.rigid_contact_max,
                    inputs=[
                        contacts.rigid_contact_count, contacts.rigid_contact_shape0, contacts.rigid_contact_shape1,
                        contacts.rigid_contact_point0, contacts.rigid_contact_point1, contacts.rigid_contact_normal,
                        contacts.rigid_contact_margin0, contacts.rigid_contact_margin1, model.shape_body, s0.body_q,
                        tol, a["flags"], a["peak"],
                    ],
                    device=device,
                )
            wp.launch(
                kern["record_interval"],
                dim=n_worlds,
                inputs=[
                    a["step"], a["bodies"], s0.body_q, s0.body_qd, a["flags"], a["verts"], a["vert_start"], a["vert_count"],
                    a["centre"], a["far_limit"], a["allowed"], a["history"], a["contact"], a["alive"], a["fail_code"],
                    a["fail_step"], a["fail_moved"],
                ],
                device=device,
            )
            wp.launch(kern["advance"], dim=1, inputs=[a["step"]], device=device)
            self.state0, self.state1 = s0, s1

        self._interval = interval
        # an odd substep count leaves the states swapped: such rollouts run eagerly and swap on the host
        is_cuda = wp.get_device(device).is_cuda
        use_graph = cuda_graph and is_cuda and n_sub % 2 == 0
        self.graph, self.graph_error = None, None
        if use_graph and T > 1:
            try:
                with wp.ScopedCapture(device=device) as capture:
                    interval()
                self.graph = capture.graph
            except Exception as exc:  # noqa: BLE001 -- a step that cannot be captured runs eagerly
                self.graph_error = f"{type(exc).__name__}: {exc}"
            self.state0, self.state1 = state0, state1  # nothing ran during the capture
        self.stream = None

    def launch_interval(self) -> None:
        import warp as wp

        if self.graph is not None:
            wp.capture_launch(self.graph, stream=self.stream)
        elif self.stream is not None:
            with wp.ScopedStream(self.stream, sync_enter=False, sync_exit=False):
                self._interval()
        else:
            self._interval()

    def finish(self, check: bool = True):
        """The results, or (with `check`) ("contacts", capacity) / ("reducer", peaks) when a buffer
        overflowed."""
        from . import world_kernels as wk

        a, T, n_worlds, prepared = self.arrays, self.T, self.n_worlds, self.prepared
        peak = int(a["peak"].numpy()[0])
        if check and peak > self.contacts.rigid_contact_max:
            return ("contacts", int(1.25 * peak) + 64)
        used, overflows, ht_failures, tri_pairs = (int(x) for x in a["reducer_peak"].numpy())
        reducer = {"reducer_peak": used, "reducer_capacity": self.reducer_capacity, "reducer_overflows": overflows,
                   "hashtable_failures": ht_failures, "triangle_pairs_peak": tri_pairs,
                   "triangle_pair_capacity": self.triangle_pair_capacity}
        dropped = overflows > 0 or ht_failures > 0 or (self.triangle_pair_capacity and tri_pairs > self.triangle_pair_capacity)
        if check and dropped:
            return ("reducer", reducer)
        history = _body_q_to_pose(a["history"].numpy().reshape(T, n_worlds, 7))
        contact = a["contact"].numpy().astype(bool)
        alive = a["alive"].numpy().astype(bool)
        codes, steps, moved = a["fail_code"].numpy(), a["fail_step"].numpy(), a["fail_moved"].numpy()
        info = {"cuda_graph": self.graph is not None, "contact_capacity": int(self.contacts.rigid_contact_max),
                "peak_contacts": peak, "worlds_in_model": n_worlds, **reducer}
        if self.graph_error:
            info["cuda_graph_error"] = self.graph_error
        results = []
        for w, p in enumerate(prepared):
            ex = history[:, w].astype(float)
            ex[0] = p["traj_sim"][0]
            ex[:, 4:] /= p["factor"]
            ex[:, :4] = quat_normalize(ex[:, :4])
            k = int(steps[w])
            reason = None if alive[w] else wk.blowup_message(int(codes[w]), k, float(moved[w]), float(p["commanded_motion"][k]))
            results.append(
                RolloutResult(
                    executed=ex,
                    contact=contact[:, w],
                    blown_up=not alive[w],
                    reason=reason,
                    substeps=self.n_sub,
                    collision_hausdorff=self.hausdorff[w],
                    info=dict(info),
                )
            )
        return results


def _run_wave(
    chunks: list[list[dict]], n_sub: int, T: int, config: SimConfig, cuda_graph: bool = False,
    contact_capacity: int | None = None,
) -> list[list[RolloutResult]]:
    """Each chunk of prepared tasks in a model of its own, the models side by side: every interval
    is launched for each model in turn, on CUDA each on its own stream, so the models' kernels can
    overlap on the device. A model whose contact buffer overflowed runs again with room for its
    peak count; one whose triangle-pair / reduction buffer overflowed (contacts dropped, so a
    world's result would depend on its batch) runs again as two halves, down to single worlds
    (which then carry ``info['contacts_dropped']``)."""
    import warp as wp

    runs = [_Worlds(chunk, n_sub, T, config, cuda_graph, contact_capacity) for chunk in chunks]
    device = resolve_device(config.device)
    if len(runs) > 1 and wp.get_device(device).is_cuda:
        wp.synchronize_device(device)  # the models' set-up (on the current stream) before their streams start
        for run in runs:
            run.stream = wp.Stream(device)
    for _ in range(T - 1):
        for run in runs:
            run.launch_interval()
    if len(runs) > 1:
        wp.synchronize_device(device)
    outs: list[list[RolloutResult]] = []
    for run, chunk in zip(runs, chunks):
        res = run.finish()
        if isinstance(res, tuple) and res[0] == "contacts":
            outs.append(_run_wave([chunk], n_sub, T, config, cuda_graph, contact_capacity=res[1])[0])
        elif isinstance(res, tuple) and res[0] == "reducer":
            if len(chunk) > 1:
                half = len(chunk) // 2
                parts = _run_wave([chunk[:half], chunk[half:]], n_sub, T, config, cuda_graph, contact_capacity)
                outs.append(parts[0] + parts[1])
            else:
                # nothing left to split: keep the world's results, flagged
                results = run.finish(check=False)
                for r in results:
                    r.info["contacts_dropped"] = True
                outs.append(results)
        else:
            outs.append(res)
    return outs

