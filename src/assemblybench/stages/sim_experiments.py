"""`assemblybench simulate-gt-arm`, `friction-table` and `postprocess`: the simulator experiments.

``simulate-gt-arm`` replays the dataset's true trajectories like ``simulate-gt``
(same ``simulate.simulate_table``), with Newton's default friction
(``--friction``) and/or every start offset sideways (``--offset``, by
``sim_experiments.offset_fraction`` of the assembly size; see
``sim_experiments``). ``friction-table`` scores four such replays (no friction
/ friction, true / offset starts) with the evaluate stage's simulated metrics
and writes the stuck shares and simulated PA / SR as (metric, value, n) rows.

``postprocess`` resolves the interpenetrations of one variant's predicted final
poses in Newton and writes the static PA / SR before and after, computed by the
evaluate stage's functions.

With ``sim.max_assemblies`` > 0 every one of them covers the seeded subset of
``sim.split`` that the simulate stage uses (``sim.config.simulated_ids``), and
its rows count those assemblies only.
"""

from __future__ import annotations

import logging
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..config import dataclass_from, load_config
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to
from ..metrics.config import MetricsConfig
from ..metrics.evaluation import GroundTruth, evaluate_assembly, metric_rows
from ..metrics.units import place
from ..sim.config import SimConfig
from ..sim_experiments import (
    EXPERIMENT_METRICS,
    SimExperimentsConfig,
    friction_rows,
    offset_predictions,
    postprocess_final_poses,
    postprocess_rows,
)
from .evaluate import blown_up_parts, ground_truth, in_subset, part_trajectories, simulated_subset
from .simulate import gt_predictions, simulate_table

log = logging.getLogger(__name__)
ARMS = ("no_friction", "friction", "no_friction_offset", "friction_offset")
OFFSET_VARIANT = "ground_truth_offset"


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate-gt-arm", help="replay the true trajectories with friction and/or offset starts")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--out", required=True, help="ROLLOUTS table to write")
    p.add_argument("--friction", action="store_true", help="Newton's default friction (sim.friction_override)")
    p.add_argument("--offset", action="store_true", help="start every moving part sideways (sim_experiments.offset_fraction)")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", help="log file")
    p.set_defaults(func=run_simulate_arm)

    f = subparsers.add_parser("friction-table", help="stuck shares and simulated PA of the friction ablation")
    f.add_argument("--dataset", required=True, help="dataset folder")
    for arm in ARMS:
        f.add_argument(f"--{arm.replace('_', '-')}", required=True, help=f"ROLLOUTS of the {arm.replace('_', ' ')} replay")
    f.add_argument("--out", required=True, help="(metric, value, n) table to write")
    f.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    f.add_argument("--log", help="log file")
    f.set_defaults(func=run_friction_table)

    q = subparsers.add_parser("postprocess", help="PA / SR of predicted final poses before and after resolving interpenetrations")
    q.add_argument("--dataset", required=True, help="dataset folder")
    q.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    q.add_argument("--variant", help="variant (default: sim_experiments.postprocess_variant)")
    q.add_argument("--setting", choices=["standard", "gt_order"], help="setting (default: sim_experiments.postprocess_setting)")
    q.add_argument("--out", required=True, help="(metric, value, n) table to write")
    q.add_argument("--poses-out", help="also write the post-processed final poses (PREDICTIONS schema, k = T-1 only)")
    q.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    q.add_argument("--log", help="log file")
    q.set_defaults(func=run_postprocess)


def _setup(args) -> tuple[dict, SimConfig, MetricsConfig, SimExperimentsConfig, int]:
    log_to(args.log)
    config = load_config(args.config)
    return (
        config,
        SimConfig.from_dict(config.get("sim")),
        dataclass_from(MetricsConfig, config.get("metrics")),
        dataclass_from(SimExperimentsConfig, config.get("sim_experiments")),
        int(config.get("seed", 0)),
    )


def _scales(dataset: Dataset) -> dict[str, float]:
    return dict(zip(dataset.assemblies.assembly_id, dataset.assemblies.scale.astype(float)))


# ---------------------------------------------------------------- friction ablation


def arm_predictions(dataset: Dataset, split: str | None, offset_fraction: float, seed: int, max_assemblies: int = 0) -> pd.DataFrame:
    """The commanded trajectories of a replay: the true ones, or with offset starts if offset_fraction > 0
    (of the seeded subset of `split` if max_assemblies > 0, as ``simulate-gt``)."""
    preds = gt_predictions(dataset, split, max_assemblies, seed)
    if offset_fraction > 0:
        preds = offset_predictions(preds, _scales(dataset), offset_fraction, seed, OFFSET_VARIANT)
    return preds


def simulate_arm(dataset_root: str | Path, out: str | Path, config: SimConfig, friction: bool,
                 offset_fraction: float, seed: int) -> pd.DataFrame:
    """ROLLOUTS of the true trajectories (offset if offset_fraction > 0), friction on or off."""
    preds = arm_predictions(Dataset(dataset_root), config.split, offset_fraction, seed, config.max_assemblies)
    return simulate_table(preds, dataset_root, out, config.with_(friction_override=bool(friction)))


def replay_metrics(gts: list[GroundTruth], rollouts: pd.DataFrame, path: str, cfg: MetricsConfig, seed: int) -> pd.DataFrame:
    """METRICS rows of a replay of the true trajectories, exactly as ``evaluate-gt-sim`` scores one.

    The commanded trajectories are the "prediction" (for the offset replay the
    static metrics therefore compare the true ones with themselves); the
    simulated metrics compare the executed poses with the true ones.
    """
    variants = sorted(rollouts.variant.unique())
    if len(variants) != 1 or rollouts.setting.nunique() != 1:
        raise ValueError(f"{path}: expected the rollouts of one replay, found variants {variants}")
    by_asm = dict(tuple(rollouts.groupby("assembly_id")))
    results = []
    for gt in tqdm(gts, desc=f"score {Path(path).stem}", unit="assembly"):
        rows = by_asm.get(gt.assembly_id)
        executed, _, _ = part_trajectories(gt, rows, "rollout", path, f"friction-table:{variants[0]}")
        failed = ~np.isfinite(executed).all(axis=(1, 2)) | blown_up_parts(gt, rows)
        results.append(evaluate_assembly(gt, gt.trajectories.copy(), None, cfg, executed, failed))
    return metric_rows(results, cfg, variants[0], rollouts.setting.iloc[0], seed)


def friction_table(dataset_root: str | Path, arm_paths: dict[str, str], cfg: MetricsConfig, seed: int,
                   sim_cfg: SimConfig | None = None) -> pd.DataFrame:
    """(metric, value, n) rows of the friction ablation from the ROLLOUTS of each arm (``ARMS``),
    over the assemblies the arms replayed (the subset of ``sim_cfg.max_assemblies``, if any)."""
    missing = [a for a in ARMS if a not in arm_paths]
    if missing:
        raise ValueError(f"friction table: no rollouts for arms {missing}")
    dataset = Dataset(dataset_root)
    gts = in_subset(ground_truth(dataset, cfg.split), simulated_subset(dataset, sim_cfg or SimConfig(), seed))
    arms = {}
    for arm in ARMS:
        rollouts = schema.read_table(arm_paths[arm], schema.ROLLOUTS)
        arms[arm] = replay_metrics(gts, rollouts, str(arm_paths[arm]), cfg, seed)
    return friction_rows(arms, cfg.pa_threshold)


def run_simulate_arm(args) -> int:
    _, sim_cfg, _, xcfg, seed = _setup(args)
    fraction = xcfg.offset_fraction if args.offset else 0.0
    log.info("replay of the true trajectories: friction %s, start offset %.3g of the assembly size",
             "on" if args.friction else "off", fraction)
    if xcfg.friction_thickness is not None:
        sim_cfg = sim_cfg.with_(thickness=xcfg.friction_thickness)
    log.info("margin (sim.thickness) of this replay: %g", sim_cfg.thickness)
    simulate_arm(args.dataset, args.out, sim_cfg, args.friction, fraction, seed)
    return 0


def run_friction_table(args) -> int:
    _, sim_cfg, mcfg, _, seed = _setup(args)
    table = friction_table(args.dataset, {arm: getattr(args, arm) for arm in ARMS}, mcfg, seed, sim_cfg)
    schema.write_table(table, args.out, EXPERIMENT_METRICS)
    log.info("friction ablation:\n%s", table.to_string(index=False))
    return 0


# ---------------------------------------------------------------- physics post-processing


def _resolve_job(job) -> tuple[np.ndarray, str | None]:
    """Post-processed (N, 7) final poses of one assembly, or NaN poses and the reason it failed."""
    root, aid, part_ids, final, scale, config = job
    record = Dataset(root).load(aid)
    meshes = dict(zip(record.part_ids, record.meshes))
    try:
        return postprocess_final_poses([meshes[p] for p in part_ids], final, scale, config), None
    except FloatingPointError as err:  # the simulator blew up: the parts have no post-processed place
        return np.full_like(np.asarray(final, float), np.nan), f"{aid}: {err}"


def mean_point_shift(points: np.ndarray, before: np.ndarray, after: np.ndarray, scale: float) -> np.ndarray:
    """(N,) mean displacement of each part's points (normalised units) between two (N, 7) poses."""
    shift = np.linalg.norm(place(points, after) - place(points, before), axis=-1).mean(axis=1)
    return scale * shift


def postprocess_table(dataset_root: str | Path, predictions: pd.DataFrame, variant: str, setting: str,
                      sim_cfg: SimConfig, cfg: MetricsConfig, seed: int, predictions_path: str = "",
                      moved_tolerance: float = 1e-4) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(metric, value, n) rows of PA / SR before and after post-processing, and the new final poses.

    Before: the evaluate stage's static metrics of the predictions. After: the
    same with every predicted final pose (k = T-1) replaced by its
    post-processed pose. A part moved by the post-processing when its points
    shift by more than `moved_tolerance` normalised units on average. Both over
    the simulated subset when ``sim_cfg.max_assemblies`` > 0 (it runs Newton on
    every assembly, as the simulate stage does).
    """
    dataset = Dataset(dataset_root)
    gts = in_subset(ground_truth(dataset, cfg.split), simulated_subset(dataset, sim_cfg, seed))
    pred = predictions[(predictions.variant == variant) & (predictions.setting == setting)]
    if pred.empty:
        raise ValueError(f"{predictions_path}: no predictions of {variant}/{setting}; run the predict stage for it")
    by_asm = dict(tuple(pred.groupby("assembly_id")))
    inputs = []
    for gt in gts:
        poses, steps, fails = part_trajectories(gt, by_asm.get(gt.assembly_id), "prediction", predictions_path, f"postprocess:{variant}/{setting}")
        for f in fails:
            log.info("%s/%s: %s", f["assembly_id"], f["part_id"], f["reason"])
        inputs.append((gt, poses, steps))
    jobs = [(str(dataset_root), gt.assembly_id, gt.part_ids, poses[:, -1], gt.scale, sim_cfg) for gt, poses, _ in inputs]
    bar = tqdm(total=len(jobs), desc=f"post-process {variant}/{setting}", unit="assembly")
    if sim_cfg.workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(sim_cfg.workers) as pool:
            resolved = []
            for r in pool.map(_resolve_job, jobs):
                resolved.append(r)
                bar.update(1)
    else:
        resolved = []
        for job in jobs:
            resolved.append(_resolve_job(job))
            bar.update(1)
    bar.close()
    reasons = [reason for _, reason in resolved if reason is not None]
    for reason in reasons:
        log.warning("post-processing failed, its parts count as wrong after: %s", reason)
    before, after, shifts, pose_rows = [], [], [], []
    T = None
    for (gt, poses, steps), (final, _) in zip(inputs, resolved):
        T = poses.shape[1]
        moved = poses.copy()
        moved[:, -1] = final
        pred_steps = steps if setting == "standard" else None
        before.append(evaluate_assembly(gt, poses, pred_steps, cfg))
        after.append(evaluate_assembly(gt, moved, pred_steps, cfg))
        have = np.isfinite(final).all(axis=1)
        shifts.append(mean_point_shift(gt.points[have], poses[have, -1], final[have], gt.scale) if have.any() else np.zeros(0))
        for i in np.flatnonzero(have):
            pose_rows.append({"variant": f"{variant}_postprocessed", "setting": setting, "assembly_id": gt.assembly_id,
                              "step": int(steps[i]), "k": T - 1, "part_id": gt.part_ids[i],
                              **dict(zip(schema.POSE_COLUMNS, map(float, final[i])))})
    shift = np.concatenate(shifts) if shifts else np.zeros(0)
    moved_parts = shift > moved_tolerance
    table = postprocess_rows(metric_rows(before, cfg, variant, setting, seed), metric_rows(after, cfg, variant, setting, seed),
                             int(moved_parts.sum()), float(shift[moved_parts].mean()) if moved_parts.any() else 0.0,
                             len(reasons))
    return table, pd.DataFrame(pose_rows, columns=schema.PREDICTIONS.names)


def run_postprocess(args) -> int:
    _, sim_cfg, mcfg, xcfg, seed = _setup(args)
    variant = args.variant or xcfg.postprocess_variant
    setting = args.setting or xcfg.postprocess_setting
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    table, poses = postprocess_table(args.dataset, predictions, variant, setting, sim_cfg, mcfg, seed, args.predictions)
    schema.write_table(table, args.out, EXPERIMENT_METRICS)
    if args.poses_out:
        schema.write_table(poses, args.poses_out, schema.PREDICTIONS)
    log.info("physics post-processing of %s/%s:\n%s", variant, setting, table.to_string(index=False))
    return 0
