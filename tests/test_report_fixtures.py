"""A tiny results folder built by hand, for the report and notebook tests.

Two test assemblies of three boxes each (a base, a part sliding down, a part
inserted sideways), their true trajectories, predictions, manual steps with
diagrams and pages, and METRICS tables whose aggregate values are chosen so a
test can say which cell they must land in.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import trimesh
from PIL import Image

from assemblybench.io import schema

T = 12
CATEGORIES = ["stationary", "translational", "insertion"]


def metrics_frame(variant: str, setting: str, aggregate: dict, categories: dict | None = None, bins: dict | None = None,
                  frames: dict | None = None, parts: dict | None = None) -> pd.DataFrame:
    """METRICS rows: aggregate {metric: value}; categories {category: {metric: value}};
    bins {lower edge: {metric: value}}; frames {k: {metric: value}}; parts {(assembly, part): {metric: value}}."""
    rows = []

    def add(metric, value, **keys):
        rows.append({"variant": variant, "setting": setting, "metric": metric, "value": float(value),
                     "assembly_id": keys.get("assembly_id"), "part_id": keys.get("part_id"), "step": keys.get("step"),
                     "k": keys.get("k"), "category": keys.get("category")})

    for m, v in aggregate.items():
        add(m, v)
    for c, values in (categories or {}).items():
        for m, v in values.items():
            add(m, v, category=c)
    for b, values in (bins or {}).items():
        for m, v in values.items():
            add(m, v, step=b)
    for k, values in (frames or {}).items():
        for m, v in values.items():
            add(m, v, k=k)
    for (aid, pid), values in (parts or {}).items():
        for m, v in values.items():
            add(m, v, assembly_id=aid, part_id=pid, step=0, category="translational")
    frame = pd.DataFrame(rows)
    frame["step"] = frame["step"].astype("Int32")
    frame["k"] = frame["k"].astype("Int32")
    return frame


def full_metrics(variant: str, setting: str, base: float) -> pd.DataFrame:
    """Every metric family, values offset by `base` so variants differ."""
    agg = {"kd": 0.8 + base / 100, "scd": 0.004 + base / 1e4, "pa": 0.7 + base / 100, "sr": 0.3 + base / 100,
           "acd_q25": 0.007, "acd_q50": 0.035 + base / 1e3, "acd_q75": 0.15, "fcd_q25": 0.003, "fcd_q50": 0.016, "fcd_q75": 0.11,
           "sim_pa": 0.4 + base / 100, "sim_sr": 0.1 + base / 100, "n_parts": 6, "n_assemblies": 2}
    if setting == "gt_order":
        agg.pop("kd")
    cats = {c: {"n_parts": 2, "pa": 0.5, "macd": 0.01 * (i + 1), "mfcd": 0.005 * (i + 1), "sim_pa": 0.25 * i} for i, c in enumerate(CATEGORIES)}
    bins = {}
    for j, b in enumerate((2, 3, 4, 5, 6, 8)):
        v = 0.9 - 0.1 * j - base / 50
        for prefix, drop in (("", 0.0), ("sim_", 0.2)):
            for m in ("pa", "sr"):
                val = max(v - drop - (0.2 if m == "sr" else 0), 0.0)
                bins[b] = {**bins.get(b, {}), f"{prefix}{m}_by_n_steps": val, f"{prefix}{m}_by_n_steps_lo": max(val - 0.1, 0),
                           f"{prefix}{m}_by_n_steps_hi": min(val + 0.1, 1)}
    frames = {k: {"trans_err_pred_q25": 0.3 * (T - k) / T, "trans_err_pred_q50": 0.5 * (T - k) / T, "trans_err_pred_q75": 0.7 * (T - k) / T,
                  "trans_err_sim_q25": 0.35 * (T - k) / T + 0.01, "trans_err_sim_q50": 0.55 * (T - k) / T + 0.02,
                  "trans_err_sim_q75": 0.8 * (T - k) / T + 0.03} for k in range(T)}
    parts = {("asm_a", "p1"): {"part_cd": 0.01 + base / 1e3}, ("asm_a", "p2"): {"part_cd": 0.05 + base / 1e3}}
    return metrics_frame(variant, setting, agg, cats, bins, frames, parts)


def _translation(k: int, direction: np.ndarray, distance: float) -> np.ndarray:
    """Pose at frame k of a straight path from `distance` along `direction` to the origin offset."""
    return direction * distance * (T - 1 - k) / (T - 1)


def write_dataset(root: Path) -> Path:
    """A dataset folder (io.dataset layout) of two test assemblies."""
    root.mkdir(parents=True, exist_ok=True)
    assemblies, parts, points, trajectories, steps = [], [], [], [], []
    rng = np.random.default_rng(0)
    offsets = {"p0": np.zeros(3), "p1": np.array([0, 0, 0.02]), "p2": np.array([0.02, 0, 0])}
    directions = {"p0": np.zeros(3), "p1": np.array([0, 0, 1.0]), "p2": np.array([1.0, 0, 0])}
    for aid in ("asm_a", "asm_b"):
        assemblies.append({"assembly_id": aid, "source": "synthetic", "family": "boxes", "n_parts": 3, "split": "test",
                           "seed": 0, "scale": 25.0, "plan_time_s": 0.5})
        for j, pid in enumerate(("p0", "p1", "p2")):
            mesh = trimesh.creation.box((0.02, 0.02, 0.01))
            mesh_rel = f"meshes/{aid}/{pid}.obj"
            (root / mesh_rel).parent.mkdir(parents=True, exist_ok=True)
            mesh.export(root / mesh_rel)
            pts = rng.uniform([-0.01, -0.01, -0.005], [0.01, 0.01, 0.005], size=(50, 3)).astype(np.float32)
            parts.append({"assembly_id": aid, "part_id": pid, "name": f"block {j}", "kind": "block", "group_id": j,
                          "mesh_path": mesh_rel, "extent_x": 0.02, "extent_y": 0.02, "extent_z": 0.01, "volume": 4e-6, "n_points": 50})
            points.append({"assembly_id": aid, "part_id": pid, "points": [list(map(float, p)) for p in pts]})
            for k in range(T):
                t = offsets[pid] + _translation(k, directions[pid], 0.05)
                trajectories.append({"assembly_id": aid, "step": j, "k": k, "part_id": pid, "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
                                     "tx": t[0], "ty": t[1], "tz": t[2]})
            steps.append({"assembly_id": aid, "step": j, "part_id": pid, "category": CATEGORIES[j], "text": f"Attach block {j}.",
                          "diagram_path": None, "segmentation_path": None, "flag": None})
    schema.write_table(pd.DataFrame(assemblies), root / "assemblies.parquet", schema.ASSEMBLIES)
    schema.write_table(pd.DataFrame(parts), root / "parts.parquet", schema.PARTS)
    schema.write_table(pd.DataFrame(points), root / "points.parquet", schema.POINTS)
    schema.write_table(pd.DataFrame(trajectories), root / "trajectories.parquet", schema.TRAJECTORIES)
    schema.write_table(pd.DataFrame(steps), root / "steps.parquet", schema.STEPS)
    schema.write_table(pd.DataFrame(columns=schema.REJECTS.names), root / "rejects.parquet", schema.REJECTS)
    return root


def write_manuals(root: Path, dataset: Path) -> Path:
    """A manuals folder: steps.parquet with diagram PNGs and one HTML page per assembly."""
    steps = schema.read_table(dataset / "steps.parquet", schema.STEPS)
    for row in steps.itertuples():
        rel = f"diagrams/{row.assembly_id}/224/step_{row.step:02d}.png"
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        img = np.full((64, 64), 255, np.uint8)
        img[16:48, 10 + 8 * row.step:30 + 8 * row.step] = 0
        Image.fromarray(img).save(root / rel)
        steps.loc[row.Index, "diagram_path"] = rel
    schema.write_table(steps, root / "steps.parquet", schema.STEPS)
    (root / "pages").mkdir(parents=True, exist_ok=True)
    for aid in steps.assembly_id.unique():
        (root / "pages" / f"{aid}.html").write_text(f"<html><body>{aid}</body></html>")
    return root


def predictions_frame(dataset: Path, variant: str, setting: str, shift: float = 0.003) -> pd.DataFrame:
    """The true trajectories shifted by `shift` metres along y, as PREDICTIONS rows."""
    traj = schema.read_table(dataset / "trajectories.parquet", schema.TRAJECTORIES)
    pred = traj.assign(ty=traj.ty + shift)
    pred.insert(0, "setting", setting)
    pred.insert(0, "variant", variant)
    return pred[schema.PREDICTIONS.names]


def write_results(root: Path) -> Path:
    """A results folder with every input the report reads (ManualPA and AssemblyDyno only; the others not run)."""
    dataset = write_dataset(root / "dataset")
    write_manuals(root / "manuals", dataset)
    for variant, base in (("assemblydyno", 1.0), ("manualpa", -5.0), ("wo_text", 0.0)):
        for setting in ("standard", "gt_order"):
            schema.write_table(full_metrics(variant, setting, base), root / "metrics" / variant / f"{setting}.parquet", schema.METRICS)
    pred = pd.concat([predictions_frame(dataset, "assemblydyno", s) for s in ("standard", "gt_order")], ignore_index=True)
    schema.write_table(pred, root / "variants" / "assemblydyno" / "predictions.parquet", schema.PREDICTIONS)
    gt = metrics_frame("ground_truth", "gt_order", {"sim_pa": 0.95, "sim_sr": 0.5, "fcd_q50": 0.001, "n_parts": 6})
    schema.write_table(gt, root / "metrics" / "ground_truth_sim.parquet", schema.METRICS)
    exc = pd.DataFrame([{"assembly_id": "asm_a", "step": 2, "part_id": "p2", "category": "insertion", "acd": 0.02, "fcd": 0.015,
                         "reason": "final chamfer 0.015 > 0.01"}])
    schema.write_table(exc, root / "tables" / "ground_truth_sim_exceptions.parquet", schema.GT_SIM_EXCEPTIONS)
    centres = np.logspace(-3, -1, 5)
    effect = pd.DataFrame({"setting": "gt_order", "variant": "assemblydyno", "ablation": "wo_text", "bin_lo": centres / 1.5,
                           "bin_hi": centres * 1.5, "bin_centre": centres, "n": 3, "median_diff": centres * 0.2,
                           "median_rel_diff": np.linspace(0.0, 0.4, 5)})
    schema.write_table(effect, root / "metrics" / "text_effect" / "assemblydyno_vs_wo_text_gt_order.parquet", schema.TEXT_EFFECT)
    extra = root / "extra"
    extra.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"metric": ["stuck_share_paper_friction", "stuck_share_default_friction"], "value": [0.0, 0.25]}).to_parquet(extra / "friction.parquet")
    pd.DataFrame({"metric": ["pa_before", "pa_after", "sr_before", "sr_after"], "value": [0.8, 0.7, 0.45, 0.35]}).to_parquet(extra / "postprocess.parquet")
    pd.DataFrame({"algorithm": ["rrt", "rrt", "rrt_connect", "rrt_connect"], "time_limit_s": [1.0, 5.0, 1.0, 5.0],
                  "success_rate": [0.025, 0.05, 0.03, 0.04]}).to_parquet(extra / "classical.parquet")
    curve = pd.DataFrame([{"variant": "assemblydyno", "model": "trajectory", "epoch": e, "component": c, "value": v / (e + 1)}
                          for e in range(5) for c, v in (("total", 3.0), ("L_T", 1.0), ("val_total", 3.5))])
    schema.write_table(curve, root / "variants" / "assemblydyno" / "trajectory_curve.parquet", schema.TRAINING_CURVE)
    return root


def test_fixture_results_are_readable(tmp_path):
    from assemblybench.io.dataset import Dataset

    root = write_results(tmp_path / "results")
    record = Dataset(root / "dataset").load("asm_a")
    assert record.n_parts == 3 and record.trajectories.shape == (3, T, 7)
    np.testing.assert_allclose(record.trajectories[1, 0, 4:], [0, 0, 0.07])  # 0.02 offset + 0.05 start distance
    m = schema.read_table(root / "metrics" / "assemblydyno" / "standard.parquet", schema.METRICS)
    assert m[(m.metric == "pa") & m.assembly_id.isna() & m.category.isna()].value.item() == 0.71
