"""The METRICS tables of the evaluate stages (``stages/evaluate.py``).

``evaluate_tables`` compares one variant's predictions (and, if given, their Newton
rollouts) with the dataset's ground truth. Every part of every evaluated
assembly is accounted for: a part with no usable prediction or rollout counts
as a failed part (chamfer +inf, not correct) and gets a row with its reason in
the failures table (REJECTS schema, stage "evaluate:<variant>/<setting>").

In the "standard" setting the predicted step of a part is the step at which it
appears in the predictions; in "gt_order" the order is given and no KD is
written.

``evaluate-text-effect`` compares the static per-part chamfer of the full
model with that of its no-text variant (the appendix's text-effect figure).

With ``sim.max_assemblies`` > 0 only a seeded subset of ``sim.split`` is simulated
(``sim.config.simulated_ids``): the simulated metrics are computed over the evaluated
assemblies of that subset and the static ones over every evaluated assembly (all of
``metrics.split``, or its ``metrics.max_assemblies`` subset); an assembly of the subset
without rollout rows still counts as failed, and so does an evaluated assembly without
predictions, but predictions of none of them are of another split: an error.

``evaluate-gt-sim`` runs the same simulated metrics on rollouts of the ground
truth trajectories (variant "ground_truth"): a sanity check of the simulator.
Its exceptions table lists every true part that does not end correct in
simulation, with the reason.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..io import schema
from ..io.dataset import Dataset
from ..sim.config import SimConfig, simulated_ids, subset_ids
from .breakdown import text_effect
from .config import MetricsConfig
from .evaluation import AssemblyResult, GroundTruth, evaluate_assembly, metric_rows
from .start_clearance import decomposed_start_gaps, start_gaps

log = logging.getLogger(__name__)


# ---------------------------------------------------------------- inputs


def evaluated_ids(dataset: Dataset, split: str | None, max_assemblies: int = 0, seed: int = 0) -> list[str]:
    """The assemblies of `split` (all if None) that are evaluated: every one, or with
    `max_assemblies` > 0 a seeded subset of that many (``sim.config.subset_ids``); the predict
    stage takes the same subset."""
    return subset_ids(dataset.ids(split), max_assemblies, seed)


def ground_truth(dataset: Dataset, split: str | None, max_assemblies: int = 0, seed: int = 0) -> list[GroundTruth]:
    """The true arrays of the evaluated assemblies of `split` (``evaluated_ids``), parts in true step order."""
    ids = evaluated_ids(dataset, split, max_assemblies, seed)
    if not ids:
        raise ValueError(f"{dataset.root}: no assemblies in split {split!r}; set metrics.split")
    out = []
    for aid in ids:
        record = dataset.load(aid, meshes=False)
        out.append(GroundTruth(assembly_id=aid, scale=record.scale, part_ids=record.part_ids, group_ids=record.group_ids,
                               categories=record.categories, points=record.points, trajectories=record.trajectories))
    return out


def simulated_subset(dataset: Dataset, sim: SimConfig, seed: int) -> set[str] | None:
    """The assemblies that have rollouts when sim.max_assemblies > 0 (``simulated_ids``, as the
    simulate stage chose them); None when every evaluated assembly is simulated."""
    return None if sim.max_assemblies == 0 else set(simulated_ids(dataset, sim, seed))


def in_subset(gts: list[GroundTruth], subset: set[str] | None) -> list[GroundTruth]:
    """The assemblies of `gts` in `subset` (all of them for None)."""
    return gts if subset is None else [g for g in gts if g.assembly_id in subset]


def part_trajectories(gt: GroundTruth, rows: pd.DataFrame | None, what: str, path: str, stage: str = "evaluate") -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Per-part (N, T, 7) poses and (N,) steps from one assembly's prediction/rollout rows.

    A part without exactly one usable trajectory of T poses keeps NaN and gets
    a failure record (REJECTS row; `stage` names the variant and setting)
    saying why. A rollout the simulator flagged as blown up keeps its executed
    poses (the per-part and ``_executed`` ACD/FCD say how far it went) and gets
    a failure record: it counts as wrong (`blown_up_parts`) and as +inf in the
    headline ACD/FCD quartiles.
    """
    n, T = gt.trajectories.shape[:2]
    poses = np.full((n, T, 7), np.nan)
    steps = np.full(n, np.nan)
    failures = []

    def fail(part_id, reason):
        failures.append({"stage": stage, "assembly_id": gt.assembly_id, "part_id": part_id, "path": path, "reason": reason})

    if rows is None or rows.empty:
        for p in gt.part_ids:
            fail(p, f"no {what} for this assembly")
        return poses, steps, failures
    by_part = dict(tuple(rows.groupby("part_id")))
    for extra in sorted(set(by_part) - set(gt.part_ids)):
        fail(extra, f"{what} names a part that is not in the assembly; ignored")
    for i, p in enumerate(gt.part_ids):
        r = by_part.get(p)
        if r is None:
            fail(p, f"no {what} for this part")
            continue
        if r.step.nunique() != 1:
            fail(p, f"{what} puts this part at several steps {sorted(r.step.unique())}")
            continue
        r = r.sort_values("k")
        if list(r.k) != list(range(T)):
            fail(p, f"{what} has time steps {list(r.k)[:3]}..({len(r)} rows), expected 0..{T - 1}")
            continue
        pose = r[schema.POSE_COLUMNS].to_numpy(float)
        if not np.isfinite(pose).all():
            fail(p, f"{what} has non-finite poses")
            continue
        if "blown_up" in r and r.blown_up.any():
            fail(p, f"{what} blew up in the simulator; counted as failed (ACD/FCD +inf, its executed poses only in the _executed rows)")
        poses[i], steps[i] = pose, r.step.iloc[0]
    return poses, steps, failures


def dataset_meshes(dataset: Dataset) -> Callable[[GroundTruth], list]:
    """gt -> the dataset's part meshes (canonical frames) in gt's part order: what ``start_gaps`` checks."""
    def meshes(gt: GroundTruth) -> list:
        record = dataset.load(gt.assembly_id)
        by_id = dict(zip(record.part_ids, record.meshes))
        return [by_id[p] for p in gt.part_ids]
    return meshes


def blown_up_parts(gt: GroundTruth, rows: pd.DataFrame | None) -> np.ndarray:
    """(N,) parts of `gt` whose rollout rows carry the blown-up flag."""
    if rows is None or rows.empty or "blown_up" not in rows:
        return np.zeros(len(gt.part_ids), bool)
    flagged = set(rows.loc[rows.blown_up, "part_id"])
    return np.array([p in flagged for p in gt.part_ids])


# ---------------------------------------------------------------- evaluation


def evaluate_tables(gts: list[GroundTruth], predictions: pd.DataFrame, rollouts: pd.DataFrame | None, cfg: MetricsConfig, seed: int, predictions_path: str = "", rollouts_path: str = "", variants: list[tuple[str, str]] | None = None, simulated: set[str] | None = None,
                    meshes: Callable[[GroundTruth], list] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """METRICS rows and failure records of every (variant, setting) to evaluate.

    With rollouts, `simulated` names the assemblies that were simulated (None: all of
    them): only those enter the simulated metrics, and one of them without rollout rows
    counts as failed. With `meshes` (``dataset_meshes``) every assembly also gets the start
    gaps of its predicted trajectories (``start_clearance``).
    """
    if variants is None:
        variants = sorted(predictions.groupby(["variant", "setting"]).groups)
    if not variants:
        raise ValueError(f"{predictions_path}: no predictions; run the predict stage or pass --variant and --setting")
    frames, failures = [], []
    for variant, setting in variants:
        pred = predictions[(predictions.variant == variant) & (predictions.setting == setting)]
        pred_by_asm = dict(tuple(pred.groupby("assembly_id")))
        roll_by_asm = None
        if rollouts is not None:
            roll = rollouts[(rollouts.variant == variant) & (rollouts.setting == setting)]
            roll_by_asm = dict(tuple(roll.groupby("assembly_id")))
        known = {g.assembly_id for g in gts}
        if known and not known & set(pred_by_asm):
            # one missing assembly is a failure of the model; none at all is predictions of another split
            raise ValueError(f"{predictions_path}: {variant}/{setting} predicts none of the {len(known)} assemblies "
                             f"evaluated (metrics split {cfg.split!r}); predict that split (the predict stage's "
                             "--split) or evaluate the one predicted")
        extra = sorted(set(pred_by_asm) - known)
        if extra:
            log.info("%s/%s: %d predicted assemblies are not in the evaluated split; not scored", variant, setting, len(extra))
        if roll_by_asm is not None and simulated is not None:
            log.info("%s/%s: simulated metrics over the %d of %d assemblies in the simulated subset (sim.max_assemblies)",
                     variant, setting, len(in_subset(gts, simulated)), len(gts))
        results: list[AssemblyResult] = []
        for gt in tqdm(gts, desc=f"evaluate {variant}/{setting}", unit="assembly"):
            stage = f"evaluate:{variant}/{setting}"
            poses, steps, fails = part_trajectories(gt, pred_by_asm.get(gt.assembly_id), "prediction", predictions_path, stage)
            failures += fails
            executed = failed = None
            if roll_by_asm is not None and (simulated is None or gt.assembly_id in simulated):
                rows = roll_by_asm.get(gt.assembly_id)
                executed, _, rfails = part_trajectories(gt, rows, "rollout", rollouts_path, stage)
                failures += rfails
                failed = ~np.isfinite(executed).all(axis=(1, 2)) | blown_up_parts(gt, rows)
            results.append(evaluate_assembly(gt, poses, steps if setting == "standard" else None, cfg, executed, failed))
            if meshes is not None:
                # the simulator's order: a part's start meets the parts predicted at earlier steps
                parts = meshes(gt)
                results[-1].start_gap = start_gaps(parts, poses, steps, gt.scale)
                results[-1].start_gap_approach, results[-1].start_gap_pose = decomposed_start_gaps(
                    parts, poses, steps, gt.trajectories, gt.scale)
        frames.append(metric_rows(results, cfg, variant, setting, seed))
        log.info("%s/%s: %s", variant, setting, _headline(frames[-1]))
    failures_frame = pd.DataFrame(failures, columns=schema.REJECTS.names)
    return pd.concat(frames, ignore_index=True), failures_frame


def _headline(frame: pd.DataFrame) -> str:
    agg = frame[frame.assembly_id.isna() & frame.category.isna() & frame.step.isna() & frame.k.isna()]
    return ", ".join(f"{m}={v:.4g}" for m, v in zip(agg.metric, agg.value))


def gt_sim_exceptions(results: list[AssemblyResult], failures: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Every true part that is not correct after simulation, with its reason."""
    reasons = {(r.assembly_id, r.part_id): r.reason for r in failures.itertuples()}
    rows = []
    for r in results:
        for i, pid in enumerate(r.gt.part_ids):
            if r.sim_fcd[i] <= threshold:  # a blown-up rollout fails even if it ends close
                continue
            reason = reasons.get((r.gt.assembly_id, pid)) or f"final chamfer {r.fcd[i]:.4g} > {threshold}"
            rows.append({"assembly_id": r.gt.assembly_id, "step": i, "part_id": pid, "category": r.gt.categories[i], "acd": r.acd[i], "fcd": r.fcd[i], "reason": reason})
    return pd.DataFrame(rows, columns=schema.GT_SIM_EXCEPTIONS.names)


def text_effect_table(full: pd.DataFrame, ablation: pd.DataFrame, n_bins: int) -> pd.DataFrame:
    """TEXT_EFFECT rows of every setting the two METRICS tables share."""
    frames = []
    for setting in sorted(set(full.setting) & set(ablation.setting)):
        def part_cd(m):
            rows = m[(m.setting == setting) & (m.metric == "part_cd")]
            return rows.set_index(["assembly_id", "part_id"]).value
        effect = text_effect(part_cd(full), part_cd(ablation), n_bins)
        effect.insert(0, "ablation", ablation.variant.iloc[0])
        effect.insert(0, "variant", full.variant.iloc[0])
        effect.insert(0, "setting", setting)
        frames.append(effect)
    if not frames:
        raise ValueError("the two metrics tables share no setting; evaluate both variants in the same settings")
    return pd.concat(frames, ignore_index=True)


def gt_sim_tables(gts: list[GroundTruth], rollouts: pd.DataFrame, cfg: MetricsConfig, seed: int,
                  rollouts_path: str = "", meshes: Callable[[GroundTruth], list] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """METRICS rows and GT_SIM_EXCEPTIONS rows of the replays of the true trajectories (variant ground_truth);
    with `meshes` also the start gaps of the true trajectories."""
    rollouts = rollouts[rollouts.variant == "ground_truth"]
    settings = sorted(rollouts.setting.unique()) or ["gt_order"]
    frames, exceptions = [], []
    for setting in settings:
        roll = rollouts[rollouts.setting == setting]
        roll_by_asm = dict(tuple(roll.groupby("assembly_id")))
        results, failures = [], []
        for gt in tqdm(gts, desc=f"evaluate ground truth in simulation ({setting})", unit="assembly"):
            rows = roll_by_asm.get(gt.assembly_id)
            executed, _, fails = part_trajectories(gt, rows, "rollout", rollouts_path, f"evaluate-gt-sim:ground_truth/{setting}")
            failures += fails
            failed = ~np.isfinite(executed).all(axis=(1, 2)) | blown_up_parts(gt, rows)
            # the true trajectories are the "prediction": static metrics are exact by construction
            results.append(evaluate_assembly(gt, gt.trajectories.copy(), None, cfg, executed, failed))
            if meshes is not None:
                results[-1].start_gap = start_gaps(meshes(gt), gt.trajectories, np.arange(len(gt.part_ids)), gt.scale)
        frames.append(metric_rows(results, cfg, "ground_truth", setting, seed))
        exceptions.append(gt_sim_exceptions(results, pd.DataFrame(failures, columns=schema.REJECTS.names), cfg.pa_threshold))
        log.info("ground_truth/%s: %s", setting, _headline(frames[-1]))
    return pd.concat(frames, ignore_index=True), pd.concat(exceptions, ignore_index=True)
