"""Part naming: the shape classifier on hand-made primitives, grouping, unique names."""


import numpy as np
import pytest
import trimesh

from assemblybench.manuals.names import (
    BANNED_WORDS,
    classify_shape,
    clean_name,
    group_by_extents,
    name_parts,
    shape_features,
    unique_names,
)

C = trimesh.creation


def _moved(mesh, offset):
    mesh = mesh.copy()
    mesh.apply_translation(offset)
    return mesh


def _difference(a, b):
    return trimesh.boolean.difference([a, b], engine="manifold")


def _primitives():
    return {
        "panel": (C.box((1.0, 0.6, 0.02)), 1.0),
        "plate": (_difference(C.box((0.2, 0.15, 0.01)), C.cylinder(0.02, 0.1, sections=32)), 1.0),
        "bar": (C.box((1.0, 0.1, 0.02)), 1.0),
        "rod": (C.cylinder(0.02, 0.5, sections=32), 1.0),
        "pin": (C.cylinder(0.02, 0.15, sections=32), 1.0),
        "peg": (C.cylinder(0.03, 0.1, sections=32), 1.0),
        "hex rod": (C.cylinder(0.02, 0.3, sections=6), 1.0),
        "ring": (_difference(C.cylinder(0.05, 0.01, sections=48), C.cylinder(0.025, 0.1, sections=48)), 1.0),
        "disc": (C.cylinder(0.05, 0.01, sections=48), 1.0),
        "block": (C.box((0.1, 0.08, 0.06)), 1.0),
        "socket": (_difference(C.box((0.1, 0.1, 0.06)), _moved(C.cylinder(0.03, 0.06, sections=32), (0, 0, 0.02))), 1.0),
        "bracket": (
            trimesh.boolean.union(
                [C.box((0.1, 0.1, 0.005)), _moved(C.box((0.1, 0.005, 0.1)), (0, 0.0475, 0.0475))], engine="manifold"
            ),
            1.0,
        ),
        "sleeve": (_difference(C.cylinder(0.03, 0.05, sections=48), C.cylinder(0.025, 0.1, sections=48)), 1.0),
    }


@pytest.mark.parametrize("expected", list(_primitives()))
def test_classifier_names_primitives(expected):
    mesh, assembly_extent = _primitives()[expected]
    assert classify_shape(shape_features(mesh, assembly_extent)) == expected


def test_classifier_is_frame_free():
    mesh = C.cylinder(0.02, 0.5, sections=32)
    rotated = mesh.copy()
    rotated.apply_transform(trimesh.transformations.random_rotation_matrix(np.random.default_rng(3).random(3)))
    assert classify_shape(shape_features(rotated, 1.0)) == "rod"


def test_small_thin_part_is_plate_large_one_panel():
    mesh = C.box((0.3, 0.2, 0.01))
    assert classify_shape(shape_features(mesh, 1.0)) == "plate"
    assert classify_shape(shape_features(mesh, 0.4)) == "panel"


def test_clean_name_drops_colour_orientation_and_plural():
    assert clean_name("Left_Side_Panels") == "side panel"
    assert clean_name("red hex bolts") == "hex bolt"
    assert clean_name("Feet") == "foot"
    assert clean_name("Horizontal") == "part"
    assert clean_name("t-nuts") == "t-nut"


def test_group_by_extents_uses_relative_tolerance():
    ext = np.array([[1.0, 0.5, 0.1], [0.1, 1.02, 0.5], [1.0, 0.5, 0.2], [2.0, 1.0, 0.2]])
    groups = group_by_extents(ext, [None] * 4, rel_tol=0.05)
    assert groups.tolist() == [0, 0, 1, 2]  # order of extents does not matter
    assert group_by_extents(ext, ["nut", "bolt", None, None], 0.05).tolist() == [0, 1, 2, 3]


def test_unique_names_size_words_or_letters():
    assert unique_names(["plate", "plate", "nut"], [2.0, 1.0, 0.1]) == ["large plate", "small plate", "nut"]
    assert unique_names(["plate", "plate"], [1.0, 1.1]) == ["plate A", "plate B"]
    assert unique_names(["rod"] * 3, [3.0, 2.0, 1.0]) == ["large rod", "medium rod", "small rod"]


def test_name_parts_groups_identical_parts_and_names_are_clean():
    bolt = C.cylinder(0.005, 0.05, sections=6)
    meshes = [C.box((0.3, 0.2, 0.01)), bolt, bolt.copy(), C.box((0.15, 0.1, 0.01))]
    groups, names, sources = name_parts(meshes, ["Left Plate", "hex bolt", "hex bolt", "plate"])
    assert groups.tolist() == [0, 1, 1, 2]
    assert names == ["large plate", "hex bolt", "small plate"]
    assert sources == ["kind", "kind", "kind"]
    for name in names:
        assert not set(name.split()) & BANNED_WORDS


def test_real_desk_names_are_unique_and_generic(real_assemblies):
    meshes = [trimesh.load(real_assemblies / "ikea_desk_alex" / f"{i:02d}.obj", force="mesh") for i in range(11)]
    groups, names, _ = name_parts(meshes, [None] * 11)
    assert len(set(names)) == len(names) == groups.max() + 1
    assert groups[8] == groups[9]  # the two identical drawer sides
    assert all(n.split()[0] in {"panel", "bar", "plate", "large", "small", "medium"} for n in names)
