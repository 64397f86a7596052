"""Fast checks of the rollout kinematics, substep choice, blow-up tests and collision meshes (no Newton run)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assemblybench.io.importers import import_folder
from assemblybench.sim.collision_mesh import MAX_ABS_ERROR, collision_mesh, surface_hausdorff
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import (
    RolloutTask,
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


def _record_one_interval(before: np.ndarray, after: np.ndarray, allowed: float, far_limit: float = 30.0):
    """Run the device's interval check once on the CPU for one world: one vertex at the part's origin."""
    import warp as wp

    from assemblybench.sim import world_kernels as wk

    to_q = lambda pose: np.r_[pose[4:], pose[1:4], pose[0]].astype(np.float32)  # noqa: E731
    arr = lambda x, dt: wp.array(np.asarray(x), dtype=dt, device="cpu")  # noqa: E731
    body_q = arr(to_q(after)[None], wp.transform)
    history = arr(np.stack([to_q(before), np.zeros(7, np.float32)])[:, None], wp.transform)
    alive, code, step, moved = (wp.zeros(1, dtype=d, device="cpu") for d in (wp.int32, wp.int32, wp.int32, wp.float32))
    alive.fill_(1)
    wp.launch(
        wk.kernels()["record_interval"], dim=1, device="cpu",
        inputs=[
            wp.zeros(1, dtype=wp.int32, device="cpu"), arr([0], wp.int32), body_q,
            wp.zeros(1, dtype=wp.spatial_vector, device="cpu"), wp.zeros(1, dtype=wp.int32, device="cpu"),
            arr(np.zeros((1, 3), np.float32), wp.vec3), arr([0], wp.int32), arr([1], wp.int32),
            arr(np.zeros((1, 3), np.float32), wp.vec3), arr([far_limit], wp.float32), arr([[allowed]], wp.float32),
            history, wp.zeros((2, 1), dtype=wp.int32, device="cpu"), alive, code, step, moved,
        ],
    )
    recorded = _body_q_to_pose(history.numpy()[1, 0])
    return int(code.numpy()[0]), recorded, _body_q_to_pose(body_q.numpy()[0])


def test_blowup_tests_of_the_interval_kernel():
    from assemblybench.sim import world_kernels as wk

    start = np.array([1.0, 0, 0, 0, 0, 0, 0])
    ok = np.array([1.0, 0, 0, 0, 1.0, 0, 0])
    allowed = 3 * 1.0 + 0.25  # factor x commanded 1.0 + slack x part size 1.0
    code, recorded, _ = _record_one_interval(start, ok, allowed)
    assert code == wk.NOT_BLOWN_UP
    np.testing.assert_allclose(recorded, ok)
    assert _record_one_interval(start, np.full(7, np.nan), allowed)[0] == wk.NON_FINITE
    assert _record_one_interval(start, np.array([1.0, 0, 0, 0, 40.0, 0, 0]), allowed)[0] == wk.FAR_OUTSIDE
    code, recorded, parked = _record_one_interval(start, np.array([1.0, 0, 0, 0, 3.5, 0, 0]), allowed)
    assert code == wk.JUMPED  # 3.5 > 3.25
    np.testing.assert_allclose(recorded, start)  # the last sane pose is kept ...
    np.testing.assert_allclose(parked[:4], start[:4])  # ... and the body parked far out of the scene
    assert np.all(parked[4:] - start[4:] > 1e3)
    assert "moved 3.5 sim units, commanded 1" in wk.blowup_message(code, 0, 3.5, 1.0)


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
    fine = trimesh.creation.icosphere(subdivisions=5, radius=0.005)  # 20480 faces, 5 mm
    cm = collision_mesh(fine, 2500, max_error=0.01)
    assert cm.decimated and len(cm.faces) <= 2500
    # a 2.5k-face sphere deviates from the 20k one by well under 1 % of the radius and the absolute bound, but not by 0
    assert 0 < cm.hausdorff < min(0.005 * np.sqrt(12) * 0.005, MAX_ABS_ERROR)
    # scaled to 1 m the same decimation is millimetres off: above the absolute bound, the mesh is kept
    assert not collision_mesh(trimesh.creation.icosphere(subdivisions=5, radius=1.0), 2500, max_error=0.01).decimated


def test_decimated_collision_meshes_of_automate_00030_keep_its_clearance(real_assemblies):
    # 1 % of the diagonal (0.54-0.73 mm) let the socket be decimated 0.43 mm off, as much as the clearance
    asm = import_folder(real_assemblies / "automate_00030")
    for part in asm.parts:
        cm = collision_mesh(part.mesh, 2500, max_error=0.01)
        if cm.decimated:
            simple = trimesh.Trimesh(cm.vertices, cm.faces, process=False)
            assert surface_hausdorff(part.mesh, simple, seed=1) <= 1.2 * MAX_ABS_ERROR
        assert cm.hausdorff <= MAX_ABS_ERROR < 0.3e-3 / 4

