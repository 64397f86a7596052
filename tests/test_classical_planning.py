"""Classical planning baseline: FCL scene, OMPL planners, step selection, success tables, the stage."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

pytest.importorskip("ompl", reason="the classical baseline needs the PyPI package ompl")

from assemblybench.baselines.classical import (  # noqa: E402
    CHECKS_PER_SECOND,
    GOAL_NOT_RUN,
    OURS,
    ClassicalConfig,
    StepProblem,
    assembly_problems,
    check_budget,
    free_start,
    ours_success,
    plan_motion,
    select_steps,
    step_rows,
    step_seed,
    success_table,
    translation_bounds,
)
from assemblybench.baselines.fcl_scene import MeshScene, bvh_model  # noqa: E402
from assemblybench.geometry.transforms import quat_angle, quat_slerp  # noqa: E402
from assemblybench.io import schema  # noqa: E402

IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0])
HOLE_R = 0.005  # 40 x 40 x 20 mm block with a 10 mm through hole along z
PEG_R = 0.0025  # 2.5 mm clearance all round
SIDEWAYS = np.array([0, 0, 0, 0, HOLE_R - PEG_R + 0.001, 0, 0])  # the peg's side 1 mm into the hole's wall


def block_with_hole() -> trimesh.Trimesh:
    block = trimesh.creation.box(extents=(0.04, 0.04, 0.02))
    return block.difference(trimesh.creation.cylinder(radius=HOLE_R, height=0.03, sections=48))


def peg(radius: float) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, height=0.03, sections=32)  # centred on its origin


START = np.array([1.0, 0, 0, 0, 0, 0, 0.05])  # 5 cm above the block, upright
GOAL = np.array([1.0, 0, 0, 0, 0, 0, 0.005])  # in the hole, sticking out 5 mm on top


def peg_problem(peg_radius: float, goal=GOAL) -> StepProblem:
    return StepProblem("pb", 1, "peg", peg(peg_radius), START, np.asarray(goal, float), [block_with_hole()], IDENTITY[None])


@pytest.fixture(scope="module")
def block_model():
    return bvh_model(block_with_hole())


# ---------------------------------------------------------------- collision scene


def test_scene_clearance_and_overlap(block_model):
    clear = MeshScene([(block_model, IDENTITY)], bvh_model(peg(PEG_R)))
    assert not clear.in_collision(GOAL)
    assert not clear.in_collision(START)
    assert not clear.in_collision(GOAL + SIDEWAYS - [0, 0, 0, 0, 0.002, 0, 0])  # 1 mm short of the wall
    assert clear.in_collision(GOAL + SIDEWAYS)
    # a peg 1 mm wider than the hole overlaps the wall by 1 mm in the hole
    assert MeshScene([(block_model, IDENTITY)], bvh_model(peg(HOLE_R + 0.001))).in_collision(GOAL)
    # rotated 90 degrees about x, the 30 mm peg lies across the 10 mm hole
    lying = np.r_[np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0, GOAL[4:]]
    assert clear.in_collision(lying)
    # nothing fixed: nothing to hit
    assert not MeshScene([], bvh_model(peg(0.01))).in_collision(GOAL)


def test_free_start_pulls_back_along_the_approach(block_model):
    scene = MeshScene([(block_model, IDENTITY)], bvh_model(peg(PEG_R)))
    assert free_start(scene, START, GOAL, 0.04) == (pytest.approx(START), False)
    # a start 1 mm into the hole's wall, approaching sideways (+x): 0.25 x 4 cm leaves the peg inside the
    # block (x = 13.5 mm), 0.5 x 4 cm takes it clear of the block's side at x = 20 mm (x = 23.5 mm)
    pose, moved = free_start(scene, GOAL + SIDEWAYS, GOAL, 0.04)
    assert moved
    np.testing.assert_allclose(pose, GOAL + SIDEWAYS + [0, 0, 0, 0, 0.02, 0, 0], atol=1e-12)
    # nowhere free along the way (the peg is 1 mm too wide for the hole, approach straight down): unchanged
    wide = MeshScene([(block_model, IDENTITY)], bvh_model(peg(HOLE_R + 0.001)))
    pose, moved = free_start(wide, GOAL + [0, 0, 0, 0, 0, 0, 1e-3], GOAL, 0.001)
    assert not moved


def test_translation_bounds_by_longest_side():
    lo, hi = translation_bounds(np.array([[0.0, 0, 0], [2.0, 1.0, 0.5]]), 1.0)
    np.testing.assert_allclose(lo, [-2, -2, -2])
    np.testing.assert_allclose(hi, [4, 3, 2.5])


def test_goal_in_collision_is_not_planned_by_default():
    rows = step_rows(peg_problem(HOLE_R + 0.001), ClassicalConfig(time_limits_s=(60,)))
    assert [r["algorithm"] for r in rows] == ["RRT", "RRT-Connect"]
    for r in rows:
        assert r["goal_in_collision"] and not r["start_in_collision"] and not r["solved"]
        assert r["status"] == GOAL_NOT_RUN and np.isnan(r["time_s"]) and r["n_checks"] == 0


# ---------------------------------------------------------------- planners


@pytest.mark.slow
def test_rrt_connect_inserts_peg_with_clearance(block_model):
    problem = peg_problem(PEG_R)
    rows = step_rows(problem, ClassicalConfig(planners=("RRT-Connect",), time_limits_s=(60,)))
    (row,) = rows
    assert row["solved"] and row["status"] == "Exact solution"
    assert not row["goal_in_collision"] and 0 < row["time_s"] < 60 and row["n_checks"] > 0
    # the path itself: from start to goal, every waypoint and every 0.2 mm between them free
    scene = MeshScene([(block_model, IDENTITY)], bvh_model(problem.moving_mesh))
    lo, hi = translation_bounds(np.vstack([START[None, 4:], GOAL[None, 4:], block_with_hole().vertices]), 1.0)
    radius = float(np.max(np.linalg.norm(problem.moving_mesh.vertices, axis=1)))
    out = plan_motion(scene, START, GOAL, lo, hi, "RRT-Connect", 60, step_seed(0, "pb", 1), 3e-4, radius)
    assert out.solved
    np.testing.assert_allclose(out.path[0], START, atol=1e-9)
    np.testing.assert_allclose(out.path[-1], GOAL, atol=1e-9)
    assert out.path[:, 6].min() < 0.01  # it entered the hole
    for a, b in zip(out.path[:-1], out.path[1:]):  # OMPL's SE(3) interpolation: linear t, slerp q
        d = np.linalg.norm(b[4:] - a[4:]) + radius * float(quat_angle(a[:4], b[:4]))
        for s in np.linspace(0, 1, int(np.ceil(d / 1e-4)) + 1):
            assert not scene.in_collision(np.r_[quat_slerp(a[:4], b[:4], s), a[4:] + s * (b[4:] - a[4:])])


@pytest.mark.slow
def test_overlapping_goal_fails_both_planners_when_run():
    cfg = ClassicalConfig(time_limits_s=(1,), run_on_invalid_goal=True)
    rows = {r["algorithm"]: r for r in step_rows(peg_problem(PEG_R, GOAL + SIDEWAYS), cfg)}
    assert rows["RRT-Connect"]["goal_in_collision"]
    assert not rows["RRT-Connect"]["solved"] and rows["RRT-Connect"]["status"] == "Invalid goal"
    assert not rows["RRT"]["solved"] and rows["RRT"]["status"] == "Approximate solution"
    assert rows["RRT"]["n_checks"] >= check_budget(1)  # searched until the budget, whatever the machine's speed


@pytest.mark.slow
def test_planning_is_deterministic_given_the_seed(block_model):
    scene = MeshScene([(block_model, IDENTITY)], bvh_model(peg(PEG_R)))
    lo, hi = translation_bounds(np.vstack([START[None, 4:], GOAL[None, 4:], block_with_hole().vertices]), 1.0)
    runs = [plan_motion(scene, START, GOAL, lo, hi, planner, 30, seed, 3e-4, 0.0152)
            for planner in ("RRT-Connect", "RRT") for seed in (8, 8, 9)]
    for a, b, c in (runs[:3], runs[3:]):
        assert a.solved and b.solved
        assert a.n_checks == b.n_checks
        np.testing.assert_array_equal(a.path, b.path)
        assert c.n_checks != a.n_checks or not np.array_equal(c.path, a.path)


@pytest.mark.slow
def test_real_plug_into_socket(real_assemblies):
    folder = real_assemblies / "automate_00004"
    plug = trimesh.load(folder / "asset_plug.obj", force="mesh")
    socket = trimesh.load(folder / "asset_socket.obj", force="mesh")
    centre = plug.centroid.copy()
    plug.apply_translation(-centre)  # canonical-like frame at its centroid
    goal = np.r_[1, 0, 0, 0, centre]  # the assembled pose: 0.3-1 mm clearance, collision-free
    start = np.r_[1, 0, 0, 0, centre + [0, 0, 0.05]]  # lifted well clear along +z
    problem = StepProblem("automate_00004", 1, "plug", plug, start, goal, [socket], IDENTITY[None])
    (row,) = step_rows(problem, ClassicalConfig(planners=("RRT",), time_limits_s=(30,)))
    assert not row["goal_in_collision"] and row["solved"] and row["time_s"] < 30
    # 1 mm further into the socket's floor: the plug's tip overlaps it
    sunk = goal - np.array([0, 0, 0, 0, 0, 0, 0.001])
    (row,) = step_rows(StepProblem("automate_00004", 1, "plug", plug, start, sunk, [socket], IDENTITY[None]),
                       ClassicalConfig(planners=("RRT",), time_limits_s=(30,)))
    assert row["goal_in_collision"] and not row["solved"] and row["status"] == GOAL_NOT_RUN


# ---------------------------------------------------------------- steps and tables


def test_success_table_hand_made():
    steps = pd.DataFrame({
        "algorithm": ["RRT"] * 4 + ["RRT-Connect"] * 4,
        "solved": [True, True, False, False, True, False, False, False],
        "time_s": [9.0, 0.1, 0.1, np.nan, 0.1, np.nan, 0.1, 0.1],  # wall times: ignored
        "n_checks": [c * CHECKS_PER_SECOND for c in (0.5, 3.0, 5.0, 0, 1.5, 0, 5.0, 5.0)],
    })
    table = success_table(steps, [5, 1, 2], ["RRT", "RRT-Connect"])
    assert list(table.columns) == ["algorithm", "time_limit_s", "success_rate", "n"]
    assert list(table.time_limit_s) == [1, 2, 5, 1, 2, 5]
    np.testing.assert_allclose(table.success_rate, [0.25, 0.25, 0.5, 0.0, 0.25, 0.25])
    assert set(table.n) == {4}


def test_ours_success_counts_failures():
    table = ours_success(4, n_failed=1, time_limits_s=[1, 5, 120])
    assert list(table.algorithm.unique()) == [OURS]
    np.testing.assert_allclose(table.success_rate, [0.8, 0.8, 0.8])  # within its expansion budget, not timed
    assert set(table.n) == {5}


def test_select_steps_skips_the_base_and_is_seeded():
    preds = pd.DataFrame([(a, s, k) for a in ("a", "b", "c") for s in range(4) for k in range(3)],
                         columns=["assembly_id", "step", "k"])
    every = select_steps(preds, ["a", "b"], None, 0)
    assert list(zip(every.assembly_id, every.step)) == [("a", 1), ("a", 2), ("a", 3), ("b", 1), ("b", 2), ("b", 3)]
    some = select_steps(preds, None, 4, 3)
    assert len(some) == 4 and (some.step >= 1).all()
    assert some.equals(select_steps(preds, None, 4, 3))
    assert list(some.sort_values(["assembly_id", "step"]).index) == list(some.index)


def _record(meshes, true_poses):
    from assemblybench.io.dataset import AssemblyRecord

    n = len(meshes)
    return AssemblyRecord(assembly_id="pb", split="test", scale=1.0, part_ids=[f"p{i}" for i in range(n)],
                          kinds=[None] * n, names=[None] * n, group_ids=np.arange(n), categories=["translational"] * n,
                          meshes=meshes, points=np.zeros((n, 4, 3)),
                          trajectories=np.repeat(np.asarray(true_poses, float)[:, None], 3, axis=1))


def _pred_rows(poses_by_step, part_ids):
    rows = []
    for step, (poses, pid) in enumerate(zip(poses_by_step, part_ids)):
        for k, pose in enumerate(poses):
            rows.append({"variant": "v", "setting": "gt_order", "assembly_id": "pb", "step": step, "k": k,
                         "part_id": pid, **dict(zip(schema.POSE_COLUMNS, pose))})
    return pd.DataFrame(rows)


def test_assembly_problems_fix_earlier_predicted_parts():
    meshes = [trimesh.creation.box(extents=(1, 1, 1)) for _ in range(3)]
    true = [IDENTITY, IDENTITY + [0, 0, 0, 0, 2, 0, 0], IDENTITY + [0, 0, 0, 0, 4, 0, 0]]
    pred = [np.stack([p + [0, 0, 0, 0, 0, 0, 5 - 2.5 * k] for k in range(3)]) for p in
            (IDENTITY + [0, 0, 0, 0, 0.1, 0, 0], IDENTITY + [0, 0, 0, 0, 2.1, 0, 0], IDENTITY + [0, 0, 0, 0, 4.1, 0, 0])]
    pred[1][-1, 0] = np.nan  # step 1's final pose is unusable
    rows = _pred_rows(pred, ["p0", "p1", "p2"])
    out = {s: (pid, prob, reason) for s, pid, prob, reason in
           assembly_problems(_record(meshes, true), rows, [1, 2], ClassicalConfig())}
    assert set(out) == {1, 2}
    assert out[1][1] is None and "non-finite" in out[1][2]
    pid, prob, reason = out[2]
    assert pid == "p2" and reason is None
    np.testing.assert_allclose(prob.start, pred[2][0])
    np.testing.assert_allclose(prob.goal, pred[2][-1])
    assert len(prob.fixed_meshes) == 1  # only step 0: step 1 fixes nothing
    np.testing.assert_allclose(prob.fixed_poses, pred[0][-1][None])
    np.testing.assert_allclose(prob.true_fixed_poses, np.asarray(true[0])[None])
    np.testing.assert_allclose(prob.true_goal, true[2])


# ---------------------------------------------------------------- the stage on a tiny hand-made dataset


def _write_dataset(root: Path) -> None:
    """Two assemblies of a block and a peg (step 1): one peg with 2.5 mm clearance, one 1 mm too wide."""
    (root / "meshes").mkdir(parents=True)
    asm, parts, points, traj, steps = [], [], [], [], []
    for aid, r_peg, t in (("pb_clear", PEG_R, 0.8), ("pb_tight", HOLE_R + 0.001, 30.0)):
        asm.append({"assembly_id": aid, "source": "synthetic", "family": "peg_block", "n_parts": 2, "split": "test",
                    "seed": 0, "scale": 25.0, "plan_time_s": t})
        (root / "meshes" / aid).mkdir()
        for step, (pid, mesh, final) in enumerate((("block", block_with_hole(), IDENTITY), ("peg", peg(r_peg), GOAL))):
            rel = f"meshes/{aid}/{pid}.obj"
            mesh.export(root / rel)
            parts.append({"assembly_id": aid, "part_id": pid, "name": pid, "kind": None, "group_id": step,
                          "mesh_path": rel, "extent_x": mesh.extents[0], "extent_y": mesh.extents[1],
                          "extent_z": mesh.extents[2], "volume": mesh.volume, "n_points": 2})
            points.append({"assembly_id": aid, "part_id": pid, "points": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.01]]})
            poses = [final, final] if step == 0 else [START, GOAL]
            for k, pose in enumerate(poses):
                traj.append({"assembly_id": aid, "step": step, "k": k, "part_id": pid, **dict(zip(schema.POSE_COLUMNS, pose))})
            steps.append({"assembly_id": aid, "step": step, "part_id": pid, "category": "insertion", "text": None,
                          "diagram_path": None, "segmentation_path": None, "flag": None})
    rejects = [{"stage": "dataset", "assembly_id": "pb_failed", "part_id": None, "path": None, "reason": "planner: stuck"}]
    for name, rows, sch in (("assemblies", asm, schema.ASSEMBLIES), ("parts", parts, schema.PARTS),
                            ("points", points, schema.POINTS), ("trajectories", traj, schema.TRAJECTORIES),
                            ("steps", steps, schema.STEPS), ("rejects", rejects, schema.REJECTS)):
        schema.write_table(pd.DataFrame(rows, columns=sch.names), root / f"{name}.parquet", sch)


def test_stage_writes_both_tables(tmp_path):
    from assemblybench.stages import classical as stage

    _write_dataset(tmp_path / "dataset")
    preds = schema.read_table(tmp_path / "dataset" / "trajectories.parquet")
    preds.insert(0, "setting", "gt_order")
    preds.insert(0, "variant", "assemblydyno")
    schema.write_table(preds, tmp_path / "predictions.parquet", schema.PREDICTIONS)
    parser = argparse.ArgumentParser()
    stage.register(parser.add_subparsers())
    config = {"seed": 0, "classical": {"planners": ["RRT"], "time_limits_s": [0.5, 10], "max_steps": None}}
    args = parser.parse_args(["classical", "--dataset", str(tmp_path / "dataset"), "--predictions",
                              str(tmp_path / "predictions.parquet"), "--out", str(tmp_path / "success.parquet"),
                              "--steps-out", str(tmp_path / "steps.parquet"), "--config", json.dumps(config),
                              "--log", str(tmp_path / "classical.log")])
    assert args.func(args) == 0

    steps = schema.read_table(tmp_path / "steps.parquet", schema.CLASSICAL_STEPS)
    assert list(zip(steps.assembly_id, steps.step)) == [("pb_clear", 1), ("pb_tight", 1)]
    clear, tight = steps.iloc[0], steps.iloc[1]
    assert clear.solved and not clear.goal_in_collision and not clear.true_goal_in_collision and clear.time_s < 10
    assert not tight.solved and tight.goal_in_collision and tight.true_goal_in_collision and tight.status == GOAL_NOT_RUN

    success = schema.read_table(tmp_path / "success.parquet", schema.CLASSICAL_SUCCESS)
    assert list(success.algorithm) == ["RRT", "RRT", OURS, OURS]
    rrt = success[success.algorithm == "RRT"]
    assert list(rrt.n) == [2, 2] and rrt.success_rate.iloc[1] == 0.5
    assert rrt.success_rate.iloc[0] == (0.5 if clear.n_checks <= check_budget(0.5) else 0.0)
    ours = success[success.algorithm == OURS]
    # two assemblies planned (their wall times 0.8 s and 30 s do not count), one the planner gave up on
    np.testing.assert_allclose(ours.success_rate, [2 / 3, 2 / 3])
    assert list(ours.n) == [3, 3]
