"""Geometric sanity checks of a generated assembly: closed single bodies, no overlaps.

Two parts overlap when the volume of their boolean intersection exceeds
max(OVERLAP_ABS, OVERLAP_REL * smaller part's volume); touching faces give ~0.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ..assembly import Part
from ..primitives import degenerate_faces, to_manifold

OVERLAP_ABS = 1e-9  # m^3 (1 mm^3)
OVERLAP_REL = 1e-4


def part_problems(mesh: trimesh.Trimesh) -> list[str]:
    """Reasons a part mesh is unusable; empty when it is a watertight positive single body."""
    problems = []
    if not mesh.is_watertight:
        problems.append("not watertight")
    if mesh.volume <= 0:
        problems.append(f"volume {mesh.volume:.3g} <= 0")
    n_bad = len(degenerate_faces(np.asarray(mesh.vertices), np.asarray(mesh.faces)))
    if n_bad:
        problems.append(f"{n_bad} degenerate faces")
    if len(to_manifold(mesh).decompose()) != 1:
        problems.append("more than one body")
    return problems


def intersection_volumes(parts: list[Part]) -> dict[tuple[str, str], float]:
    """Boolean intersection volume (m^3) of every pair of parts whose boxes meet."""
    solids = [to_manifold(p.mesh) for p in parts]
    bounds = [p.mesh.bounds for p in parts]
    out = {}
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            lo = np.maximum(bounds[i][0], bounds[j][0])
            hi = np.minimum(bounds[i][1], bounds[j][1])
            if np.any(hi < lo):
                continue
            out[(parts[i].part_id, parts[j].part_id)] = (solids[i] ^ solids[j]).volume()
    return out


def overlapping_pairs(parts: list[Part]) -> list[tuple[str, str, float]]:
    """Pairs whose intersection volume passes the overlap threshold."""
    vol = {p.part_id: p.mesh.volume for p in parts}
    bad = []
    for (a, b), v in intersection_volumes(parts).items():
        if v > max(OVERLAP_ABS, OVERLAP_REL * min(vol[a], vol[b])):
            bad.append((a, b, v))
    return bad
