"""Path search for one part: breadth-first over multi-segment motions.

A segment pushes the part along one action (see `motions`) from a state D0
until it is free, blocked, or has gone `max_travel_rel` x L (or
`max_rotation_deg`). It steps coarse-to-fine: poses are checked in chunks of
2, 4, 8, ... steps (each step moves no point farther than the step length h,
see `SearchContext.steps`), so a blocked push costs one small batch and a long
free push few large ones; the first blocked step is refined by bisection to
`contact_margin_rel` x L / 2. Once free, the segment goes on by the exit margin
max(exit_margin_part_rel x part length, exit_margin_rel x L), so that the
assembly path starts with the part clearly apart from the others.

The search is breadth-first (as ATA's): the root is the assembled pose, every
segment that ends blocked or at its limit queues its end pose for further
segments, up to `depth` segments per path, and a state within `revisit_rel` x L
(translation of the centre + radius x rotation angle) of an earlier one is not
expanded, which rules out back-and-forth. Within one level, the states whose
segment moved farthest are expanded first (a turn that lines a lug up with its
slot before a wiggle within the clearance). On the last level only
translations are tried (a last segment must free the part; turns do not).
The first path found wins; actions are tried in `motions.action_list` order,
so straight exits away from the other parts are preferred. One segment simulated = one expansion; the limits
are counted in expansions, so results are deterministic; the time limit is a
safety net only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .collision import CollisionWorld
from .config import PlannerConfig
from .motions import Action, action_list, motion_poses, rate


@dataclass
class SearchContext:
    world: CollisionWorld
    config: PlannerConfig
    steps: list[float]  # coarse displacement step h per moving part (same units as the meshes)
    fine: float  # bisection resolution
    expansions: int = 0  # over the whole assembly
    deadline: float = float("inf")  # time.monotonic() beyond which the assembly gives up


@dataclass
class Segment:
    poses: list[np.ndarray]  # displacements reached, in order (excluding the start)
    status: str  # "free", "blocked" or "limit"
    travel: float  # largest point displacement along the segment (rate x parameter)
    engaged: float  # centre travel until free (whole segment if not free)


@dataclass
class PathResult:
    success: bool
    poses: np.ndarray  # (n, 4, 4) disassembly direction, poses[0] = identity
    expansions: int
    engaged_length: float = 0.0  # centre travel while still overlapping the others
    reason: str = ""
    segments: list[str] = field(default_factory=list)


def _centre_travel(poses: list[np.ndarray], centre: np.ndarray) -> float:
    c = np.array([P[:3, :3] @ centre + P[:3, 3] for P in poses])
    return float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))) if len(c) > 1 else 0.0


def run_segment(ctx: SearchContext, i: int, fixed: list[int], D0: np.ndarray, action: Action) -> Segment:
    world, cfg = ctx.world, ctx.config
    part = world.parts[i]
    step = ctx.steps[i]
    v = rate(action, part)
    h = step / v
    if action.kind == "rotate":
        s_max = np.deg2rad(cfg.max_rotation_deg)
    else:
        s_max = cfg.max_travel_rel * world.size
    n_total = int(np.ceil(s_max / h))
    poses: list[np.ndarray] = []
    k, chunk = 0, 2
    while k < n_total:
        ks = np.arange(k + 1, min(k + chunk, n_total) + 1)
        D = motion_poses(action, D0, part.centre, np.minimum(ks * h, s_max))
        blocked = world.blocked(i, fixed, D, step)
        first_blocked = int(np.argmax(blocked)) if blocked.any() else len(ks)
        free = world.free(i, fixed, D[:first_blocked])
        if free.any():
            f = int(np.argmax(free))
            poses.extend(D[: f + 1])
            s_free = min(ks[f] * h, s_max)
            engaged = _centre_travel([D0] + poses, part.centre)
            poses.extend(_exit_margin(ctx, i, fixed, D0, action, s_free, v))
            return Segment(poses, "free", s_free * v, engaged)
        poses.extend(D[:first_blocked])
        if first_blocked < len(ks):
            lo = (ks[first_blocked] - 1) * h
            hi = ks[first_blocked] * h
            while (hi - lo) * v > ctx.fine:
                mid = 0.5 * (lo + hi)
                if world.blocked(i, fixed, motion_poses(action, D0, part.centre, [mid]), step)[0]:
                    hi = mid
                else:
                    lo = mid
            if lo > 0:
                Dl = motion_poses(action, D0, part.centre, [lo])
                poses.append(Dl[0])
            return Segment(poses, "blocked", lo * v, _centre_travel([D0] + poses, part.centre))
        k += len(ks)
        chunk *= 2
    return Segment(poses, "limit", s_max * v, _centre_travel([D0] + poses, part.centre))


def _exit_margin(ctx, i, fixed, D0, action, s_free, v) -> list[np.ndarray]:
    """Poses beyond the freeing point along the same motion, up to the exit margin (stops if blocked)."""
    cfg, part = ctx.config, ctx.world.parts[i]
    margin = max(cfg.exit_margin_part_rel * part.length, cfg.exit_margin_rel * ctx.world.size)
    n = max(int(np.ceil(margin / ctx.steps[i])), 1)
    s = s_free + np.arange(1, n + 1) * (margin / n) / v
    D = motion_poses(action, D0, part.centre, s)
    blocked = ctx.world.blocked(i, fixed, D, ctx.steps[i])
    keep = int(np.argmax(blocked)) if blocked.any() else n
    return list(D[:keep])


def _state_distance(A: np.ndarray, B: np.ndarray, centre: np.ndarray, radius: float) -> float:
    ca = A[:3, :3] @ centre + A[:3, 3]
    cb = B[:3, :3] @ centre + B[:3, 3]
    R = A[:3, :3] @ B[:3, :3].T
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))
    return float(np.linalg.norm(ca - cb) + radius * angle)


def _budget_exhausted(ctx: SearchContext, expansions: int, depth: int, t_end: float) -> str:
    cfg = ctx.config
    if expansions >= cfg.max_expansions_per_path:
        return f"path search exhausted {cfg.max_expansions_per_path} expansions at depth {depth}"
    if ctx.expansions + expansions >= cfg.max_expansions:
        return f"assembly exhausted {cfg.max_expansions} expansions"
    if time.monotonic() > t_end:
        return "time limit"
    return ""


def find_path(ctx: SearchContext, i: int, fixed: list[int], depth: int) -> PathResult:
    """Breadth-first search for a disassembly path of part i with at most `depth` segments."""
    world, cfg = ctx.world, ctx.config
    part = world.parts[i]
    start = np.eye(4)
    away = part.centre - np.mean([world.parts[j].centre for j in fixed], axis=0)
    away = away / (np.linalg.norm(away) + 1e-12)
    actions = action_list(part, away, world.size, cfg.axis_merge_deg,
                          cfg.screw_pitch_diameter_ratio, cfg.screw_pitches_rel, straight_only=depth == 1)
    expansions = 0
    t_end = min(time.monotonic() + cfg.path_time_limit_s, ctx.deadline)

    if world.free(i, fixed, start[None])[0]:  # already apart: just move it clear
        for action in actions[: len(actions)]:
            if action.kind != "translate":
                continue
            extra = _exit_margin(ctx, i, fixed, start, action, 0.0, 1.0)
            expansions += 1
            if extra:
                ctx.expansions += expansions
                return PathResult(True, np.array([start] + extra), expansions, 0.0, segments=[action.kind])

    revisit = cfg.revisit_rel * world.size
    visited = [start]
    level = [(start, [start], 0.0, [])]
    for d in range(depth):
        last_level = d + 1 == depth
        children = []
        for D0, path, engaged, kinds in level:
            for action in actions:
                if last_level and d > 0 and action.kind != "translate":
                    continue  # a last segment that does not free the part is wasted; turns rarely do
                failure = _budget_exhausted(ctx, expansions, depth, t_end)
                if failure:
                    ctx.expansions += expansions
                    return PathResult(False, np.array([start]), expansions, reason=failure)
                seg = run_segment(ctx, i, fixed, D0, action)
                expansions += 1
                if seg.status == "free":
                    ctx.expansions += expansions
                    return PathResult(True, np.array(path + seg.poses), expansions, engaged + seg.engaged,
                                      segments=kinds + [action.kind])
                if last_level or not seg.poses:
                    continue
                end = seg.poses[-1]
                if min(_state_distance(end, V, part.centre, part.radius) for V in visited) < revisit:
                    continue
                visited.append(end)
                children.append((seg.travel, len(children), (end, path + seg.poses, engaged + seg.engaged,
                                                             kinds + [action.kind])))
        # most progress first: the states that moved farthest are expanded first (ties: action order)
        level = [c[2] for c in sorted(children, key=lambda c: (-c[0], c[1]))]
        if not level:
            break
    ctx.expansions += expansions
    return PathResult(False, np.array([start]), expansions,
                      reason=f"no path with {depth} segment(s): every motion is blocked")
