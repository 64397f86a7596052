"""What an assembly is, before planning: named part meshes in the assembled pose.

Both the procedural families and the importers of real data produce an
`Assembly`; the planner, the renderer and the simulator consume it. A part's
`kind` is descriptive only (it feeds part naming); nothing downstream may read a
generator's intended motion, so there is none here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh


@dataclass
class Part:
    part_id: str
    mesh: trimesh.Trimesh  # world frame, assembled pose, metres
    kind: str | None = None  # e.g. "hex bolt"; None for imported parts


@dataclass
class Assembly:
    assembly_id: str
    source: str  # "synthetic" or the importer's name
    family: str  # generator family or the imported folder's name
    parts: list[Part]
    seed: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def meshes(self) -> list[trimesh.Trimesh]:
        return [p.mesh for p in self.parts]

    @property
    def part_ids(self) -> list[str]:
        return [p.part_id for p in self.parts]

    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds of the assembled shape."""
        return np.array(trimesh.util.concatenate(self.meshes).bounds)

    def normalisation_scale(self) -> float:
        """Factor that makes the longest side of the assembled bounding box 1."""
        return 1.0 / float(np.max(np.ptp(self.bounds(), axis=0)))
