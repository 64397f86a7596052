"""Checks an assembly must pass before it is planned: sound meshes, no heavy overlaps.

Each failure is a (part_id, reason) pair; the dataset stage writes them to the
rejects table and leaves the assembly out, so nothing disappears silently.
"""

from __future__ import annotations

import itertools

import manifold3d
import numpy as np
import trimesh

from ..geometry.assembly import Assembly


def to_manifold(mesh: trimesh.Trimesh) -> manifold3d.Manifold:
    return manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
        )
    )


def mesh_problems(mesh: trimesh.Trimesh) -> list[str]:
    """Reasons a part mesh cannot be used (empty list when it is sound).

    Zero-area (collinear) triangles are accepted in a closed solid of positive
    volume: CAD tessellations need them to keep the surface closed where edges
    of different lengths meet, and they bound no volume. Elsewhere they are
    named beside the defect that rejects the mesh.
    """
    if len(mesh.faces) == 0:
        return ["mesh has no triangles"]
    bad = ~np.isfinite(np.asarray(mesh.vertices, float)).all(axis=1)
    if bad.any():  # every other test below would be meaningless
        return [f"{int(bad.sum())} vertices with non-finite (NaN or inf) coordinates; fix or remove them"]
    problems = []
    if np.any(np.ptp(mesh.vertices, axis=0) <= 0):
        problems.append("mesh is flat (zero extent along an axis)")
    if not mesh.is_watertight:
        problems.append("mesh is not watertight (open or non-manifold edges); repair or re-export it closed")
    elif mesh.volume <= 0:
        problems.append("mesh has non-positive volume (inverted faces); fix the winding")
    n_degenerate = int(np.sum(mesh.area_faces <= 0))
    if n_degenerate and problems:
        problems.append(f"{n_degenerate} degenerate (zero-area) triangles")
    return problems


def overlap_problems(assembly: Assembly, max_overlap: float) -> list[tuple[str, str]]:
    """Pairs of parts whose intersection exceeds `max_overlap` of the smaller part's volume."""
    out = []
    solids = [to_manifold(p.mesh) for p in assembly.parts]
    for (i, a), (j, b) in itertools.combinations(enumerate(assembly.parts), 2):
        lo = np.maximum(a.mesh.bounds[0], b.mesh.bounds[0])
        hi = np.minimum(a.mesh.bounds[1], b.mesh.bounds[1])
        if np.any(hi <= lo):
            continue
        shared = (solids[i] ^ solids[j]).volume()
        smaller = min(a.mesh.volume, b.mesh.volume)
        if shared > max_overlap * smaller:
            out.append((a.part_id, f"overlaps part {b.part_id} by {100 * shared / smaller:.1f} % of the smaller part's volume"))
    return out


def validate_assembly(assembly: Assembly, max_overlap: float = 0.01) -> list[tuple[str | None, str]]:
    """All problems of an assembly as (part_id or None, reason)."""
    problems: list[tuple[str | None, str]] = []
    if len(assembly.parts) < 2:
        problems.append((None, f"an assembly needs at least 2 parts, found {len(assembly.parts)}"))
    for part in assembly.parts:
        problems += [(part.part_id, r) for r in mesh_problems(part.mesh)]
    if not problems:  # booleans need sound meshes
        problems += overlap_problems(assembly, max_overlap)
    return problems
