"""Rollout throughput: one rollout at a time versus many worlds in one Newton model.

Warp's kernels are compiled (or loaded from its cache) before the clock starts;
each scene is timed once alone (``n_single`` rollouts one after another) and
once as a batch of ``n_batch`` worlds in one model. Timings on a shared
machine are noisy: compare the ratios of one run.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..sim.config import SimConfig
from ..sim.rollout import RolloutTask, rollout, rollout_batch
from ..sim.scenes import automate_task, final_error, peg_in_hole_task
from . import BenchConfig


def reference_scenes(real_assemblies: Path | None = None) -> dict[str, RolloutTask]:
    """Scenes to time: a ~2k-triangle peg in hole, and AutoMate plug 00007 if its folder is given."""
    scenes = {"peg_in_hole_2k_triangles": peg_in_hole_task(segments=256)}
    if real_assemblies is not None and (Path(real_assemblies) / "automate_00007").is_dir():
        import json

        lift = json.loads((Path(real_assemblies) / "automate_disassembly_dist.json").read_text())["asset_00007"]
        scenes["automate_00007_plug_socket"] = automate_task(Path(real_assemblies) / "automate_00007", lift + 0.01)
    return scenes


def bench_rollouts(
    config: SimConfig, scenes: dict[str, RolloutTask] | None = None, n_single: int = 2, n_batch: int = 8
) -> dict:
    """{scene: {n_triangles, single_rollouts_per_s, batched_rollouts_per_s, batch_speedup, final_error_mm}}."""
    scenes = scenes if scenes is not None else reference_scenes()
    out = {}
    for name, task in scenes.items():
        rollout(task, config)  # compile / load kernels and build collision meshes outside the clock
        start = time.perf_counter()
        for _ in range(n_single):
            res = rollout(task, config)
        single = n_single / (time.perf_counter() - start)
        start = time.perf_counter()
        batch = rollout_batch([task] * n_batch, config)
        batched = n_batch / (time.perf_counter() - start)
        out[name] = {
            "n_triangles": int(len(task.moving_mesh.faces) + sum(len(m.faces) for m in task.fixed_meshes)),
            "substeps": res.substeps,
            "single_rollouts_per_s": single,
            "batched_rollouts_per_s": batched,
            "batch_speedup": batched / single,
            "final_error_mm": 1000 * final_error(task, res.executed[-1]),
            "batch_equals_single": all((b.executed == res.executed).all() for b in batch),
        }
    return out


def dataset_bench_scene(dataset_root: str, split: str | None):
    """(name, RolloutTask) of a real insertion step: among the split's insertion steps that
    collide with earlier parts, the one whose scene has the median number of triangles."""
    from ..io.dataset import Dataset
    from ..sim.tasks import assembly_tasks, gt_predictions

    dataset = Dataset(dataset_root)
    preds = gt_predictions(dataset, split)
    steps = dataset.steps.set_index(["assembly_id", "step"]).category
    candidates = []
    for aid, rows in preds.groupby("assembly_id", sort=True):
        for step, _, _, task, _ in assembly_tasks(rows, dataset):
            if task is not None and task.fixed_meshes and steps.get((aid, step)) in ("insertion", "insert+rotate"):
                n = len(task.moving_mesh.faces) + sum(len(m.faces) for m in task.fixed_meshes)
                candidates.append((n, f"{aid}_step{step}", task))
    if not candidates:
        raise ValueError(f"{dataset_root}: no insertion step with earlier parts in split {split!r} to time")
    candidates.sort(key=lambda c: (c[0], c[1]))
    _, name, task = candidates[len(candidates) // 2]
    return name, task


def rollouts_table(sim: SimConfig, bench: BenchConfig, dataset_root: str | None = None):
    """The bench-rollouts table: the reference scenes (and a real insertion step of `dataset_root`)."""
    import pandas as pd

    from ..sim.config import resolve_device

    scenes = reference_scenes()
    if dataset_root:
        name, task = dataset_bench_scene(dataset_root, sim.split)
        scenes[f"dataset {name}"] = task
    result = bench_rollouts(sim, scenes, n_single=int(bench.rollouts_single),
                            n_batch=int(bench.rollouts_batch))
    table = pd.DataFrame([{"scene": scene, **values} for scene, values in result.items()])
    for col in ("single_rollouts_per_s", "batched_rollouts_per_s", "batch_speedup", "final_error_mm"):
        table[col] = table[col].map(lambda v: f"{v:.3g}")
    table.insert(1, "device", resolve_device(sim.device))
    return table
