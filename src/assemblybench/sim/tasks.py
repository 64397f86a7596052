"""Rollout tasks of predicted steps and the chunked, cached driver that simulates them (ROLLOUTS).

What the ``simulate`` and ``simulate-gt`` stages (``stages/simulate.py``) run.

One rollout task per (variant, setting, assembly, step): the parts predicted at
earlier steps stand fixed at their predicted final poses (k = T-1), the part
predicted at this step follows its predicted trajectory (see
``sim.rollout``). A step with no earlier part (the base part) has nothing to
collide with, so its executed trajectory is its commanded one and it is not
simulated.

With ``sim.max_assemblies`` > 0 both stages simulate only a fixed, seeded subset
of that many assemblies of ``sim.split`` (``sim.config.simulated_ids``), the same
for every variant and setting; the evaluate stage scores the simulated metrics
over it.

Resumable: assemblies are processed in chunks of ``sim.chunk_assemblies``;
each chunk's rows are cached as ``<out>.chunks/<index>_<digest>.parquet``,
where the digest covers the chunk's input rows, the sim config but its run-only keys
(``RUN_ONLY_KEYS``: the process count) and the source of ``sim/``, so a rerun skips
finished chunks, and a changed input, setting or simulator recomputes what it touches. The
chunks are merged in (variant, setting, assembly_id, step, k) order.

Steps whose rollout could not run or blew up are kept with ``blown_up = True``
and their reason in ``<out>_rejects.parquet`` (REJECTS schema).
"""

from __future__ import annotations

import hashlib
import json
import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..config import code_digest
from ..io import schema
from ..io.dataset import Dataset
from .config import SimConfig, simulated_ids
from .rollout import RolloutResult, RolloutTask, rollout_batch

log = logging.getLogger(__name__)

# SimConfig fields that say how a job runs, not what it computes: left out of the chunk digests
# (and of the workflow's job configs, workflow/rules/common.smk), so another process count
# reuses every cached rollout.
RUN_ONLY_KEYS = ("workers",)


def computed_settings(config: SimConfig) -> dict:
    """The settings a rollout depends on: every field of `config` but RUN_ONLY_KEYS."""
    return {k: v for k, v in asdict(config).items() if k not in RUN_ONLY_KEYS}


IDENTITY_POSE = np.array([1.0, 0, 0, 0, 0, 0, 0])


# ---------------------------------------------------------------- tasks


def gt_predictions(dataset: Dataset, split: str | None, max_assemblies: int = 0, seed: int = 0) -> pd.DataFrame:
    """The dataset's true trajectories as a PREDICTIONS-shaped frame (ground_truth / gt_order).

    Those of every assembly of `split`, or of the seeded subset ``simulated_ids`` picks when
    max_assemblies > 0.
    """
    if not dataset.ids(split):
        raise ValueError(f"{dataset.root}: no assemblies in split {split!r}; set sim.split")
    ids = set(simulated_ids(dataset, SimConfig(split=split, max_assemblies=max_assemblies), seed))
    traj = dataset.trajectories[dataset.trajectories.assembly_id.isin(ids)].copy()
    traj.insert(0, "setting", "gt_order")
    traj.insert(0, "variant", "ground_truth")
    return traj[schema.PREDICTIONS.names]


def subset_predictions(predictions: pd.DataFrame, dataset: Dataset, config: SimConfig, seed: int) -> pd.DataFrame:
    """The prediction rows to simulate: all of them, or with sim.max_assemblies > 0 those of the
    seeded subset of sim.split (``simulated_ids``), the same for every variant and setting."""
    if config.max_assemblies == 0:
        return predictions
    keep = simulated_ids(dataset, config, seed)
    log.info("simulating a seeded subset of %d of the %d assemblies of split %r (sim.max_assemblies): %s",
             len(keep), len(dataset.ids(config.split)), config.split, keep)
    return predictions[predictions.assembly_id.isin(keep)]


def assembly_tasks(rows: pd.DataFrame, dataset: Dataset):
    """Tasks of one (variant, setting, assembly): yields (step, part_id, task or None, reason or None).

    `rows` are that assembly's prediction rows. The task of step s has the parts
    of steps < s fixed at their predicted k = T-1 poses. None + reason: the step
    cannot be simulated (unknown part, wrong number of poses, ...).
    """
    aid = rows.assembly_id.iloc[0]
    record = dataset.load(aid)
    meshes = dict(zip(record.part_ids, record.meshes))
    steps = []
    for step, r in rows.sort_values(["step", "k"]).groupby("step", sort=True):
        part_ids = r.part_id.unique()
        traj = r[schema.POSE_COLUMNS].to_numpy(float)
        reason = None
        if len(part_ids) != 1:
            reason = f"step {step} names several parts {list(part_ids)}"
        elif part_ids[0] not in meshes:
            reason = f"predicted part {part_ids[0]!r} is not in assembly {aid}"
        elif list(r.k) != list(range(len(r))):
            reason = f"step {step} has time steps {list(r.k)[:4]}..; expected 0..T-1"
        steps.append((int(step), str(part_ids[0]), traj, reason))
    fixed_meshes, fixed_poses = [], []
    for step, part_id, traj, reason in steps:
        if reason is not None:
            yield step, part_id, traj, None, reason
            continue
        task = RolloutTask(
            fixed_meshes=list(fixed_meshes),
            fixed_poses=np.array(fixed_poses).reshape(-1, 7),
            moving_mesh=meshes[part_id],
            trajectory=traj,
            scale=record.scale,
            key=(aid, step, part_id),
        )
        yield step, part_id, traj, task, None
        if np.all(np.isfinite(traj[-1])):
            fixed_meshes.append(meshes[part_id])
            fixed_poses.append(traj[-1])


def _rows(variant, setting, aid, step, part_id, executed, contact, blown_up) -> list[dict]:
    out = []
    for k, pose in enumerate(executed):
        if not np.all(np.isfinite(pose)):
            pose = IDENTITY_POSE
        out.append(
            {
                "variant": variant, "setting": setting, "assembly_id": aid, "step": step, "k": k,
                "part_id": part_id, **dict(zip(schema.POSE_COLUMNS, map(float, pose))),
                "contact": bool(contact[k]), "blown_up": bool(blown_up),
            }
        )
    return out


def simulate_chunk(predictions: pd.DataFrame, dataset_root: str, config: SimConfig) -> tuple[pd.DataFrame, pd.DataFrame]:
    """ROLLOUTS rows and REJECTS rows for the prediction rows of a few assemblies."""
    dataset = Dataset(dataset_root)
    rows, rejects, pending = [], [], []
    for (variant, setting, aid), r in predictions.groupby(["variant", "setting", "assembly_id"], sort=True):
        stage = f"simulate:{variant}/{setting}"
        for step, part_id, traj, task, reason in assembly_tasks(r, dataset):
            if task is None:
                rows += _rows(variant, setting, aid, step, part_id, traj, np.zeros(len(traj), bool), True)
                rejects.append({"stage": stage, "assembly_id": aid, "part_id": part_id, "path": None, "reason": reason})
            elif len(task.fixed_meshes) == 0:
                # nothing to collide with: the free motion is the commanded one
                rows += _rows(variant, setting, aid, step, part_id, traj, np.zeros(len(traj), bool), False)
            else:
                pending.append((variant, setting, task))
    results: list[RolloutResult] = rollout_batch([t for _, _, t in pending], config) if pending else []
    for (variant, setting, task), res in zip(pending, results):
        aid, step, part_id = task.key
        rows += _rows(variant, setting, aid, step, part_id, res.executed, res.contact, res.blown_up)
        if res.blown_up:
            rejects.append(
                {"stage": f"simulate:{variant}/{setting}", "assembly_id": aid, "part_id": part_id, "path": None, "reason": res.reason}
            )
    return pd.DataFrame(rows, columns=schema.ROLLOUTS.names), pd.DataFrame(rejects, columns=schema.REJECTS.names)


def _digest(frame: pd.DataFrame, config: SimConfig) -> str:
    h = hashlib.sha256(pd.util.hash_pandas_object(frame, index=False).values.tobytes())
    h.update(json.dumps(computed_settings(config), sort_keys=True).encode())
    h.update(code_digest("sim").encode())  # new simulator code: recompute, never reuse old rollouts
    return h.hexdigest()[:12]


def _run_chunk(args) -> tuple[Path, Path]:
    frame, root, config, path, rej_path = args
    rows, rejects = simulate_chunk(frame, root, config)
    schema.write_table(rejects, rej_path, schema.REJECTS)
    schema.write_table(rows, path, schema.ROLLOUTS)  # written last: its presence marks the chunk done
    return path, rej_path


def simulate_table(predictions: pd.DataFrame, dataset_root: str | Path, out: str | Path, config: SimConfig) -> pd.DataFrame:
    """Run every step of `predictions` (chunked, cached, resumable); write and return ROLLOUTS."""
    out = Path(out)
    cache = out.with_name(out.stem + ".chunks")
    cache.mkdir(parents=True, exist_ok=True)
    predictions = predictions.sort_values(["variant", "setting", "assembly_id", "step", "k"]).reset_index(drop=True)
    ids = sorted(predictions.assembly_id.unique())
    jobs, paths = [], []
    for i in range(0, len(ids), config.chunk_assemblies):
        frame = predictions[predictions.assembly_id.isin(ids[i : i + config.chunk_assemblies])].reset_index(drop=True)
        tag = f"{i // config.chunk_assemblies:05d}_{_digest(frame, config)}"
        path, rej = cache / f"{tag}.parquet", cache / f"{tag}_rejects.parquet"
        paths.append((path, rej))
        if not path.exists():
            jobs.append((frame, str(dataset_root), config, path, rej))
    log.info("%d assemblies in %d chunks, %d cached, %d to simulate", len(ids), len(paths), len(paths) - len(jobs), len(jobs))
    bar = tqdm(total=len(paths), initial=len(paths) - len(jobs), desc="simulate", unit="chunk")
    if config.workers > 1 and len(jobs) > 1:
        from ..cli import die_with_parent  # a worker stops when its job does (killed, say)

        with ProcessPoolExecutor(config.workers, initializer=die_with_parent) as pool:
            for _ in pool.map(_run_chunk, jobs):
                bar.update(1)
    else:
        for job in jobs:
            _run_chunk(job)
            bar.update(1)
    bar.close()
    rollouts = pd.concat([schema.read_table(p, schema.ROLLOUTS) for p, _ in paths], ignore_index=True)
    rollouts = rollouts.sort_values(["variant", "setting", "assembly_id", "step", "k"]).reset_index(drop=True)
    rejects = pd.concat([schema.read_table(r, schema.REJECTS) for _, r in paths], ignore_index=True)
    schema.write_table(rollouts, out, schema.ROLLOUTS)
    schema.write_table(rejects, out.with_name(out.stem + "_rejects.parquet"), schema.REJECTS)
    n_steps = rollouts.groupby(["variant", "setting", "assembly_id", "step"]).ngroups
    n_blown = rollouts[rollouts.blown_up].groupby(["variant", "setting", "assembly_id", "step"]).ngroups
    log.info("%d steps simulated, %d failed or blown up; wrote %s", n_steps, n_blown, out)
    return rollouts
