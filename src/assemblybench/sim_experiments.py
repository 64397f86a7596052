"""The simulator experiments of the paper's appendix, as array and table functions.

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

Physics post-processing ("Physics-aware or physics-in-the-loop?"): every
predicted final pose is handed to ``sim.postprocess.resolve_interpenetrations`` and
the static PA / SR are measured before and after.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyarrow as pa

from .io import schema

INSERTION_CATEGORIES = ("insertion", "insert+rotate")

# the friction and post-processing tables: one row per statistic; shares in
# [0, 1] where the name says so (pa, sr, share), which the report shows in %
EXPERIMENT_METRICS = pa.schema(
    [
        pa.field("metric", pa.string(), nullable=False),
        pa.field("value", pa.float64(), nullable=True),  # NaN: nothing to measure it on
        pa.field("n", pa.int64(), nullable=False),  # parts or assemblies the value is over
    ]
)


@dataclass
class SimExperimentsConfig:
    """Mirrors ``sim_experiments:`` in config/config.yaml."""

    offset_fraction: float = 0.005  # sideways start offset of the friction variant, share of the assembly size
    # margin (sim units) of the friction ablation's replays; None: sim.thickness. The paper's 1e-5 by
    # default: under a negative margin touching faces carry no force, so friction has nothing to act on
    friction_thickness: float | None = 1.0e-5
    postprocess_variant: str = "assemblydyno"  # predictions whose final poses are post-processed
    postprocess_setting: str = "gt_order"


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


def aggregate_value(metrics: pd.DataFrame, metric: str) -> float:
    """The aggregate row (no assembly, part, step, k or category) of one METRICS metric."""
    rows = metrics[(metrics.metric == metric) & metrics.assembly_id.isna() & metrics.part_id.isna()
                   & metrics.step.isna() & metrics.k.isna() & metrics.category.isna()]
    if len(rows) != 1:
        raise ValueError(f"METRICS rows: expected one aggregate {metric!r} row, found {len(rows)}")
    return float(rows.value.iloc[0])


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


# ---------------------------------------------------------------- post-processing


def postprocess_final_poses(meshes: list, final_poses: np.ndarray, scale: float, config) -> np.ndarray:
    """(N, 7) final poses after resolving interpenetrations; parts with a NaN pose stay NaN
    and are left out of the simulation (they have no predicted place)."""
    from .sim.postprocess import resolve_interpenetrations

    final_poses = np.asarray(final_poses, float)
    have = np.isfinite(final_poses).all(axis=1)
    out = np.full_like(final_poses, np.nan)
    if have.sum() == 0:
        return out
    if have.sum() == 1:  # nothing to collide with
        out[have] = final_poses[have]
        return out
    out[have] = resolve_interpenetrations([m for m, h in zip(meshes, have) if h], final_poses[have], config, scale=scale)
    return out


def postprocess_rows(before: pd.DataFrame, after: pd.DataFrame, n_moved_parts: int, mean_shift: float,
                     n_failed_assemblies: int = 0) -> pd.DataFrame:
    """(metric, value, n) rows: pa/sr before and after from two METRICS tables (static metrics),
    the share of parts the post-processing moved, their mean point shift (normalised units) and
    the share of assemblies whose post-processing blew up (their parts count as wrong after)."""
    n_asm = int(aggregate_value(before, "n_assemblies"))
    n_parts = int(aggregate_value(before, "n_parts"))
    rows = [
        {"metric": "pa_before", "value": aggregate_value(before, "pa"), "n": n_asm},
        {"metric": "pa_after", "value": aggregate_value(after, "pa"), "n": n_asm},
        {"metric": "sr_before", "value": aggregate_value(before, "sr"), "n": n_asm},
        {"metric": "sr_after", "value": aggregate_value(after, "sr"), "n": n_asm},
        {"metric": "moved_share", "value": n_moved_parts / n_parts if n_parts else float("nan"), "n": n_parts},
        {"metric": "mean_shift_moved", "value": mean_shift, "n": n_moved_parts},
        {"metric": "failed_share", "value": n_failed_assemblies / n_asm if n_asm else float("nan"), "n": n_asm},
    ]
    return pd.DataFrame(rows, columns=EXPERIMENT_METRICS.names)
