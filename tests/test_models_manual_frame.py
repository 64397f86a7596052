"""The models' target frame: what the manual determines.

The cameras are 90 degrees apart about the up axis, so an assembly and its quarter
turn get the same diagrams and text; the targets, expressed in the manual
camera's frame, must then be the same too, and they must map back to the world.
"""

import numpy as np
import pytest
import trimesh
from PIL import Image

from assemblybench.geometry.transforms import apply_pose, quat_multiply
from assemblybench.io.dataset import Dataset
from assemblybench.manuals.build import build_manuals
from assemblybench.manuals.cameras import manual_frame
from assemblybench.manuals.config import ManualsConfig
from assemblybench.models.data import assembled_centre, to_normalised, to_world
from test_manuals_stage import write_dataset


def random_poses(rng, shape):
    q = rng.normal(size=shape + (4,))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.concatenate([q * np.sign(q[..., :1]), rng.normal(size=shape + (3,))], axis=-1)


def test_manual_frame_turns_about_up_by_minus_the_azimuth():
    q = manual_frame(90.0, "z")
    # a turn by -90 deg about z maps +y (the camera at azimuth 90) onto +x (azimuth 0)
    x = apply_pose(np.concatenate([q, np.zeros(3)]), np.array([[0.0, 1.0, 0.0]]))
    assert np.allclose(x, [[1.0, 0.0, 0.0]])
    assert np.allclose(manual_frame(0.0), [1, 0, 0, 0])
    with pytest.raises(ValueError, match="up_axis"):
        manual_frame(45.0, "w")


def test_normalised_frame_round_trip_and_point_placement():
    """Oracle: the world poses come back from the targets, and a part placed with its
    normalised pose sits where the world pose puts it, turned, shifted and scaled."""
    rng = np.random.default_rng(0)
    poses = random_poses(rng, (3, 5))
    centre, scale, frame = rng.normal(size=3), 2.5, manual_frame(225.0)
    norm = to_normalised(poses, centre, scale, frame)
    assert np.allclose(to_world(norm, centre, scale, frame), poses)
    pts = rng.normal(size=(20, 3))
    world = apply_pose(poses[1, 2], pts)
    turn = np.concatenate([frame, np.zeros(3)])
    assert np.allclose(apply_pose(norm[1, 2], pts * scale), apply_pose(turn, (world - centre) * scale))


def quarter_turn(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    out = mesh.copy()
    out.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1]))
    return out


def irregular_part(seed: int, size, centre) -> trimesh.Trimesh:
    """The convex hull of seeded random points: no symmetry, so its canonical frame
    (principal axes, signs from the third moment) is unique."""
    pts = np.random.default_rng(seed).uniform(-0.5, 0.5, size=(12, 3)) * np.asarray(size)
    return trimesh.convex.convex_hull(pts + np.asarray(centre))


def irregular_assembly(aid: str, turned: bool) -> dict:
    """A base, a post off one corner and a bar beside it: no symmetry about the up
    axis, so one camera is best."""
    meshes = [irregular_part(1, (0.12, 0.08, 0.02), (0, 0, 0)), irregular_part(2, (0.02, 0.02, 0.06), (0.04, 0.02, 0.05)),
              irregular_part(3, (0.06, 0.02, 0.02), (-0.03, -0.03, 0.03))]
    offsets = [np.zeros(3), np.array([0.0, 0.0, 0.08]), np.array([-0.08, 0.0, 0.0])]
    if turned:
        turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])[:3, :3]
        meshes, offsets = [quarter_turn(m) for m in meshes], [turn @ o for o in offsets]
    return dict(id=aid, meshes=meshes, part_ids=["base", "post", "bar"], kinds=["base", "post", "bar"],
                offsets=offsets, categories=["stationary", "translational", "translational"])


def test_a_quarter_turn_gives_the_same_inputs_and_targets(tmp_path):
    cfg = ManualsConfig(sizes=[96], table_size=96, score_size=96)
    seen = {}
    for turned in (False, True):
        root = tmp_path / ("turned" if turned else "plain")
        dataset = write_dataset(root / "dataset", [irregular_assembly("lshape", turned)])
        tables = build_manuals(dataset, root / "manuals", cfg, progress=False)
        ranking = tables["camera_ranking"]
        chosen = ranking[ranking["rank"] == 0].iloc[0]
        steps = tables["steps"].sort_values("step")
        record = Dataset(dataset).load("lshape")
        frame = manual_frame(float(chosen.azimuth_deg))
        seen[turned] = dict(
            azimuth=float(chosen.azimuth_deg),
            diagrams=[np.asarray(Image.open(root / "manuals" / p)) for p in steps.diagram_path],
            text=list(steps.text),
            points=record.points,
            targets=to_normalised(record.trajectories, assembled_centre(record), record.scale, frame),
            world=record.trajectories,
        )
    plain, turned = seen[False], seen[True]
    assert (turned["azimuth"] - plain["azimuth"]) % 360 == pytest.approx(90.0)
    for a, b in zip(plain["diagrams"], turned["diagrams"]):
        assert np.array_equal(a, b)
    assert plain["text"] == turned["text"]
    assert np.allclose(plain["points"], turned["points"], atol=1e-9)
    # the model's inputs agree, and so do its targets in the manual frame ...
    assert np.allclose(plain["targets"], turned["targets"], atol=1e-9)
    # ... while the world targets are a quarter turn apart, which no model could tell
    qz90 = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    turned_rot = quat_multiply(np.broadcast_to(qz90, plain["world"][..., :4].shape), plain["world"][..., :4])
    assert np.allclose(np.abs(np.sum(turned_rot * turned["world"][..., :4], -1)), 1.0, atol=1e-9)
    assert not np.allclose(plain["world"][..., 4:], turned["world"][..., 4:], atol=1e-3)
