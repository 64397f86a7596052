"""The planner on real CAD assemblies (tests/data/real_assemblies): AutoMate plugs,
the ASAP beam, the IKEA Alex desk, loaded directly with trimesh."""

import json
import time

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from assemblybench.io.importers import import_folder
from assemblybench.io.validate import validate_assembly
from assemblybench.planning import CATEGORIES, PlannerConfig, plan_assembly
from assemblybench.planning.categories import MIN_DEPTH_REL
from assemblybench.planning.config import CategoryConfig
from conftest import REAL_ASSEMBLIES as REAL


def load_folder(name: str) -> tuple[list[str], list[trimesh.Trimesh]]:
    folder = REAL / name
    if (folder / "config.json").exists():  # ASAP: part-local meshes + final_state [x, y, z, rx, ry, rz]
        config = json.loads((folder / "config.json").read_text())
        meshes = []
        for pid, state in config.items():
            mesh = trimesh.load(folder / f"{pid}.obj", force="mesh")
            M = np.eye(4)
            M[:3, :3] = Rotation.from_euler("xyz", state["final_state"][3:]).as_matrix()
            M[:3, 3] = state["final_state"][:3]
            mesh.apply_transform(M)
            meshes.append(mesh)
        return list(config), meshes
    files = sorted(folder.glob("*.obj"))
    return [f.stem for f in files], [trimesh.load(f, force="mesh") for f in files]


AUTOMATE = sorted(p.name for p in REAL.glob("automate_*") if p.is_dir())


def test_every_shipped_automate_pair_is_checked():
    assert AUTOMATE == ["automate_00004", "automate_00007", "automate_00030", "automate_00301", "automate_00437"]


@pytest.mark.parametrize("name", AUTOMATE)
def test_automate_plug_exit_lift_and_category(name):
    """Exit, lift and category of every shipped plug, the category derived from the geometry
    (the plug's depth in its socket and the lift distance), not hard-coded."""
    asm = import_folder(REAL / name)
    assert validate_assembly(asm) == []
    ids, meshes = asm.part_ids, [p.mesh for p in asm.parts]
    lift = json.loads((REAL / "automate_disassembly_dist.json").read_text())[name.replace("automate", "asset")]
    res = plan_assembly(meshes, PlannerConfig())
    assert res.success, res.reason
    plug, socket = ids.index("plug"), ids.index("socket")
    assert res.order == [socket, plug]
    assert res.segments[plug] == ["translate"]
    start = res.paths[plug][0]  # k = 0: free, above the socket
    direction = start[:3, 3] / np.linalg.norm(start[:3, 3])
    np.testing.assert_allclose(direction, [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(start[:3, :3], np.eye(3), atol=1e-9)
    assert lift <= start[2, 3] < 2 * lift  # starts clear of the socket, not far beyond
    # free after about the lift distance (travel until free, before the exit margin)
    assert res.engaged_length[plug] == pytest.approx(lift, rel=0.2)
    np.testing.assert_allclose(res.paths[plug][-1], np.eye(4), atol=1e-12)
    # depth: the overlap of the plug's and the socket's extents along the exit (z)
    (p_lo, p_hi), (s_lo, s_hi) = meshes[plug].bounds[:, 2], meshes[socket].bounds[:, 2]
    depth = min(p_hi, s_hi) - max(p_lo, s_lo)
    assert res.engaged_depth[plug] == pytest.approx(depth, rel=0.05)
    length = np.ptp(meshes[plug].vertices, axis=0).max()
    rel = CategoryConfig().insertion_part_rel
    inserted = lift >= rel * length or (depth >= MIN_DEPTH_REL * length and lift >= rel * depth)
    assert res.categories() == {socket: "stationary", plug: "insertion" if inserted else "translational"}


def _check_full_plan(res, n):
    assert res.success, res.reason
    assert sorted(res.order) == list(range(n))
    for p in res.order[1:]:
        path = res.paths[p]
        assert path.shape == (12, 4, 4)
        np.testing.assert_allclose(path[-1], np.eye(4), atol=1e-9)
        assert np.linalg.norm(path[0][:3, 3]) > 0 or not np.allclose(path[0][:3, :3], np.eye(3))
    cats = res.categories()
    assert cats[res.order[0]] == "stationary"
    assert set(cats.values()) <= set(CATEGORIES)


def _check_starts_apart(res, meshes):
    """At k = 0 every part is clear of the parts assembled before it (independent check: FCL on the meshes)."""
    for step, p in enumerate(res.order[1:], start=1):
        manager = trimesh.collision.CollisionManager()
        for q in res.order[:step]:
            manager.add_object(str(q), meshes[q])
        moved = meshes[p].copy()
        moved.apply_transform(res.paths[p][0])
        assert not manager.in_collision_single(moved), f"part {p} starts inside the assembly at step {step}"


def test_asap_beam_is_fully_planned():
    ids, meshes = load_folder("asap_beam")
    t0 = time.monotonic()
    res = plan_assembly(meshes, PlannerConfig())
    elapsed = time.monotonic() - t0
    _check_full_plan(res, len(meshes))
    _check_starts_apart(res, meshes)
    print(f"asap_beam order {[ids[p] for p in res.order]} in {elapsed:.2f} s, {res.expansions} expansions")
    assert elapsed < 60


def test_ikea_desk_is_fully_planned():
    ids, meshes = load_folder("ikea_desk_alex")
    t0 = time.monotonic()
    res = plan_assembly(meshes, PlannerConfig())
    elapsed = time.monotonic() - t0
    _check_full_plan(res, len(meshes))
    _check_starts_apart(res, meshes)
    print(f"ikea_desk_alex order {[ids[p] for p in res.order]} in {elapsed:.2f} s, {res.expansions} expansions")
    assert elapsed < 60


def test_plan_is_deterministic():
    _, meshes = load_folder("automate_00007")
    a = plan_assembly(meshes, PlannerConfig())
    b = plan_assembly(meshes, PlannerConfig())
    assert a.order == b.order and a.expansions == b.expansions
    for p in a.paths:
        np.testing.assert_array_equal(a.paths[p], b.paths[p])
