"""Shared test fixtures: where the real example assemblies live (tests/data, carried by the
repository), the project's default config, and a one-step peg-in-hole dataset."""

from __future__ import annotations

from pathlib import Path

import pytest

REAL_ASSEMBLIES = Path(__file__).resolve().parent / "data" / "real_assemblies"
DEFAULT_CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"


def default_config() -> dict:
    """config/config.yaml, validated and with the schema's defaults filled in."""
    from assemblybench.config import load_config

    return load_config(str(DEFAULT_CONFIG))


@pytest.fixture(scope="session")
def real_assemblies() -> Path:
    # the data ships with the repository: a missing folder is a broken checkout, not a reason to skip
    if not REAL_ASSEMBLIES.is_dir():
        raise FileNotFoundError(f"{REAL_ASSEMBLIES}: the real example assemblies are missing from the checkout")
    return REAL_ASSEMBLIES


@pytest.fixture(scope="session")
def peg_dataset_factory():
    """write(root, n_points, ids) -> true trajectories: a dataset folder (io/dataset.py layout) of
    one assembly per id (default one, ``pegs_0``), each a block (step 0) and a peg inserted into its
    hole (step 1)."""

    def write(root: Path, n_points: int, ids: tuple[str, ...] = ("pegs_0",)) -> dict:
        import numpy as np
        import pandas as pd

        from assemblybench.io import schema
        from assemblybench.sim.scenes import peg_in_hole_task

        task = peg_in_hole_task()
        meshes = {"block": task.fixed_meshes[0], "peg": task.moving_mesh}
        T = len(task.trajectory)
        trajectories = {"block": np.repeat(task.fixed_poses[:1], T, axis=0), "peg": task.trajectory}

        def pose(p):
            return dict(zip(schema.POSE_COLUMNS, map(float, p)))

        tables = {name: [] for name in ("assemblies", "parts", "points", "trajectories", "steps")}
        for aid in ids:
            (root / "meshes" / aid).mkdir(parents=True)
            for pid, mesh in meshes.items():
                mesh.export(root / "meshes" / aid / f"{pid}.obj")
            tables["assemblies"].append({"assembly_id": aid, "source": "synthetic", "family": "pegs", "n_parts": 2,
                                         "split": "test", "seed": 0, "scale": task.scale, "plan_time_s": 0.0})
            tables["parts"] += [{"assembly_id": aid, "part_id": pid, "name": pid, "kind": None, "group_id": i,
                                 "mesh_path": f"meshes/{aid}/{pid}.obj", "extent_x": 0.0, "extent_y": 0.0,
                                 "extent_z": 0.0, "volume": float(m.volume), "n_points": n_points}
                                for i, (pid, m) in enumerate(meshes.items())]
            tables["points"] += [{"assembly_id": aid, "part_id": pid,
                                  "points": np.asarray(m.sample(n_points, seed=1), np.float32).tolist()}
                                 for pid, m in meshes.items()]
            tables["trajectories"] += [{"assembly_id": aid, "step": s, "k": k, "part_id": pid, **pose(p)}
                                       for s, pid in enumerate(meshes) for k, p in enumerate(trajectories[pid])]
            tables["steps"] += [{"assembly_id": aid, "step": s, "part_id": pid, "category": c, "text": None,
                                 "diagram_path": None, "segmentation_path": None, "flag": None}
                                for s, (pid, c) in enumerate([("block", "stationary"), ("peg", "insertion")])]
        for name, rows in tables.items():
            schema.write_table(pd.DataFrame(rows), root / f"{name}.parquet", getattr(schema, name.upper()))
        return trajectories

    return write


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """One finished run of the tiny workflow (config/test.yaml), shared by the tests that read one."""
    from test_workflow import run_tiny

    return run_tiny(tmp_path_factory.mktemp("tiny"))
