"""Step text from hand-made insertions: part, target, direction, twist; wording varies with the seed."""

import numpy as np
import pytest

from assemblybench.geometry.transforms import quat_multiply
from assemblybench.manuals.cameras import Camera
from assemblybench.manuals.step_geometry import step_geometry
from assemblybench.manuals.text import step_sentence, turn_amount
from assemblybench.manuals.writers import ManualContext, TemplateWriter

T = 12
CAM = Camera("iso", 45.0, 35.264)
IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0])


def box_points(half, n=400, seed=0):
    """Points on the surface of a box of half-extents `half` (canonical frame)."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, (n, 3))
    axis = rng.integers(3, size=n)
    p[np.arange(n), axis] = np.sign(p[np.arange(n), axis])
    return p * np.asarray(half)


def path(final, offset, turn_deg=0.0, axis=(0, 0, 1)):
    """(T, 7) straight path from final + offset to final, turning `turn_deg` about `axis` on the way."""
    s = np.linspace(1.0, 0.0, T)
    traj = np.repeat(np.asarray(final, float)[None], T, axis=0)
    traj[:, 4:] += s[:, None] * np.asarray(offset, float)
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    for k in range(T):
        half = -np.radians(turn_deg) * s[k] / 2  # start turned back, so the part turns +turn_deg
        q = np.concatenate([[np.cos(half)], np.sin(half) * a])
        traj[k, :4] = quat_multiply(q, final[:4])
    return traj


def scene(offset, turn_deg=0.0, axis=(0, 0, 1), peg_half=(0.01, 0.01, 0.03), peg_final_z=0.0):
    """A 0.1 m block (part 0) with a peg (part 1) that ends at its centre."""
    base_half = np.array([0.05, 0.05, 0.05])
    pts = np.stack([box_points(base_half), box_points(peg_half, seed=1)])
    final_peg = IDENTITY.copy()
    final_peg[6] = peg_final_z
    traj = np.stack([np.repeat(IDENTITY[None], T, 0), path(final_peg, offset, turn_deg, axis)])
    halves = np.stack([base_half, np.asarray(peg_half)])
    return traj, pts, halves


def describe(traj, pts, halves):
    return step_geometry(1, traj, pts, halves, CAM, size=0.1)


def test_insertion_from_above_names_part_target_and_direction():
    geo = describe(*scene(offset=(0, 0, 0.2)))
    assert (geo.relation, geo.approach, geo.targets, geo.twist_deg) == ("into", "above", [0], 0.0)
    text = step_sentence(geo, "peg", ["block"], np.random.default_rng(0))
    assert "peg" in text and "into the block" in text
    assert ("from above" in text.lower()) or ("from the top" in text.lower())


def test_side_approach_uses_camera_right():
    right = CAM.basis()[0]
    geo = describe(*scene(offset=0.2 * right))
    assert geo.approach == "right"
    geo = describe(*scene(offset=-0.2 * right))
    assert geo.approach == "left"
    towards_viewer = -CAM.basis()[2] * np.array([1, 1, 0])
    geo = describe(*scene(offset=0.2 * towards_viewer / np.linalg.norm(towards_viewer)))
    assert geo.approach == "front"


def test_through_when_part_sticks_out_both_sides():
    geo = describe(*scene(offset=(0, 0, 0.3), peg_half=(0.01, 0.01, 0.08)))
    assert geo.relation == "through"


def test_resting_on_top_is_onto_not_into():
    geo = describe(*scene(offset=(0, 0, 0.2), peg_half=(0.02, 0.02, 0.01), peg_final_z=0.06))
    assert (geo.relation, geo.approach) == ("onto", "above")


def test_twist_sense_seen_along_the_motion():
    # moving down (-z) while turning +90 deg about +z: seen from above (looking along
    # the motion) that is counterclockwise; about -z it is clockwise
    ccw = describe(*scene(offset=(0, 0, 0.2), turn_deg=90, axis=(0, 0, 1)))
    cw = describe(*scene(offset=(0, 0, 0.2), turn_deg=90, axis=(0, 0, -1)))
    assert ccw.twist_deg == pytest.approx(-90, abs=1) and cw.twist_deg == pytest.approx(90, abs=1)
    text = step_sentence(cw, "hex bolt", ["block"], np.random.default_rng(0))
    assert "a quarter turn clockwise" in text
    # a turn beyond half a revolution adds up over the increments
    assert describe(*scene(offset=(0, 0, 0.2), turn_deg=270, axis=(0, 0, -1))).twist_deg == pytest.approx(270, abs=1)


def test_small_turns_are_not_mentioned():
    assert describe(*scene(offset=(0, 0, 0.2), turn_deg=5)).twist_deg == 0.0


def test_turn_words():
    assert turn_amount(92) == "a quarter turn" and turn_amount(180) == "half a turn"
    assert turn_amount(720) == "2 full turns" and turn_amount(130) == "about 130 degrees"


def test_wording_varies_with_seed_and_is_deterministic():
    geo = describe(*scene(offset=(0, 0, 0.2)))
    texts = {step_sentence(geo, "peg", ["block"], np.random.default_rng(s)) for s in range(20)}
    assert len(texts) >= 3
    assert step_sentence(geo, "peg", ["block"], np.random.default_rng(4)) == step_sentence(geo, "peg", ["block"], np.random.default_rng(4))


def test_template_writer_first_step_and_repeated_parts():
    traj, pts, halves = scene(offset=(0, 0, 0.2))
    geos = [step_geometry(j, traj, pts, halves, CAM, 0.1) for j in range(2)]
    ctx = ManualContext("a", np.array([0, 1]), ["block", "peg"], geos, seed=3)
    texts = TemplateWriter().write_steps(ctx, ["block", "peg"])
    assert "block" in texts[0] and "work surface" in texts[0] or "surface" in texts[0]
    assert "peg" in texts[1]
    ctx = ManualContext("a", np.array([0, 0]), ["plate A"], geos, seed=3)
    texts = TemplateWriter().write_steps(ctx, ["plate A"])
    assert "another plate A" in texts[1] and "the plate A" not in texts[1]
