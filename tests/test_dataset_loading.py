"""Dataset.load reads each assembly from array indexes of the tables: it must give what
filtering, sorting and re-indexing the data frames gives, whatever order the rows are in."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from assemblybench.io import schema
from assemblybench.io.dataset import Dataset

T = 3  # poses per trajectory


def write_tables(root, rng, drop: str | None = None):
    """Two assemblies of 3 and 4 parts, every table's rows shuffled and the assemblies interleaved;
    `drop` leaves out one row of that table."""
    rows = {name: [] for name in ("assemblies", "parts", "points", "trajectories", "steps")}
    for a, n in (("a_0", 3), ("b_1", 4)):
        rows["assemblies"].append({"assembly_id": a, "source": "synthetic", "family": "f", "n_parts": n, "split": "test",
                                   "seed": 0, "scale": 1.5 + n, "plan_time_s": 0.0})
        order = rng.permutation(n)  # step s places part p{order[s]}
        for s, p in enumerate(order):
            pid = f"p{p}"
            rows["steps"].append({"assembly_id": a, "step": s, "part_id": pid, "category": f"c{s}", "text": None,
                                  "diagram_path": None, "segmentation_path": None, "flag": None})
            for k in range(T):
                rows["trajectories"].append({"assembly_id": a, "step": s, "k": k, "part_id": pid,
                                             **dict(zip(schema.POSE_COLUMNS, rng.normal(size=7).tolist()))})
        for p in range(n):
            rows["parts"].append({"assembly_id": a, "part_id": f"p{p}", "name": None if p == 1 else f"n{p}",
                                  "kind": "bolt" if p % 2 else None, "group_id": p // 2, "mesh_path": f"meshes/{a}/p{p}.obj",
                                  "extent_x": 0.0, "extent_y": 0.0, "extent_z": 0.0, "volume": 1.0, "n_points": 5})
            rows["points"].append({"assembly_id": a, "part_id": f"p{p}",
                                   "points": rng.normal(size=(5, 3)).astype(np.float32).tolist()})
    for name, table in rows.items():
        frame = pd.DataFrame(table).sample(frac=1.0, random_state=int(rng.integers(1 << 30))).reset_index(drop=True)
        if name == drop:
            frame = frame.iloc[1:]
        schema.write_table(frame, root / f"{name}.parquet", getattr(schema, name.upper()))
    schema.write_table(pd.DataFrame(columns=schema.REJECTS.names), root / "rejects.parquet", schema.REJECTS)


def reference_load(root, assembly_id):
    """The assembly the plain way: each table filtered to it, sorted by step, indexed by part."""
    read = {n: schema.read_table(root / f"{n}.parquet") for n in ("assemblies", "parts", "points", "trajectories", "steps")}
    of = {n: t[t.assembly_id == assembly_id] for n, t in read.items()}
    steps = of["steps"].sort_values("step")
    order = list(steps.part_id)
    parts = of["parts"].set_index("part_id").loc[order]
    points = of["points"].set_index("part_id").loc[order]
    traj = of["trajectories"].sort_values(["step", "k"])
    return {
        "scale": float(of["assemblies"].scale.iloc[0]),
        "part_ids": order,
        "kinds": [None if pd.isna(k) else k for k in parts.kind],
        "names": [None if pd.isna(k) else k for k in parts.name],
        "group_ids": parts.group_id.to_numpy(),
        "categories": list(steps.category),
        "points": np.stack([np.stack(p) for p in points.points]).astype(np.float64),
        "trajectories": traj[schema.POSE_COLUMNS].to_numpy().reshape(len(order), T, 7),
    }


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_load_equals_the_plain_reading_of_shuffled_tables(tmp_path, seed):
    write_tables(tmp_path, np.random.default_rng(seed))
    data = Dataset(tmp_path)
    for aid in ("a_0", "b_1"):
        record, expected = data.load(aid, meshes=False), reference_load(tmp_path, aid)
        for key, value in expected.items():
            got = getattr(record, key)
            if isinstance(value, np.ndarray):
                assert got.dtype == value.dtype and np.array_equal(got, value), key
            else:
                assert got == value, key
        assert record.split == "test" and record.meshes == []


@pytest.mark.parametrize("table, error", [("points", KeyError), ("trajectories", ValueError)])
def test_a_missing_part_or_pose_row_names_the_table(tmp_path, table, error):
    write_tables(tmp_path, np.random.default_rng(0), drop=table)
    data = Dataset(tmp_path)
    with pytest.raises(error, match=f"{table}.parquet"):
        for aid in data.ids():
            data.load(aid, meshes=False)


def test_an_unknown_assembly_names_the_table(tmp_path):
    write_tables(tmp_path, np.random.default_rng(0))
    with pytest.raises(KeyError, match="assemblies.parquet"):
        Dataset(tmp_path).load("nope", meshes=False)
