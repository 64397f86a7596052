"""Classical motion planning (OMPL's RRT and RRT-Connect) from predicted final poses.

The appendix experiment "Performance of Classic Motion Planning": for each
assembly step, the part predicted at that step must move from a free pose to
its predicted final pose while the parts of every earlier step stand fixed at
their predicted final poses. We report the share of steps for which a planner
returns any path within each time limit, beside our own disassembly planner
(the per-assembly planning time of the dataset stage).

Problem of one step s (setting ``gt_order``: the true part order):

* state space SE(3) of the moving part's pose (its canonical frame in the world);
  translation bounds = the bounding box of the scene (fixed parts at their
  predicted poses, the moving part at start and goal) enlarged by
  ``bounds_margin_rel`` x its longest side on every side;
* start = the predicted trajectory's k = 0 pose (the model's free start; the
  paper plans "from a free pose"). Where that pose hits a fixed part and
  ``move_start_out`` is on, it is pulled back along its approach direction
  (k = 0 minus k = T-1) by 0.25, 0.5, 1, 2 x the scene's longest side until it
  is free (``start_moved``), so that a failure is the goal's, not the start's;
* goal = the predicted k = T-1 pose, exactly as predicted;
* validity = no triangle of the moving part intersects a fixed part's
  (``fcl_scene.MeshScene``, no tolerance: a classical planner needs a
  collision-free goal, which is what the experiment shows);
* metric d = |t_a - t_b| + r * angle(q_a, q_b), r = the moving part's radius
  (farthest vertex from its canonical origin), so d bounds how far any point
  of the part moves; motions are checked every ``resolution_rel`` x the part's
  longest side of d.

Step 0 (the base part) has no earlier part to collide with and is not planned.

Budgets, not wall times: a result must not depend on the machine's speed, so a
limit of t seconds is a budget of ``t x CHECKS_PER_SECOND`` state validity checks
(a nominal rate, of the order of this scene checker's on one core). Each planner
runs once per step until its first exact solution or the largest budget, stopped
by a termination condition that counts the scene's checks (plus a wall-clock
safety net of ``SAFETY_FACTOR`` x the largest limit, which only a much slower
machine reaches; such a step's status says so), and "solved within t" is
``solved and n_checks <= t x CHECKS_PER_SECOND``. With OMPL's RNG seeded per step
(``ompl.util.RNG.setSeed``) RRT and RRT-Connect draw the same samples whatever
the budget, so the run with budget t is a prefix of the run with the largest one
and the table is the same on every machine. The planner time (``time_s``) is kept
in the per-step table as a measurement only. Approximate solutions (RRT's nearest
state when stopped) do not count.

A goal in collision admits no exact path (OMPL's motion validator checks a
motion's end state): RRT-Connect keeps trying to sample a valid goal until the
limit, then answers ``Invalid goal``; RRT searches until the limit and returns
an approximate solution. With ``run_on_invalid_goal = False`` such steps are
recorded as unsolved without running the planners (status ``goal in collision
(not run)``), which changes no number and saves up to the largest limit per
step and planner (RRT-Connect, waiting for a valid goal sample, checks nothing
and so waits for the wall-clock safety net). Worst-case time budget: n_steps x max(time_limits_s) x
n_planners (default 20 x 5 s x 2 = 200 s; paper scale every test step x 120 s x 2).

Our planner: the share of assemblies it planned within its own deterministic
budget (``planning.max_expansions`` segment simulations per assembly, counted,
not timed), the same share in every limit's column: the dataset keeps no
expansion count per assembly, and its ``plan_time_s`` is a wall time, reported
only by the bench tables. Assemblies the planner gave up on (``planner:``
rejects of the dataset stage) count as unsolved.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd
import trimesh

from ..config.builder import build
from ..geometry.transforms import pose_to_matrix
from .fcl_scene import MeshScene, bvh_model

RRT = "RRT"
RRT_CONNECT = "RRT-Connect"
OURS = "Ours (disassembly planner)"
EXACT = "Exact solution"
GOAL_NOT_RUN = "goal in collision (not run)"
# validity checks per second of a time limit: limits are check budgets (see the module docstring)
CHECKS_PER_SECOND = 100_000
# wall-clock safety net of a planner run, x the largest limit (reached only on a far slower machine)
SAFETY_FACTOR = 3.0
SAFETY_NET = "stopped by the wall-clock safety net"


@dataclass(frozen=True)
class ClassicalConfig:
    """The ``classical:`` config section (plus the workflow seed)."""

    planners: tuple[str, ...] = (RRT, RRT_CONNECT)
    time_limits_s: tuple[float, ...] = (1.0, 2.0, 5.0)
    setting: str = "gt_order"  # predictions setting whose final poses are planned to
    split: str | None = "test"  # assemblies whose steps are planned; None: every predicted one
    max_steps: int | None = 20  # steps drawn (seeded) from the split's planned steps; None: all
    bounds_margin_rel: float = 1.0  # translation bounds: scene box enlarged by this x its longest side
    resolution_rel: float = 0.01  # motion-check spacing, fraction of the moving part's longest side
    run_on_invalid_goal: bool = False  # also run the planners when the goal is in collision
    move_start_out: bool = True  # pull a predicted start in collision back along its approach until free
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "planners", tuple(self.planners))
        object.__setattr__(self, "time_limits_s", tuple(float(t) for t in self.time_limits_s))
        unknown = [p for p in self.planners if p not in planner_classes()]
        if unknown:
            raise ValueError(f"classical.planners: unknown planners {unknown}; known: {sorted(planner_classes())}")
        if not self.time_limits_s or min(self.time_limits_s) <= 0:
            raise ValueError(f"classical.time_limits_s must be positive seconds, got {list(self.time_limits_s)}")

    @classmethod
    def from_dict(cls, section: dict | None, seed: int = 0) -> "ClassicalConfig":
        return build(cls, {**(section or {}), "seed": seed}, "classical")

    @property
    def max_time_s(self) -> float:
        return max(self.time_limits_s)

    @property
    def max_checks(self) -> int:
        return check_budget(self.max_time_s)


def check_budget(time_limit_s: float) -> int:
    """The validity checks a limit of `time_limit_s` seconds allows."""
    return int(round(float(time_limit_s) * CHECKS_PER_SECOND))


def planner_classes() -> dict[str, Callable]:
    from ompl import geometric as og

    return {RRT: og.RRT, RRT_CONNECT: og.RRTConnect}


# ---------------------------------------------------------------- one planning problem


@dataclass
class PlanOutcome:
    solved: bool  # an exact solution within the check budget
    time_s: float  # planner computation time (the first solution's when solved); a measurement only
    status: str  # OMPL's planner status
    n_checks: int  # state validity checks
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))  # (n, 7) poses when solved


def step_seed(seed: int, assembly_id: str, step: int) -> int:
    """A per-step OMPL seed in [1, 2^31 - 1] (OMPL ignores 0)."""
    return zlib.crc32(f"{seed}/{assembly_id}/{step}".encode()) % (2**31 - 2) + 1


def _set_state(state, pose: np.ndarray) -> None:
    q = np.asarray(pose[:4], float) / np.linalg.norm(pose[:4])
    state.setXYZ(float(pose[4]), float(pose[5]), float(pose[6]))
    rot = state.rotation()
    rot.w, rot.x, rot.y, rot.z = map(float, q)


def _state_pose(state) -> np.ndarray:
    rot = state.rotation()
    return np.array([rot.w, rot.x, rot.y, rot.z, state.getX(), state.getY(), state.getZ()])


def plan_motion(scene: MeshScene, start: np.ndarray, goal: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                planner: str, time_limit_s: float, seed: int, segment_length: float, radius: float,
                max_checks: int | None = None) -> PlanOutcome:
    """Run one OMPL planner from pose `start` to pose `goal` in SE(3) among `scene`'s fixed parts.

    `lo`, `hi`: translation bounds (metres); `segment_length`: longest motion
    (metric |dt| + radius * angle) between validity checks; `seed`: OMPL's
    global seed, set before the problem's samplers exist. The run stops at its
    first exact solution, after `max_checks` validity checks (default
    ``check_budget(time_limit_s)``: deterministic) or, as a safety net only,
    after ``SAFETY_FACTOR`` x `time_limit_s` seconds.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)  # statuses are recorded; OMPL's console chatter is not wanted
    ou.RNG.setSeed(int(seed))
    space = ob.SE3StateSpace()
    bounds = ob.RealVectorBounds(3)
    for i in range(3):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    # OMPL's SO(3) distance is acos|q_a . q_b|, half the rotation angle: weight 2r gives d = |dt| + r * angle
    space.setSubspaceWeight(1, 2.0 * float(radius))
    setup = og.SimpleSetup(space)
    n_checks_before = scene.n_checks

    def is_valid(state) -> bool:
        rot = state.rotation()
        return not scene.in_collision_qt((rot.w, rot.x, rot.y, rot.z), (state.getX(), state.getY(), state.getZ()))

    setup.setStateValidityChecker(is_valid)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(min(1.0, segment_length / space.getMaximumExtent()))
    start_state, goal_state = space.allocState(), space.allocState()
    _set_state(start_state, start)
    _set_state(goal_state, goal)
    setup.setStartAndGoalStates(start_state, goal_state)
    setup.setPlanner(planner_classes()[planner](info))
    budget = check_budget(time_limit_s) if max_checks is None else int(max_checks)
    spent = ob.PlannerTerminationCondition(lambda: scene.n_checks - n_checks_before >= budget)
    wall = ob.timedPlannerTerminationCondition(SAFETY_FACTOR * float(time_limit_s))
    status = setup.solve(ob.plannerOrTerminationCondition(spent, wall))
    status_text = str(status.asString()) if hasattr(status, "asString") else str(status)
    n_checks = scene.n_checks - n_checks_before
    if n_checks < budget and status_text not in (EXACT, "Invalid goal", "Invalid start") and wall():
        status_text = f"{status_text} ({SAFETY_NET})"
    # a solution found in the iteration that crossed the budget is past it
    solved = status_text == EXACT and setup.haveExactSolutionPath() and n_checks <= budget
    path = np.array([_state_pose(s) for s in setup.getSolutionPath().getStates()]) if solved else np.zeros((0, 7))
    return PlanOutcome(solved=bool(solved), time_s=float(setup.getLastPlanComputationTime()), status=status_text,
                       n_checks=n_checks, path=path)


def translation_bounds(points: np.ndarray, margin_rel: float) -> tuple[np.ndarray, np.ndarray]:
    """Box of `points` ((n, 3), metres) enlarged by margin_rel x its longest side on every side."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    margin = margin_rel * float(np.max(hi - lo))
    return lo - margin, hi + margin


def free_start(scene: MeshScene, start: np.ndarray, goal: np.ndarray, size: float,
               factors=(0.25, 0.5, 1.0, 2.0)) -> tuple[np.ndarray, bool]:
    """`start` if it is free, else the first free pose start + f * size * u (u = unit(start_t - goal_t), +z if
    they coincide) over `factors`; returns (pose, moved). No free pose found: `start` unchanged, moved False."""
    start = np.asarray(start, float)
    if not scene.in_collision(start):
        return start, False
    away = start[4:7] - np.asarray(goal, float)[4:7]
    norm = float(np.linalg.norm(away))
    away = away / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
    for f in factors:
        moved = start.copy()
        moved[4:7] += f * size * away
        if not scene.in_collision(moved):
            return moved, True
    return start, False


def world_vertices(mesh: trimesh.Trimesh, pose: np.ndarray) -> np.ndarray:
    M = pose_to_matrix(np.asarray(pose, float))
    return np.asarray(mesh.vertices) @ M[:3, :3].T + M[:3, 3]


# ---------------------------------------------------------------- one assembly step


@dataclass
class StepProblem:
    """Step `step` of an assembly: the moving part, its start and goal, the fixed parts."""

    assembly_id: str
    step: int
    part_id: str
    moving_mesh: trimesh.Trimesh  # canonical frame
    start: np.ndarray  # (7,) predicted k = 0
    goal: np.ndarray  # (7,) predicted k = T-1
    fixed_meshes: list[trimesh.Trimesh]  # earlier steps' parts, canonical frames
    fixed_poses: np.ndarray  # (m, 7) their predicted final poses
    true_goal: np.ndarray | None = None  # (7,) the dataset's assembled pose of the part
    true_fixed_poses: np.ndarray | None = None  # (m, 7) the earlier parts' assembled poses


def step_rows(problem: StepProblem, cfg: ClassicalConfig, models: dict | None = None) -> list[dict]:
    """Plan one step with every configured planner; one row per planner (the STEPS table's columns).

    `models` caches BVH models by id(mesh) across the steps of one assembly.
    """
    models = {} if models is None else models

    def model(mesh):
        if id(mesh) not in models:
            models[id(mesh)] = bvh_model(mesh)
        return models[id(mesh)]

    moving = model(problem.moving_mesh)
    fixed = [model(m) for m in problem.fixed_meshes]
    scene = MeshScene(list(zip(fixed, problem.fixed_poses)), moving)
    start_hit = scene.in_collision(problem.start)
    goal_hit = scene.in_collision(problem.goal)
    true_hit = None
    if problem.true_goal is not None:
        true_hit = MeshScene(list(zip(fixed, problem.true_fixed_poses)), moving).in_collision(problem.true_goal)

    scene_points = [world_vertices(problem.moving_mesh, problem.goal)]
    scene_points += [world_vertices(m, p) for m, p in zip(problem.fixed_meshes, problem.fixed_poses)]
    scene_points = np.vstack(scene_points)
    start, moved = problem.start, False
    if start_hit and cfg.move_start_out:
        start, moved = free_start(scene, problem.start, problem.goal, float(np.max(np.ptp(scene_points, axis=0))))
    points = np.vstack([scene_points, world_vertices(problem.moving_mesh, start), start[None, 4:7], problem.goal[None, 4:7]])
    lo, hi = translation_bounds(points, cfg.bounds_margin_rel)
    radius = float(np.max(np.linalg.norm(np.asarray(problem.moving_mesh.vertices), axis=1)))
    segment = cfg.resolution_rel * float(np.max(problem.moving_mesh.extents))
    seed = step_seed(cfg.seed, problem.assembly_id, problem.step)

    base = {"assembly_id": problem.assembly_id, "step": int(problem.step), "part_id": problem.part_id,
            "goal_in_collision": bool(goal_hit), "start_in_collision": bool(start_hit),
            "true_goal_in_collision": true_hit, "start_moved": bool(moved)}
    rows = []
    for planner in cfg.planners:
        if goal_hit and not cfg.run_on_invalid_goal:
            outcome = PlanOutcome(solved=False, time_s=float("nan"), status=GOAL_NOT_RUN, n_checks=0)
        else:
            outcome = plan_motion(scene, start, problem.goal, lo, hi, planner, cfg.max_time_s, seed, segment, radius,
                                  max_checks=cfg.max_checks)
        rows.append({**base, "algorithm": planner, "solved": outcome.solved, "time_s": outcome.time_s,
                     "status": outcome.status, "n_checks": int(outcome.n_checks)})
    return rows


def invalid_rows(assembly_id: str, step: int, part_id: str, reason: str, cfg: ClassicalConfig) -> list[dict]:
    """Rows of a step that cannot be planned (bad prediction): unsolved, with the reason as status."""
    return [{"assembly_id": assembly_id, "step": int(step), "part_id": part_id, "goal_in_collision": None,
             "start_in_collision": None, "true_goal_in_collision": None, "start_moved": False, "algorithm": planner, "solved": False,
             "time_s": float("nan"), "status": f"invalid prediction: {reason}", "n_checks": 0} for planner in cfg.planners]


def assembly_problems(record, rows: pd.DataFrame, steps: list[int], cfg: ClassicalConfig):
    """Yield (step, part_id, StepProblem or None, reason or None) for the wanted `steps` of one assembly.

    `record`: the dataset's ``AssemblyRecord``; `rows`: its PREDICTIONS rows of one
    setting. The fixed parts of step s are the parts predicted at steps < s at
    their predicted k = T-1 poses (a step whose prediction is unusable fixes
    nothing, as in the simulate stage).
    """
    meshes = dict(zip(record.part_ids, record.meshes))
    true_final = dict(zip(record.part_ids, record.final_poses()))
    fixed_ids, fixed_poses = [], []
    wanted = set(int(s) for s in steps)
    pose_columns = ["qw", "qx", "qy", "qz", "tx", "ty", "tz"]
    for step, r in rows.sort_values(["step", "k"]).groupby("step", sort=True):
        step = int(step)
        part_ids = list(r.part_id.unique())
        traj = r[pose_columns].to_numpy(float)
        reason = None
        if len(part_ids) != 1:
            reason = f"step {step} names several parts {part_ids}"
        elif part_ids[0] not in meshes:
            reason = f"predicted part {part_ids[0]!r} is not in assembly {record.assembly_id}"
        elif list(r.k) != list(range(len(r))) or len(r) < 2:
            reason = f"step {step} has time steps {list(r.k)[:4]}..; expected 0..T-1"
        elif not np.all(np.isfinite(traj[[0, -1]])) or np.min(np.linalg.norm(traj[[0, -1], :4], axis=1)) < 1e-9:
            reason = f"step {step} has a non-finite or zero-quaternion start or final pose"
        part_id = str(part_ids[0])
        if step in wanted:
            if reason is not None:
                yield step, part_id, None, reason
            else:
                yield step, part_id, StepProblem(
                    assembly_id=record.assembly_id, step=step, part_id=part_id, moving_mesh=meshes[part_id],
                    start=traj[0], goal=traj[-1], fixed_meshes=[meshes[p] for p in fixed_ids],
                    fixed_poses=np.array(fixed_poses, float).reshape(-1, 7), true_goal=true_final[part_id],
                    true_fixed_poses=np.array([true_final[p] for p in fixed_ids], float).reshape(-1, 7)), None
        if reason is None:
            fixed_ids.append(part_id)
            fixed_poses.append(traj[-1])


def evaluate_classical(dataset, predictions: pd.DataFrame, cfg: ClassicalConfig, progress=None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(success table, per-step table) of the configured planners on `predictions`, plus our planner's row.

    `dataset`: ``io.dataset.Dataset``; `predictions`: a PREDICTIONS table;
    `progress`: optional callable wrapping an iterable of steps (tqdm).
    """
    rows = predictions[predictions.setting == cfg.setting]
    if rows.empty:
        raise ValueError(f"predictions have no rows of setting {cfg.setting!r} (settings: "
                         f"{sorted(predictions.setting.unique())}); predict that setting or set classical.setting")
    variants = sorted(rows.variant.unique())
    if len(variants) != 1:
        raise ValueError(f"predictions hold several variants {variants}; pass one variant's predictions table")
    ids = dataset.ids(cfg.split) if cfg.split is not None else None
    chosen = select_steps(rows, ids, cfg.max_steps, cfg.seed)
    if chosen.empty:
        raise ValueError(f"no predicted steps >= 1 in split {cfg.split!r}; check classical.split and the predictions")
    out = []
    bar = progress(total=len(chosen)) if progress is not None else None
    for aid, wanted in chosen.groupby("assembly_id", sort=True):
        record = dataset.load(aid)
        models: dict = {}
        for step, part_id, problem, reason in assembly_problems(record, rows[rows.assembly_id == aid], list(wanted.step), cfg):
            out += step_rows(problem, cfg, models) if problem is not None else invalid_rows(aid, step, part_id, reason, cfg)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    steps = pd.DataFrame(out, columns=STEP_COLUMNS)
    success = success_table(steps, cfg.time_limits_s, cfg.planners)
    n_failed = planner_failures(dataset.root / "rejects.parquet")
    success = pd.concat([success, ours_success(len(dataset.assemblies), n_failed, cfg.time_limits_s)], ignore_index=True)
    return success, steps


def planner_failures(rejects_path) -> int:
    """Assemblies the dataset stage's planner gave up on (``planner:`` rejects); 0 if there is no rejects table."""
    from ..io import schema

    if not rejects_path.exists():
        return 0
    rejects = schema.read_table(rejects_path, schema.REJECTS)
    failed = rejects[rejects.reason.astype(str).str.startswith("planner:")]
    return int(failed.assembly_id.nunique())


STEP_COLUMNS = ["assembly_id", "step", "part_id", "algorithm", "solved", "time_s", "goal_in_collision",
                "start_in_collision", "true_goal_in_collision", "start_moved", "status", "n_checks"]


# ---------------------------------------------------------------- which steps, and the success table


def select_steps(predictions: pd.DataFrame, assembly_ids: list[str] | None, max_steps: int | None, seed: int) -> pd.DataFrame:
    """The (assembly_id, step) pairs to plan: every predicted step >= 1 of `assembly_ids`, or a seeded sample.

    Returns them sorted by (assembly_id, step).
    """
    steps = predictions[["assembly_id", "step"]].drop_duplicates()
    steps = steps[steps.step >= 1]
    if assembly_ids is not None:
        steps = steps[steps.assembly_id.isin(set(assembly_ids))]
    steps = steps.sort_values(["assembly_id", "step"]).reset_index(drop=True)
    if max_steps is not None and len(steps) > max_steps:
        pick = np.sort(np.random.default_rng(seed).choice(len(steps), size=max_steps, replace=False))
        steps = steps.iloc[pick].reset_index(drop=True)
    return steps


def success_table(steps: pd.DataFrame, time_limits_s, planners) -> pd.DataFrame:
    """Share of steps each planner solved within each limit's check budget: solved and
    n_checks <= check_budget(t), over all its steps (no wall time enters)."""
    rows = []
    for planner in planners:
        mine = steps[steps.algorithm == planner]
        solved = mine.solved.to_numpy(bool)
        checks = mine.n_checks.to_numpy(np.int64)
        for t in sorted(time_limits_s):
            hit = solved & (checks <= check_budget(t))
            rows.append({"algorithm": planner, "time_limit_s": float(t),
                         "success_rate": float(hit.mean()) if len(mine) else float("nan"), "n": int(len(mine))})
    return pd.DataFrame(rows, columns=["algorithm", "time_limit_s", "success_rate", "n"])


def ours_success(n_planned: int, n_failed: int, time_limits_s) -> pd.DataFrame:
    """Share of assemblies our planner planned within its expansion budget (`n_planned` of
    `n_planned` + `n_failed`), one row per limit with the same share: its budget is
    counted in expansions, not seconds, and no per-assembly count is kept to cut it finer."""
    n = int(n_planned) + int(n_failed)
    rows = [{"algorithm": OURS, "time_limit_s": float(t), "success_rate": float(n_planned / n) if n else float("nan"),
             "n": int(n)} for t in sorted(time_limits_s)]
    return pd.DataFrame(rows, columns=["algorithm", "time_limit_s", "success_rate", "n"])


__all__ = ["ClassicalConfig", "assembly_problems", "evaluate_classical", "PlanOutcome", "StepProblem", "plan_motion", "step_rows", "invalid_rows", "select_steps", "free_start",
           "success_table", "ours_success", "translation_bounds", "step_seed", "check_budget", "CHECKS_PER_SECOND", "RRT",
           "RRT_CONNECT", "OURS"]
