"""Start gaps of commanded trajectories: exact distances between boxes, touching and a peg started
inside a block (gap 0), the simulator's order, the two counterfactual starts that tell a short
approach from misplaced poses, and the aggregate rows built from them."""

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from assemblybench.metrics.evaluation import start_rows
from assemblybench.metrics.start_clearance import carried_start, decomposed_start_gaps, start_gaps
from assemblybench.sim.scenes import block_with_hole, peg

IDENTITY = [1.0, 0, 0, 0]


def still(x, y, z, T=3):
    """T identical poses at (x, y, z), unrotated."""
    return np.tile([*IDENTITY, x, y, z], (T, 1))


def path(start, end, T=3):
    return np.concatenate([np.tile(IDENTITY, (T, 1)), np.linspace(start, end, T)], axis=1)


def test_box_gaps_are_the_distance_times_scale_and_the_first_part_has_none():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    # base at the origin; part 1 starts 0.5 beyond the base's face; part 2 starts 0.25 beyond part 1's end pose
    trajectories = np.stack([still(0, 0, 0), path([1.5, 0, 0], [1.0, 0, 0]), path([2.25, 0, 0], [2.0, 0, 0])])
    gaps = start_gaps([box, box, box], trajectories, np.array([0, 1, 2.0]), scale=0.5)
    assert np.isnan(gaps[0])
    assert gaps[1] == pytest.approx(0.25, abs=1e-9)  # 0.5 x 0.5
    assert gaps[2] == pytest.approx(0.125, abs=1e-9)  # nearest: part 1 at x = 1 (0.25 apart), not the base (1.25)


def test_gaps_follow_the_given_order_not_the_storage_order():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    trajectories = np.stack([still(0, 0, 0), path([1.5, 0, 0], [1.0, 0, 0])])
    gaps = start_gaps([box, box], trajectories, np.array([1, 0.0]), scale=1.0)
    # part 1 is placed first: nothing to meet; part 0 starts touching part 1's end pose: gap 0, intersecting
    assert np.isnan(gaps[1]) and gaps[0] == 0.0
    # a part without a step (not placed) or without finite poses is left out on both sides
    gaps = start_gaps([box, box], trajectories, np.array([0, np.nan]), scale=1.0)
    assert np.isnan(gaps).all()


def test_peg_started_inside_the_block_intersects_and_one_above_the_hole_is_clear():
    block = block_with_hole()  # 10 x 10 x 5 cm, hole of radius 1.5 cm along z, bottom at z = 0
    pin = peg()  # radius 1.4 cm, 6 cm long, centred at its origin
    above = path([0, 0, 0.10], [0, 0, 0.025])  # bottom 2 cm above the block's top face
    inside = path([0.03, 0, 0.05], [0.03, 0, 0.025])  # 3 cm off axis: half-way into the solid block
    gaps = start_gaps([block, pin, pin], np.stack([still(0, 0, 0), above, inside]), np.array([0, 1, 2.0]), scale=10.0)
    assert gaps[1] == pytest.approx(0.2, abs=1e-3)  # 2 cm x 10 (FCL: to 0.1 mm)
    assert gaps[2] == 0.0  # its start cuts through the block's top face


def test_mismatched_lengths_are_an_error():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="one each per part"):
        start_gaps([box], np.stack([still(0, 0, 0), still(2, 0, 0)]), np.array([0, 1.0]), scale=1.0)


def test_start_rows_count_by_hand():
    # 6 parts over two simulated assemblies: NaN = first part; 2 intersecting starts (one failed), 2 clear
    # (one failed); a third assembly was not simulated (no failures known), a fourth not measured
    results = [SimpleNamespace(start_gap=np.array([np.nan, 0.0, 0.2]), sim_failed=np.array([False, True, False])),
               SimpleNamespace(start_gap=np.array([np.nan, 0.0, 0.3]), sim_failed=np.array([False, False, True])),
               SimpleNamespace(start_gap=np.array([np.nan, 0.0]), sim_failed=None),
               SimpleNamespace(start_gap=None, sim_failed=np.array([True]))]
    rows = {r["metric"]: r["value"] for r in start_rows(results, (0.25, 0.5, 0.75))}
    # static, every measured assembly: 5 starts, 3 intersecting; sorted gaps [0, 0, 0, 0.2, 0.3]
    assert rows["n_checked_starts"] == 5 and rows["n_intersecting_starts"] == 3
    assert rows["start_intersects"] == pytest.approx(0.6)
    assert rows["start_gap_q25"] == 0.0 and rows["start_gap_q50"] == 0.0
    assert rows["start_gap_q75"] == pytest.approx(0.2)
    # simulated assemblies only: 4 starts, 2 intersecting
    assert rows["n_sim_checked_starts"] == 4 and rows["sim_start_intersects"] == 0.5
    assert rows["sim_failed_intersecting_start"] == 0.5 and rows["sim_failed_clear_start"] == 0.5
    assert start_rows([SimpleNamespace(start_gap=None, sim_failed=np.array([True]))], (0.5,)) == []
    static = {r["metric"] for r in start_rows(results[2:3], (0.5,))}
    assert "start_intersects" in static and not any(m.startswith("sim_") for m in static)
    assert "start_intersects_approach" not in static  # the counterfactual starts were not measured


def test_start_rows_share_of_the_counterfactual_starts_over_their_own_parts():
    results = [SimpleNamespace(start_gap=np.array([np.nan, 0.0, 0.2]), sim_failed=None,
                               start_gap_approach=np.array([np.nan, 0.1, 0.0]), start_gap_pose=np.array([np.nan, 0.0, 0.0])),
               SimpleNamespace(start_gap=np.array([0.0, np.nan, 0.4]), sim_failed=None,  # predicted first: part 1
                               start_gap_approach=np.array([np.nan, 0.3, 0.2]), start_gap_pose=np.array([0.2, np.nan, 0.1]))]
    rows = {r["metric"]: r["value"] for r in start_rows(results, (0.5,))}
    assert rows["start_intersects"] == pytest.approx(2 / 4)
    assert rows["start_intersects_approach"] == pytest.approx(1 / 4)  # 0.1, 0, 0.3, 0.2
    assert rows["start_intersects_pose"] == pytest.approx(2 / 4)  # 0, 0, 0.2, 0.1


def test_a_carried_start_keeps_the_motion_translation_and_its_turn_about_the_part():
    quarter = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]  # 90 degrees about z
    start, final = np.array([*quarter, 1.0, 2.0, 3.5]), np.array([*IDENTITY, 1.0, 2.0, 3.0])
    onto = np.array([*quarter, -1.0, 0.0, 0.0])
    carried = carried_start(start, final, onto)
    assert carried[4:] == pytest.approx([-1.0, 0.0, 0.5])  # the same 0.5 up
    assert carried[:4] == pytest.approx([0.0, 0.0, 0.0, 1.0], abs=1e-12)  # two quarter turns: 180 degrees about z
    assert carried_start(final, final, onto) == pytest.approx(onto)


def test_a_short_approach_and_a_misplaced_base_are_told_apart():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    # truth: a base at the origin, part 1 comes in from x = 1.5 to 1.0 (its start 0.5 clear of the base)
    true = np.stack([still(0, 0, 0), path([1.5, 0, 0], [1.0, 0, 0])])
    steps = np.array([0, 1.0])
    # the approach is wrong: part 1 placed right but started at x = 0.9, inside the base
    short = np.stack([still(0, 0, 0), path([0.9, 0, 0], [1.0, 0, 0])])
    approach, pose = decomposed_start_gaps([box, box], short, steps, true, 1.0)
    assert start_gaps([box, box], short, steps, 1.0)[1] == 0.0
    assert approach[1] == 0.0 and pose[1] == pytest.approx(0.5)
    # the poses are wrong: part 1's motion is the true one, but the base is predicted 0.8 too far in x
    shifted = np.stack([still(0.8, 0, 0), path([1.5, 0, 0], [1.0, 0, 0])])
    approach, pose = decomposed_start_gaps([box, box], shifted, steps, true, 1.0)
    assert start_gaps([box, box], shifted, steps, 1.0)[1] == 0.0
    assert approach[1] == pytest.approx(0.5) and pose[1] == 0.0
    assert np.isnan(approach[0]) and np.isnan(pose[0])  # the first part meets nothing
    # a part without a prediction has neither; the others still meet it where it truly stands
    missing = short.copy()
    missing[0] = np.nan
    approach, pose = decomposed_start_gaps([box, box], missing, steps, true, 1.0)
    assert np.isnan(approach[0]) and approach[1] == 0.0 and np.isnan(pose).all()


def test_a_real_automate_plug_intersects_when_shifted_sideways_in_its_socket_and_is_clear_above_it():
    import json

    from conftest import REAL_ASSEMBLIES as REAL

    socket = trimesh.load(REAL / "automate_00007" / "asset_socket.obj", force="mesh")
    plug = trimesh.load(REAL / "automate_00007" / "asset_plug.obj", force="mesh")
    lift = json.loads((REAL / "automate_disassembly_dist.json").read_text())["asset_00007"]
    scale = 1.0 / np.ptp(trimesh.util.concatenate([socket, plug]).bounds, axis=0).max()
    # 3 mm off its axis, in the socket; assembled (the CAD's fit clearance); lifted out twice the exit distance
    for offset, intersects in (([0.003, 0, 0], True), ([0, 0, 0], False), ([0, 0, 2 * lift], False)):
        trajectories = np.stack([still(0, 0, 0), path(offset, [0, 0, 0])])
        gaps = start_gaps([socket, plug], trajectories, np.array([0, 1.0]), scale)
        assert (gaps[1] == 0.0) == intersects, offset
        if not intersects:  # the distance trimesh's collision manager finds, in normalised units
            manager = trimesh.collision.CollisionManager()
            manager.add_object("socket", socket)
            moved = plug.copy()
            moved.apply_translation(offset)
            assert gaps[1] == pytest.approx(scale * manager.min_distance_single(moved), rel=1e-6)
