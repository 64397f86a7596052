"""The dataset stage on real inputs: procedural families and an imported real assembly."""

import json
import shutil

import numpy as np
import pytest

from assemblybench.geometry.transforms import apply_pose
from assemblybench.io import schema
from assemblybench.io.build import DatasetConfig, build_dataset, list_sources
from assemblybench.io.dataset import Dataset
from assemblybench.planning import PlannerConfig, TrajectoryConfig


@pytest.fixture(scope="module")
def built(tmp_path_factory, real_assemblies):
    root = tmp_path_factory.mktemp("imports")
    shutil.copytree(real_assemblies / "automate_00007", root / "automate_00007")
    shutil.copytree(real_assemblies / "ikea_desk_alex", root / "ikea_desk_alex")  # two open meshes
    cfg = DatasetConfig(n_assemblies=3, families=["bolted_plates", "bayonet"], n_points=200, workers=1,
                        imports=[{"path": str(root)}])  # one folder of two assemblies: the rejected one is a rejects row
    out = tmp_path_factory.mktemp("dataset")
    counts = build_dataset(cfg, PlannerConfig(), TrajectoryConfig(), seed=0, out_dir=out)
    return out, counts


@pytest.mark.slow
def test_every_assembly_is_built_or_rejected_with_a_reason(built):
    out, counts = built
    assert counts == {"requested": 5, "built": 4, "rejected": 1}
    rejects = schema.read_table(out / "rejects.parquet", schema.REJECTS)
    assert set(rejects.assembly_id) == {"real_ikea_desk_alex"}
    assert set(rejects.part_id) == {"08", "09"}


@pytest.mark.slow
def test_tables_agree_and_trajectories_end_in_the_assembled_pose(built, real_assemblies):
    out, _ = built
    data = Dataset(out)
    assert sorted(data.assemblies.split.unique()) == ["test", "train", "val"] or len(data.assemblies) < 3
    for aid in data.ids():
        rec = data.load(aid)
        assert rec.trajectories.shape == (rec.n_parts, 12, 7)
        assert rec.points.shape == (rec.n_parts, 200, 3)
        assert rec.categories[0] == "stationary"
        np.testing.assert_allclose(rec.trajectories[0], np.repeat(rec.trajectories[0, -1:], 12, axis=0), atol=1e-9)
    # the imported plug, placed at its last pose, is back where the source file has it
    plug = data.load("real_automate_00007")
    import trimesh

    source = trimesh.load(real_assemblies / "automate_00007" / "asset_plug.obj", force="mesh")
    i = plug.part_ids.index("plug")
    world = apply_pose(plug.final_poses()[i], plug.meshes[i].vertices)
    np.testing.assert_allclose(world.mean(0), source.vertices.mean(0), atol=1e-5)
    # ... and it leaves upwards (+z), the way AutoMate says it comes out
    assert plug.trajectories[i, 0, 6] - plug.trajectories[i, -1, 6] > 0.01


@pytest.mark.slow
def test_a_rebuild_resumes_from_the_cache_and_gives_the_same_tables(built):
    out, _ = built
    before = schema.read_table(out / "trajectories.parquet")
    cfg = DatasetConfig(n_assemblies=3, families=["bolted_plates", "bayonet"], n_points=200, workers=1)
    build_dataset(cfg, PlannerConfig(), TrajectoryConfig(), seed=0, out_dir=out)  # the imports dropped: fewer rows
    after = schema.read_table(out / "trajectories.parquet")
    synthetic = before[~before.assembly_id.str.startswith("real_")].reset_index(drop=True)
    assert after.equals(synthetic)
    # the per-assembly cache is plain JSON (data, never code to run on loading)
    cached = sorted((out / "cache").rglob("*.json"))
    assert len(cached) == 5 and not list((out / "cache").rglob("*.pkl"))
    assert all("rejects" in json.loads(f.read_text()) for f in cached)


def test_bad_config_entries_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="unknown families"):
        list_sources(DatasetConfig(families=["teapots"]), seed=0)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        list_sources(DatasetConfig(n_assemblies=0, imports=[{"path": str(tmp_path / "nowhere")}]), seed=0)
    with pytest.raises(Exception, match="empty folder"):
        list_sources(DatasetConfig(n_assemblies=0, imports=[{"path": str(tmp_path)}]), seed=0)
