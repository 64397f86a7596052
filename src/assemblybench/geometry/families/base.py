"""What every procedural family shares: the spec, a part collector, and sampling helpers.

A family builds its parts in a local frame (metres) with manifold3d solids and
hands them to `PartList`; `generate_assembly` then turns the whole assembly by
one of the 24 axis-aligned orientations so that the data do not all come apart
along the same world axis.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np
from manifold3d import Manifold

from ..assembly import Part
from ..primitives import place, to_trimesh

MM = 1e-3

# The descriptive part vocabulary; a family may only use these words.
KINDS = frozenset(
    {
        "plate", "hex bolt", "nut", "washer", "shaft", "bearing", "retaining ring", "gear", "housing",
        "lid", "screw", "bracket", "rail", "slider", "flange", "hinge leaf", "pin", "wheel", "pulley",
        "axle", "cap", "panel", "dowel", "block", "t-nut", "end plate", "fork", "spacer", "plug",
        "jar", "fastener", "frame", "base plate",
    }
)


@dataclass(frozen=True)
class FamilySpec:
    build: Callable[[np.random.Generator], list[Part]]
    description: str


class PartList:
    """Collects (solid, kind) pairs; identical parts are rigid copies of one solid."""

    def __init__(self) -> None:
        self._items: list[tuple[Manifold, str]] = []

    def add(self, solid: Manifold, kind: str, R: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> None:
        if kind not in KINDS:
            raise ValueError(f"part kind {kind!r} is not in the vocabulary geometry.families.base.KINDS")
        self._items.append((place(solid, R, t), kind))

    def __len__(self) -> int:
        return len(self._items)

    def solids(self) -> list[Manifold]:
        return [m for m, _ in self._items]

    def parts(self) -> list[Part]:
        out = []
        for i, (m, kind) in enumerate(self._items):
            if m.is_empty() or m.volume() <= 0:
                raise RuntimeError(f"part {i:02d} ({kind}) came out empty: the family's dimensions conflict")
            out.append(Part(part_id=f"{i:02d}", mesh=to_trimesh(m), kind=kind))
        return out


def clearance(rng: np.random.Generator) -> float:
    """Radial clearance of one assembly's fits: 0.2-1.0 mm."""
    return float(rng.uniform(0.2, 1.0)) * MM


def uniform_mm(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi)) * MM


def axis_aligned_rotations() -> np.ndarray:
    """(24, 3, 3): every proper rotation that maps the coordinate axes onto themselves."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            R = np.zeros((3, 3))
            for row, (col, s) in enumerate(zip(perm, signs)):
                R[row, col] = s
            if np.linalg.det(R) > 0:
                out.append(R)
    return np.array(out)


def orient(parts: list[Part], R: np.ndarray) -> list[Part]:
    """Turn a whole assembly rigidly about the origin."""
    M = np.eye(4)
    M[:3, :3] = R
    for p in parts:
        p.mesh.apply_transform(M)
    return parts
