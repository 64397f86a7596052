"""Part names for a manual: group similar parts, give each group one generic,
singular name, unique within the manual.

Similar parts are found as the appendix does, by their bounding-box sizes: two
parts fall in one group when their sorted canonical extents agree within a
relative tolerance. A group's name comes from the generator's part kind when
there is one, otherwise from `classify_shape`, a small rule-based classifier on
shape features (aspect ratios, cross-section, holes, fill, wall thickness).
Names carry no colour and no orientation words (left, right, horizontal, ...).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import trimesh

COLOUR_WORDS = {
    "red", "green", "blue", "yellow", "black", "white", "grey", "gray", "orange",
    "purple", "pink", "brown", "silver", "gold", "golden", "cyan", "magenta",
}  # fmt: skip
ORIENTATION_WORDS = {
    "left", "right", "horizontal", "vertical", "top", "bottom", "upper", "lower",
    "front", "rear", "back", "inner", "outer",
}  # fmt: skip
BANNED_WORDS = COLOUR_WORDS | ORIENTATION_WORDS
IRREGULAR_PLURALS = {"feet": "foot", "teeth": "tooth", "legs": "leg", "axes": "axis", "bushes": "bush"}


def clean_name(text: str) -> str:
    """Lowercase, singular, words only, no colour or orientation words ("Left_Side_Panels" -> "side panel")."""
    words = [w.strip("-") for w in re.split(r"[^a-z0-9-]+", str(text).replace("_", " ").lower())]
    words = [w for w in words if w and w not in BANNED_WORDS]
    if not words:
        return "part"
    last = words[-1]
    if last in IRREGULAR_PLURALS:
        last = IRREGULAR_PLURALS[last]
    elif last.endswith("ies") and len(last) > 4:
        last = last[:-3] + "y"
    elif last.endswith("s") and not last.endswith(("ss", "us", "is")) and len(last) > 3:
        last = last[:-1]
    words[-1] = last
    return " ".join(words)


# ------------------------------------------------------------------ shape features


@dataclass
class ShapeFeatures:
    extents: np.ndarray  # (3,) sorted, largest first
    genus: int  # handles (through holes) of the closed surface; 0 when unknown
    fill: float  # volume / convex-hull volume (1 when not a closed volume)
    wall: float  # 2 volume / area, divided by the largest extent: thin walls are small
    roundness_long: float  # cross-section across the longest axis vs its circle
    roundness_thin: float  # cross-section across the shortest axis vs its circle
    relative_size: float  # largest extent / the assembly's largest extent


def _roundness(points2d: np.ndarray) -> float:
    """Convex-hull area / area of the circle through the farthest hull point from
    the bounding-box centre: 1 for a circle, 0.83 for a hexagon, 0.64 for a square."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points2d)
    except (QhullError, ValueError):
        return 0.0
    hp = points2d[hull.vertices]
    centre = 0.5 * (hp.min(axis=0) + hp.max(axis=0))
    r = np.max(np.linalg.norm(hp - centre, axis=1))
    return float(hull.volume / (np.pi * r * r)) if r > 0 else 0.0


def shape_features(mesh: trimesh.Trimesh, assembly_extent: float | None = None) -> ShapeFeatures:
    """Features of a (canonical-frame) mesh; any frame works, axes are re-derived."""
    verts = np.asarray(mesh.vertices, float)
    centred = verts - verts.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    local = centred @ vt.T  # principal axes of the vertex cloud
    ext = np.ptp(local, axis=0)
    order = np.argsort(-ext)
    ext, local = ext[order], local[:, order]
    merged = mesh.copy()
    merged.merge_vertices()
    closed = bool(merged.is_watertight) and merged.volume > 0
    if closed:
        genus = max(0, int(round((2 * merged.body_count - merged.euler_number) / 2)))
        hull_volume = merged.convex_hull.volume
        fill = float(merged.volume / hull_volume) if hull_volume > 0 else 1.0
        wall = float(2 * merged.volume / merged.area) / max(ext[0], 1e-12)
    else:
        genus, fill, wall = 0, 1.0, 1.0
    return ShapeFeatures(
        extents=ext,
        genus=genus,
        fill=fill,
        wall=wall,
        roundness_long=_roundness(local[:, [1, 2]]),
        roundness_thin=_roundness(local[:, [0, 1]]),
        relative_size=float(ext[0] / assembly_extent) if assembly_extent else 1.0,
    )


ROUND = 0.88  # a 24-gon scores 0.99, an octagon 0.90
HEX = (0.78, 0.88)  # a hexagon scores 0.83


def classify_shape(f: ShapeFeatures) -> str:
    """A generic part name from shape features.

    flat (c/a < 0.2 and c/b < 0.5): ring or disc when round across the thin axis (a hole makes
    a ring), bar when also narrow (b/a < 0.25), else panel when it spans at least
    half the assembly, plate otherwise.
    elongated (b/a < 0.5): round cross-section gives rod (a/b >= 6), pin
    (>= 2.5) or peg; hexagonal gives hex rod; a thin-walled open profile gives
    bracket; else bar (a/b >= 4) or block.
    compact: thin walls around much empty hull space give bracket (never when
    round); a round part with one through hole and little fill gives sleeve;
    other holes or cavities (fill < 0.88) give socket; round gives peg; else block.
    """
    a, b, c = f.extents
    if a <= 0 or not np.isfinite(a):
        return "part"
    bb, cc = b / a, c / a
    round_any = max(f.roundness_long, f.roundness_thin) > ROUND
    thin_walled = f.fill < 0.55 and f.wall < 0.12 and not round_any
    if cc < 0.2 and c / max(b, 1e-12) < 0.5:
        if f.roundness_thin > ROUND and bb > 0.85:
            return "ring" if f.genus >= 1 else "disc"
        if thin_walled and c / max(b, 1e-12) > 0.3:
            return "bracket"
        if bb < 0.25:
            return "bar"
        return "panel" if f.relative_size >= 0.5 else "plate"
    if bb < 0.5:
        if f.roundness_long > ROUND and c / b > 0.85:
            slender = a / b
            return "rod" if slender >= 6 else "pin" if slender >= 2.5 else "peg"
        if HEX[0] <= f.roundness_long <= HEX[1] and c / b > 0.8:
            return "hex rod"
        if thin_walled:
            return "bracket"
        return "bar" if a / b >= 4 else "block"
    if thin_walled:
        return "bracket"
    if round_any and f.genus == 1 and f.fill < 0.6:
        return "sleeve"
    if f.genus >= 1 or f.fill < 0.88:
        return "socket"
    return "peg" if round_any else "block"


# ------------------------------------------------------------------ grouping and naming


def group_by_extents(extents: np.ndarray, kinds: list[str | None], rel_tol: float = 0.05) -> np.ndarray:
    """(N,) group index per part, numbered by first appearance.

    Parts i, j share a group when their kinds agree and every sorted extent
    agrees within `rel_tol`: |e_i - e_j| <= rel_tol * max(e_i, e_j). Greedy: a part
    joins the first group whose first member it matches.
    """
    ext = -np.sort(-np.asarray(extents, float), axis=1)
    groups = np.full(len(ext), -1, dtype=int)
    leaders: list[int] = []
    for i in range(len(ext)):
        for g, j in enumerate(leaders):
            if kinds[i] != kinds[j]:
                continue
            if np.all(np.abs(ext[i] - ext[j]) <= rel_tol * np.maximum(ext[i], ext[j]) + 1e-12):
                groups[i] = g
                break
        else:
            groups[i] = len(leaders)
            leaders.append(i)
    return groups


SIZE_WORDS = {2: ["large", "small"], 3: ["large", "medium", "small"]}


def unique_names(base: list[str], sizes: list[float], distinct_ratio: float = 1.25) -> list[str]:
    """Make group names unique: groups sharing a base name get size words when their
    sizes differ by `distinct_ratio` from one to the next ("large plate", "small
    plate"), otherwise letters in order of appearance ("plate A", "plate B")."""
    out = list(base)
    for name in dict.fromkeys(base):
        members = [g for g, b in enumerate(base) if b == name]
        if len(members) == 1:
            continue
        by_size = sorted(members, key=lambda g: -sizes[g])
        ratios = [sizes[by_size[i]] / max(sizes[by_size[i + 1]], 1e-12) for i in range(len(by_size) - 1)]
        if len(members) in SIZE_WORDS and all(r >= distinct_ratio for r in ratios):
            for word, g in zip(SIZE_WORDS[len(members)], by_size):
                out[g] = f"{word} {name}"
        else:
            for letter, g in zip("ABCDEFGHIJKLMNOPQRSTUVWXYZ", members):
                out[g] = f"{name} {letter}"
    return out


def name_parts(
    meshes: list[trimesh.Trimesh],
    kinds: list[str | None],
    rel_tol: float = 0.05,
) -> tuple[np.ndarray, list[str], list[str]]:
    """Group and name the parts of one assembly.

    Returns (group per part, unique name per group, naming source per group:
    "kind" or "shape").
    """
    extents = np.array([np.sort(np.ptp(np.asarray(m.vertices), axis=0))[::-1] if len(m.vertices) else np.zeros(3) for m in meshes])
    groups = group_by_extents(extents, kinds, rel_tol)
    assembly_extent = float(extents.max()) if len(extents) else 1.0
    base, sizes, sources = [], [], []
    for g in range(groups.max() + 1):
        first = int(np.flatnonzero(groups == g)[0])
        if kinds[first]:
            base.append(clean_name(kinds[first]))
            sources.append("kind")
        else:
            drawable = len(meshes[first].faces) and meshes[first].area > 0
            base.append(classify_shape(shape_features(meshes[first], assembly_extent)) if drawable else "part")
            sources.append("shape")
        sizes.append(float(np.prod(np.maximum(extents[first], 1e-9)) ** (1 / 3)))
    return groups, unique_names(base, sizes), sources
