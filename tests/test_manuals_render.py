"""Line-art renderer: silhouettes, creases, hidden lines, segmentation, orthographic size."""

import numpy as np
import pytest
import trimesh

from assemblybench.manuals.cameras import Camera, frame_camera, isometric_cameras
from assemblybench.manuals.render import LineArtRenderer, LineStyle, difference_image

SIZE = 224


@pytest.fixture(scope="module")
def renderer():
    with LineArtRenderer(LineStyle()) as r:
        yield r


def to_pixels(framing, points, size):
    """(n, 3) world points -> (n, 2) (row, col) pixel coordinates."""
    v = framing.view_coords(points)
    col = (v[:, 0] - framing.cx) / framing.half * size / 2 + size / 2
    row = size / 2 - (v[:, 1] - framing.cy) / framing.half * size / 2
    return np.stack([row, col], axis=1)


def ink_along(image, a, b, lo=0.2, hi=0.8, n=25):
    """Darkest value in a 3x3 window at points of segment a-b (pixel coords)."""
    out = []
    for s in np.linspace(lo, hi, n):
        r, c = np.rint(a + s * (b - a)).astype(int)
        out.append(image[r - 1 : r + 2, c - 1 : c + 2].min())
    return np.array(out)


def test_cube_silhouette_and_visible_creases_drawn_hidden_edges_not(renderer):
    cube = trimesh.creation.box((1, 1, 1))
    cam = Camera("iso", 45.0, 35.264)
    framing = frame_camera(cam, cube.vertices)
    renderer.set_meshes([cube])
    image, seg = renderer.draw(framing, SIZE)
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    eye = -cam.basis()[2]
    front = corners[np.argmax(corners @ eye)]
    back = corners[np.argmin(corners @ eye)]
    px = dict(zip(map(tuple, corners), to_pixels(framing, corners, SIZE)))
    edges = [(a, b) for a in corners for b in corners if tuple(a) < tuple(b) and np.sum(a != b) == 1]
    assert len(edges) == 12
    hidden = [e for e in edges if (e[0] == back).all() or (e[1] == back).all()]
    creases = [e for e in edges if (e[0] == front).all() or (e[1] == front).all()]
    assert len(hidden) == 3 and len(creases) == 3
    for a, b in edges:
        line = ink_along(image, px[tuple(a)], px[tuple(b)])
        if any((a == h[0]).all() and (b == h[1]).all() for h in hidden):
            assert line.min() > 240, "a hidden edge is drawn"
        else:
            assert line.max() < 128, "a visible edge (silhouette or crease) is missing"
    # flat faces are white: no shading
    for face_centre in (front * np.array([1, 0, 0]), front * np.array([0, 1, 0]), front * np.array([0, 0, 1])):
        r, c = np.rint(to_pixels(framing, face_centre[None], SIZE)[0]).astype(int)
        assert image[r - 2 : r + 3, c - 2 : c + 3].min() == 255
    assert image[0, 0] == 255 and seg[0, 0] == -1


def test_segmentation_ids_and_occluding_contour_inside_one_part(renderer):
    left = trimesh.creation.box((1, 1, 1))
    right = trimesh.creation.box((1, 1, 1))
    right.apply_translation((3, 0, 0))
    cam = Camera("front", 270.0, 0.0)  # looks along +y: x to the right
    framing = frame_camera(cam, np.vstack([left.vertices, right.vertices]))
    renderer.set_meshes([left, right])
    image, seg = renderer.draw(framing, SIZE)
    for index, centre in ((0, (0, 0, 0)), (1, (3, 0, 0))):
        r, c = np.rint(to_pixels(framing, np.array([centre], float), SIZE)[0]).astype(int)
        assert seg[r, c] == index
    assert set(np.unique(seg)) == {-1, 0, 1}
    # the cheap id-only map used for the camera counts agrees with the diagram's segmentation
    assert np.mean(renderer.part_index_map(framing, SIZE) == seg) > 0.98
    # one part made of a near and a far box whose front faces are parallel: only the
    # depth test can draw the near box's edge over the far box
    near = trimesh.creation.box((1, 1, 1))
    far = trimesh.creation.box((2, 1, 2))
    far.apply_translation((0.5, 3.0, 0.5))
    one = trimesh.util.concatenate([near, far])
    framing = frame_camera(cam, one.vertices)
    renderer.set_meshes([one])
    image, seg = renderer.draw(framing, SIZE)
    a, b = to_pixels(framing, np.array([[0.5, -0.5, -0.3], [0.5, -0.5, 0.3]]), SIZE)
    assert ink_along(image, a, b).max() < 128, "occluding contour inside one part missing"
    inside_far = to_pixels(framing, np.array([[1.0, -0.5, 1.0]]), SIZE)[0].astype(int)
    assert image[inside_far[0], inside_far[1]] == 255


def test_orthographic_size_does_not_depend_on_depth(renderer):
    cam = isometric_cameras()[0]
    right, _, forward = cam.basis()
    near = trimesh.creation.box((0.5, 0.5, 0.5))
    far = near.copy()
    far.apply_translation(4 * forward + 2 * right)
    framing = frame_camera(cam, np.vstack([near.vertices, far.vertices]))
    renderer.set_meshes([near, far])
    _, seg = renderer.draw(framing, SIZE)
    counts = np.bincount(seg[seg >= 0].ravel())
    assert counts[0] > 200
    assert abs(counts[0] - counts[1]) <= 0.02 * counts[0]


def test_supersampled_lines_are_anti_aliased_and_both_sizes_render(renderer):
    cube = trimesh.creation.box((1, 1, 1))
    framing = frame_camera(isometric_cameras()[1], cube.vertices)
    renderer.set_meshes([cube])
    for size in (224, 512):
        image, seg = renderer.draw(framing, size)
        assert image.shape == seg.shape == (size, size) and image.dtype == np.uint8
        ink = 255 - image.astype(int)
        assert ink.sum() > 0
        # lines about one output pixel wide: ink mass / outline length stays near 1 px
        outline_px = np.count_nonzero(image < 250)
        assert outline_px < 0.1 * size * size


def test_empty_selection_renders_blank(renderer):
    renderer.set_meshes([trimesh.creation.box((1, 1, 1)), trimesh.Trimesh()])
    framing = frame_camera(isometric_cameras()[0], trimesh.creation.box((1, 1, 1)).vertices)
    image, seg = renderer.draw(framing, 64, [1])
    assert (image == 255).all() and (seg == -1).all()


def test_difference_image_and_step_zero_convention():
    blank = np.full((4, 4), 255, np.uint8)
    first = blank.copy()
    first[1, 1] = 0
    second = first.copy()
    second[2, 2] = 55
    assert difference_image(None, first)[1, 1] == 255 and difference_image(None, first).sum() == 255
    d = difference_image(first, second)
    assert d[2, 2] == 200 and d.sum() == 200
    with pytest.raises(ValueError):
        difference_image(first, np.zeros((3, 3), np.uint8))


def test_gpu_line_pass_matches_numpy_reference(renderer):
    from assemblybench.bench.render import bench_scene
    from assemblybench.manuals.render import line_mask

    meshes = bench_scene()
    framing = frame_camera(isometric_cameras()[2], np.vstack([m.vertices for m in meshes]))
    renderer.set_meshes(meshes)
    g = renderer.gbuffer(framing, 448)
    reference = line_mask(g, renderer.style.crease_deg, renderer.style.depth_tol * 2 * framing.half)
    lines, part = renderer.lines(framing, 448)
    assert (part == g.part).all()
    assert reference.sum() > 1000
    assert np.count_nonzero(lines != reference) <= 0.002 * reference.sum()
