"""Build the dataset: generate or import assemblies, check them, plan them, write tables.

For each assembly source (a procedural family + seed, or a real folder):

1. build the `Assembly` (meshes in the assembled pose, metres);
2. validate it (`io.validate`); a failure becomes rejects rows;
3. plan assembly-by-disassembly on the geometry alone (`planning`); an
   unsolved assembly becomes a rejects row;
4. move each part to its canonical frame, sample its surface points, turn the
   planner's world displacements into canonical-frame poses, categorise steps.

Each assembly's result is cached under ``cache/<digest>/`` as soon as it is
done, the digest covering the config and the code that builds it, and each entry
keyed by its source: a family and seed, or an imported folder with the contents
of its files (a mesh repaired in place is imported again). A crashed run resumes
where it stopped and a changed config, code or input file never reuses stale
results; the tables are merged from the cache in a fixed order, so the output
does not depend on the number of workers.

Bad input: an assembly that cannot be read or fails a check is a rejects row with
the reason; an import path that does not exist, is a file or holds nothing, an
import path none of whose assemblies is accepted, and a dataset with no assembly
stop the build with an error that names them.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..config import check_splits, folder_digest, import_folders
from ..geometry.assembly import Assembly
from ..geometry.frames import to_canonical
from ..geometry.groups import group_identical
from ..geometry.sampling import sample_surface_points
from ..geometry.transforms import matrix_to_pose, pose_to_matrix
from ..planning import PlannerConfig, TrajectoryConfig, plan_assembly
from . import schema
from .importers import AssemblyInputError, import_folder
from .splits import assign_splits
from .validate import validate_assembly


@dataclass
class DatasetConfig:
    n_assemblies: int = 60
    families: list[str] = field(default_factory=list)
    family_weights: dict = field(default_factory=dict)
    imports: list[dict] = field(default_factory=list)
    n_points: int = 1000
    splits: dict = field(default_factory=lambda: {"train": 0.8, "val": 0.1, "test": 0.1})
    max_overlap: float = 0.01
    workers: int = 2


@dataclass(frozen=True)
class Source:
    """Where one assembly comes from: a family and seed, or a folder to import."""

    assembly_id: str
    seed: int
    family: str | None = None
    path: str | None = None
    format: str = "auto"
    length_unit: float | None = None

    def build(self) -> Assembly:
        if self.family is not None:
            from ..geometry.families import generate_assembly

            return generate_assembly(self.family, self.seed, self.assembly_id)
        assembly = import_folder(self.path, self.format, self.length_unit)
        assembly.assembly_id = self.assembly_id
        return assembly


def list_sources(cfg: DatasetConfig, seed: int) -> list[Source]:
    """Every assembly the config asks for, in a fixed order."""
    from ..geometry.families import FAMILIES, sample_assemblies

    unknown = sorted((set(cfg.families) | set(cfg.family_weights)) - set(FAMILIES))
    if unknown:
        raise ValueError(f"config dataset.families: unknown families {unknown}; choose from {sorted(FAMILIES)}")
    sources = [
        Source(assembly_id=f"{family}_{i:05d}", seed=s, family=family)
        for i, (family, s) in enumerate(sample_assemblies(cfg.n_assemblies, seed, cfg.families or None, cfg.family_weights))
    ]
    for i, entry in enumerate(cfg.imports):
        unknown = sorted(set(entry) - {"path", "format", "length_unit"})
        if unknown or "path" not in entry:
            raise ValueError(f"config dataset.imports[{i}]: unknown keys {unknown} or no path; "
                             "an entry has path, format and length_unit")
        for folder in import_folders(entry["path"], f"config dataset.imports[{i}].path"):
            name = folder.name
            sources.append(Source(assembly_id=f"real_{name}", seed=seed, path=str(folder),
                                  format=entry.get("format", "auto"), length_unit=entry.get("length_unit")))
    ids = [s.assembly_id for s in sources]
    duplicated = sorted({i for i in ids if ids.count(i) > 1})
    if duplicated:
        raise ValueError(f"config dataset.imports: assembly ids {duplicated} appear twice; import each folder once")
    return sources


def _reject(assembly_id: str, reason: str, part_id: str | None = None, path: str | None = None) -> dict:
    return {"stage": "dataset", "assembly_id": assembly_id, "part_id": part_id, "path": path, "reason": reason}


def build_one(source: Source, cfg: DatasetConfig, planner: PlannerConfig, trajectory: TrajectoryConfig, out_dir: Path) -> dict:
    """Build, check and plan one assembly; returns its rows for every table."""
    aid = source.assembly_id
    try:
        assembly = source.build()
    except (AssemblyInputError, ValueError, OSError) as exc:
        return {"rejects": [_reject(aid, str(exc), path=source.path)]}
    problems = validate_assembly(assembly, cfg.max_overlap)
    if problems:
        return {"rejects": [_reject(aid, reason, part_id, source.path) for part_id, reason in problems]}

    start = time.perf_counter()
    result = plan_assembly(assembly.meshes, planner, n_poses=trajectory.n_poses)
    plan_time = time.perf_counter() - start
    if not result.success:
        return {"rejects": [_reject(aid, f"planner: {result.reason}", path=source.path)], "plan_time_s": plan_time}

    T = trajectory.n_poses
    categories = result.categories(trajectory.categories)
    mesh_dir = out_dir / "meshes" / aid
    mesh_dir.mkdir(parents=True, exist_ok=True)
    canon = [to_canonical(p.mesh) for p in assembly.parts]
    extents = np.array([m.extents for m, _ in canon])
    volumes = np.array([m.volume for m, _ in canon])
    groups = group_identical(extents, volumes)

    parts, points, trajectories, steps = [], [], [], []
    for i, (part, (mesh, final_pose)) in enumerate(zip(assembly.parts, canon)):
        rel = f"meshes/{aid}/{part.part_id}.obj"
        mesh.export(out_dir / rel)
        parts.append({
            "assembly_id": aid, "part_id": part.part_id, "name": part.kind, "kind": part.kind,
            "group_id": int(groups[i]), "mesh_path": rel,
            "extent_x": extents[i, 0], "extent_y": extents[i, 1], "extent_z": extents[i, 2],
            "volume": float(volumes[i]), "n_points": cfg.n_points,
        })
        pts = sample_surface_points(mesh, cfg.n_points, seed=source.seed * 1000 + i)
        points.append({"assembly_id": aid, "part_id": part.part_id, "points": pts.astype(np.float32).tolist()})

    for step, index in enumerate(result.order):
        part = assembly.parts[index]
        displacements = result.paths[index]  # (T, 4, 4): world motion from the assembled pose
        if len(displacements) != T:
            raise ValueError(f"{aid}: planner returned {len(displacements)} poses, config asks for {T}")
        final = pose_to_matrix(canon[index][1])
        poses = matrix_to_pose(displacements @ final)
        for k, pose in enumerate(poses):
            trajectories.append({"assembly_id": aid, "step": step, "k": k, "part_id": part.part_id,
                                 **dict(zip(schema.POSE_COLUMNS, pose))})
        steps.append({"assembly_id": aid, "step": step, "part_id": part.part_id, "category": categories[index],
                      "text": None, "diagram_path": None, "segmentation_path": None, "flag": None})

    row = {"assembly_id": aid, "source": assembly.source, "family": assembly.family, "n_parts": len(assembly.parts),
           "seed": source.seed, "scale": assembly.normalisation_scale(), "plan_time_s": plan_time}
    return {"assembly": row, "parts": parts, "points": points, "trajectories": trajectories, "steps": steps,
            "rejects": [], "plan_time_s": plan_time}


def cache_digest(cfg: DatasetConfig, planner: PlannerConfig, trajectory: TrajectoryConfig) -> str:
    """Digest of everything one assembly's result depends on besides its source."""
    from ..config import code_digest

    per_assembly = {"n_points": cfg.n_points, "max_overlap": cfg.max_overlap}  # not the count or the mix
    payload = json.dumps([per_assembly, asdict(planner), asdict(trajectory)], sort_keys=True, default=str)
    return hashlib.sha256((payload + code_digest("geometry", "planning", "io")).encode()).hexdigest()[:12]


def source_key(source: Source) -> str:
    """Cache key of one source: its fields, and for an import the contents of its folder's files."""
    key = repr(source)  # the id with its seed, or its folder, format and unit
    if source.path is not None:
        key += folder_digest(source.path)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def _plain(value):
    """A numpy scalar as the Python number it holds (JSON writes Python numbers exactly)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot cache a {type(value).__name__} in the dataset cache")


def _cached_build(args) -> dict:
    source, cfg, planner, trajectory, out_dir, digest = args
    # JSON, not pickle: a results folder from someone else can hold data but never code
    cache = out_dir / "cache" / digest / f"{source.assembly_id}_{source_key(source)}.json"
    if cache.exists():
        return json.loads(cache.read_text())
    rows = build_one(source, cfg, planner, trajectory, out_dir)
    tmp = cache.with_suffix(".tmp")
    tmp.write_text(json.dumps(rows, default=_plain))
    tmp.replace(cache)  # atomic: a crash leaves either nothing or a whole result
    return json.loads(cache.read_text())  # the cached form, so a rebuild from the cache gives the same tables


class DatasetInputError(ValueError):
    """The dataset has nothing usable from an import path, or nothing at all; the message says which and why."""


def _reasons(results: list[dict], limit: int = 5) -> str:
    rejects = [x for r in results for x in r["rejects"]]
    shown = "; ".join(f"{x['assembly_id']}{'/' + x['part_id'] if x['part_id'] else ''}: {x['reason']}" for x in rejects[:limit])
    more = f"; and {len(rejects) - limit} more" if len(rejects) > limit else ""
    return f": {shown}{more}" if shown else ""


def _check_imports(cfg: DatasetConfig, sources: list[Source], results: list[dict]) -> None:
    """Stop when an import path gave no accepted assembly: the user asked for it and would get nothing."""
    by_folder = {s.path: r for s, r in zip(sources, results) if s.path is not None}
    for i, entry in enumerate(cfg.imports):
        folders = [str(f) for f in import_folders(entry["path"], f"config dataset.imports[{i}].path")]
        results_here = [by_folder[f] for f in folders]
        if not any("assembly" in r for r in results_here):
            raise DatasetInputError(
                f"config dataset.imports[{i}].path: {entry['path']}: none of its {len(folders)} assemblies is usable"
                f"{_reasons(results_here)}; repair the files named (the import reads them again once they change) "
                "or remove the entry from dataset.imports")


def build_dataset(cfg: DatasetConfig, planner: PlannerConfig, trajectory: TrajectoryConfig, seed: int, out_dir: str | Path) -> dict:
    """Build every assembly of the config into `out_dir`; returns counts."""
    out_dir = Path(out_dir)
    check_splits(cfg.splits)  # before any assembly is planned
    sources = list_sources(cfg, seed)
    digest = cache_digest(cfg, planner, trajectory)
    (out_dir / "cache" / digest).mkdir(parents=True, exist_ok=True)
    jobs = [(s, cfg, planner, trajectory, out_dir, digest) for s in sources]
    if cfg.workers > 1 and len(jobs) > 1:
        from ..cli import die_with_parent  # a worker stops when its job does (killed, say)

        with get_context("spawn").Pool(cfg.workers, initializer=die_with_parent) as pool:
            results = list(tqdm(pool.imap(_cached_build, jobs), total=len(jobs), desc="assemblies", unit="asm"))
    else:
        results = [_cached_build(j) for j in tqdm(jobs, desc="assemblies", unit="asm")]

    done = [r for r in results if "assembly" in r]
    _check_imports(cfg, sources, results)
    if not done:
        raise DatasetInputError(f"no assembly was built ({len(sources)} requested, all rejected){_reasons(results)}; "
                                "fix the inputs or the config (dataset.n_assemblies, dataset.imports)")
    splits = assign_splits([r["assembly"]["assembly_id"] for r in done], cfg.splits, seed)
    assemblies = pd.DataFrame([{**r["assembly"], "split": splits[r["assembly"]["assembly_id"]]} for r in done],
                              columns=schema.ASSEMBLIES.names)
    tables = {
        "assemblies": (assemblies, schema.ASSEMBLIES),
        "parts": (pd.DataFrame([x for r in done for x in r["parts"]], columns=schema.PARTS.names), schema.PARTS),
        "points": (pd.DataFrame([x for r in done for x in r["points"]], columns=schema.POINTS.names), schema.POINTS),
        "trajectories": (pd.DataFrame([x for r in done for x in r["trajectories"]], columns=schema.TRAJECTORIES.names), schema.TRAJECTORIES),
        "steps": (pd.DataFrame([x for r in done for x in r["steps"]], columns=schema.STEPS.names), schema.STEPS),
        "rejects": (pd.DataFrame([x for r in results for x in r["rejects"]], columns=schema.REJECTS.names), schema.REJECTS),
    }
    for name, (frame, table_schema) in tables.items():
        schema.write_table(frame, out_dir / f"{name}.parquet", table_schema)
    return {"requested": len(sources), "built": len(done), "rejected": len(sources) - len(done)}
