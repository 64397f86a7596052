"""Read a built dataset folder back as per-assembly records.

Layout of a dataset folder (written by the dataset stage)::

    assemblies.parquet  parts.parquet  points.parquet  trajectories.parquet
    steps.parquet       rejects.parquet
    meshes/<assembly_id>/<part_id>.obj   each part in its canonical frame

Every later stage (manuals, features, training, simulation, evaluation) reads
the data through `Dataset`, so they all agree on order and frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd
import trimesh

from . import schema


@dataclass
class AssemblyRecord:
    """One assembly, every per-part list in assembly (step) order."""

    assembly_id: str
    split: str
    scale: float  # metres -> normalised units (longest assembled side = 1)
    part_ids: list[str]
    kinds: list[str | None]
    names: list[str | None]
    group_ids: np.ndarray  # (N,) identical/similar parts share a group
    categories: list[str]
    meshes: list[trimesh.Trimesh]  # canonical frame; empty when loaded with meshes=False
    points: np.ndarray  # (N, P, 3) canonical frame, metres
    trajectories: np.ndarray  # (N, T, 7) poses, world frame, metres

    @property
    def n_parts(self) -> int:
        return len(self.part_ids)

    def final_poses(self) -> np.ndarray:
        """(N, 7) assembled poses."""
        return self.trajectories[:, -1]


class Dataset:
    """Lazy access to the tables and meshes of one dataset folder."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not (self.root / "assemblies.parquet").exists():
            raise FileNotFoundError(
                f"{self.root}: no assemblies.parquet; build the dataset first "
                "(snakemake --cores 2 <results>/dataset/assemblies.parquet)"
            )
        self._positions: dict[str, dict] = {}  # table -> assembly id -> its row positions, filled on first use

    @cached_property
    def assemblies(self) -> pd.DataFrame:
        return schema.read_table(self.root / "assemblies.parquet", schema.ASSEMBLIES)

    @cached_property
    def parts(self) -> pd.DataFrame:
        return schema.read_table(self.root / "parts.parquet", schema.PARTS)

    @cached_property
    def trajectories(self) -> pd.DataFrame:
        return schema.read_table(self.root / "trajectories.parquet", schema.TRAJECTORIES)

    @cached_property
    def steps(self) -> pd.DataFrame:
        return schema.read_table(self.root / "steps.parquet", schema.STEPS)

    @cached_property
    def points(self) -> pd.DataFrame:
        return schema.read_table(self.root / "points.parquet", schema.POINTS)

    def ids(self, split: str | None = None) -> list[str]:
        frame = self.assemblies
        if split is not None:
            frame = frame[frame.split == split]
        return sorted(frame.assembly_id)

    def _rows(self, table: str, assembly_id: str) -> pd.DataFrame:
        """The rows of `table` of one assembly, in the table's order (the positions of every
        assembly are found in one pass over the table, not in one pass per assembly)."""
        frame = getattr(self, table)
        if table not in self._positions:
            self._positions[table] = frame.groupby("assembly_id", sort=False).indices
        return frame.iloc[self._positions[table].get(assembly_id, [])]

    def load(self, assembly_id: str, meshes: bool = True) -> AssemblyRecord:
        """One assembly; ``meshes=False`` leaves its meshes unread (the models need points and
        poses only, and reading the meshes took half of loading a training split)."""
        row = self.assemblies.set_index("assembly_id").loc[assembly_id]
        steps = self._rows("steps", assembly_id).sort_values("step")
        order = list(steps.part_id)
        parts = self._rows("parts", assembly_id).set_index("part_id").loc[order]
        pts = self._rows("points", assembly_id).set_index("part_id").loc[order]
        traj = self._rows("trajectories", assembly_id).sort_values(["step", "k"])
        n, T = len(order), int(traj.k.max()) + 1
        poses = traj[schema.POSE_COLUMNS].to_numpy().reshape(n, T, 7)
        loaded = [trimesh.load(self.root / p, force="mesh", process=False) for p in parts.mesh_path] if meshes else []
        return AssemblyRecord(
            assembly_id=assembly_id,
            split=str(row.split),
            scale=float(row.scale),
            part_ids=order,
            kinds=[None if pd.isna(k) else k for k in parts.kind],
            names=[None if pd.isna(k) else k for k in parts.name],
            group_ids=parts.group_id.to_numpy(),
            categories=list(steps.category),
            meshes=loaded,
            points=np.stack([np.stack(p) for p in pts.points]).astype(np.float64),
            trajectories=poses,
        )
