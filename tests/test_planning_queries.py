"""The planner's signed-distance and inside queries on a box whose answers are known by hand."""

import numpy as np
import trimesh

from assemblybench.planning.collision import PartGeometry


def box_part() -> PartGeometry:
    # a 2 x 2 x 2 box centred at the origin: the distance to its surface is known in closed form
    return PartGeometry.build(trimesh.creation.box((2.0, 2.0, 2.0)), spacing=0.5, min_samples=16,
                              max_samples=256, seed=0)


def test_signed_distance_of_a_box_is_exact_and_capped():
    part = box_part()
    points = np.array([[0.0, 0.0, 0.5],    # inside, 0.5 below the top face
                       [0.0, 0.0, 1.25],   # outside, 0.25 above it
                       [1.5, 0.0, 0.0],    # outside, 0.5 beyond a side face
                       [0.0, 0.0, 3.0]])   # 2 above the top: farther than the cap
    d = part.signed_distance(points, 1.0)
    np.testing.assert_allclose(d, [-0.5, 0.25, 0.5, 1.0], atol=1e-6)
    # one cap per point: the last point is now within reach
    d = part.signed_distance(points, np.array([1.0, 1.0, 1.0, 2.5]))
    np.testing.assert_allclose(d, [-0.5, 0.25, 0.5, 2.0], atol=1e-6)


def test_a_small_query_after_a_large_one_reads_only_its_own_points():
    part = box_part()
    rng = np.random.default_rng(0)
    many = rng.uniform(-0.9, 0.9, (5000, 3))  # all inside: negative distances fill the buffers
    assert (part.signed_distance(many, 1.0) < 0).all()
    assert part.confirm_inside(many, 1.0).all()
    few = np.array([[0.0, 0.0, 1.5], [0.0, 1.2, 0.0]])  # outside, 0.5 and 0.2 from the box
    np.testing.assert_allclose(part.signed_distance(few, 1.0), [0.5, 0.2], atol=1e-6)
    assert not part.confirm_inside(few, 1.0).any()
    assert part.signed_distance(few[:0], 1.0).shape == (0,)
