"""Importers for real assembly data, each producing an `Assembly` in the assembled pose.

Formats:

- ``ata``: Assemble-Them-All, one folder per assembly with one ``<part_id>.obj``
  per part, already in the assembled pose (the released set is centred and scaled
  so its longest side is 10 units).
- ``automate``: AutoMate plug/socket folders (``asset_plug.obj``,
  ``asset_socket.obj``), the ATA layout with other file names, metres, z up.
- ``asap``: ASAP, part OBJs in part-local frames plus ``config.json`` with, per
  part, ``final_state = [x, y, z, rx, ry, rz]`` (Euler 'xyz', extrinsic, radians);
  the assembled pose is x_world = R(rx, ry, rz) x_local + (x, y, z).

Units: the project stores metres. `length_unit` is the length of one file unit
in metres (AutoMate: 1; ASAP's beam: centimetres, 0.01). For ATA, whose units are
normalised, the assembly is rescaled so its longest side is `ata_longest_side_m`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from ..geometry.assembly import Assembly, Part

FORMATS = ("ata", "automate", "asap")
DEFAULT_LENGTH_UNIT = {"ata": None, "automate": 1.0, "asap": 0.01}


class AssemblyInputError(ValueError):
    """Bad input folder or file; the message names it and says what to fix."""


def detect_format(folder: str | Path) -> str:
    """Guess a folder's format from its files."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AssemblyInputError(f"{folder}: not a folder; point the import at one folder per assembly")
    objs = sorted(folder.glob("*.obj"))
    if (folder / "config.json").exists():
        return "asap"
    if not objs:
        raise AssemblyInputError(f"{folder}: no .obj files; expected one <part_id>.obj per part (ATA/AutoMate) or OBJs + config.json (ASAP)")
    if any(p.stem.startswith("asset_") for p in objs):
        return "automate"
    return "ata"


def _load_obj(path: Path) -> trimesh.Trimesh:
    """The file's triangles with its own vertex indexing: nothing is welded or dropped.

    trimesh's processing merges vertices closer than 1e-8 *file units*, which joins
    coincident but distinct vertices of closed meshes (making them non-manifold) and
    collapses meshes stored in small units. Only where the file as read is open
    (texture or normal seams make trimesh split a vertex into copies of one
    position) are exactly equal positions merged.
    """
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds on broken files
        raise AssemblyInputError(f"{path}: cannot be read as a mesh ({exc}); re-export it as a triangle OBJ") from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise AssemblyInputError(f"{path}: contains no triangles; re-export it as a triangle OBJ")
    mesh = trimesh.Trimesh(np.asarray(loaded.vertices, float), np.asarray(loaded.faces), process=False)
    mesh.remove_unreferenced_vertices()
    if not mesh.is_watertight:
        mesh = _merge_equal_vertices(mesh)
    return mesh


def _merge_equal_vertices(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh with bit-identical vertex positions joined (no tolerance, so no unit dependence)."""
    unique, inverse = np.unique(mesh.vertices, axis=0, return_inverse=True)
    return trimesh.Trimesh(unique, inverse.reshape(-1)[mesh.faces], process=False)


def _part_id(path: Path, fmt: str) -> str:
    return path.stem[len("asset_"):] if fmt == "automate" and path.stem.startswith("asset_") else path.stem


def import_folder(
    folder: str | Path,
    fmt: str = "auto",
    length_unit: float | None = None,
    ata_longest_side_m: float = 0.2,
) -> Assembly:
    """Read one assembly folder of format `fmt` ("auto" detects it) into metres."""
    folder = Path(folder)
    fmt = detect_format(folder) if fmt == "auto" else fmt
    if fmt not in FORMATS:
        raise AssemblyInputError(f"{folder}: unknown format {fmt!r}; use one of {FORMATS} or 'auto'")
    if fmt == "asap":
        parts = _read_asap(folder)
    else:
        objs = sorted(folder.glob("*.obj"))
        if not objs:
            raise AssemblyInputError(f"{folder}: no .obj files for format {fmt!r}")
        parts = [Part(_part_id(p, fmt), _load_obj(p)) for p in objs]
    if len(parts) < 2:
        raise AssemblyInputError(f"{folder}: an assembly needs at least 2 parts, found {len(parts)}")

    unit = DEFAULT_LENGTH_UNIT[fmt] if length_unit is None else length_unit
    if unit is None:  # normalised ATA units: rescale to a physical size
        extent = np.ptp(trimesh.util.concatenate([p.mesh for p in parts]).bounds, axis=0).max()
        unit = ata_longest_side_m / extent
    for p in parts:
        p.mesh.apply_scale(unit)
    name = folder.name if folder.name.startswith(fmt) else f"{fmt}_{folder.name}"
    return Assembly(assembly_id=name, source=fmt, family=folder.name, parts=parts, meta={"length_unit": unit})


def _read_asap(folder: Path) -> list[Part]:
    config_path = folder / "config.json"
    try:
        config = json.loads(config_path.read_text())
    except json.JSONDecodeError as exc:
        raise AssemblyInputError(f"{config_path}: invalid JSON ({exc})") from exc
    parts = []
    for part_id in sorted(config, key=lambda s: (len(s), s)):
        entry = config[part_id]
        if "final_state" not in entry or len(entry["final_state"]) != 6:
            raise AssemblyInputError(f"{config_path}: part {part_id!r} needs final_state = [x, y, z, rx, ry, rz]")
        obj = folder / f"{part_id}.obj"
        if not obj.exists():
            raise AssemblyInputError(f"{config_path}: part {part_id!r} is listed but {obj.name} is missing")
        mesh = _load_obj(obj)
        state = np.asarray(entry["final_state"], dtype=float)
        M = np.eye(4)
        M[:3, :3] = Rotation.from_euler("xyz", state[3:]).as_matrix()
        M[:3, 3] = state[:3]
        mesh.apply_transform(M)
        parts.append(Part(part_id, mesh))
    unlisted = sorted({p.stem for p in folder.glob("*.obj")} - set(config))
    if unlisted:
        raise AssemblyInputError(f"{config_path}: {unlisted} have OBJ files but no entry; add them or remove the files")
    return parts
