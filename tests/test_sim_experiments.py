"""Friction ablation and physics post-processing: offset starts, stuck shares, the (metric, value)
tables, and (slow) the stages on a one-assembly dataset of a block with a hole and a peg."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd
import pytest

from assemblybench.experiments import EXPERIMENT_METRICS
from assemblybench.experiments.friction import (
    friction_rows,
    offset_predictions,
    offset_trajectory,
    sideways_direction,
    stuck_shares,
)
from assemblybench.experiments.postprocess import mean_point_shift, postprocess_rows
from assemblybench.io import schema


def _traj(T=12, lift=(0.0, 0.0, 0.1)):
    s = np.linspace(1.0, 0.0, T)[:, None]
    traj = np.zeros((T, 7))
    traj[:, 0] = 1.0
    traj[:, 4:] = s * np.asarray(lift)
    return traj


def test_sideways_direction_is_a_unit_vector_perpendicular_to_the_motion():
    rng = np.random.default_rng(3)
    u = sideways_direction(np.array([0.0, 0.0, -0.2]), rng)
    assert np.linalg.norm(u) == pytest.approx(1.0)
    assert u[2] == pytest.approx(0.0, abs=1e-12)
    again = sideways_direction(np.array([0.0, 0.0, -0.2]), np.random.default_rng(3))
    np.testing.assert_array_equal(u, again)
    still = sideways_direction(np.zeros(3), np.random.default_rng(0))  # pure rotation: any direction
    assert np.linalg.norm(still) == pytest.approx(1.0)


def test_offset_trajectory_starts_beside_and_ends_on_the_true_pose():
    traj = _traj()
    out = offset_trajectory(traj, 0.004, np.array([1.0, 0, 0]))
    np.testing.assert_allclose(out[:, 4] - traj[:, 4], 0.004 * (1 - np.arange(12) / 11))
    np.testing.assert_array_equal(out[-1], traj[-1])
    np.testing.assert_array_equal(out[:, :4], traj[:, :4])
    np.testing.assert_array_equal(out[:, 5:], traj[:, 5:])


def _prediction_rows(aid, trajs):
    return pd.DataFrame([{"variant": "ground_truth", "setting": "gt_order", "assembly_id": aid, "step": s, "k": k,
                          "part_id": f"p{s}", **dict(zip(schema.POSE_COLUMNS, p))}
                         for s, t in enumerate(trajs) for k, p in enumerate(t)])


def test_offset_predictions_move_only_starts_of_moving_parts_by_the_share_of_the_size():
    base = np.repeat(_traj()[-1:], 12, axis=0)
    preds = _prediction_rows("a", [base, _traj(lift=(0.0, 0.0, 0.1)), _traj(lift=(0.1, 0.0, 0.0))])
    out = offset_predictions(preds, {"a": 5.0}, 0.01, seed=0)  # size 0.2 m -> 2 mm offset
    assert set(out.variant) == {"ground_truth_offset"} and list(out.columns) == schema.PREDICTIONS.names
    old = preds.sort_values(["step", "k"])[schema.POSE_COLUMNS].to_numpy().reshape(3, 12, 7)
    new = out.sort_values(["step", "k"])[schema.POSE_COLUMNS].to_numpy().reshape(3, 12, 7)
    np.testing.assert_array_equal(new[0], old[0])  # the base does not move
    np.testing.assert_array_equal(new[:, -1], old[:, -1])  # final poses unchanged
    start_shift = new[1:, 0, 4:] - old[1:, 0, 4:]
    np.testing.assert_allclose(np.linalg.norm(start_shift, axis=1), 0.002)
    assert abs(start_shift[0, 2]) < 1e-12 and abs(start_shift[1, 0]) < 1e-12  # sideways of each motion
    with pytest.raises(ValueError, match="no assembly scale"):
        offset_predictions(preds, {}, 0.01, seed=0)


def _metrics(fcds, categories, sim_pa, sim_sr, n_assemblies=1):
    rows = [{"metric": "fcd", "value": v, "assembly_id": "a", "part_id": f"p{i}", "step": i, "k": None, "category": c}
            for i, (v, c) in enumerate(zip(fcds, categories))]
    rows += [{"metric": m, "value": v, "assembly_id": None, "part_id": None, "step": None, "k": None, "category": None}
             for m, v in (("sim_pa", sim_pa), ("sim_sr", sim_sr), ("n_assemblies", n_assemblies))]
    frame = pd.DataFrame(rows)
    frame["step"] = frame["step"].astype("Int32")
    frame["k"] = frame["k"].astype("Int32")
    return frame


def test_stuck_shares_count_moved_parts_above_the_threshold():
    cats = ["stationary", "insertion", "insert+rotate", "translational", "insertion"]
    m = _metrics([0.5, 0.02, 0.001, np.inf, 0.01], cats, 0.4, 0.0)
    shares = stuck_shares(m, 0.01)
    # insertions: 0.02 stuck, 0.001 fine, 0.01 fine (inclusive threshold) -> 1 / 3; the base is left out
    assert shares["insertion"] == (pytest.approx(1 / 3), 3)
    assert shares["all"] == (pytest.approx(2 / 4), 4)  # + the failed (inf) translational part


def test_friction_rows_name_every_arm_as_the_report_shows_them():
    from assemblybench.report.result_tables import _is_share

    cats = ["stationary", "insertion", "insertion"]
    arms = {"no_friction": _metrics([0, 0.0, 0.0], cats, 1.0, 1.0), "friction": _metrics([0, 0.5, 0.0], cats, 2 / 3, 0.0)}
    table = friction_rows(arms, 0.01)
    values = dict(zip(table.metric, table.value))
    assert values["stuck_share_insertion_no_friction"] == 0.0 and values["stuck_share_insertion_friction"] == 0.5
    assert values["sim_pa_friction"] == pytest.approx(2 / 3) and values["sim_sr_no_friction"] == 1.0
    assert all(_is_share(m) for m in table.metric)
    assert list(table.columns) == EXPERIMENT_METRICS.names


def test_postprocess_rows_and_point_shift():
    def agg(pa, sr):
        return pd.DataFrame([{"metric": m, "value": v, "assembly_id": None, "part_id": None, "step": None, "k": None,
                              "category": None} for m, v in (("pa", pa), ("sr", sr), ("n_assemblies", 2), ("n_parts", 8))])

    table = postprocess_rows(agg(0.75, 0.5), agg(0.5, 0.0), 2, 0.01, n_failed_assemblies=1)
    values = dict(zip(table.metric, table.value))
    assert (values["pa_before"], values["pa_after"], values["sr_before"], values["sr_after"]) == (0.75, 0.5, 0.5, 0.0)
    assert values["moved_share"] == 0.25 and values["failed_share"] == 0.5
    points = np.array([[[1.0, 0, 0], [-1.0, 0, 0]]])
    a = np.array([[1.0, 0, 0, 0, 0, 0, 0]])
    b = np.array([[1.0, 0, 0, 0, 0.0, 0.3, 0.4]])  # 0.5 m
    assert mean_point_shift(points, a, b, 2.0)[0] == pytest.approx(1.0)
    turn = np.array([[0.0, 0, 0, 1, 0, 0, 0]])  # 180 degrees about z: each point moves 2 m
    assert mean_point_shift(points, a, turn, 1.0)[0] == pytest.approx(2.0)


# ---------------------------------------------------------------- stages (Newton)


def _pose_cols(pose):
    return dict(zip(schema.POSE_COLUMNS, map(float, pose)))


@pytest.fixture(scope="module")
def peg_dataset(tmp_path_factory, peg_dataset_factory):
    root = tmp_path_factory.mktemp("dataset")
    return root, peg_dataset_factory(root, n_points=64)


CONFIG = {"seed": 0, "sim": {"device": "cpu", "split": None, "chunk_assemblies": 1, "workers": 1},
          "metrics": {"split": None}, "sim_experiments": {"offset_fraction": 0.005}}


@pytest.mark.slow
def test_friction_stage_replays_and_scores_every_arm(peg_dataset, tmp_path):
    from assemblybench.experiments.friction import ARMS
    from assemblybench.stages import sim_experiments as stage
    from assemblybench.stages import simulate

    root, _ = peg_dataset
    cfg = json.dumps(CONFIG)
    paths = {arm: tmp_path / f"{arm}.parquet" for arm in ARMS}
    simulate.run_simulate_gt(argparse.Namespace(dataset=str(root), out=str(paths["no_friction"]), config=cfg, log=None))
    for arm in ARMS[1:]:
        stage.run_simulate_arm(argparse.Namespace(dataset=str(root), out=str(paths[arm]), config=cfg, log=None,
                                                  friction=arm.startswith("friction"), offset=arm.endswith("_offset")))
    offset = schema.read_table(paths["friction_offset"], schema.ROLLOUTS)
    assert set(offset.variant) == {"ground_truth_offset"}
    out = tmp_path / "friction.parquet"
    stage.run_friction_table(argparse.Namespace(dataset=str(root), out=str(out), config=cfg, log=None,
                                                **{arm: str(p) for arm, p in paths.items()}))
    table = schema.read_table(out, EXPERIMENT_METRICS)
    values = dict(zip(table.metric, table.value))
    assert len(table) == 16
    # the straight peg path is collision-free: it goes in with and without friction
    assert values["stuck_share_insertion_no_friction"] == 0.0 and values["stuck_share_insertion_friction"] == 0.0
    assert values["sim_pa_no_friction"] == 1.0 and values["sim_pa_friction"] == 1.0
    assert all(0.0 <= values[f"stuck_share_{arm}"] <= 1.0 for arm in ARMS)


@pytest.mark.slow
def test_postprocess_pushes_a_peg_out_of_the_block(peg_dataset, tmp_path):
    from assemblybench.experiments.postprocess import postprocess_table
    from assemblybench.metrics.config import MetricsConfig
    from assemblybench.sim.config import SimConfig

    root, traj = peg_dataset
    peg = traj["peg"].copy()
    peg[-1, 4] += 0.03  # final pose 30 mm sideways: the peg sits inside the block's wall
    rows = []
    for s, (pid, t) in enumerate([("block", traj["block"]), ("peg", peg)]):
        rows += [{"variant": "v", "setting": "gt_order", "assembly_id": "pegs_0", "step": s, "k": k, "part_id": pid,
                  **_pose_cols(p)} for k, p in enumerate(t)]
    table, poses = postprocess_table(root, pd.DataFrame(rows), "v", "gt_order", SimConfig(device="cpu", workers=1),
                                     MetricsConfig(split=None), 0)
    values = dict(zip(table.metric, table.value))
    assert values["pa_before"] == values["pa_after"] == 0.5  # the block is right, the peg is wrong either way
    assert values["sr_before"] == values["sr_after"] == 0.0
    assert values["moved_share"] > 0 and values["failed_share"] == 0.0  # the overlap was pushed apart
    assert len(poses) == 2 and set(poses.k) == {11}
    with pytest.raises(ValueError, match="no predictions of w/gt_order"):
        postprocess_table(root, pd.DataFrame(rows), "w", "gt_order", SimConfig(device="cpu"), MetricsConfig(split=None), 0)


# ---------------------------------------------------------------- benches


def test_bench_scene_of_the_dataset_is_its_insertion_step(peg_dataset):
    from assemblybench.bench.rollouts import dataset_bench_scene

    root, traj = peg_dataset
    name, task = dataset_bench_scene(str(root), None)
    assert name == "pegs_0_step1" and len(task.fixed_meshes) == 1
    np.testing.assert_allclose(task.trajectory, traj["peg"])
    with pytest.raises(ValueError, match="no assemblies in split"):
        dataset_bench_scene(str(root), "train")


def test_bench_render_writes_a_rate_per_size(tmp_path):
    from assemblybench.cli import main

    out, log = tmp_path / "render.md", tmp_path / "render.log"
    config = json.dumps({"bench": {"render_sizes": [64, 96], "render_diagrams": 2}})
    assert main(["bench-render", "--config", config, "--out", str(out), "--log", str(log)]) == 0
    assert "diagrams per second" in log.read_text()
    table = pd.read_csv(tmp_path / "render.csv")
    rates = dict(zip(table.metric, table.value))
    assert float(rates["diagrams per second, 64 px"]) > 0 and float(rates["diagrams per second, 96 px"]) > 0
    assert "512 px" not in out.read_text()
