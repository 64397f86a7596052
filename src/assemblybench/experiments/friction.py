"""The friction ablation of the paper's appendix, as array and table functions.

Friction ablation ("Physics Simulator Configurations"): the dataset's true
trajectories are replayed with the paper's ``kf = mu = 0`` and with Newton's
default friction. A true insertion that does not reach its true final pose is
*stuck*: its final chamfer (normalised units, after identical-part matching, as
the ``fcd`` metric) is above the PA threshold. The true paths are
collision-free, so friction may never act on them; the *offset* variant starts
every moving part sideways of its true path,

    t'_k = t_k + d (1 - k / (T - 1)) u,     d = offset_fraction / scale,

a start displaced by ``offset_fraction`` of the assembly's size that converges
linearly to the true final pose (k = T-1 is unchanged, so the parts of earlier
steps still stand at their true final poses). ``u`` is a unit vector
perpendicular to the part's net translation ``t_{T-1} - t_0`` (any direction
for a pure rotation), drawn from the seed, the assembly and the step. Parts
whose approach was a clean line now press sideways against rims and hole
walls: without friction they slide along them, with friction they may stick.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..io import schema
from ..io.dataset import Dataset
from ..metrics.config import MetricsConfig
from ..metrics.evaluate import blown_up_parts, ground_truth, in_subset, part_trajectories, simulated_subset
from ..metrics.evaluation import GroundTruth, evaluate_assembly, metric_rows
from ..sim.config import SimConfig
from ..sim.tasks import gt_predictions, simulate_table
from . import EXPERIMENT_METRICS, aggregate_value

INSERTION_CATEGORIES = ("insertion", "insert+rotate")
ARMS = ("no_friction", "friction", "no_friction_offset", "friction_offset")
OFFSET_VARIANT = "ground_truth_offset"

# ---------------------------------------------------------------- offset start


def sideways_direction(motion: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Unit vector perpendicular to `motion` (3,); random direction if `motion` is ~0.

    u = normalise(r - (r . m) m) with m = motion / |motion| and r ~ N(0, I).
    """
    motion = np.asarray(motion, float)
    norm = float(np.linalg.norm(motion))
    for _ in range(16):
        r = rng.standard_normal(3)
        if norm > 1e-12:
            m = motion / norm
            r = r - (r @ m) * m
        if np.linalg.norm(r) > 1e-6:
            return r / np.linalg.norm(r)
    raise RuntimeError("could not draw a direction perpendicular to the motion")


def offset_trajectory(trajectory: np.ndarray, distance: float, direction: np.ndarray) -> np.ndarray:
    """(T, 7) trajectory with translations t_k + distance (1 - k / (T-1)) direction."""
    out = np.array(trajectory, float, copy=True)
    T = len(out)
    if T < 2:
        return out
    w = 1.0 - np.arange(T) / (T - 1)
    out[:, 4:] += distance * w[:, None] * np.asarray(direction, float)[None]
    return out


def _step_rng(seed: int, assembly_id: str, step: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), zlib.crc32(str(assembly_id).encode()), int(step)])


def offset_predictions(predictions: pd.DataFrame, scales: dict[str, float], fraction: float, seed: int,
                       variant: str = "ground_truth_offset") -> pd.DataFrame:
    """PREDICTIONS-shaped rows with every step's start offset sideways (module docstring).

    `scales`: assembly_id -> ``assemblies.scale`` (1 / the assembly's size in
    metres); the offset is ``fraction / scale`` metres. Step 0 (the base part)
    is left as it is: it does not move.
    """
    if fraction < 0:
        raise ValueError(f"offset fraction must be >= 0, got {fraction}")
    missing = sorted(set(predictions.assembly_id) - set(scales))
    if missing:
        raise ValueError(f"no assembly scale for {missing[:3]}; rebuild assemblies.parquet")
    frames = []
    for (aid, step), r in predictions.sort_values(["assembly_id", "step", "k"]).groupby(["assembly_id", "step"], sort=True):
        r = r.copy()
        if step > 0 and fraction > 0:
            traj = r[schema.POSE_COLUMNS].to_numpy(float)
            u = sideways_direction(traj[-1, 4:] - traj[0, 4:], _step_rng(seed, aid, step))
            r[schema.POSE_COLUMNS] = offset_trajectory(traj, fraction / scales[aid], u)
        frames.append(r)
    out = pd.concat(frames, ignore_index=True)
    out["variant"] = variant
    return out[schema.PREDICTIONS.names]


# ---------------------------------------------------------------- friction table


def stuck_shares(metrics: pd.DataFrame, threshold: float) -> dict[str, tuple[float, int]]:
    """{"insertion": (share, n), "all": (share, n)} of moved true parts ending stuck.

    `metrics`: METRICS rows of one simulated replay (per-part ``fcd`` rows with
    the true step and category). A part is stuck when fcd > threshold or its
    rollout failed (a ``sim_part_correct`` row of 0 with a small fcd: a flagged
    blow-up; no usable poses give fcd = +inf); the base part (step 0) is not
    simulated and left out. NaN share when there is no such part.
    """
    parts = metrics[metrics.part_id.notna()]
    fcd = parts[parts.metric == "fcd"]
    if fcd.empty:
        raise ValueError("METRICS rows have no per-part fcd: evaluate them with rollouts")
    correct = parts[parts.metric == "sim_part_correct"].set_index(["assembly_id", "part_id"]).value
    moved = fcd[fcd.step.astype(int) > 0]
    out = {}
    for name, rows in (("insertion", moved[moved.category.isin(INSERTION_CATEGORIES)]), ("all", moved)):
        failed = np.array([correct.get((a, p), 1.0) < 0.5 for a, p in zip(rows.assembly_id, rows.part_id)], bool)
        stuck = (rows.value.to_numpy(float) > threshold) | failed
        out[name] = (float(stuck.mean()) if len(rows) else float("nan"), int(len(rows)))
    return out


def friction_rows(arms: dict[str, pd.DataFrame], threshold: float) -> pd.DataFrame:
    """(metric, value, n) rows of the friction ablation.

    `arms`: arm suffix (``no_friction``, ``friction``, ``no_friction_offset``,
    ``friction_offset``) -> METRICS rows of that replay. Per arm:
    ``stuck_share_insertion_<arm>`` and ``stuck_share_<arm>`` (all moved
    steps; n = parts) and ``sim_pa_<arm>`` / ``sim_sr_<arm>`` (mean over
    assemblies as the evaluate stage computes them; n = assemblies).
    """
    rows = []
    for arm, metrics in arms.items():
        shares = stuck_shares(metrics, threshold)
        n_asm = int(aggregate_value(metrics, "n_assemblies"))
        rows += [
            {"metric": f"stuck_share_insertion_{arm}", "value": shares["insertion"][0], "n": shares["insertion"][1]},
            {"metric": f"stuck_share_{arm}", "value": shares["all"][0], "n": shares["all"][1]},
            {"metric": f"sim_pa_{arm}", "value": aggregate_value(metrics, "sim_pa"), "n": n_asm},
            {"metric": f"sim_sr_{arm}", "value": aggregate_value(metrics, "sim_sr"), "n": n_asm},
        ]
    return pd.DataFrame(rows, columns=EXPERIMENT_METRICS.names)


def _scales(dataset: Dataset) -> dict[str, float]:
    return dict(zip(dataset.assemblies.assembly_id, dataset.assemblies.scale.astype(float)))


# ---------------------------------------------------------------- replays and their table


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

    The true trajectories stand in as the "prediction", also for the offset replay
    (whose commanded starts differ from them), so the static metrics compare the
    truth with itself; the simulated metrics compare the executed poses with the
    true ones.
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
