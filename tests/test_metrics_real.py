"""Metrics on a real CAD assembly (AutoMate plug and socket, metres)."""

import json
import time

import numpy as np
import pytest

from assemblybench.geometry.frames import to_canonical
from assemblybench.geometry.sampling import sample_surface_points
from assemblybench.io.importers import import_folder
from assemblybench.metrics.config import MetricsConfig
from assemblybench.metrics.evaluation import GroundTruth, evaluate_assembly

T = 12


@pytest.fixture(scope="module")
def plug_socket(real_assemblies):
    folder = real_assemblies / "automate_00004"
    assembly = import_folder(folder, "automate")
    lift = json.loads((real_assemblies / "automate_disassembly_dist.json").read_text())["asset_00004"]
    order = sorted(assembly.parts, key=lambda p: p.part_id != "socket")  # socket first, then plug
    points, trajectories = [], []
    for part in order:
        local, pose = to_canonical(part.mesh)
        points.append(sample_surface_points(local, 1000, seed=0))
        traj = np.tile(pose, (T, 1))
        if part.part_id == "plug":  # comes in straight down from `lift` above its seat
            traj[:, 6] += np.linspace(2 * lift, 0, T)
        trajectories.append(traj)
    world = np.concatenate([p.mesh.vertices for p in order])
    scale = 1.0 / np.ptp(world, axis=0).max()
    return GroundTruth("automate_00004", scale, [p.part_id for p in order], np.array([0, 1]), ["stationary", "insertion"], np.stack(points).astype(float), np.stack(trajectories))


def shifted(traj, part, dz):
    out = traj.copy()
    out[part, :, 6] += dz
    return out


def test_exact_prediction_scores_perfectly(plug_socket):
    gt = plug_socket
    start = time.perf_counter()
    r = evaluate_assembly(gt, gt.trajectories.copy(), np.array([0.0, 1.0]), MetricsConfig(), gt.trajectories.copy(), np.zeros(2, bool))
    assert time.perf_counter() - start < 3.0
    assert r.kd == 1.0 and r.scd == pytest.approx(0, abs=1e-12)
    np.testing.assert_allclose(r.part_cd, 0, atol=1e-12)
    np.testing.assert_allclose(r.acd, 0, atol=1e-12)


def test_plug_offsets_against_the_threshold(plug_socket):
    gt = plug_socket
    side = 1.0 / gt.scale  # metres per normalised unit
    cfg = MetricsConfig()
    # 0.05 normalised: CD <= 2 * 0.05^2 = 0.005 (every point's own image is 0.05 away)
    near = evaluate_assembly(gt, shifted(gt.trajectories, 1, 0.05 * side), None, cfg)
    assert 0 < near.part_cd[1] <= 0.005 and near.part_cd[0] == pytest.approx(0, abs=1e-12)
    # out of its socket by half the assembly's size: clearly wrong
    far = evaluate_assembly(gt, shifted(gt.trajectories, 1, 0.5 * side), None, cfg)
    assert far.part_cd[1] > cfg.pa_threshold
    assert far.scd > near.scd > 0


def test_real_assembly_metrics_do_not_depend_on_the_unit(plug_socket):
    gt = plug_socket
    pred = shifted(gt.trajectories, 1, 0.004)
    ex = shifted(gt.trajectories, 1, 0.002)
    a = evaluate_assembly(gt, pred, None, MetricsConfig(), ex, np.zeros(2, bool))
    mm = GroundTruth(gt.assembly_id, gt.scale / 1000, gt.part_ids, gt.group_ids, gt.categories, gt.points * 1000, gt.trajectories.copy())
    mm.trajectories[..., 4:] *= 1000
    pred_mm, ex_mm = pred.copy(), ex.copy()
    pred_mm[..., 4:] *= 1000
    ex_mm[..., 4:] *= 1000
    b = evaluate_assembly(mm, pred_mm, None, MetricsConfig(), ex_mm, np.zeros(2, bool))
    np.testing.assert_allclose([a.scd, *a.part_cd, *a.acd, *a.fcd], [b.scd, *b.part_cd, *b.acd, *b.fcd], rtol=1e-6, atol=1e-15)
