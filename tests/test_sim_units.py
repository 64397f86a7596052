"""Fast checks of the rollout kinematics, substep choice, blow-up tests and collision meshes (no Newton run)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assemblybench.sim.collision_mesh import collision_mesh, surface_hausdorff
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import (
    RolloutTask,
    _blowup_reason,
    _body_q_to_pose,
    commanded_velocities,
    rollout_batch,
    substeps_for,
    vertex_motion,
)


def _traj(translations, angles_z):
    out = []
    for t, a in zip(translations, angles_z):
        out.append([np.cos(a / 2), 0, 0, np.sin(a / 2), *t])
    return np.array(out, float)


def test_commanded_velocity_is_finite_difference_of_com():
    traj = _traj([(0, 0, 0), (0.1, 0, -0.2)], [0.0, np.pi / 2])
    v = commanded_velocities(traj, dt=0.5, com_local=np.zeros(3))
    np.testing.assert_allclose(v[0, :3], [0.2, 0, -0.4], atol=1e-12)
    np.testing.assert_allclose(v[0, 3:], [0, 0, np.pi], atol=1e-12)  # 90 degrees in 0.5 s about +z


def test_commanded_velocity_with_offset_centre_of_mass():
    # the frame origin turns 90 degrees about z in place; a COM at local (1, 0, 0) moves (1,0,0) -> (0,1,0)
    traj = _traj([(0, 0, 0), (0, 0, 0)], [0.0, np.pi / 2])
    v = commanded_velocities(traj, dt=1.0, com_local=np.array([1.0, 0, 0]))
    np.testing.assert_allclose(v[0, :3], [-1, 1, 0], atol=1e-12)


def test_substeps_grow_with_fast_intervals():
    pts = np.array([[0.0, 0, 0]])
    slow = _traj([(0, 0, 0), (0.6, 0, 0)], [0, 0])  # 0.6 / 60 = 0.01 per substep: fine at limit 0.02
    fast = _traj([(0, 0, 0), (2.5, 0, 0)], [0, 0])  # 2.5 / 60 = 0.042 -> 3 x 60 substeps
    cfg = SimConfig(substeps=60, max_substep_motion=0.02)
    assert substeps_for(pts, slow, cfg) == 60
    assert substeps_for(pts, fast, cfg) == 180


def test_vertex_motion_includes_rotation():
    pts = np.array([[1.0, 0, 0]])
    traj = _traj([(0, 0, 0), (0, 0, 0)], [0, np.pi / 2])
    np.testing.assert_allclose(vertex_motion(pts, traj), [np.sqrt(2)])


def test_body_q_layout_conversion():
    np.testing.assert_allclose(_body_q_to_pose(np.array([1, 2, 3, 0.1, 0.2, 0.3, 0.9])), [0.9, 0.1, 0.2, 0.3, 1, 2, 3])


def test_blowup_reasons():
    cfg = SimConfig()
    p = {
        "scene_centre": np.zeros(3), "scene_size": 10.0, "part_size": 1.0,
        "verts_sim": np.array([[0.0, 0, 0]]), "commanded_motion": np.array([1.0]),
    }
    start = np.array([1.0, 0, 0, 0, 0, 0, 0])
    ok = np.array([1.0, 0, 0, 0, 1.0, 0, 0])
    assert _blowup_reason(p, start, ok, 0, cfg) is None
    assert "non-finite" in _blowup_reason(p, start, np.full(7, np.nan), 0, cfg)
    assert "far outside" in _blowup_reason(p, start, np.array([1.0, 0, 0, 0, 40.0, 0, 0]), 0, cfg)
    assert "moved" in _blowup_reason(p, start, np.array([1.0, 0, 0, 0, 3.5, 0, 0]), 0, cfg)  # > 3 * 1 + 0.25


def test_bad_predictions_are_flagged_not_crashed():
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    nan_traj = np.tile([1.0, 0, 0, 0, 0, 0, 0], (12, 1))
    nan_traj[3, 5] = np.nan
    zero_q = np.tile([0.0, 0, 0, 0, 0, 0, 0], (12, 1))
    tasks = [RolloutTask([box], np.array([[1.0, 0, 0, 0, 1, 1, 1]]), box, t, 5.0, key=(i,)) for i, t in enumerate([nan_traj, zero_q])]
    results = rollout_batch(tasks, SimConfig(device="cpu"))
    assert [r.blown_up for r in results] == [True, True]
    assert "non-finite" in results[0].reason and "zero quaternion" in results[1].reason
    assert results[0].executed.shape == (12, 7) and results[1].key == (1,)


def test_config_rejects_unknown_keys_and_maps_friction_override():
    with pytest.raises(ValueError, match="unknown keys"):
        SimConfig.from_dict({"substep": 60})
    cfg = SimConfig.from_dict({"friction_override": True})
    assert (cfg.effective_mu, cfg.effective_kf) == (1.0, 1000.0)
    assert (SimConfig().effective_mu, SimConfig().effective_kf) == (0.0, 0.0)


def test_hausdorff_of_shifted_mesh_is_the_shift():
    a = trimesh.creation.box((1.0, 1.0, 1.0))
    b = a.copy()
    b.apply_translation([0.1, 0, 0])
    assert surface_hausdorff(a, b, n_samples=4000) == pytest.approx(0.1, abs=2e-3)


def test_collision_mesh_keeps_coarse_and_decimates_fine_meshes():
    coarse = trimesh.creation.box((1.0, 1.0, 1.0))
    cm = collision_mesh(coarse, 2500)
    assert not cm.decimated and cm.hausdorff == 0.0
    fine = trimesh.creation.icosphere(subdivisions=5, radius=1.0)  # 20480 faces
    cm = collision_mesh(fine, 2500, max_error=0.01)
    assert cm.decimated and len(cm.faces) <= 2500
    # a 2.5k-face sphere deviates from the 20k one by well under 1 % of the radius, but not by 0
    assert 0 < cm.hausdorff < 0.005 * np.sqrt(12)
