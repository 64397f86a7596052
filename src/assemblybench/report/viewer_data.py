"""What one viewer page shows, gathered from a results folder as plain JSON-able data.

Three tracks of part poses, each over the same timeline of steps x T frames:

* ``gt``: the dataset's true trajectories (``dataset/trajectories.parquet``);
* ``pred``: the chosen variant's predictions in the chosen setting
  (``variants/<variant>/predictions.parquet``); in the standard setting the model
  also chose the order, so a part moves at its *predicted* step;
* ``sim``: the same predictions executed in Newton
  (``variants/<variant>/rollouts_<setting>.parquet``). Each step was simulated on its
  own with the parts of earlier steps held at their predicted final poses, so that is
  where this track shows them (``rest``); a step whose rollout blew up or lost its poses
  is marked failed, with the simulator's reason (``..._rejects.parquet``).

Beside them: the manual's diagram and text of every step, the part names, per-part and
per-assembly metrics of the variant when it was evaluated, and the manual's chosen camera
(``manuals/camera_ranking.parquet``, rank 0) framed on the motion of every track.
"""

from __future__ import annotations

import base64
import logging
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from ..geometry.transforms import apply_pose
from ..io import schema
from ..io.dataset import Dataset
from ..manuals.cameras import UP_AXES, Camera, frame_camera
from .viewer_mesh import DisplayMesh, display_mesh, mesh_digest

log = logging.getLogger(__name__)

# the manual's default camera when an assembly has no camera ranking (true isometric)
FALLBACK_CAMERA = ("az045_el+35", 45.0, 35.264)
# poses of the predicted and simulated tracks this many times the true motion's half-size from its centre
# are left out of the camera's frame (the page still draws them: zoom out to see)
FRAME_REACH = 3.0
PART_METRICS = ("part_cd", "part_correct", "sim_failed", "sim_part_correct", "sim_seated", "seat_dist")
ASSEMBLY_METRICS = ("pa", "sr", "scd", "kd", "sim_pa", "sim_sr", "seated_pa", "seated_sr")


@dataclass
class ViewerSources:
    """The files a viewer page reads; None means that input was not run (its track is left out)."""

    dataset: Path
    manuals: Path | None = None
    predictions: Path | None = None
    rollouts: Path | None = None
    rollout_rejects: Path | None = None
    metrics: Path | None = None
    variant: str = "assemblydyno"
    setting: str = "gt_order"
    up_axis: str = "z"
    max_faces: int = 1500
    max_error: float = 0.005  # fraction of the assembly's longest side


def _optional(path: Path | None, table_schema=None) -> pd.DataFrame | None:
    if path is None or not Path(path).exists():
        return None
    return schema.read_table(path, table_schema)


def _poses(rows: pd.DataFrame) -> np.ndarray:
    return rows.sort_values("k")[schema.POSE_COLUMNS].to_numpy(np.float64)


def clean_poses(poses: np.ndarray) -> tuple[np.ndarray, bool]:
    """(poses with every unusable frame replaced by the nearest earlier usable one, or for leading
    frames the first usable one; whether any was unusable).

    Unusable: a non-finite value or a (near) zero quaternion, which the simulator writes for
    poses it lost; the page must not draw NaN. A track with no usable frame holds identity."""
    poses = np.array(poses, np.float64, copy=True)
    norms = np.linalg.norm(np.nan_to_num(poses[:, :4]), axis=1)
    good = np.isfinite(poses).all(axis=1) & (norms > 1e-6)
    if good.all():
        poses[:, :4] /= norms[:, None]
        return poses, False
    if not good.any():
        return np.tile([1.0, 0, 0, 0, 0, 0, 0], (len(poses), 1)), True
    last = poses[np.argmax(good)]
    for k in range(len(poses)):
        if good[k]:
            last = poses[k]
        else:
            poses[k] = last
    poses[:, :4] /= np.linalg.norm(poses[:, :4], axis=1, keepdims=True)
    return poses, True


def _round_poses(poses: np.ndarray) -> list[list[float]]:
    # 1e-6 on unit quaternions, 0.1 micrometre on translations: far below a pixel
    return [[round(float(v), 6) for v in p[:4]] + [round(float(v), 7) for v in p[4:]] for p in poses]


class ViewerData:
    """Loads the run's tables once; ``assembly(aid)`` is the data of one page."""

    def __init__(self, sources: ViewerSources):
        self.src = sources
        self.dataset = Dataset(sources.dataset)

    # ---------------------------------------------------------------- tables, read once

    @cached_property
    def manual_steps(self) -> pd.DataFrame:
        steps = _optional(self.src.manuals / "steps.parquet", schema.STEPS) if self.src.manuals else None
        return steps if steps is not None else self.dataset.steps

    @cached_property
    def part_names(self) -> pd.DataFrame | None:
        return _optional(self.src.manuals / "part_names.parquet", schema.PART_NAMES) if self.src.manuals else None

    @cached_property
    def cameras(self) -> pd.DataFrame | None:
        return _optional(self.src.manuals / "camera_ranking.parquet", schema.CAMERA_RANKING) if self.src.manuals else None

    def _by_assembly(self, frame: pd.DataFrame | None) -> dict[str, pd.DataFrame]:
        if frame is None:
            return {}
        return {aid: rows for aid, rows in frame.groupby("assembly_id", sort=False)}

    def _chosen_by_assembly(self, path: Path | None, table_schema) -> dict[str, pd.DataFrame]:
        """The rows of the chosen variant and setting in an optional table, by assembly."""
        frame = _optional(path, table_schema)
        if frame is not None:
            frame = frame[(frame.variant == self.src.variant) & (frame.setting == self.src.setting)]
        return self._by_assembly(frame)

    @cached_property
    def predictions(self) -> dict[str, pd.DataFrame]:
        return self._chosen_by_assembly(self.src.predictions, schema.PREDICTIONS)

    @cached_property
    def rollouts(self) -> dict[str, pd.DataFrame]:
        return self._chosen_by_assembly(self.src.rollouts, schema.ROLLOUTS)

    @cached_property
    def rejects(self) -> dict[tuple[str, str], str]:
        frame = _optional(self.src.rollout_rejects, schema.REJECTS)
        if frame is None:
            return {}
        return {(r.assembly_id, r.part_id): r.reason for r in frame.itertuples() if isinstance(r.part_id, str)}

    @cached_property
    def metrics(self) -> dict[str, pd.DataFrame]:
        frame = _optional(self.src.metrics, schema.METRICS)
        if frame is None:
            return {}
        return self._by_assembly(frame[frame.assembly_id.notna()])

    # ---------------------------------------------------------------- one assembly

    def ids(self, split: str) -> list[str]:
        return self.dataset.ids(split)

    def assembly(self, aid: str) -> dict:
        """The page data of one assembly (JSON-able)."""
        record = self.dataset.load(aid)
        size = 1.0 / record.scale  # metres: the assembled object's longest side
        meshes, mesh_of_part, errors = self._meshes(record, size)
        steps = self._steps(aid, record)
        parts = []
        names = self._names(aid, record)
        for p, pid in enumerate(record.part_ids):
            parts.append({"id": pid, "name": names[p], "step": p, "category": record.categories[p],
                          "mesh": mesh_of_part[p], "group": int(record.group_ids[p])})
        metrics = self.metrics.get(aid)
        tracks = [self._gt_track(record)]
        pred = self._pred_track(record, metrics)
        if pred is not None:
            tracks.append(pred)
        sim = self._sim_track(record, metrics)
        if sim is not None:
            tracks.append(sim)
        row = self.dataset.assemblies.set_index("assembly_id").loc[aid]
        return {
            "assembly": {"id": aid, "family": str(row.family), "source": str(row.source), "split": str(row.split),
                         "n_parts": record.n_parts, "size_m": size},
            "variant": self.src.variant, "setting": self.src.setting,
            "T": int(record.trajectories.shape[1]),
            "parts": parts, "meshes": [m.to_json() for m in meshes], "steps": steps, "tracks": tracks,
            "camera": self._camera(aid, record, tracks),
            "metrics": self._assembly_metrics(metrics),
            "missing_tracks": self._missing_tracks(aid, pred, sim),
            "display": {"max_faces": self.src.max_faces, "tolerance_rel": self.src.max_error,
                        "max_error_m": max(errors), "max_error_rel": max(errors) / size},
        }

    def _meshes(self, record, size: float) -> tuple[list[DisplayMesh], list[int], list[float]]:
        """Unique display meshes, the mesh index of each part, each part's display error (metres)."""
        unique: dict[str, int] = {}
        meshes: list[DisplayMesh] = []
        of_part = []
        for mesh in record.meshes:
            key = mesh_digest(mesh)
            if key not in unique:
                unique[key] = len(meshes)
                meshes.append(display_mesh(mesh, self.src.max_faces, self.src.max_error * size))
            of_part.append(unique[key])
        return meshes, of_part, [meshes[i].error_m for i in of_part]

    def _names(self, aid: str, record) -> list[str]:
        names = [n or pid for n, pid in zip(record.names, record.part_ids)]
        if self.part_names is not None:
            rows = self.part_names[self.part_names.assembly_id == aid].set_index("part_id").name
            names = [str(rows.get(pid, names[p])) for p, pid in enumerate(record.part_ids)]
        return names

    def _steps(self, aid: str, record) -> list[dict]:
        rows = self.manual_steps[self.manual_steps.assembly_id == aid].set_index("step")
        out = []
        for s in range(record.n_parts):
            row = rows.loc[s] if s in rows.index else None
            text = row.text if row is not None and isinstance(row.text, str) else None
            flag = row.flag if row is not None and isinstance(row.flag, str) else None
            out.append({"step": s, "part": s, "text": text, "flag": flag, "diagram": self._diagram(row)})
        return out

    def _diagram(self, row) -> str | None:
        """The step's diagram as a data URI, or None when the manual has none."""
        if row is None or not isinstance(row.diagram_path, str) or self.src.manuals is None:
            return None
        path = Path(self.src.manuals) / row.diagram_path
        if not path.exists():
            log.warning("%s: diagram named in steps.parquet is missing; the page shows none", path)
            return None
        return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")

    def _gt_track(self, record) -> dict:
        parts = []
        for p in range(record.n_parts):
            poses = record.trajectories[p]
            parts.append({"part": p, "step": p, "poses": _round_poses(poses), "rest": _round_poses(poses[-1:])[0]})
        return {"key": "gt", "label": "ground truth", "parts": parts,
                "note": "the dataset's trajectories, planned by assembly-by-disassembly"}

    def _pred_parts(self, record, rows: pd.DataFrame) -> tuple[dict[int, dict], list[str]]:
        index = {pid: p for p, pid in enumerate(record.part_ids)}
        parts, notes = {}, []
        for pid, part_rows in rows.groupby("part_id", sort=False):
            if pid not in index:
                notes.append(f"part {pid} is not in the dataset; left out")
                continue
            poses, bad = clean_poses(_poses(part_rows))
            if bad:
                notes.append(f"part {pid}: unusable predicted poses held at the last usable one")
            parts[index[pid]] = {"part": index[pid], "step": int(part_rows.step.iloc[0]), "poses": poses}
        return parts, notes

    def _pred_track(self, record, metrics: pd.DataFrame | None) -> dict | None:
        rows = self.predictions.get(record.assembly_id)
        if rows is None:
            return None
        parts, notes = self._pred_parts(record, rows)
        per_part = _part_metrics(metrics, record.part_ids)
        out = []
        for p, part in sorted(parts.items()):
            m = per_part.get(p, {})
            status = None
            if "part_correct" in m:
                status = {"ok": bool(m["part_correct"] >= 0.5),
                          "text": f"chamfer {1e3 * m['part_cd']:.2f}e-3" if "part_cd" in m else ""}
            out.append({"part": p, "step": part["step"], "poses": _round_poses(part["poses"]),
                        "rest": _round_poses(part["poses"][-1:])[0], "status": status})
        order = "the model's order" if self.src.setting == "standard" else "the true order"
        return {"key": "pred", "label": f"{self.src.variant} predicted", "parts": out, "notes": notes,
                "note": f"{self.src.variant}'s predicted trajectories ({self.src.setting} setting: {order})"}

    def _sim_track(self, record, metrics: pd.DataFrame | None) -> dict | None:
        rows = self.rollouts.get(record.assembly_id)
        if rows is None:
            return None
        pred_rows = self.predictions.get(record.assembly_id)
        commanded = self._pred_parts(record, pred_rows)[0] if pred_rows is not None else {}
        index = {pid: p for p, pid in enumerate(record.part_ids)}
        per_part = _part_metrics(metrics, record.part_ids)
        out, notes = [], []
        for pid, part_rows in rows.groupby("part_id", sort=False):
            if pid not in index:
                notes.append(f"part {pid} is not in the dataset; left out")
                continue
            p = index[pid]
            poses, lost = clean_poses(_poses(part_rows))
            blown = bool(part_rows.blown_up.any())
            m = per_part.get(p, {})
            failed = blown or lost or bool(m.get("sim_failed", 0.0) >= 0.5)
            reason = self.rejects.get((record.assembly_id, pid))
            if failed and reason is None:
                reason = "lost its poses (zero quaternion or NaN)" if lost else "blew up in the simulator"
            # where the simulator held this part while later steps ran: its predicted final pose
            rest = commanded[p]["poses"][-1] if p in commanded else poses[-1]
            if failed:
                text = f"failed: {reason}"
            elif "sim_part_correct" in m:
                seated = " and seated" if m.get("sim_seated", 0.0) >= 0.5 else ", not seated"
                text = ("reached its place" + seated) if m["sim_part_correct"] >= 0.5 else "ended off its place"
            else:
                text = ""
            ok = None if failed or "sim_part_correct" not in m else bool(m["sim_part_correct"] >= 0.5)
            out.append({"part": p, "step": int(part_rows.step.iloc[0]), "poses": _round_poses(poses),
                        "rest": _round_poses(rest[None])[0], "failed": failed,
                        "status": {"ok": False if failed else ok, "text": text}})
        out.sort(key=lambda part: part["part"])
        return {"key": "sim", "label": f"{self.src.variant} simulated", "parts": out, "notes": notes,
                "note": ("the predictions executed in Newton; each step is simulated on its own, with the parts of "
                         "earlier steps held at their predicted final poses, which is where this track shows them")}

    def _missing_tracks(self, aid: str, pred: dict | None, sim: dict | None) -> list[str]:
        out = []
        if pred is None:
            out.append(f"no predictions of {self.src.variant} ({self.src.setting}) for this assembly"
                       if self.src.predictions is not None else f"{self.src.variant} was not run")
        if sim is None:
            if self.src.rollouts is None:
                out.append(f"{self.src.variant} ({self.src.setting}) was not simulated")
            else:
                out.append("not in the simulated subset (sim.max_assemblies)")
        return out

    def _camera(self, aid: str, record, tracks: list[dict]) -> dict:
        """The manual's chosen camera, framed on every pose of every part in every track (so the whole motion
        fits), leaving out the poses farther than FRAME_REACH times the true motion's frame from its centre
        (a rollout that blew up would shrink everything else to a dot)."""
        name, az, el = FALLBACK_CAMERA
        from_manual = False
        if self.cameras is not None:
            rows = self.cameras[(self.cameras.assembly_id == aid) & (self.cameras["rank"] == 0)]
            if len(rows):
                name, az, el = str(rows.camera.iloc[0]), float(rows.azimuth_deg.iloc[0]), float(rows.elevation_deg.iloc[0])
                from_manual = True
        camera = Camera(name, az, el, self.src.up_axis)
        step = max(1, record.points.shape[1] // 100)  # ~100 points a part are enough to frame
        sampled = [record.points[p][::step] for p in range(record.n_parts)]
        true = np.concatenate([apply_pose(pose, sampled[p]) for p in range(record.n_parts) for pose in record.trajectories[p]])
        framing = frame_camera(camera, true, margin=0.1)
        others = [apply_pose(pose, sampled[tp["part"]]) for t in tracks if t["key"] != "gt" for tp in t["parts"]
                  for pose in np.asarray([*tp["poses"], tp["rest"]])]
        if others:
            others = np.concatenate(others)
            centre = 0.5 * (true.min(axis=0) + true.max(axis=0))
            near = np.linalg.norm(others - centre, axis=1) <= FRAME_REACH * framing.half
            framing = frame_camera(camera, np.concatenate([true, others[near]]), margin=0.1)
        right, up, forward = camera.basis()
        centre = framing.cx * right + framing.cy * up + 0.5 * (framing.near + framing.far) * forward
        world_up = np.zeros(3)
        world_up[UP_AXES[self.src.up_axis]] = 1.0  # the orbit axis, as the manual's up
        return {"name": name, "azimuth_deg": az, "elevation_deg": el, "from_manual": from_manual,
                "target": [float(v) for v in centre], "to_eye": [float(v) for v in -forward],
                "up": [float(v) for v in world_up], "half": framing.half, "depth": framing.far - framing.near}

    def _assembly_metrics(self, metrics: pd.DataFrame | None) -> dict:
        if metrics is None:
            return {}
        rows = metrics[metrics.part_id.isna() & metrics.metric.isin(ASSEMBLY_METRICS)]
        return {m: float(v) for m, v in zip(rows.metric, rows.value) if v is not None and np.isfinite(v)}


def _part_metrics(metrics: pd.DataFrame | None, part_ids: list[str]) -> dict[int, dict[str, float]]:
    """{part index: {metric: value}} of the per-part METRICS rows."""
    if metrics is None:
        return {}
    index = {pid: p for p, pid in enumerate(part_ids)}
    rows = metrics[metrics.part_id.isin(index) & metrics.metric.isin(PART_METRICS)]
    out: dict[int, dict[str, float]] = {}
    for r in rows.itertuples():
        if r.value is not None and np.isfinite(r.value):
            out.setdefault(index[r.part_id], {})[r.metric] = float(r.value)
    return out
