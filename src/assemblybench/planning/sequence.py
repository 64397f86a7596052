"""Assembly by disassembly: the order of removal and every part's path.

Preparation: each mesh is copied, duplicate vertices merged if that closes an
open mesh (texture seams; a closed mesh is left alone, as merging near-coincident
vertices can open it),
and the assembly moved so its bounding-box centre is the origin (float32 BVH
queries stay precise); the results are moved back. L = longest side of the
assembled bounding box; the coarse step is

    h = clip(min(step_rel L, step_thickness_frac max(t, t_min)), min_step_rel L, step_rel L)

per moving part, with t its thickness (smallest extent along its principal axes)
replaced by max(t, t_min), t_min the thinnest part: a point cannot jump through
a wall between two checked poses unless both parts are thinner than 2h, and
then h is small enough (a point of the moving part that skips a thin fixed wall
is caught the other way round: the wall's samples end up inside the thick
moving part).

Sequence (ATA's progressive queue, restarted after each removal): every part
starts with depth limit 1 and the queue is sorted by volume, smallest first
(ties by index). The head of the queue is tried with all other remaining parts
fixed; on failure its depth is raised by 1 (up to `max_depth`) and it goes to
the back; on success it is removed and the queue starts over (depth 1 for all,
smallest first), since a removal can free the others: deep searches are spent
only when no part comes out with fewer segments, and the largest part is tried
only after all others failed, so it tends to remain as the base. Done when one part
remains (the base); failed when every remaining part has failed at
`max_depth` since the last removal, or a budget ran out.

The assembly order is the reversed removal order (order[0] = the base); each
removal path is reversed into an assembly path and resampled to T poses
(k = 0 free, k = T-1 assembled, see `resample`).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import trimesh
from tqdm import tqdm

from .categories import categorize
from .collision import CollisionWorld, PartGeometry
from .config import CategoryConfig, PlannerConfig
from .resample import resample_path
from .search import SearchContext, find_path


@dataclass
class PlanResult:
    success: bool
    reason: str  # empty on success; else why (for the rejects table)
    order: list[int]  # assembly order of part indices, order[0] = base; removal order reversed
    paths: dict[int, np.ndarray]  # part index -> (T, 4, 4) world displacements, k = T-1 identity
    raw_paths: dict[int, np.ndarray]  # part index -> (n, 4, 4) disassembly path as searched
    engaged_length: dict[int, float]  # centre travel while still overlapping the fixed parts
    segments: dict[int, list[str]]  # kinds of the path's segments, disassembly order
    part_length: dict[int, float]  # longest side of each part's bounding box
    centres: dict[int, np.ndarray]  # centre of mass of each part, assembled pose
    radius: dict[int, float]
    expansions: int
    part_time_s: dict[int, float]  # search time spent on each part (all its attempts)
    total_time_s: float
    hit_time_limit: bool = False
    attempts: list[tuple[int, int, bool]] = field(default_factory=list)  # (part, depth, success)
    engaged_depth: dict[int, float] = field(default_factory=dict)  # overlap with the others along the exit, see engaged_depth

    def categories(self, config: CategoryConfig | None = None) -> dict[int, str]:
        """Motion category of every planned part (see `categories`)."""
        out = {}
        for p, path in self.paths.items():
            if self.order and p == self.order[0]:
                out[p] = "stationary"
                continue
            out[p] = categorize(path, self.part_length[p], config, centre=self.centres[p],
                                engaged_length=self.engaged_length[p], engaged_depth=self.engaged_depth.get(p))
        return out


def _prepare(meshes: list[trimesh.Trimesh]) -> tuple[list[trimesh.Trimesh], np.ndarray]:
    if len(meshes) < 2:
        raise ValueError(f"plan_assembly: need at least 2 parts, got {len(meshes)}")
    out = []
    for idx, m in enumerate(meshes):
        if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
            raise ValueError(f"plan_assembly: part {idx} has no triangles; pass one triangle mesh per part")
        if not np.all(np.isfinite(m.vertices)):
            raise ValueError(f"plan_assembly: part {idx} has non-finite vertices; repair the mesh")
        c = trimesh.Trimesh(np.asarray(m.vertices, float), np.asarray(m.faces), process=False)
        if not c.is_watertight:  # texture seams split vertices; merging may close the mesh
            merged = c.copy()
            merged.merge_vertices(merge_tex=True, merge_norm=True)
            merged.remove_unreferenced_vertices()
            if merged.is_watertight:
                c = merged
        out.append(c)
    lo = np.min([m.bounds[0] for m in out], axis=0)
    hi = np.max([m.bounds[1] for m in out], axis=0)
    offset = 0.5 * (lo + hi)
    for m in out:
        m.apply_translation(-offset)
    return out, offset


def engaged_depth(moving: trimesh.Trimesh, others: list[trimesh.Trimesh], poses: np.ndarray, centre: np.ndarray,
                  engaged_length: float, margin: float = 0.0) -> float:
    """How deep a part sits in the others along its exit: the overlap of its extent and a neighbour's
    extent along the direction from its assembled centre to where it came free (the largest overlap
    over the neighbours whose bounding boxes, grown by `margin`, touch its own). 0 without a move.

    `poses` (n, 4, 4) is its disassembly path from the assembled pose, `engaged_length` the centre
    travel until it was free (``PathResult.engaged_length``)."""
    P = np.asarray(poses, float)
    c = P[:, :3, :3] @ np.asarray(centre, float) + P[:, :3, 3]
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    k = min(int(np.searchsorted(travel, engaged_length)), len(c) - 1)
    u = c[k] - c[0]
    if np.linalg.norm(u) <= 1e-12:
        return 0.0
    u = u / np.linalg.norm(u)
    a = moving.vertices @ u
    lo, hi = moving.bounds[0] - margin, moving.bounds[1] + margin
    depth = 0.0
    for other in others:
        if np.any(other.bounds[0] > hi) or np.any(other.bounds[1] < lo):
            continue
        b = other.vertices @ u
        depth = max(depth, min(a.max(), b.max()) - max(a.min(), b.min()))
    return float(depth)


def _to_world(D: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Displacements in the centred frame -> the input frame: T(o) D T(-o)."""
    out = np.array(D, float, copy=True)
    out[..., :3, 3] = D[..., :3, 3] + offset - D[..., :3, :3] @ offset
    return out


def plan_assembly(meshes: list[trimesh.Trimesh], config: PlannerConfig | None = None, n_poses: int = 12,
                  progress: bool = False) -> PlanResult:
    """Plan an assembly from its meshes in the assembled pose (see module docstring)."""
    cfg = config or PlannerConfig()
    t0 = time.monotonic()
    centred, offset = _prepare(meshes)
    size = float(np.max(np.ptp(np.vstack([m.bounds for m in centred]), axis=0)))
    spacing = cfg.sample_spacing_rel * size
    parts = [PartGeometry.build(m, spacing, cfg.min_samples, cfg.max_samples, seed=k) for k, m in enumerate(centred)]
    margin = cfg.contact_margin_rel * size
    t_min = min(p.thickness for p in parts)
    steps = [float(np.clip(min(cfg.step_rel * size, cfg.step_thickness_frac * max(p.thickness, t_min)),
                           cfg.min_step_rel * size, cfg.step_rel * size)) for p in parts]
    world = CollisionWorld(parts, size, margin, probe_depth=max(0.05 * size, 4 * max(steps)))
    ctx = SearchContext(world, cfg, steps=steps, fine=0.5 * margin, deadline=t0 + cfg.assembly_time_limit_s)

    n = len(parts)
    remaining = list(range(n))
    depth = {p: 1 for p in remaining}
    queue = deque(sorted(remaining, key=lambda p: (parts[p].volume, p)))
    removed: list[int] = []
    raw, engaged, segments, depths = {}, {}, {}, {}
    part_time = {p: 0.0 for p in remaining}
    failed_at_max: set[int] = set()
    attempts = []
    reason, hit_time = "", False
    bar = tqdm(total=n - 1, desc="plan", disable=not progress, leave=False)
    while len(remaining) > 1:
        p = queue.popleft()
        fixed = [q for q in remaining if q != p]
        t_part = time.monotonic()
        res = find_path(ctx, p, fixed, depth[p])
        part_time[p] += time.monotonic() - t_part
        attempts.append((p, depth[p], res.success))
        if res.success:
            removed.append(p)
            remaining.remove(p)
            raw[p], engaged[p], segments[p] = res.poses, res.engaged_length, res.segments
            depths[p] = engaged_depth(centred[p], [centred[q] for q in fixed], res.poses, parts[p].centre,
                                      res.engaged_length, margin)
            failed_at_max.clear()
            # a removal can free the others: start again from depth 1, smallest first, so that
            # deeper searches are spent only when nothing comes out straight, and the largest
            # part is tried only after all others failed
            queue = deque(sorted(remaining, key=lambda q: (parts[q].volume, q)))
            depth = {q: 1 for q in remaining}
            bar.update(1)
            continue
        if res.reason in ("time limit",) or res.reason.startswith("assembly exhausted"):
            hit_time = res.reason == "time limit"
            reason = f"{res.reason} while removing part {p}; {len(remaining)} parts left"
            break
        if depth[p] >= cfg.max_depth:
            failed_at_max.add(p)
        depth[p] = min(depth[p] + 1, cfg.max_depth)
        queue.append(p)
        if failed_at_max >= set(queue):
            reason = (f"no removable part: parts {sorted(remaining)} all blocked with up to "
                      f"{cfg.max_depth} segments ({res.reason})")
            break
    bar.close()

    success = len(remaining) == 1
    order = (remaining + removed[::-1]) if success else []
    paths = {}
    if success:
        base = remaining[0]
        paths[base] = np.tile(np.eye(4), (n_poses, 1, 1))
        raw[base], engaged[base], segments[base], depths[base] = np.eye(4)[None], 0.0, [], 0.0
        for p in removed:
            assembly_path = raw[p][::-1]
            resampled = resample_path(assembly_path, n_poses, parts[p].centre, parts[p].radius)
            paths[p] = _to_world(resampled, offset)
    return PlanResult(
        success=success,
        reason=reason,
        order=order,
        paths=paths,
        raw_paths={p: _to_world(D, offset) for p, D in raw.items()},
        engaged_length=engaged,
        segments=segments,
        part_length={k: parts[k].length for k in range(n)},
        centres={k: parts[k].centre + offset for k in range(n)},
        radius={k: parts[k].radius for k in range(n)},
        expansions=ctx.expansions,
        part_time_s=part_time,
        total_time_s=time.monotonic() - t0,
        hit_time_limit=hit_time,
        attempts=attempts,
        engaged_depth=depths,
    )
