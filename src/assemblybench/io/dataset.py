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
import pyarrow.parquet as pq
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

    @cached_property
    def _index(self) -> "_TableIndex":
        return _TableIndex(self)

    def load(self, assembly_id: str, meshes: bool = True) -> AssemblyRecord:
        """One assembly; ``meshes=False`` leaves its meshes unread (the models need points and
        poses only, and reading the meshes took half of loading a training split)."""
        ix = self._index
        if assembly_id not in ix.assembly_row:
            raise KeyError(f"{self.root}/assemblies.parquet: no assembly {assembly_id!r}")
        split, scale = ix.assembly_row[assembly_id]
        steps = ix.step_rows.get(assembly_id, _NO_ROWS)
        steps = steps[np.argsort(ix.step[steps], kind="stable")]
        order = [str(p) for p in ix.step_part[steps]]
        parts = ix.rows_of("parts", assembly_id, order)
        pts = ix.rows_of("points", assembly_id, order)
        traj = ix.trajectory_rows.get(assembly_id, _NO_ROWS)
        traj = traj[np.lexsort((ix.trajectory_k[traj], ix.trajectory_step[traj]))]
        n, T = len(order), int(ix.trajectory_k[traj].max()) + 1 if len(traj) else 0
        if len(traj) == 0 or len(traj) != n * T:
            raise ValueError(f"{self.root}/trajectories.parquet: {assembly_id} has {len(traj)} rows, expected "
                             f"{n} parts x {T}; rebuild the dataset")
        poses = ix.poses[traj].reshape(n, T, 7)
        loaded = [trimesh.load(self.root / ix.part_mesh[r], force="mesh", process=False) for r in parts] if meshes else []
        return AssemblyRecord(
            assembly_id=assembly_id,
            split=split,
            scale=scale,
            part_ids=order,
            kinds=[None if pd.isna(k) else k for k in ix.part_kind[parts]],
            names=[None if pd.isna(k) else k for k in ix.part_name[parts]],
            group_ids=ix.part_group[parts],
            categories=[str(c) for c in ix.step_category[steps]],
            meshes=loaded,
            points=np.stack([ix.points_of(r) for r in pts]).astype(np.float64),
            trajectories=poses,
        )


_NO_ROWS = np.zeros(0, dtype=np.int64)


class _TableIndex:
    """The dataset's tables as arrays with each assembly's row positions, built once: loading
    an assembly then slices arrays instead of filtering, sorting and re-indexing data frames
    (which took most of the time of loading a training split)."""

    def __init__(self, dataset: Dataset):
        a = dataset.assemblies
        self.assembly_row = {aid: (str(sp), float(sc)) for aid, sp, sc in zip(a.assembly_id, a.split, a.scale)}
        steps, traj = dataset.steps, dataset.trajectories
        self.step_rows = steps.groupby("assembly_id", sort=False).indices
        self.step, self.step_part = steps.step.to_numpy(), steps.part_id.to_numpy(object)
        self.step_category = steps.category.to_numpy(object)
        self.trajectory_rows = traj.groupby("assembly_id", sort=False).indices
        self.trajectory_step, self.trajectory_k = traj.step.to_numpy(), traj.k.to_numpy()
        self.poses = traj[schema.POSE_COLUMNS].to_numpy()
        parts = dataset.parts
        self.part_kind, self.part_name = parts.kind.to_numpy(object), parts.name.to_numpy(object)
        self.part_group, self.part_mesh = parts.group_id.to_numpy(), parts.mesh_path.to_numpy(object)
        self._dataset = dataset
        self._part_rows: dict[str, dict] = {}  # table -> (assembly id, part id) -> row position
        self._points: tuple[np.ndarray, np.ndarray, pd.DataFrame] | None = None

    def rows_of(self, table: str, assembly_id: str, part_ids: list[str]) -> np.ndarray:
        """The positions in `table` (parts or points) of the parts `part_ids` of one assembly."""
        if table not in self._part_rows:
            frame = self._dataset.parts if table == "parts" else self._point_table()[2]
            self._part_rows[table] = {key: i for i, key in enumerate(zip(frame.assembly_id, frame.part_id))}
        rows = self._part_rows[table]
        missing = [p for p in part_ids if (assembly_id, p) not in rows]
        if missing:
            raise KeyError(f"{self._dataset.root}/{table}.parquet: {assembly_id} has no rows for parts {missing}; "
                           "rebuild the dataset")
        return np.array([rows[(assembly_id, p)] for p in part_ids], dtype=np.int64)

    def _point_table(self) -> tuple[np.ndarray, np.ndarray, pd.DataFrame]:
        """(row offsets, every point as one (M, 3) float32 array, the id columns) of points.parquet,
        read as Arrow lists: their values are taken as one array, not one small array per point."""
        if self._points is None:
            table = pq.read_table(self._dataset.root / "points.parquet")
            if "points" not in table.schema.names:
                raise ValueError(f"{self._dataset.root}/points.parquet: no points column; rebuild the dataset")
            column = table.column("points").combine_chunks()
            flat = column.flatten().flatten().to_numpy(zero_copy_only=False).reshape(-1, 3)
            ids = table.select(["assembly_id", "part_id"]).to_pandas()
            self._points = (column.offsets.to_numpy(), flat, ids)
        return self._points

    def points_of(self, row: int) -> np.ndarray:
        offsets, flat, _ = self._point_table()
        return flat[offsets[row] : offsets[row + 1]]
