"""Evaluate one assembly's predictions and roll results up into METRICS rows.

``evaluate_assembly`` takes arrays in storage units (metres), changes them to
normalised units (``units.normalise``) and computes every metric of the paper
for that assembly. ``metric_rows`` turns a list of such results into the long
METRICS table. Stored values are raw: chamfer distances in normalised units
(the report multiplies them by 1e3) and PA / SR as shares in [0, 1] (the
report multiplies by 100).

Metric names (aggregate rows leave assembly_id/part_id/step/k/category null):

- per part (assembly_id, part_id, step = true step, category): ``part_cd``
  (static final-pose chamfer after matching), ``part_correct``, ``pred_step``
  (standard setting), and with rollouts ``acd``, ``fcd`` (on the executed
  poses, also for a blown-up rollout), ``sim_failed`` (1 where the rollout
  blew up or is missing, or any executed pose is missing: non-finite or a zero
  quaternion), ``sim_part_correct``, ``seat_dist`` (the seat distance of the
  executed final pose, ``final_pose.seat_distances``, also for a blown-up
  rollout; +inf where the poses are unusable) and ``sim_seated`` (0 where failed);
  ``start_gap`` (``start_clearance``: the commanded start's distance to the
  parts placed before it, 0 where it intersects one; every part but the first)
  where measured; ``approach_length`` (the true approach's length),
  ``approach_reach`` and ``approach_cos`` (``approach``: how far along the true
  approach direction the predicted start lies, and the angle's cosine; every
  part that truly moves).
- per assembly (assembly_id): ``kd`` and ``kd_plain`` (standard setting only),
  ``scd``, ``pa``, ``sr``, ``n_steps``, with rollouts ``sim_pa``, ``sim_sr``,
  ``seated_pa``, ``seated_sr``.
- aggregate: ``kd``, ``kd_plain``, ``scd``, ``pa``, ``sr`` (means over
  assemblies; an assembly with no predicted part has no shape, so its SCD is
  NaN and left out of the SCD mean, while it counts as PA = SR = 0 and KD = 0),
  ``n_assemblies``, ``n_parts``, ``n_missing_parts``; with rollouts ``sim_pa``,
  ``sim_sr``, ``seated_pa``, ``seated_sr``, ``seat_dist_q25/q50/q75`` (failed
  rollouts as +inf), ``acd_q25/q50/q75``, ``fcd_q25/q50/q75`` (over all simulated parts, a
  failed rollout as +inf), ``acd_q25_executed`` ... ``fcd_q75_executed`` (the
  same, a blown-up rollout scored on its executed poses), ``n_failed_rollouts``,
  ``n_sim_assemblies``.
- aggregate, where the start gaps were measured (``start_clearance``):
  ``n_checked_starts`` (parts placed after the first), ``n_intersecting_starts``,
  ``start_intersects`` (their share) and ``start_gap_q25/q50/q75`` over every
  evaluated assembly, and where the two counterfactual starts were measured
  (``start_clearance.decomposed_start_gaps``) ``start_intersects_approach``
  (the predicted approach from the true final pose) and ``start_intersects_pose``
  (the true approach from the predicted final pose), each over the parts it was
  measured on; with
  rollouts, over the simulated ones,
  ``n_sim_checked_starts``, ``sim_start_intersects`` and the failure shares
  ``sim_failed_intersecting_start`` and ``sim_failed_clear_start``.
- aggregate: ``n_approaches`` (parts that truly move and have a prediction),
  ``approach_reach_q25/q50/q75`` and ``approach_cos_q25/q50/q75`` over them.
- per category (category): ``n_parts``, ``pa``, and with rollouts ``macd``,
  ``mfcd`` (failed rollouts +inf), ``macd_executed``, ``mfcd_executed``,
  ``sim_pa`` (pooled over that category's parts).
- per step bin (step = the bin's lower edge in number of steps):
  ``pa_by_n_steps``, ``sr_by_n_steps`` and with rollouts ``sim_pa_by_n_steps``,
  ``sim_sr_by_n_steps``, each with ``_lo`` / ``_hi`` interval bounds, and
  ``n_assemblies_by_n_steps``.
- per frame (k): ``trans_err_pred_q25/q50/q75`` and with rollouts
  ``trans_err_sim_q25/q50/q75``.

Simulated metrics (every ``sim_*``, ``acd*``, ``fcd*``, ``macd*``, ``mfcd*``, ``trans_err_sim*``
and ``n_failed_rollouts`` row) are computed over the assemblies evaluated with rollouts
(``executed`` given), static ones over all: with ``sim.max_assemblies`` only a seeded subset
is simulated, and ``n_sim_assemblies`` says how many beside ``n_assemblies``.

In the gt_order setting the order is given, so no ``kd``, ``kd_plain`` or ``pred_step`` rows
are written.

KD is Kendall's tau-b with swaps of identical parts counted as correct (when
``match_identical_parts`` is on, ``ordering``); ``kd_plain`` is the plain tau
over each part's predicted vs true step (Manual-PA's), no grouping.

Seated success (beyond the paper): PA's chamfer threshold lets a part stop
several millimetres short of home (a plug resting on top of its socket) and
still count. A simulated part is *seated* when its rollout did not fail and its
seat distance is at most ``SEATED_TOLERANCE`` (1 %) of the assembly's longest
side, i.e. <= 0.01 in normalised units; ``seated_pa`` is the seated share of an
assembly's parts and ``seated_sr`` is 1 when every part is seated.

A blown-up rollout often stays near its start pose, which can be closer to the
truth than a free rollout; scoring it on those poses would flatter the model,
so the headline ACD / FCD quartiles count it as failed (+inf) and the
``_executed`` rows keep the executed-pose numbers beside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .approach import approach_agreement
from .breakdown import by_category, by_step_count, per_frame_bands
from .chamfer import missing_poses
from .config import MetricsConfig
from .final_pose import match_identical_parts, part_accuracy, seat_distances, shape_chamfer, success
from .ordering import kendall_tau
from .stats import quantiles
from .trajectory import average_chamfer, final_chamfer, trajectory_chamfers, translation_errors
from .units import normalise

# a simulated part is seated when its seat distance is at most this share of the assembly's longest side
SEATED_TOLERANCE = 0.01


@dataclass
class GroundTruth:
    """One assembly's true data, per-part arrays in true step order, metres."""

    assembly_id: str
    scale: float
    part_ids: list[str]
    group_ids: np.ndarray  # (N,)
    categories: list[str]
    points: np.ndarray  # (N, P, 3) canonical frame
    trajectories: np.ndarray  # (N, T, 7)


@dataclass
class AssemblyResult:
    """Every per-part and per-assembly value of one assembly (normalised units)."""

    gt: GroundTruth
    pred_steps: np.ndarray | None  # (N,) NaN = missing; None in gt_order
    kd: float
    scd: float
    part_cd: np.ndarray  # (N,)
    trans_err_pred: np.ndarray  # (N, T)
    acd: np.ndarray | None = None  # (N,) +inf for failed rollouts
    fcd: np.ndarray | None = None
    trans_err_sim: np.ndarray | None = None
    sim_failed: np.ndarray | None = None  # (N,) bool: blown up or missing, counts as wrong
    seat_dist: np.ndarray | None = None  # (N,) seat distance of the executed final pose (normalised units)
    kd_plain: float = float("nan")  # tau without identical-part matching
    approach_reach: np.ndarray | None = None  # (N,) share of the true approach covered (approach); NaN: does not move
    approach_cos: np.ndarray | None = None  # (N,) cosine of predicted and true approach
    approach_length: np.ndarray | None = None  # (N,) length of the true approach (normalised units)
    start_gap: np.ndarray | None = None  # (N,) gap of the commanded start to earlier parts, 0: intersects (start_clearance); NaN: first part
    start_gap_approach: np.ndarray | None = None  # (N,) the same for the predicted approach from the true final pose
    start_gap_pose: np.ndarray | None = None  # (N,) the same for the true approach from the predicted final pose

    @property
    def sim_fcd(self) -> np.ndarray:
        """FCD for deciding simulated correctness and for the quartiles: +inf where the rollout failed."""
        return np.where(self.sim_failed, np.inf, self.fcd)

    @property
    def sim_seat_dist(self) -> np.ndarray:
        """Seat distance with failed rollouts as +inf."""
        return np.where(self.sim_failed, np.inf, self.seat_dist)

    @property
    def sim_seated(self) -> np.ndarray:
        """(N,) bool: the rollout did not fail and the part ended within SEATED_TOLERANCE of home."""
        return self.sim_seat_dist <= SEATED_TOLERANCE

    @property
    def sim_acd(self) -> np.ndarray:
        """ACD for the quartiles: +inf where the rollout failed."""
        return np.where(self.sim_failed, np.inf, self.acd)


def evaluate_assembly(gt: GroundTruth, pred_trajectories: np.ndarray, pred_steps: np.ndarray | None, cfg: MetricsConfig, executed: np.ndarray | None = None, executed_failed: np.ndarray | None = None) -> AssemblyResult:
    """All metrics of one assembly.

    pred_trajectories (N, T, 7) in true step order, NaN rows for parts with no
    prediction; pred_steps (N,) predicted step of each part (NaN if missing;
    None in the gt_order setting); executed (N, T, 7) rollout poses and
    executed_failed (N,) parts whose rollout blew up or is missing: they count as
    wrong in simulated PA/SR; their per-part ACD/FCD are computed on the
    executed poses when those are finite (+inf otherwise), and ``sim_acd`` /
    ``sim_fcd`` make them +inf.
    """
    n, T = gt.trajectories.shape[:2]
    if pred_trajectories.shape != (n, T, 7):
        raise ValueError(f"{gt.assembly_id}: predicted trajectories {pred_trajectories.shape}, expected {(n, T, 7)}")
    others = [pred_trajectories] + ([executed] if executed is not None else [])
    norm = normalise(gt.points, gt.trajectories, gt.scale, *others)
    P, G, pred = norm.points, norm.trajectories[0], norm.trajectories[1]
    groups = gt.group_ids if cfg.match_identical_parts else np.arange(n)

    kd = kd_plain = float("nan")
    if pred_steps is not None:
        kd = kendall_tau(np.arange(n), pred_steps, groups if cfg.match_identical_parts else None)
        kd_plain = kendall_tau(np.arange(n), pred_steps, None)
    scd = shape_chamfer(P, pred[:, -1], G[:, -1])
    part_cd, partner = match_identical_parts(P, pred[:, -1], G[:, -1], groups, cfg.match_clamp)
    result = AssemblyResult(gt=gt, pred_steps=pred_steps, kd=kd, kd_plain=kd_plain, scd=scd, part_cd=part_cd, trans_err_pred=translation_errors(pred, G, partner))
    result.approach_reach, result.approach_cos, result.approach_length = approach_agreement(pred, G, partner)

    if executed is not None:
        ex = norm.trajectories[2]
        # no usable poses: ACD = FCD = inf; flagged (blown up) but finite: scored on
        # the poses the simulator produced, and counted as failed all the same
        unusable = missing_poses(ex).any(axis=1)  # a NaN, inf or zero-quaternion pose anywhere in the rollout
        failed = np.asarray(executed_failed, bool) | unusable
        ex_final = np.where(unusable[:, None], np.nan, ex[:, -1])
        _, sim_partner = match_identical_parts(P, ex_final, G[:, -1], groups, cfg.match_clamp)
        C = trajectory_chamfers(P, ex, G, sim_partner, unusable)
        result.acd, result.fcd = average_chamfer(C), final_chamfer(C)
        err = translation_errors(ex, G, sim_partner)
        err[unusable] = np.nan
        result.trans_err_sim, result.sim_failed = err, failed
        result.seat_dist = seat_distances(P, ex_final, G[:, -1], sim_partner)
    return result


def start_rows(results: list[AssemblyResult], quartiles) -> list[dict]:
    """Aggregate rows on the commanded starts (``start_clearance``) of the assemblies where they were
    measured: how many intersect the parts placed before them (a static property of the
    prediction, so over every evaluated assembly), and over the simulated ones how often a
    rollout fails from an intersecting and from a clear start."""
    checked = [r for r in results if r.start_gap is not None]
    if not checked:
        return []
    gap = np.concatenate([r.start_gap for r in checked])
    moving = np.isfinite(gap)
    rows = [_row("n_checked_starts", moving.sum()), _row("n_intersecting_starts", (moving & (gap <= 0)).sum()),
            _row("start_intersects", np.mean(gap[moving] <= 0) if moving.any() else np.nan)]
    for q, v in zip(quartiles, quantiles(gap[moving], quartiles)):
        rows.append(_row(f"start_gap_q{round(q * 100)}", v))
    for name in ("approach", "pose"):
        parts = [getattr(r, f"start_gap_{name}", None) for r in checked]
        if all(p is not None for p in parts):
            other = np.concatenate(parts)
            measured = np.isfinite(other)  # in the standard setting its first part may differ from the commanded one's
            rows.append(_row(f"start_intersects_{name}", np.mean(other[measured] <= 0) if measured.any() else np.nan))
    simulated = [r for r in checked if r.sim_failed is not None]
    if simulated:
        gap = np.concatenate([r.start_gap for r in simulated])
        failed = np.concatenate([r.sim_failed for r in simulated])
        moving = np.isfinite(gap)
        inside, clear = moving & (gap <= 0), moving & (gap > 0)
        rows += [_row("n_sim_checked_starts", moving.sum()),
                 _row("sim_start_intersects", inside.sum() / moving.sum() if moving.any() else np.nan),
                 _row("sim_failed_intersecting_start", failed[inside].mean() if inside.any() else np.nan),
                 _row("sim_failed_clear_start", failed[clear].mean() if clear.any() else np.nan)]
    return rows


def approach_rows(results: list[AssemblyResult], quartiles) -> list[dict]:
    """Quartiles of the approach reach and cosine (``approach``) over every part that truly moves."""
    reach = np.concatenate([r.approach_reach for r in results if r.approach_reach is not None] or [np.zeros(0)])
    cosine = np.concatenate([r.approach_cos for r in results if r.approach_cos is not None] or [np.zeros(0)])
    known = np.isfinite(reach)
    rows = [_row("n_approaches", known.sum())]
    # a prediction that does not move at all has reach 0 and no cosine
    for name, values in (("approach_reach", reach[known]), ("approach_cos", cosine[np.isfinite(cosine)])):
        for q, v in zip(quartiles, quantiles(values, quartiles) if len(values) else [np.nan] * len(quartiles)):
            rows.append(_row(f"{name}_q{round(q * 100)}", v))
    return rows


def _row(metric: str, value: float, **keys) -> dict:
    return {"metric": metric, "value": float(value), "assembly_id": keys.get("assembly_id"), "part_id": keys.get("part_id"), "step": keys.get("step"), "k": keys.get("k"), "category": keys.get("category")}


def metric_rows(results: list[AssemblyResult], cfg: MetricsConfig, variant: str, setting: str, seed: int = 0) -> pd.DataFrame:
    """The long METRICS rows of one (variant, setting) (names in the module docstring)."""
    if not results:
        raise ValueError(f"{variant}/{setting}: no assemblies to evaluate")
    thr = cfg.pa_threshold
    # simulated metrics over the assemblies that have rollouts; static ones over all
    sim_results = [r for r in results if r.acd is not None]
    simulated = bool(sim_results)
    rows: list[dict] = []
    per_asm = []
    for r in results:
        aid, ok = r.gt.assembly_id, r.part_cd <= thr
        for i, pid in enumerate(r.gt.part_ids):
            keys = dict(assembly_id=aid, part_id=pid, step=i, category=r.gt.categories[i])
            rows.append(_row("part_cd", r.part_cd[i], **keys))
            rows.append(_row("part_correct", ok[i], **keys))
            if r.pred_steps is not None:
                rows.append(_row("pred_step", r.pred_steps[i], **keys))
            if r.approach_reach is not None and np.isfinite(r.approach_reach[i]):
                rows += [_row("approach_length", r.approach_length[i], **keys), _row("approach_reach", r.approach_reach[i], **keys),
                         _row("approach_cos", r.approach_cos[i], **keys)]
            if r.start_gap is not None and np.isfinite(r.start_gap[i]):
                rows.append(_row("start_gap", r.start_gap[i], **keys))
            if r.acd is not None:
                rows += [_row("acd", r.acd[i], **keys), _row("fcd", r.fcd[i], **keys), _row("sim_failed", r.sim_failed[i], **keys),
                         _row("sim_part_correct", r.sim_fcd[i] <= thr, **keys), _row("seat_dist", r.seat_dist[i], **keys),
                         _row("sim_seated", r.sim_seated[i], **keys)]
        a = {"assembly_id": aid, "n_steps": len(r.gt.part_ids), "kd": r.kd, "kd_plain": r.kd_plain, "scd": r.scd, "pa": part_accuracy(r.part_cd, thr), "sr": success(r.part_cd, thr)}
        if r.acd is not None:
            a.update(sim_pa=part_accuracy(r.sim_fcd, thr), sim_sr=success(r.sim_fcd, thr),
                     seated_pa=float(np.mean(r.sim_seated)), seated_sr=float(np.all(r.sim_seated)))
        per_asm.append(a)
    asm = pd.DataFrame(per_asm)
    asm_metrics = ["n_steps", "scd", "pa", "sr"] + (["kd", "kd_plain"] if results[0].pred_steps is not None else []) + (["sim_pa", "sim_sr", "seated_pa", "seated_sr"] if simulated else [])
    for a in per_asm:
        rows += [_row(m, a[m], assembly_id=a["assembly_id"]) for m in asm_metrics if m in a]

    # aggregates: per-shape values, then the mean over shapes
    for m in asm_metrics:
        if m != "n_steps":  # sim_pa / sim_sr are NaN (left out) where not simulated
            rows.append(_row(m, np.nanmean(asm[m]) if asm[m].notna().any() else np.nan))
    part_cd = np.concatenate([r.part_cd for r in results])
    rows += [_row("n_assemblies", len(results)), _row("n_parts", len(part_cd)), _row("n_missing_parts", np.isinf(part_cd).sum())]
    categories = np.concatenate([r.gt.categories for r in results])
    for _, c in by_category(categories, None, None, part_cd <= thr, None).iterrows():
        rows += [_row(m, c[m], category=c.category) for m in ("n_parts", "pa")]
    if simulated:
        acd = np.concatenate([r.acd for r in sim_results])
        fcd = np.concatenate([r.fcd for r in sim_results])
        sim_acd = np.concatenate([r.sim_acd for r in sim_results])
        sim_fcd = np.concatenate([r.sim_fcd for r in sim_results])
        # headline quartiles with failed rollouts as +inf; "_executed" on the executed poses
        for name, suffix, values in (("acd", "", sim_acd), ("fcd", "", sim_fcd), ("acd", "_executed", acd), ("fcd", "_executed", fcd)):
            for q, v in zip(cfg.quartiles, quantiles(values, cfg.quartiles)):
                rows.append(_row(f"{name}_q{round(q * 100)}{suffix}", v))
        seat = np.concatenate([r.sim_seat_dist for r in sim_results])
        for q, v in zip(cfg.quartiles, quantiles(seat, cfg.quartiles)):
            rows.append(_row(f"seat_dist_q{round(q * 100)}", v))
        rows.append(_row("n_failed_rollouts", np.concatenate([r.sim_failed for r in sim_results]).sum()))
        rows.append(_row("n_sim_assemblies", len(sim_results)))
        # per category over the simulated assemblies' parts
        sim_categories = np.concatenate([r.gt.categories for r in sim_results])
        sim_static_ok = np.concatenate([r.part_cd for r in sim_results]) <= thr  # by_category wants it; not written
        for _, c in by_category(sim_categories, sim_acd, sim_fcd, sim_static_ok, sim_fcd <= thr).iterrows():
            rows += [_row(m, c[m], category=c.category) for m in ("macd", "mfcd", "sim_pa")]
        for _, c in by_category(sim_categories, acd, fcd, sim_static_ok, None).iterrows():
            rows += [_row(f"{m}_executed", c[m], category=c.category) for m in ("macd", "mfcd")]

    sim_asm = asm[asm.sim_pa.notna()] if simulated else None
    protocols = [("", asm, "pa", "sr")] + ([("sim_", sim_asm, "sim_pa", "sim_sr")] if simulated else [])
    for prefix, table, pa_col, sr_col in protocols:
        bins = by_step_count(table.n_steps, table[pa_col], table[sr_col], cfg.step_bin_edges, cfg.ci_level, cfg.bootstrap_resamples, seed)
        for _, b in bins.iterrows():
            for col in ("pa", "pa_lo", "pa_hi", "sr", "sr_lo", "sr_hi"):
                rows.append(_row(f"{prefix}{col.replace('_', '_by_n_steps_') if '_' in col else col + '_by_n_steps'}", b[col], step=int(b.bin)))
            if not prefix:
                rows.append(_row("n_assemblies_by_n_steps", b.n, step=int(b.bin)))

    bands = [("pred", [r.trans_err_pred for r in results])] + ([("sim", [r.trans_err_sim for r in sim_results])] if simulated else [])
    for name, errs in bands:
        q = per_frame_bands(np.concatenate(errs), cfg.quartiles)
        for qi, qv in enumerate(cfg.quartiles):
            rows += [_row(f"trans_err_{name}_q{round(qv * 100)}", q[qi, k], k=k) for k in range(q.shape[1])]

    rows += approach_rows(results, cfg.quartiles)
    rows += start_rows(results, cfg.quartiles)

    frame = pd.DataFrame(rows)
    frame.insert(0, "setting", setting)
    frame.insert(0, "variant", variant)
    frame["step"] = frame["step"].astype("Int32")
    frame["k"] = frame["k"].astype("Int32")
    return frame
