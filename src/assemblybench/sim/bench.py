"""Rollout throughput: one rollout at a time versus many worlds in one Newton model.

Warp's kernels are compiled (or loaded from its cache) before the clock starts;
each scene is timed once alone (``n_single`` rollouts one after another) and
once as a batch of ``n_batch`` worlds in one model. Timings on a shared
machine are noisy: compare the ratios of one run.
"""

from __future__ import annotations

import time
from pathlib import Path

from .config import SimConfig
from .rollout import RolloutTask, rollout, rollout_batch
from .scenes import automate_task, final_error, peg_in_hole_task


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
