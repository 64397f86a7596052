import json

import numpy as np
import pytest
import trimesh

from assemblybench.io.importers import AssemblyInputError, detect_format, import_folder
from assemblybench.io.validate import mesh_problems, validate_assembly


def test_detects_each_real_format(real_assemblies):
    assert detect_format(real_assemblies / "asap_beam") == "asap"
    assert detect_format(real_assemblies / "automate_00004") == "automate"
    assert detect_format(real_assemblies / "ikea_desk_alex") == "ata"


def test_asap_final_state_puts_parts_in_the_assembled_pose(real_assemblies):
    beam = import_folder(real_assemblies / "asap_beam")
    assert beam.part_ids == ["0", "1", "2", "3", "6"]
    # the README gives the assembled extent in centimetres: about 15.2 x 7.6 x 7.9
    np.testing.assert_allclose(np.ptp(beam.bounds(), axis=0), [0.152, 0.076, 0.079], atol=0.002)
    config = json.loads((real_assemblies / "asap_beam" / "config.json").read_text())
    # a part with zero rotation only moves by its final translation (cm -> m)
    local = trimesh.load(real_assemblies / "asap_beam" / "6.obj", force="mesh")
    shift = beam.parts[4].mesh.vertices.mean(0) - local.vertices.mean(0) * 0.01
    rot = config["6"]["final_state"]
    assert rot[3:5] == [0, 0]
    assert abs(shift[2] - 0.01 * rot[2]) < 1e-6


def test_automate_parts_are_named_from_files_and_kept_in_metres(real_assemblies):
    asm = import_folder(real_assemblies / "automate_00007")
    assert asm.part_ids == ["plug", "socket"]
    assert asm.source == "automate"
    assert 0.02 < np.ptp(asm.bounds(), axis=0).max() < 0.05


def test_ata_layout_is_rescaled_to_a_physical_size(real_assemblies):
    desk = import_folder(real_assemblies / "ikea_desk_alex", ata_longest_side_m=0.5)
    assert len(desk.parts) == 11
    assert np.isclose(np.ptp(desk.bounds(), axis=0).max(), 0.5)


def test_real_assemblies_pass_validation_or_name_the_broken_part(real_assemblies):
    for name in ("asap_beam", "automate_00004", "automate_00007", "automate_00030", "automate_00301", "automate_00437"):
        assert validate_assembly(import_folder(real_assemblies / name)) == [], name
    problems = validate_assembly(import_folder(real_assemblies / "ikea_desk_alex"))
    assert {p for p, _ in problems} == {"08", "09"}
    assert all("watertight" in reason for _, reason in problems)


def test_bad_folders_raise_errors_that_name_them(tmp_path):
    with pytest.raises(AssemblyInputError, match="no .obj files"):
        import_folder(tmp_path)
    (tmp_path / "a.obj").write_text("this is not a mesh\n")
    (tmp_path / "b.obj").write_text("v 0 0 0\n")
    with pytest.raises(AssemblyInputError, match="a.obj"):
        import_folder(tmp_path)
    asap = tmp_path / "asap"
    asap.mkdir()
    (asap / "config.json").write_text(json.dumps({"0": {"final_state": [0, 0, 0, 0, 0, 0]}, "1": {"final_state": [1, 0, 0]}}))
    trimesh.creation.box().export(asap / "0.obj")
    trimesh.creation.box().export(asap / "1.obj")
    with pytest.raises(AssemblyInputError, match="final_state"):
        import_folder(asap)
    with pytest.raises(AssemblyInputError, match="unknown format"):
        import_folder(asap, fmt="step")


def test_heavy_overlap_is_reported():
    from assemblybench.geometry.assembly import Assembly, Part

    a = trimesh.creation.box((0.1, 0.1, 0.1))
    b = trimesh.creation.box((0.1, 0.1, 0.1))
    b.apply_translation([0.05, 0, 0])  # half inside a
    touching = trimesh.creation.box((0.1, 0.1, 0.1))
    touching.apply_translation([0.1, 0, 0])  # face contact only
    problems = validate_assembly(Assembly("x", "synthetic", "test", [Part("a", a), Part("b", b)]))
    assert len(problems) == 1 and "50.0 %" in problems[0][1]
    assert validate_assembly(Assembly("y", "synthetic", "test", [Part("a", a), Part("t", touching)])) == []


def _obj_lines(path):
    return path.read_text().splitlines()


def test_coincident_distinct_vertices_are_not_welded(real_assemblies):
    # 00301's socket is closed as stored; two of its vertices share a position, and welding them
    # makes edges non-manifold
    raw = trimesh.load(real_assemblies / "automate_00301" / "asset_socket.obj", force="mesh", process=False)
    assert raw.is_watertight and len(np.unique(raw.vertices, axis=0)) < len(raw.vertices)
    socket = import_folder(real_assemblies / "automate_00301").parts[1].mesh
    assert len(socket.vertices) == len(raw.vertices)
    assert socket.is_watertight and socket.volume > 0


@pytest.mark.parametrize("file_unit", [1e6, 1e-3])
def test_import_does_not_depend_on_the_file_unit(real_assemblies, tmp_path, file_unit):
    # the same pair written in another unit (1e6 m per unit: coordinates around 1e-8) reads back the same
    folder = tmp_path / "automate_00004"
    folder.mkdir()
    for name in ("asset_plug.obj", "asset_socket.obj"):
        out = []
        for line in _obj_lines(real_assemblies / "automate_00004" / name):
            if line.startswith("v "):
                xyz = np.array(line.split()[1:4], float) / file_unit
                line = "v " + " ".join(repr(float(c)) for c in xyz)
            out.append(line)
        (folder / name).write_text("\n".join(out) + "\n")
    ref = import_folder(real_assemblies / "automate_00004")
    asm = import_folder(folder, length_unit=file_unit)
    for a, b in zip(ref.parts, asm.parts):
        assert len(a.mesh.vertices) == len(b.mesh.vertices)
        np.testing.assert_allclose(b.mesh.vertices, a.mesh.vertices, atol=1e-12)
    assert validate_assembly(asm) == []


def test_zero_area_triangles_of_a_closed_solid_are_accepted(real_assemblies):
    # 00437's plug needs 7 collinear triangles to stay closed
    plug = import_folder(real_assemblies / "automate_00437").parts[0].mesh
    assert int(np.sum(plug.area_faces <= 0)) == 7
    assert plug.is_watertight and plug.volume > 0
    assert mesh_problems(plug) == []


def test_zero_area_triangles_are_named_on_a_rejected_mesh():
    box = trimesh.creation.box()
    v = np.vstack([box.vertices, [[0.5, 0.5, 0.7], [0.5, 0.5, 0.8], [0.5, 0.5, 0.9]]])
    open_mesh = trimesh.Trimesh(v, np.vstack([box.faces[1:], [[8, 9, 10]]]), process=False)
    problems = mesh_problems(open_mesh)
    assert any("watertight" in p for p in problems) and any("1 degenerate" in p for p in problems)


def test_non_finite_vertices_are_named(tmp_path):
    for bad in ("nan", "inf"):
        folder = tmp_path / bad
        folder.mkdir()
        trimesh.creation.box((0.1, 0.1, 0.1)).export(folder / "a.obj")
        b = trimesh.creation.box((0.1, 0.1, 0.1))
        b.apply_translation([0.2, 0, 0])
        lines = b.export(file_type="obj").splitlines()
        first = next(i for i, line in enumerate(lines) if line.startswith("v "))
        lines[first] = f"v {bad} 0 0"
        (folder / "b.obj").write_text("\n".join(lines) + "\n")
        problems = validate_assembly(import_folder(folder, fmt="ata", length_unit=1.0))
        assert [p for p, _ in problems] == ["b"]
        assert "non-finite (NaN or inf)" in problems[0][1]
