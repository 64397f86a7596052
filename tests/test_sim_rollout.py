"""Rollouts in Newton on a peg and a block with a hole (manifold3d): what should go in goes in,
what passes through the block is stopped, a world in a batch equals the same world alone, and a
collision-free rollout follows the commanded motion (translation and rotation)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from assemblybench.geometry.frames import to_canonical
from assemblybench.geometry.transforms import quat_angle
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import RolloutTask, rollout, rollout_batch
from assemblybench.sim.scenes import final_error, insertion_trajectory, peg_in_hole_task

pytestmark = pytest.mark.slow
CFG = SimConfig(device="cpu")


@pytest.fixture(scope="module")
def cylinder_runs():
    tasks = {
        "straight": peg_in_hole_task(),  # 1 mm radial clearance
        "offset_0.5mm": peg_in_hole_task(offset=(0.0005, 0, 0)),
        "offset_5mm": peg_in_hole_task(offset=(0.005, 0, 0)),
    }
    results = rollout_batch(list(tasks.values()), CFG)
    return tasks, dict(zip(tasks, results))


def test_straight_and_within_clearance_insertions_go_in(cylinder_runs):
    tasks, res = cylinder_runs
    for name in ("straight", "offset_0.5mm"):
        assert not res[name].blown_up
        assert final_error(tasks[name], res[name].executed[-1]) < 1e-4, name  # 0.1 mm
        assert not res[name].contact.any(), name


def test_offset_beyond_clearance_is_stopped_on_the_top_face(cylinder_runs):
    tasks, res = cylinder_runs
    r = res["offset_5mm"]
    assert not r.blown_up and r.contact[-1]
    # commanded: peg bottom 5 mm above the block's bottom; stopped on the top face, 45 mm higher
    assert final_error(tasks["offset_5mm"], r.executed[-1]) == pytest.approx(0.045, abs=0.003)
    # rim-edge contacts nudge it toward the hole (2 to 4 mm, by how the peg's facets meet the rim's),
    # never back onto the axis: it stays on the top face (above)
    assert np.abs(r.executed[-1, 4:6] - tasks["offset_5mm"].trajectory[-1, 4:6]).max() < 4.5e-3


def test_world_in_a_batch_equals_the_same_rollout_alone(cylinder_runs):
    tasks, res = cylinder_runs
    alone = rollout(tasks["offset_5mm"], CFG)
    np.testing.assert_array_equal(alone.executed, res["offset_5mm"].executed)
    np.testing.assert_array_equal(alone.contact, res["offset_5mm"].contact)


def test_box_peg_in_square_hole():
    good = peg_in_hole_task(box_peg=True, clearance=0.001)
    bad = peg_in_hole_task(box_peg=True, clearance=0.001, offset=(0, 0.005, 0))
    r_good, r_bad = rollout_batch([good, bad], CFG)
    assert final_error(good, r_good.executed[-1]) < 1e-4
    assert final_error(bad, r_bad.executed[-1]) > 0.04


def test_sideways_pass_through_the_block_is_blocked():
    task = peg_in_hole_task()
    # peg at mid height of the block, commanded from x = -0.1 to x = +0.1 through the solid wall
    traj = insertion_trajectory(task.trajectory[-1], lift=(-0.2, 0, 0), offset=(0.1, 0, 0.01))
    task.trajectory = traj
    r = rollout(task, CFG)
    assert not r.blown_up and r.contact.any()
    assert r.executed[-1, 4] < -0.05 + 0.015 + 1e-3  # stopped at the block's outer face (x = -0.05 - radius)


def test_collision_free_rotation_follows_the_command():
    part, _ = to_canonical(trimesh.creation.box((0.02, 0.04, 0.08)))
    far, far_pose = to_canonical(trimesh.creation.box((0.01, 0.01, 0.01)))
    far_pose[4:] = 0.5
    T, axis = 12, np.array([1.0, 1, 1]) / np.sqrt(3)
    traj = np.zeros((T, 7))
    for k in range(T):
        x, y, z, w = Rotation.from_rotvec(axis * np.pi / 2 * k / (T - 1)).as_quat()
        traj[k] = [w, x, y, z, 0.01 * k, 0.0, -0.005 * k]
    r = rollout(RolloutTask([far], far_pose[None], part, traj, scale=1 / 0.6), CFG)
    assert not r.contact.any() and not r.blown_up
    assert np.abs(r.executed[:, 4:] - traj[:, 4:]).max() < 1e-5
    assert np.degrees(quat_angle(r.executed[:, :4], traj[:, :4])).max() < 0.01


def test_contact_buffer_overflow_reruns_the_batch_with_room():
    """Newton drops contacts beyond its buffer; a batch that overflowed runs again, so a world
    pressed onto a block gives the same result in a starved batch as alone."""
    identity = np.array([1.0, 0, 0, 0, 0, 0, 0])
    box, block = trimesh.creation.box((0.02, 0.02, 0.04)), trimesh.creation.box((0.1, 0.1, 0.05))
    traj = np.repeat(identity[None], 4, axis=0)
    traj[:, 6] = np.linspace(0.06, 0.03, 4)  # ends 15 mm into the block
    task = RolloutTask([block], identity[None].copy(), box, traj, scale=10.0)
    config = SimConfig(device="cpu", substeps=8, max_substep_motion=10.0)
    alone = rollout(task, config)
    starved = rollout_batch([task] * 3, config.with_(contacts_per_world=1))  # room for 3 contacts in all
    assert alone.contact[-1] and alone.info["peak_contacts"] <= alone.info["contact_capacity"]
    assert starved[0].info["peak_contacts"] > 3 and starved[0].info["contact_capacity"] > starved[0].info["peak_contacts"]
    for res in starved:
        np.testing.assert_array_equal(res.executed, alone.executed)


def test_project_settings_keep_the_peg_out_of_the_wall_and_let_it_into_its_hole():
    """The default config's simulator settings (negative margin, collision every substep): the
    same reference outcomes as the paper's margin."""
    from conftest import default_config

    config = SimConfig.from_dict(default_config()["sim"]).with_(device="cpu")
    straight, off5 = peg_in_hole_task(), peg_in_hole_task(offset=(0.005, 0, 0))
    wall = peg_in_hole_task()
    wall.trajectory = insertion_trajectory(wall.trajectory[-1], lift=(-0.2, 0, 0), offset=(0.1, 0, 0.01))
    r_straight, r_off5, r_wall = rollout_batch([straight, off5, wall], config)
    assert final_error(straight, r_straight.executed[-1]) < 1e-4
    # resting on the top face, its centre 45 mm above the goal; it may tip about the rim's edge
    # (7 degrees with a margin of -0.005, 11 with -0.01), which a vertex distance would count
    assert r_off5.executed[-1, 6] - off5.trajectory[-1, 6] == pytest.approx(0.045, abs=0.003)
    assert not r_wall.blown_up and r_wall.executed[-1, 4] < -0.05 + 0.015 + 1e-3
