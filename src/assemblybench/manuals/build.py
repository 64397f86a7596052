"""Build the manual of one assembly, and the manuals of a whole dataset folder.

Per assembly: check the meshes, frame every camera on the assembled object,
count each part's pixels in every camera (camera choice), draw the chosen
camera's diagrams and segmentation maps at every output size, name the part
groups, describe every step, write the HTML page. Each assembly's rows are
cached as one json file written last and atomically, so an interrupted run
resumes where it stopped.

Output layout (under the manuals folder)::

    steps.parquet part_names.parquet camera_ranking.parquet rejects.parquet
    diagrams/<assembly_id>/<size>/step_<jj>.png  line art, 8-bit grey
    diagrams/<assembly_id>/<size>/seg_<jj>.png   16-bit: part index + 1, 0 = paper
    pages/<assembly_id>.html
    cache/<assembly_id>.json
"""

from __future__ import annotations

import hashlib
import json
import logging
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import trimesh
from PIL import Image

from ..geometry.transforms import pose_to_matrix
from ..io import schema
from ..io.dataset import AssemblyRecord, Dataset
from .camera_choice import pixel_counts, rank_cameras
from .cameras import frame_camera, isometric_cameras
from .config import ManualsConfig
from .names import name_parts
from .page import manual_page
from .render import LineArtRenderer
from .step_geometry import step_geometry
from .writers import InstructionWriter, ManualContext, TemplateWriter, make_writer

log = logging.getLogger(__name__)
STAGE = "manuals"
TABLES = ("steps", "part_names", "camera_ranking", "rejects")


def mesh_problem(mesh: trimesh.Trimesh, pose: np.ndarray) -> str | None:
    """Why a part cannot be drawn, or None."""
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        return "degenerate mesh: no faces"
    if not np.all(np.isfinite(mesh.vertices)):
        return "degenerate mesh: non-finite vertices"
    if not np.all(np.isfinite(pose)):
        return "non-finite assembled pose"
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
    if np.max(np.ptp(mesh.vertices, axis=0)) <= 0 or np.all(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) <= 0):
        return "degenerate mesh: zero area"
    return None


def text_seed(seed: int, assembly_id: str) -> int:
    return int(seed) * 1_000_003 + zlib.crc32(assembly_id.encode())


@dataclass
class AssemblyManual:
    steps: list[dict]
    part_names: list[dict]
    camera_ranking: list[dict]
    rejects: list[dict]
    files: list[str]  # every file written, relative to the manuals folder


def _save_png(path: Path, array: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    Image.fromarray(array).save(tmp, format="PNG")
    tmp.replace(path)


def segmentation_to_png(seg: np.ndarray) -> np.ndarray:
    """int part index (-1 paper) -> uint16 (part index + 1, 0 paper)."""
    return (np.asarray(seg, np.int64) + 1).astype(np.uint16)


def read_segmentation(path: str | Path) -> np.ndarray:
    """Read a segmentation PNG back as int32 part index per pixel, -1 on paper."""
    return np.asarray(Image.open(path), dtype=np.int32) - 1


def build_assembly(
    record: AssemblyRecord,
    cfg: ManualsConfig,
    out_dir: Path,
    renderer: LineArtRenderer,
    writer: InstructionWriter,
) -> AssemblyManual:
    aid, n = record.assembly_id, record.n_parts
    out_dir = Path(out_dir)
    flags: list[list[str]] = [[] for _ in range(n)]
    rejects: list[dict] = []

    def reject(p: int | None, reason: str, path: str | None = None):
        rejects.append({"stage": STAGE, "assembly_id": aid, "part_id": None if p is None else record.part_ids[p], "path": path, "reason": reason})
        if p is not None:
            flags[p].append(reason)

    final = record.final_poses()
    world = []
    for p, (mesh, pose) in enumerate(zip(record.meshes, final)):
        problem = mesh_problem(mesh, pose)
        if problem:
            reject(p, problem)
            world.append(trimesh.Trimesh())
            continue
        m = mesh.copy()
        m.apply_transform(pose_to_matrix(pose))
        world.append(m)
    renderer.set_meshes(world)
    valid_vertices = [np.asarray(m.vertices) for m in world if len(m.faces)]
    cameras = isometric_cameras(tuple(cfg.azimuths_deg), tuple(cfg.elevations_deg), cfg.up_axis)
    C = len(cameras)

    if valid_vertices:
        points = np.vstack(valid_vertices)
        framings = [frame_camera(c, points, cfg.margin) for c in cameras]
        n_A = np.zeros((C, n), int)
        n_F = np.zeros((C, n), int)
        for c, framing in enumerate(framings):
            maps = np.stack([renderer.part_index_map(framing, cfg.score_size, list(range(j + 1))) for j in range(n)])
            n_A[c], n_F[c] = pixel_counts(maps, n)
        ranking = rank_cameras(n_A, n_F, cfg.visibility_lambda)
        chosen = ranking.best
        for p in range(n):
            if ranking.invisible_parts[p] and not flags[p]:
                reject(p, "part invisible in every camera at its step")
            elif n_A[chosen, p] == 0 and not flags[p]:
                flags[p].append("part not visible in the chosen camera at its step")
        best_per_part = np.argmax(n_A, axis=0)
    else:
        reject(None, "no drawable part in the assembly")
        framings, chosen, best_per_part = [], 0, np.zeros(n, int)
        ranking = None

    # diagrams of the chosen camera (and of all cameras when asked), cached for the writer
    cache: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}

    def diagram(step: int, camera: int, size: int):
        key = (step, camera, size)
        if key not in cache:
            if framings:
                cache[key] = renderer.draw(framings[camera], size, list(range(step + 1)))
            else:
                cache[key] = (np.full((size, size), 255, np.uint8), np.full((size, size), -1, np.int32))
        return cache[key]

    files: list[str] = []
    paths: dict[tuple[int, int], tuple[str, str]] = {}
    keep = range(C) if (cfg.keep_all_cameras and framings) else [chosen]
    for c in keep:
        sub = Path("diagrams") / aid if c == chosen else Path("diagrams") / aid / "cameras" / cameras[c].name
        for size in cfg.sizes:
            for j in range(n):
                image, seg = diagram(j, c, size)
                img_rel, seg_rel = sub / str(size) / f"step_{j:02d}.png", sub / str(size) / f"seg_{j:02d}.png"
                _save_png(out_dir / img_rel, image)
                _save_png(out_dir / seg_rel, segmentation_to_png(seg))
                files += [str(img_rel), str(seg_rel)]
                if c == chosen:
                    paths[(j, size)] = (str(img_rel), str(seg_rel))
                    if size == cfg.table_size and framings and not np.any(image < 128):
                        flags[j].append("empty diagram")
        if c != chosen:  # other cameras' renders are not needed again
            for key in [k for k in cache if k[1] == c]:
                del cache[key]

    groups, geometric_names, sources = name_parts(record.meshes, record.kinds, cfg.group_tol)
    half_extents = np.array([np.max(np.abs(m.bounds), axis=0) if len(m.faces) else np.zeros(3) for m in record.meshes])
    size_m = 1.0 / record.scale
    chosen_camera = cameras[chosen]
    geometries = [
        step_geometry(j, record.trajectories, record.points, half_extents, chosen_camera, size_m, cfg.contact_frac, cfg.twist_min_deg)
        for j in range(n)
    ]
    ctx = ManualContext(
        assembly_id=aid,
        groups=groups,
        geometric_names=geometric_names,
        geometries=geometries,
        seed=text_seed(cfg.seed, aid),
        diagram=diagram,
        chosen_camera=chosen,
        best_camera_per_part=best_per_part,
        image_size=max(cfg.sizes),
    )
    group_names = writer.name_groups(ctx)
    texts = writer.write_steps(ctx, group_names)

    steps = []
    for j in range(n):
        img_rel, seg_rel = paths[(j, cfg.table_size)]
        steps.append(
            {
                "assembly_id": aid,
                "step": j,
                "part_id": record.part_ids[j],
                "category": record.categories[j],
                "text": texts[j],
                "diagram_path": img_rel,
                "segmentation_path": seg_rel,
                "flag": "; ".join(flags[j]) if flags[j] else None,
            }
        )
    part_names = [
        {
            "assembly_id": aid,
            "part_id": record.part_ids[p],
            "step": p,
            "group": int(groups[p]),
            "name": group_names[int(groups[p])],
            "source": sources[int(groups[p])] if isinstance(writer, TemplateWriter) else "vlm",
        }
        for p in range(n)
    ]
    camera_rows = [
        {
            "assembly_id": aid,
            "camera": cam.name,
            "azimuth_deg": cam.azimuth_deg,
            "elevation_deg": cam.elevation_deg,
            "score": float(ranking.scores[c]) if ranking is not None else 0.0,
            "rank": int(ranking.ranks[c]) if ranking is not None else c,
        }
        for c, cam in enumerate(cameras)
    ]

    page_size = max(cfg.sizes)
    counts: dict[str, int] = {}
    for p in range(n):
        counts[group_names[int(groups[p])]] = counts.get(group_names[int(groups[p])], 0) + 1
    page = manual_page(
        f"{aid}",
        list(counts.items()),
        [
            {"number": j + 1, "image": "../" + paths[(j, page_size)][0], "text": texts[j], "flag": steps[j]["flag"]}
            for j in range(n)
        ],
    )
    page_rel = Path("pages") / f"{aid}.html"
    (out_dir / page_rel).parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / (str(page_rel) + ".tmp")
    tmp.write_text(page)
    tmp.replace(out_dir / page_rel)
    files.append(str(page_rel))
    return AssemblyManual(steps, part_names, camera_rows, rejects, files)


# ------------------------------------------------------------------ a whole dataset


def config_fingerprint(cfg: ManualsConfig) -> str:
    """Digest of the config and of the manuals code: a cached manual from other settings or code is rebuilt."""
    from ..config import code_digest

    settings = {k: v for k, v in cfg.to_dict().items() if k != "workers"}  # any number of workers builds the same
    payload = json.dumps(settings, sort_keys=True, default=str) + code_digest("manuals")
    return hashlib.sha1(payload.encode()).hexdigest()[:16]


def _load_cached(path: Path, out_dir: Path, fingerprint: str) -> AssemblyManual | None:
    """A cached assembly, if complete and built with the same config."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if data.get("config") != fingerprint:
        return None
    if not all((out_dir / f).exists() for f in data["files"]):
        return None
    return AssemblyManual(data["steps"], data["part_names"], data["camera_ranking"], data["rejects"], data["files"])


def _save_cached(path: Path, manual: AssemblyManual, fingerprint: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps({"config": fingerprint, **manual.__dict__}))
    tmp.replace(path)


class _Builder:
    """One process's renderer and writer, kept for every assembly it builds (the GL context
    and, with an LLM writer, its client are made once per process)."""

    def __init__(self, dataset_dir: str | Path, out_dir: Path, cfg: ManualsConfig):
        self.dataset, self.out_dir, self.cfg = Dataset(dataset_dir), out_dir, cfg
        self.fingerprint = config_fingerprint(cfg)
        self.writer = make_writer(cfg.writer, cfg.llm)
        self.renderer = LineArtRenderer(cfg.line_style())

    def close(self) -> None:
        self.renderer.release()

    def manual(self, aid: str) -> AssemblyManual | dict:
        """The assembly's manual, from its cache or built now; a rejects row if it cannot be loaded."""
        cache_path = self.out_dir / "cache" / f"{aid}.json"
        manual = _load_cached(cache_path, self.out_dir, self.fingerprint)
        if manual is None:
            try:
                record = self.dataset.load(aid)
            except Exception as exc:  # unreadable mesh or table rows: record it, go on
                log.warning("%s: cannot load: %s", aid, exc)
                return {"stage": STAGE, "assembly_id": aid, "part_id": None, "path": str(self.dataset.root),
                        "reason": f"cannot load assembly: {exc}"}
            manual = build_assembly(record, self.cfg, self.out_dir, self.renderer, self.writer)
            _save_cached(cache_path, manual, self.fingerprint)
        return manual


_worker_builder: _Builder | None = None


def _start_worker(dataset_dir, out_dir, cfg) -> None:
    from ..cli import die_with_parent  # a worker stops when its job does (killed, say)

    global _worker_builder
    die_with_parent()
    _worker_builder = _Builder(dataset_dir, out_dir, cfg)


def _worker_manual(aid: str):
    return _worker_builder.manual(aid)


def build_manuals(dataset_dir: str | Path, out_dir: str | Path, cfg: ManualsConfig, progress: bool = True,
                  workers: int = 1) -> dict[str, pd.DataFrame]:
    """Build every assembly's manual and write the four tables. Returns the tables.

    With `workers` > 1 the assemblies are shared among that many processes, each with its
    own GL context; every manual depends on its assembly only, so the output does not
    depend on the number of workers."""
    from multiprocessing import get_context

    from tqdm import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ids = Dataset(dataset_dir).ids()
    bar = dict(total=len(ids), desc="manuals", unit="assembly", disable=not progress)
    if workers > 1 and len(ids) > 1:
        with get_context("spawn").Pool(workers, initializer=_start_worker, initargs=(dataset_dir, out_dir, cfg)) as pool:
            manuals = list(tqdm(pool.imap(_worker_manual, ids), **bar))
    else:
        builder = _Builder(dataset_dir, out_dir, cfg)
        try:
            manuals = [builder.manual(aid) for aid in tqdm(ids, **bar)]
        finally:
            builder.close()
    rows: dict[str, list[dict]] = {t: [] for t in TABLES}
    for manual in manuals:
        if isinstance(manual, dict):  # not loadable: its rejects row
            rows["rejects"].append(manual)
            continue
        for t in TABLES:
            rows[t] += getattr(manual, t)
    tables = {
        "steps": pd.DataFrame(rows["steps"], columns=schema.STEPS.names),
        "part_names": pd.DataFrame(rows["part_names"], columns=schema.PART_NAMES.names),
        "camera_ranking": pd.DataFrame(rows["camera_ranking"], columns=schema.CAMERA_RANKING.names),
        "rejects": pd.DataFrame(rows["rejects"], columns=schema.REJECTS.names),
    }
    schemas = {"steps": schema.STEPS, "part_names": schema.PART_NAMES, "camera_ranking": schema.CAMERA_RANKING, "rejects": schema.REJECTS}
    for t in TABLES:
        frame = tables[t]
        for col, typ in zip(schemas[t].names, schemas[t].types):
            if str(typ).startswith("int"):
                frame[col] = frame[col].astype("int32" if str(typ) == "int32" else "int64")
        schema.write_table(frame, out_dir / f"{t}.parquet", schemas[t])
    return tables
