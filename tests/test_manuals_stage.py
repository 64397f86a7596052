"""The manuals stage end to end on a small dataset folder built from real assemblies."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from assemblybench.geometry.frames import to_canonical
from assemblybench.io import schema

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
            # a zero-area mesh has no frame: keep it as it is (identity pose)
            canon, pose = to_canonical(mesh) if mesh.area > 0 else (mesh.copy(), np.array([1.0, 0, 0, 0, 0, 0, 0]))
            rel = f"meshes/{aid}/{pid}.obj"
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            canon.export(root / rel)
            ext = canon.extents if len(canon.faces) else np.zeros(3)
            pts = canon.sample(256, seed=int(rng.integers(1 << 30))) if len(canon.faces) else np.zeros((256, 3))
            rows["parts"].append(
                dict(assembly_id=aid, part_id=pid, name=kind, kind=kind, group_id=j, mesh_path=rel,
                     extent_x=float(ext[0]), extent_y=float(ext[1]), extent_z=float(ext[2]),
                     volume=float(abs(canon.volume)) if canon.area > 0 else 0.0, n_points=256)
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


def real_examples(real: Path) -> list[dict]:
    out = []
    lift = json.loads((real / "automate_disassembly_dist.json").read_text())
    for folder in ("automate_00004", "automate_00007"):
        socket = trimesh.load(real / folder / "asset_socket.obj", force="mesh")
        plug = trimesh.load(real / folder / "asset_plug.obj", force="mesh")
        dist = float(next(v for k, v in lift.items() if folder.split("_")[1] in k)) if lift else 0.05
        out.append(dict(id=folder, meshes=[socket, plug], part_ids=["socket", "plug"], kinds=[None, None],
                        offsets=[np.zeros(3), np.array([0, 0, 1.5 * dist])], categories=["stationary", "insertion"]))
    desk = [trimesh.load(real / "ikea_desk_alex" / f"{i:02d}.obj", force="mesh") for i in range(11)]
    y_up_to_z_up = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])
    for m in desk:
        m.apply_transform(y_up_to_z_up)
    # bottom-up order by height, each part dropped in from above
    order = np.argsort([m.bounds[0, 2] for m in desk], kind="stable")
    out.append(dict(id="ikea_desk_alex", meshes=[desk[i] for i in order], part_ids=[f"{i:02d}" for i in order], kinds=[None] * 11,
                    offsets=[np.zeros(3)] + [np.array([0, 0, 0.4])] * 10, categories=["stationary"] + ["translational"] * 10))
    return out


@pytest.fixture(scope="module")
def real_dataset(tmp_path_factory, real_assemblies):
    return write_dataset(tmp_path_factory.mktemp("dataset"), real_examples(real_assemblies))


from assemblybench.cli import main  # noqa: E402
from assemblybench.manuals.build import build_manuals, read_segmentation  # noqa: E402
from assemblybench.manuals.config import ManualsConfig  # noqa: E402


def bad_input_assembly() -> dict:
    """A box; a small cube hidden inside it (invisible in every camera); a degenerate
    mesh (all faces of zero area); a plate on top."""
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    hidden = trimesh.creation.box((0.01, 0.01, 0.01))
    flat = trimesh.Trimesh(vertices=[[0, 0, 0.2], [0.01, 0, 0.2], [0.02, 0, 0.2]], faces=[[0, 1, 2]], process=False)
    plate = trimesh.creation.box((0.08, 0.08, 0.01))
    plate.apply_translation((0, 0, 0.055))
    return dict(id="bad", meshes=[box, hidden, flat, plate], part_ids=["box", "hidden", "flat", "plate"], kinds=[None, "cube", None, None],
                offsets=[np.zeros(3), np.array([0, 0, 0.2]), np.array([0, 0, 0.1]), np.array([0, 0, 0.1])],
                categories=["stationary", "insertion", "translational", "translational"])  # fmt: skip


def test_bad_input_is_flagged_and_the_manual_still_builds(tmp_path):
    dataset = write_dataset(tmp_path / "dataset", [bad_input_assembly()])
    out = tmp_path / "manuals"
    tables = build_manuals(dataset, out, ManualsConfig(sizes=[64, 96], table_size=64, score_size=64), progress=False)
    steps = tables["steps"].set_index("part_id")
    assert "invisible in every camera" in steps.loc["hidden", "flag"]
    assert "degenerate mesh" in steps.loc["flat", "flag"]
    assert pd.isna(steps.loc["plate", "flag"]) and pd.isna(steps.loc["box", "flag"])
    rejects = tables["rejects"]
    assert set(rejects.part_id) == {"hidden", "flat"} and (rejects.stage == "manuals").all()
    assert all(isinstance(t, str) and t for t in steps.text)
    for rel in steps.diagram_path:
        assert (out / rel).exists()
    assert (out / "pages" / "bad.html").exists()
    written = schema.read_table(out / "rejects.parquet", schema.REJECTS)
    assert len(written) == 2


def test_assembly_without_any_drawable_part_still_builds(tmp_path):
    flat = trimesh.Trimesh(vertices=[[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]], faces=[[0, 1, 2]], process=False)
    assembly = dict(id="nothing", meshes=[flat, flat.copy()], part_ids=["a", "b"], kinds=[None, None],
                    offsets=[np.zeros(3), np.array([0, 0, 0.1])], categories=["stationary", "translational"])  # fmt: skip
    dataset = write_dataset(tmp_path / "dataset", [assembly])
    tables = build_manuals(dataset, tmp_path / "manuals", ManualsConfig(sizes=[64], table_size=64, score_size=64), progress=False)
    assert tables["steps"].flag.str.contains("degenerate mesh").all()
    assert "no drawable part in the assembly" in set(tables["rejects"].reason)
    assert len(tables["camera_ranking"]) == 8


@pytest.mark.slow
def test_real_assemblies_end_to_end_and_resume(real_dataset, tmp_path):
    out = tmp_path / "manuals"
    config = json.dumps({"seed": 0, "manuals": {"sizes": [224, 512], "table_size": 224}})
    log = tmp_path / "log.txt"
    assert main(["manuals", "--dataset", str(real_dataset), "--out", str(out), "--config", config, "--log", str(log), "--no-progress"]) == 0
    assert "assemblies" in log.read_text()  # the stage's summary line
    steps = schema.read_table(out / "steps.parquet", schema.STEPS)
    names = schema.read_table(out / "part_names.parquet", schema.PART_NAMES)
    ranking = schema.read_table(out / "camera_ranking.parquet", schema.CAMERA_RANKING)
    assert len(steps) == 2 + 2 + 11 and steps.flag.isna().all()
    assert list(steps[steps.assembly_id == "ikea_desk_alex"].step) == list(range(11))
    assert (steps.groupby("assembly_id").category.first() == "stationary").all()
    # one name per group, unique within a manual, same part -> same name every step
    for aid, frame in names.groupby("assembly_id"):
        per_group = frame.groupby("group").name.nunique()
        assert (per_group == 1).all() and frame.groupby("name").group.nunique().max() == 1
    # the plug goes into the socket from above
    plug = steps[(steps.assembly_id == "automate_00007") & (steps.part_id == "plug")].text.item()
    plug_name = names[(names.assembly_id == "automate_00007") & (names.part_id == "plug")].name.item()
    assert plug_name in plug and ("into" in plug or "through" in plug) and ("above" in plug or "top" in plug)
    # ranking: 8 cameras, ranks 0..7, the chosen one is the best score
    for aid, frame in ranking.groupby("assembly_id"):
        assert sorted(frame["rank"]) == list(range(8))
        assert frame.loc[frame["rank"].idxmin(), "score"] == frame.score.max()
    # diagrams at both sizes, segmentation lossless and consistent with the step
    from PIL import Image

    for row in steps.itertuples():
        image = np.asarray(Image.open(out / row.diagram_path))
        seg = read_segmentation(out / row.segmentation_path)
        assert image.shape == seg.shape == (224, 224)
        assert (out / row.diagram_path.replace("/224/", "/512/")).exists()
        assert seg.max() == row.step and (seg == row.step).any()
    page = (out / "pages" / "ikea_desk_alex.html").read_text()
    assert page.count('class="step"') == 11 and "../diagrams/ikea_desk_alex/512/step_10.png" in page
    # resume: a second run reuses every cached assembly and rewrites nothing
    png = out / steps.diagram_path.iloc[0]
    stamp = png.stat().st_mtime_ns
    build_manuals(real_dataset, out, ManualsConfig.from_dict({"sizes": [224, 512], "table_size": 224}), progress=False)
    assert png.stat().st_mtime_ns == stamp
    pd.testing.assert_frame_equal(schema.read_table(out / "steps.parquet"), steps)


def test_two_worker_processes_write_what_one_writes(tmp_path):
    flat = trimesh.Trimesh(vertices=[[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]], faces=[[0, 1, 2]], process=False)
    nothing = dict(id="nothing", meshes=[flat, flat.copy()], part_ids=["a", "b"], kinds=[None, None],
                   offsets=[np.zeros(3), np.array([0, 0, 0.1])], categories=["stationary", "translational"])  # fmt: skip
    dataset = write_dataset(tmp_path / "dataset", [bad_input_assembly(), nothing])
    cfg = ManualsConfig(sizes=[64], table_size=64, score_size=64)
    one = build_manuals(dataset, tmp_path / "one", cfg, progress=False)
    two = build_manuals(dataset, tmp_path / "two", cfg, progress=False, workers=2)
    for name in one:
        pd.testing.assert_frame_equal(one[name], two[name])
    for rel in one["steps"].diagram_path:
        assert (tmp_path / "one" / rel).read_bytes() == (tmp_path / "two" / rel).read_bytes()
