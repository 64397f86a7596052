"""`assemblybench evaluate` and `evaluate-gt-sim`: the METRICS table of a variant.

``evaluate`` compares one variant's predictions (and, if given, their Newton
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
assemblies of that subset and the static ones over the whole split; an assembly of the
subset without rollout rows still counts as failed.

``evaluate-gt-sim`` runs the same simulated metrics on rollouts of the ground
truth trajectories (variant "ground_truth"): a sanity check of the simulator.
Its exceptions table lists every true part that does not end correct in
simulation, with the reason.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..config import dataclass_from, load_config
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to
from ..metrics.breakdown import text_effect
from ..metrics.config import MetricsConfig
from ..metrics.evaluation import AssemblyResult, GroundTruth, evaluate_assembly, metric_rows
from ..sim.config import SimConfig, simulated_ids

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="static and simulated metrics of one variant")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    p.add_argument("--rollouts", help="rollouts table (ROLLOUTS schema); without it only static metrics")
    p.add_argument("--out", required=True, help="METRICS table to write")
    p.add_argument("--failures", help="failures table to write (default: <out>_failures.parquet beside --out)")
    p.add_argument("--variant", help="evaluate this variant only (default: every variant in the table)")
    p.add_argument("--setting", choices=["standard", "gt_order"], help="evaluate this setting only")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run_evaluate)

    g = subparsers.add_parser("evaluate-gt-sim", help="simulated metrics of the ground truth trajectories")
    g.add_argument("--dataset", required=True, help="dataset folder")
    g.add_argument("--rollouts", required=True, help="rollouts of the true trajectories (variant ground_truth)")
    g.add_argument("--out", required=True, help="METRICS table to write")
    g.add_argument("--exceptions", required=True, help="table of true parts that fail in simulation")
    g.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    g.add_argument("--log", help="log file")
    g.set_defaults(func=run_evaluate_gt_sim)

    t = subparsers.add_parser("evaluate-text-effect", help="per-part chamfer gain of the full model over its no-text variant")
    t.add_argument("--full", required=True, help="METRICS table of the full model")
    t.add_argument("--ablation", required=True, help="METRICS table of the variant without text")
    t.add_argument("--out", required=True, help="TEXT_EFFECT table to write")
    t.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    t.add_argument("--log", help="log file")
    t.set_defaults(func=run_text_effect)


# ---------------------------------------------------------------- inputs


def ground_truth(dataset: Dataset, split: str | None) -> list[GroundTruth]:
    """The true arrays of every assembly of `split` (all if None), parts in true step order."""
    ids = dataset.ids(split)
    if not ids:
        raise ValueError(f"{dataset.root}: no assemblies in split {split!r}; set metrics.split")
    assemblies = dataset.assemblies.set_index("assembly_id")
    steps = dataset.steps.sort_values(["assembly_id", "step"]).groupby("assembly_id")
    parts = dataset.parts.set_index(["assembly_id", "part_id"])
    points = dataset.points.set_index(["assembly_id", "part_id"])
    trajectories = dataset.trajectories.sort_values(["assembly_id", "step", "k"]).groupby("assembly_id")
    out = []
    for aid in ids:
        st = steps.get_group(aid)
        order = list(st.part_id)
        keys = [(aid, p) for p in order]
        traj = trajectories.get_group(aid)
        T = int(traj.k.max()) + 1
        if len(traj) != len(order) * T:
            raise ValueError(f"{dataset.root}/trajectories.parquet: {aid} has {len(traj)} rows, expected {len(order)} parts x {T}; rebuild the dataset")
        out.append(
            GroundTruth(
                assembly_id=aid,
                scale=float(assemblies.loc[aid, "scale"]),
                part_ids=order,
                group_ids=parts.loc[keys, "group_id"].to_numpy(),
                categories=list(st.category),
                points=np.stack([np.stack(p) for p in points.loc[keys, "points"]]).astype(float),
                trajectories=traj[schema.POSE_COLUMNS].to_numpy(float).reshape(len(order), T, 7),
            )
        )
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


def blown_up_parts(gt: GroundTruth, rows: pd.DataFrame | None) -> np.ndarray:
    """(N,) parts of `gt` whose rollout rows carry the blown-up flag."""
    if rows is None or rows.empty or "blown_up" not in rows:
        return np.zeros(len(gt.part_ids), bool)
    flagged = set(rows.loc[rows.blown_up, "part_id"])
    return np.array([p in flagged for p in gt.part_ids])


# ---------------------------------------------------------------- evaluation


def evaluate_tables(gts: list[GroundTruth], predictions: pd.DataFrame, rollouts: pd.DataFrame | None, cfg: MetricsConfig, seed: int, predictions_path: str = "", rollouts_path: str = "", variants: list[tuple[str, str]] | None = None, simulated: set[str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """METRICS rows and failure records of every (variant, setting) to evaluate.

    With rollouts, `simulated` names the assemblies that were simulated (None: all of
    them): only those enter the simulated metrics, and one of them without rollout rows
    counts as failed.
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


# ---------------------------------------------------------------- commands


def _setup(args) -> tuple[MetricsConfig, int, SimConfig]:
    """The metrics section, the seed and the sim section (its split and max_assemblies choose the simulated subset)."""
    log_to(args.log)
    config = load_config(args.config)
    return dataclass_from(MetricsConfig, config.get("metrics")), int(config.get("seed", 0)), SimConfig.from_dict(config.get("sim"))


def failures_path(out: str) -> Path:
    out = Path(out)
    return out.with_name(out.stem + "_failures.parquet")


def run_evaluate(args) -> int:
    cfg, seed, sim = _setup(args)
    dataset = Dataset(args.dataset)
    gts = ground_truth(dataset, cfg.split)
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    rollouts = schema.read_table(args.rollouts, schema.ROLLOUTS) if args.rollouts else None
    variants = None
    if args.variant or args.setting:
        if not (args.variant and args.setting):
            raise ValueError("pass both --variant and --setting, or neither")
        variants = [(args.variant, args.setting)]
    metrics, failures = evaluate_tables(gts, predictions, rollouts, cfg, seed, args.predictions, args.rollouts or "", variants,
                                        simulated_subset(dataset, sim, seed))
    schema.write_table(metrics, args.out, schema.METRICS)
    schema.write_table(failures, args.failures or failures_path(args.out), schema.REJECTS)
    log.info("wrote %s (%d rows) and %d failure records", args.out, len(metrics), len(failures))
    return 0


def run_evaluate_gt_sim(args) -> int:
    cfg, seed, sim = _setup(args)
    dataset = Dataset(args.dataset)
    # the replay covers the simulated subset only: score those assemblies
    gts = in_subset(ground_truth(dataset, cfg.split), simulated_subset(dataset, sim, seed))
    if not gts:
        raise ValueError(f"{args.dataset}: no assembly of metrics split {cfg.split!r} is in the simulated subset "
                         f"of sim split {sim.split!r}; make the two splits agree")
    rollouts = schema.read_table(args.rollouts, schema.ROLLOUTS)
    rollouts = rollouts[rollouts.variant == "ground_truth"]
    settings = sorted(rollouts.setting.unique()) or ["gt_order"]
    frames, exceptions = [], []
    for setting in settings:
        roll = rollouts[rollouts.setting == setting]
        roll_by_asm = dict(tuple(roll.groupby("assembly_id")))
        results, failures = [], []
        for gt in tqdm(gts, desc=f"evaluate ground truth in simulation ({setting})", unit="assembly"):
            rows = roll_by_asm.get(gt.assembly_id)
            executed, _, fails = part_trajectories(gt, rows, "rollout", args.rollouts, f"evaluate-gt-sim:ground_truth/{setting}")
            failures += fails
            failed = ~np.isfinite(executed).all(axis=(1, 2)) | blown_up_parts(gt, rows)
            # the true trajectories are the "prediction": static metrics are exact by construction
            results.append(evaluate_assembly(gt, gt.trajectories.copy(), None, cfg, executed, failed))
        frames.append(metric_rows(results, cfg, "ground_truth", setting, seed))
        exceptions.append(gt_sim_exceptions(results, pd.DataFrame(failures, columns=schema.REJECTS.names), cfg.pa_threshold))
        log.info("ground_truth/%s: %s", setting, _headline(frames[-1]))
    schema.write_table(pd.concat(frames, ignore_index=True), args.out, schema.METRICS)
    table = pd.concat(exceptions, ignore_index=True)
    schema.write_table(table, args.exceptions, schema.GT_SIM_EXCEPTIONS)
    log.info("wrote %s and %s (%d exceptions)", args.out, args.exceptions, len(table))
    return 0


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


def run_text_effect(args) -> int:
    cfg, _, _ = _setup(args)
    full = schema.read_table(args.full, schema.METRICS)
    ablation = schema.read_table(args.ablation, schema.METRICS)
    for path, m in ((args.full, full), (args.ablation, ablation)):
        if m.variant.nunique() != 1:
            raise ValueError(f"{path}: expected the metrics of one variant, found {sorted(m.variant.unique())}")
    table = text_effect_table(full, ablation, cfg.text_effect_bins)
    schema.write_table(table, args.out, schema.TEXT_EFFECT)
    log.info("wrote %s (%d bins)", args.out, len(table))
    return 0
