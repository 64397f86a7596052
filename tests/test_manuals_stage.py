"""The manuals stage end to end on a small dataset folder built from real assemblies."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from assemblybench.geometry.frames import to_canonical
from assemblybench.io import schema

REAL = Path(__file__).resolve().parents[2] / "shared" / "real_assemblies"
T = 12


def straight_trajectory(final_pose: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """(T, 7): from final + offset (k = 0) to final (k = T-1) in a straight line."""
    s = np.linspace(1.0, 0.0, T)[:, None]
    traj = np.repeat(final_pose[None], T, axis=0)
    traj[:, 4:] = final_pose[4:] + s * np.asarray(offset, float)
    return traj


def write_dataset(root: Path, assemblies: list[dict]) -> Path:
    """Write a dataset folder in the layout of `io.dataset`.

    Each assembly: {"id", "meshes" (world, assembled, in assembly order), "part_ids",
    "kinds", "offsets" (start - final translation per part), "categories"}; a
    "trajectories" entry (N, T, 7) overrides the straight lines.
    """
    rows = {k: [] for k in ("assemblies", "parts", "points", "trajectories", "steps")}
    rng = np.random.default_rng(0)
    for a in assemblies:
        aid = a["id"]
        allv = np.vstack([m.vertices for m in a["meshes"]])
        scale = 1.0 / float(np.ptp(allv, axis=0).max())
        rows["assemblies"].append(
            dict(assembly_id=aid, source="test", family="test", n_parts=len(a["meshes"]), split="train", seed=0, scale=scale, plan_time_s=0.0)
        )
        for j, (mesh, pid, kind) in enumerate(zip(a["meshes"], a["part_ids"], a["kinds"])):
            canon, pose = to_canonical(mesh)
            rel = f"meshes/{aid}/{pid}.obj"
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            canon.export(root / rel)
            ext = canon.extents if len(canon.faces) else np.zeros(3)
            pts = canon.sample(256, seed=int(rng.integers(1 << 30))) if len(canon.faces) else np.zeros((256, 3))
            rows["parts"].append(
                dict(assembly_id=aid, part_id=pid, name=kind, kind=kind, group_id=j, mesh_path=rel,
                     extent_x=float(ext[0]), extent_y=float(ext[1]), extent_z=float(ext[2]),
                     volume=float(abs(canon.volume)) if len(canon.faces) else 0.0, n_points=256)
            )
            rows["points"].append(dict(assembly_id=aid, part_id=pid, points=[list(map(float, p)) for p in pts]))
            traj = a["trajectories"][j] if "trajectories" in a else straight_trajectory(pose, a["offsets"][j])
            for k in range(T):
                rows["trajectories"].append(dict(assembly_id=aid, step=j, k=k, part_id=pid, **dict(zip(schema.POSE_COLUMNS, map(float, traj[k])))))
            rows["steps"].append(
                dict(assembly_id=aid, step=j, part_id=pid, category=a["categories"][j], text=None, diagram_path=None, segmentation_path=None, flag=None)
            )
    tables = {"assemblies": schema.ASSEMBLIES, "parts": schema.PARTS, "points": schema.POINTS, "trajectories": schema.TRAJECTORIES, "steps": schema.STEPS}
    for name, sch in tables.items():
        frame = pd.DataFrame(rows[name])
        for col, typ in zip(sch.names, sch.types):
            if str(typ) == "int32":
                frame[col] = frame[col].astype("int32")
        schema.write_table(frame, root / f"{name}.parquet", sch)
    schema.write_table(pd.DataFrame(columns=schema.REJECTS.names), root / "rejects.parquet", schema.REJECTS)
    return root


def real_assemblies() -> list[dict]:
    out = []
    lift = json.loads((REAL / "automate_disassembly_dist.json").read_text())
    for folder in ("automate_00004", "automate_00007"):
        socket = trimesh.load(REAL / folder / "asset_socket.obj", force="mesh")
        plug = trimesh.load(REAL / folder / "asset_plug.obj", force="mesh")
        dist = float(next(v for k, v in lift.items() if folder.split("_")[1] in k)) if lift else 0.05
        out.append(dict(id=folder, meshes=[socket, plug], part_ids=["socket", "plug"], kinds=[None, None],
                        offsets=[np.zeros(3), np.array([0, 0, 1.5 * dist])], categories=["stationary", "insertion"]))
    desk = [trimesh.load(REAL / "ikea_desk_alex" / f"{i:02d}.obj", force="mesh") for i in range(11)]
    y_up_to_z_up = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])
    for m in desk:
        m.apply_transform(y_up_to_z_up)
    # bottom-up order by height, each part dropped in from above
    order = np.argsort([m.bounds[0, 2] for m in desk], kind="stable")
    out.append(dict(id="ikea_desk_alex", meshes=[desk[i] for i in order], part_ids=[f"{i:02d}" for i in order], kinds=[None] * 11,
                    offsets=[np.zeros(3)] + [np.array([0, 0, 0.4])] * 10, categories=["stationary"] + ["translational"] * 10))
    return out


@pytest.fixture(scope="module")
def real_dataset(tmp_path_factory):
    if not REAL.exists():
        pytest.skip("shared/real_assemblies not present")
    return write_dataset(tmp_path_factory.mktemp("dataset"), real_assemblies())
