"""Rollouts per second on a GPU, alone and with many worlds in one Newton model,
checked against CPU results of the same tasks.

Two halves, so that the GPU host needs only numpy, scipy, trimesh, warp and newton:

1. Where the whole project is installed, ``export_tasks`` writes the scenes
   (the peg-in-hole reference scene and real steps with their true
   trajectories) as plain arrays into one ``.npz``, together with each
   scene's CPU rollout. Meshes are stored as their collision meshes (already
   decimated where ``collision_mesh`` would decimate), so the GPU host
   collides with exactly the triangles the CPU did and never decimates::

       python -m assemblybench.bench.gpu export --dataset DATASET_DIR --config config/config.yaml --out tasks.npz

2. On the GPU host::

       python -m assemblybench.bench.gpu bench --tasks tasks.npz --out OUT_DIR \
           --worlds 1 64 512 2048 --budget-s 300 [--cuda-graph --eager-worlds 1 512] \
           [--settings exported collide1:collide_every=1 sdf:sdf_max_resolution=64]

   times, for each scene, ``n_single`` rollouts one after another and one
   ``rollout_batch`` of N copies of the scene in one model (``batch_size = N``),
   and writes ``gpu_bench.json`` and ``gpu_bench.md`` (the table). Kernel
   compilation happens in a warm-up rollout outside the clock. A batch size
   whose predicted time would overrun ``--budget-s`` is skipped and recorded.

A GPU result "agrees" with the CPU when both reach (final error below
``reach_tolerance`` of the assembly's size) or both are blocked; the final
errors themselves are reported side by side (they are not bit-identical:
floating-point order differs between devices).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import hashlib
import io
import json
import pstats
import time
from pathlib import Path

import numpy as np
import trimesh

from ..geometry.transforms import pose_to_matrix
from ..sim.collision_mesh import collision_mesh
from ..sim.config import SimConfig, resolve_device
from ..sim.rollout import RolloutResult, RolloutTask, rollout, rollout_batch

REACH_TOLERANCE = 0.01  # final error / assembly size below which a rollout reached its goal


# ---------------------------------------------------------------- tasks as arrays


def final_error(task: RolloutTask, executed_final: np.ndarray) -> float:
    """Largest vertex distance (metres) between the executed and the commanded final pose."""
    v = np.asarray(task.moving_mesh.vertices)
    a = v @ pose_to_matrix(executed_final)[:3, :3].T + executed_final[4:]
    b = v @ pose_to_matrix(task.trajectory[-1])[:3, :3].T + task.trajectory[-1][4:]
    return float(np.linalg.norm(a - b, axis=1).max())


def reached(task: RolloutTask, executed_final: np.ndarray) -> bool:
    return final_error(task, executed_final) * task.scale < REACH_TOLERANCE


def _as_collision_mesh(mesh: trimesh.Trimesh, config: SimConfig) -> trimesh.Trimesh:
    cm = collision_mesh(mesh, config.max_triangles, config.max_decimation_error)
    return trimesh.Trimesh(cm.vertices.astype(np.float32), cm.faces.astype(np.int32), process=False)


def collision_task(task: RolloutTask, config: SimConfig) -> RolloutTask:
    """The same task with every mesh replaced by its collision mesh in float32 / int32
    (what the arrays of the .npz hold, so CPU and GPU run on identical input)."""
    return RolloutTask(
        fixed_meshes=[_as_collision_mesh(m, config) for m in task.fixed_meshes],
        fixed_poses=np.asarray(task.fixed_poses, float).reshape(-1, 7),
        moving_mesh=_as_collision_mesh(task.moving_mesh, config),
        trajectory=np.asarray(task.trajectory, float),
        scale=float(task.scale),
        key=task.key,
    )


def _mesh_key(m: trimesh.Trimesh) -> str:
    v = np.ascontiguousarray(m.vertices, np.float32)
    f = np.ascontiguousarray(m.faces, np.int32)
    return hashlib.sha1(v.tobytes() + b"|" + f.tobytes()).hexdigest()


def tasks_to_arrays(tasks: dict[str, RolloutTask], references: dict[str, RolloutResult] | None = None) -> dict:
    """Flat {name/field: array} of the tasks (and their reference results) for ``np.savez``; each
    distinct mesh is stored once (``mesh<i>_v`` / ``mesh<i>_f``) and tasks name theirs by index."""
    out: dict[str, np.ndarray] = {"names": np.array(list(tasks))}
    index: dict[str, int] = {}

    def mesh_id(m) -> int:
        key = _mesh_key(m)
        if key not in index:
            index[key] = len(index)
            out[f"mesh{index[key]}_v"] = np.asarray(m.vertices, np.float32)
            out[f"mesh{index[key]}_f"] = np.asarray(m.faces, np.int32)
        return index[key]

    for name, t in tasks.items():
        out[f"{name}/fixed_meshes"] = np.array([mesh_id(m) for m in t.fixed_meshes], np.int64)
        out[f"{name}/fixed_poses"] = np.asarray(t.fixed_poses, float).reshape(-1, 7)
        out[f"{name}/moving_mesh"] = np.array(mesh_id(t.moving_mesh))
        out[f"{name}/trajectory"] = np.asarray(t.trajectory, float)
        out[f"{name}/scale"] = np.array(float(t.scale))
        if references and name in references:
            r = references[name]
            out[f"{name}/ref_executed"] = r.executed
            out[f"{name}/ref_blown_up"] = np.array(r.blown_up)
            out[f"{name}/ref_substeps"] = np.array(r.substeps)
    return out


def tasks_from_arrays(arrays) -> tuple[dict[str, RolloutTask], dict[str, dict]]:
    """Inverse of `tasks_to_arrays`: ({name: task}, {name: reference fields, possibly empty}).
    Reads the older layout (meshes stored per task, ``<name>/fixed<j>_v``) too. Tasks that share a
    stored mesh share one trimesh object (so the simulator builds its collision mesh once)."""
    tasks, refs = {}, {}
    meshes: dict[int, trimesh.Trimesh] = {}

    def stored(i: int) -> trimesh.Trimesh:
        if i not in meshes:
            meshes[i] = trimesh.Trimesh(arrays[f"mesh{i}_v"], arrays[f"mesh{i}_f"], process=False)
        return meshes[i]

    for name in [str(n) for n in arrays["names"]]:
        if f"{name}/moving_mesh" in arrays:
            fixed = [stored(int(i)) for i in np.asarray(arrays[f"{name}/fixed_meshes"]).reshape(-1)]
            moving = stored(int(arrays[f"{name}/moving_mesh"]))
        else:
            mesh = lambda p: trimesh.Trimesh(arrays[f"{name}/{p}_v"], arrays[f"{name}/{p}_f"], process=False)  # noqa: E731
            fixed = [mesh(f"fixed{j}") for j in range(int(arrays[f"{name}/n_fixed"]))]
            moving = mesh("moving")
        tasks[name] = RolloutTask(
            fixed_meshes=fixed,
            fixed_poses=np.asarray(arrays[f"{name}/fixed_poses"], float).reshape(-1, 7),
            moving_mesh=moving,
            trajectory=np.asarray(arrays[f"{name}/trajectory"], float),
            scale=float(arrays[f"{name}/scale"]),
            key=(name,),
        )
        refs[name] = {
            k: arrays[f"{name}/ref_{k}"] for k in ("executed", "blown_up", "substeps") if f"{name}/ref_{k}" in arrays
        }
    return tasks, refs


# ---------------------------------------------------------------- export (full project installed)


def reference_tasks(dataset_root: str | Path | None, n_real: int = 3) -> dict[str, RolloutTask]:
    """Peg in hole (straight: inserts; 5 mm off axis: blocked on the block's top face) and up to
    `n_real` real steps with fixed parts from the dataset's true trajectories (the last step of
    the first assembly of each family, test split first)."""
    from ..sim.scenes import peg_in_hole_task

    tasks = {
        "peg_in_hole_2k": peg_in_hole_task(segments=256),
        "peg_in_hole_2k_offset5mm": peg_in_hole_task(offset=(0.005, 0.0, 0.0), segments=256),
    }
    if dataset_root is None:
        return tasks
    from ..io.dataset import Dataset
    from ..sim.tasks import assembly_tasks

    dataset = Dataset(dataset_root)
    traj = dataset.trajectories
    # test-split assemblies (the ones the evaluation replays), one per family
    assemblies = dataset.assemblies.sort_values(["split", "assembly_id"], key=lambda c: c.ne("test") if c.name == "split" else c)
    first_of_family = assemblies.drop_duplicates("family").assembly_id
    for aid in [a for a in first_of_family if a in set(traj.assembly_id)]:
        if sum(1 for n in tasks if not n.startswith("peg")) >= n_real:
            break
        # the last step of each assembly: the most fixed parts to collide with
        steps = [t for _, _, _, t, _ in assembly_tasks(traj[traj.assembly_id == aid], dataset) if t is not None]
        steps = [t for t in steps if t.fixed_meshes]
        if steps:
            t = steps[-1]
            tasks[f"{aid}_step{t.key[1]}"] = t
    return tasks


def export_tasks(dataset_root, out: str | Path, config: SimConfig, n_real: int = 3) -> dict[str, RolloutResult]:
    """Write the reference tasks (as collision meshes), their CPU rollouts and `config` (the
    settings both devices use) to `out` (.npz)."""
    cpu = config.with_(device="cpu")
    tasks = {n: collision_task(t, cpu) for n, t in reference_tasks(dataset_root, n_real).items()}
    # a mesh still above max_triangles would be decimated again where it is loaded: leave such scenes out
    small = lambda t: all(len(m.faces) <= cpu.max_triangles for m in [t.moving_mesh, *t.fixed_meshes])  # noqa: E731
    for name in [n for n, t in tasks.items() if not small(t)]:
        print(f"{name}: left out, a collision mesh has more than {cpu.max_triangles} triangles", flush=True)
        del tasks[name]
    refs = {}
    for name, task in tasks.items():
        start = time.perf_counter()
        refs[name] = rollout(task, cpu)
        print(
            f"{name}: cpu {time.perf_counter() - start:.1f} s, final error {1000 * final_error(task, refs[name].executed[-1]):.2f} mm,"
            f" substeps {refs[name].substeps}, blown_up {refs[name].blown_up}",
            flush=True,
        )
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    arrays = tasks_to_arrays(tasks, refs)
    arrays["sim_config"] = np.array(json.dumps(dataclasses.asdict(config)))
    np.savez_compressed(out, **arrays)
    return refs


def ground_truth_tasks(dataset_root, split: str = "test") -> dict[str, RolloutTask]:
    """Every step of `split` that has a fixed part to collide with, its true trajectory commanded
    (what ``simulate-gt`` replays), named ``<assembly>_step<step>``."""
    from ..io.dataset import Dataset
    from ..sim.tasks import assembly_tasks

    dataset = Dataset(dataset_root)
    traj = dataset.trajectories
    tasks = {}
    for aid in sorted(dataset.ids(split)):
        for step, _, _, task, _ in assembly_tasks(traj[traj.assembly_id == aid], dataset):
            if task is not None and task.fixed_meshes:
                tasks[f"{aid}_step{step}"] = task
    return tasks


def references_from_rollouts(path, tasks: dict[str, RolloutTask]) -> dict[str, RolloutResult]:
    """CPU results of the tasks from a ROLLOUTS table (``simulation/ground_truth*.parquet`` of a run),
    for the steps it holds."""
    import pandas as pd

    table = pd.read_parquet(path)
    out = {}
    for (aid, step), rows in table.groupby(["assembly_id", "step"]):
        name = f"{aid}_step{int(step)}"
        if name in tasks:
            rows = rows.sort_values("k")
            ex = rows[["qw", "qx", "qy", "qz", "tx", "ty", "tz"]].to_numpy(float)
            out[name] = RolloutResult(ex, rows.contact.to_numpy(bool), bool(rows.blown_up.any()), None, 0, 0.0)
    return out


def export_ground_truth(dataset_root, out: str | Path, config: SimConfig, references: dict[str, str],
                        split: str = "test") -> dict:
    """Write the true steps of `split` as collision-mesh tasks (each distinct mesh once) with, per
    named reference setting, the CPU results of a run's ROLLOUTS table (``references``: name -> path)."""
    cpu = config.with_(device="cpu")
    tasks = {n: collision_task(t, cpu) for n, t in ground_truth_tasks(dataset_root, split).items()}
    small = lambda t: all(len(m.faces) <= cpu.max_triangles for m in [t.moving_mesh, *t.fixed_meshes])  # noqa: E731
    left_out = [n for n, t in tasks.items() if not small(t)]
    for name in left_out:
        del tasks[name]
    arrays = tasks_to_arrays(tasks)
    for ref_name, path in references.items():
        for name, r in references_from_rollouts(path, tasks).items():
            arrays[f"{name}/cpu_{ref_name}"] = r.executed
            arrays[f"{name}/cpu_{ref_name}_blown_up"] = np.array(r.blown_up)
    arrays["sim_config"] = np.array(json.dumps(dataclasses.asdict(config)))
    arrays["left_out"] = np.array(left_out, dtype=str)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **arrays)
    summary = {"tasks": len(tasks), "left_out": left_out, "references": {
        k: sum(f"{n}/cpu_{k}" in arrays for n in tasks) for k in references}}
    print(json.dumps(summary), flush=True)
    return summary


def config_of(arrays) -> SimConfig:
    """The exported sim settings (SimConfig's defaults for an export that has none), device auto."""
    if "sim_config" not in arrays:
        return SimConfig()
    return SimConfig.from_dict(json.loads(str(arrays["sim_config"]))).with_(device="auto")


def parse_setting(text: str) -> tuple[str, dict]:
    """``name`` or ``name:key=value,key=value`` -> (name, SimConfig overrides); values are JSON
    where they parse (numbers, true/false), else strings."""
    name, _, rest = text.partition(":")
    overrides = {}
    for item in filter(None, rest.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"setting {text!r}: {item!r} is not key=value")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    return name, overrides


# ---------------------------------------------------------------- bench (GPU host)


def _agreement(task: RolloutTask, ref: dict, res: RolloutResult) -> dict:
    out = {
        "gpu_final_error_mm": 1000 * final_error(task, res.executed[-1]),
        "gpu_reached": reached(task, res.executed[-1]),
        "gpu_blown_up": bool(res.blown_up),
        "substeps": int(res.substeps),
    }
    if "executed" in ref:
        ex = np.asarray(ref["executed"])
        out["cpu_final_error_mm"] = 1000 * final_error(task, ex[-1])
        out["cpu_reached"] = reached(task, ex[-1])
        out["cpu_blown_up"] = bool(ref["blown_up"])
        out["agrees"] = out["cpu_reached"] == out["gpu_reached"] and out["cpu_blown_up"] == out["gpu_blown_up"]
        out["max_pose_diff_mm"] = 1000 * float(np.abs(res.executed[:, 4:] - ex[:, 4:]).max())
    return out


def bench_scene(
    task: RolloutTask, ref: dict, config: SimConfig, worlds, n_single: int, deadline: float,
    cuda_graph: bool = False, eager_worlds=(),
) -> dict:
    """Timings of one scene; stops growing the batch when the next size would pass `deadline`
    (predicted linearly from the last batch of at least 64 worlds; smaller ones always run).
    `eager_worlds`: batch sizes also timed without CUDA graphs, for comparison."""
    res = rollout_batch([task], config, cuda_graph=cuda_graph)[0]  # compile / load kernels outside the clock
    row = {"n_triangles": int(len(task.moving_mesh.faces) + sum(len(m.faces) for m in task.fixed_meshes))}
    row.update(_agreement(task, ref, res))
    row["cuda_graph"] = res.info
    start = time.perf_counter()
    for _ in range(n_single):
        single = rollout_batch([task], config, cuda_graph=cuda_graph)[0]
    row["single_rollouts_per_s"] = n_single / (time.perf_counter() - start)
    row["single_repeatable"] = bool(np.array_equal(single.executed, res.executed))
    row["batched"] = {}
    last = None  # (n, seconds)
    for n in worlds:
        # predict from a batch of at least 64 worlds only: below that the time hardly grows with n
        if n > 64 and last is not None and last[0] >= 64 and time.perf_counter() + last[1] * n / last[0] > deadline:
            row["batched"][str(n)] = {"skipped": "predicted past the time budget"}
            continue
        try:
            start = time.perf_counter()
            batch = rollout_batch([task] * n, config.with_(batch_size=n), cuda_graph=cuda_graph)
            seconds = time.perf_counter() - start
        except Exception as exc:  # noqa: BLE001 -- record (e.g. out of memory) and go on
            row["batched"][str(n)] = {"error": f"{type(exc).__name__}: {exc}"[:300]}
            continue
        last = (n, seconds)
        row["batched"][str(n)] = {
            "seconds": seconds,
            "rollouts_per_s": n / seconds,
            **model_stats(batch),
            "equal_to_single": bool(all(np.array_equal(b.executed, res.executed) for b in batch)),
            "max_diff_to_single_mm": 1000 * float(max(np.abs(b.executed[:, 4:] - res.executed[:, 4:]).max() for b in batch)),
        }
        print(f"  {n} worlds: {seconds:.2f} s, {n / seconds:.1f} rollouts/s", flush=True)
    row["eager"] = {}
    for n in eager_worlds:
        start = time.perf_counter()
        batch = rollout_batch([task] * n, config.with_(batch_size=n), cuda_graph=False)
        seconds = time.perf_counter() - start
        row["eager"][str(n)] = {
            "seconds": seconds,
            "rollouts_per_s": n / seconds,
            "max_diff_to_graph_mm": 1000 * float(max(np.abs(b.executed[:, 4:] - res.executed[:, 4:]).max() for b in batch)),
            "reached_all": bool(all(reached(task, b.executed[-1]) for b in batch)),
        }
        print(f"  eager {n} worlds: {seconds:.2f} s, {n / seconds:.1f} rollouts/s", flush=True)
    return row


def model_stats(results: list[RolloutResult]) -> dict:
    """How a batch was split into Newton models and how full their contact-reduction buffers got."""
    info = [r.info for r in results if r.info]
    if not info:
        return {}
    models = sum(1.0 / i.get("worlds_in_model", 1) for i in info)
    return {
        "models": int(round(models)),
        "largest_model_worlds": max(i.get("worlds_in_model", 0) for i in info),
        "reducer_peak": max(i.get("reducer_peak", 0) for i in info),
        "reducer_capacity": max(i.get("reducer_capacity", 0) for i in info),
        "reducer_peak_per_world": max(i.get("reducer_peak", 0) / max(i.get("worlds_in_model", 1), 1) for i in info),
        "contacts_dropped": sum(bool(i.get("contacts_dropped")) for i in info),
        "peak_contacts": max(i.get("peak_contacts", 0) for i in info),
    }


def profile_kernels(task: RolloutTask, config: SimConfig, n: int, intervals: int = 2, top: int = 30) -> list[dict]:
    """GPU time per kernel of one eager batch of `n` copies of `task`, cut to `intervals` intervals
    (warp's CUDA activity timing; graphs hide their kernels from it)."""
    import warp as wp

    short = dataclasses.replace(task, trajectory=np.asarray(task.trajectory)[: intervals + 1])
    rollout_batch([short], config)  # load kernels outside the timing
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN | wp.TIMING_MEMCPY | wp.TIMING_MEMSET)
    start = time.perf_counter()
    rollout_batch([short] * n, config.with_(batch_size=n), cuda_graph=False)
    wall = time.perf_counter() - start
    results = wp.timing_end()
    totals: dict[str, list] = {}
    for r in results:
        t = totals.setdefault(r.name, [0, 0.0])
        t[0] += 1
        t[1] += r.elapsed
    gpu_ms = sum(t[1] for t in totals.values())
    rows = [{"kernel": k, "launches": c, "ms": ms, "share": ms / gpu_ms if gpu_ms else 0.0}
            for k, (c, ms) in sorted(totals.items(), key=lambda kv: -kv[1][1])[:top]]
    rows.insert(0, {"kernel": "(all, wall s)", "launches": sum(t[0] for t in totals.values()), "ms": gpu_ms, "share": wall})
    return rows


def run_replay(tasks_path, out_dir, settings, worlds: int = 2048, cuda_graph: bool = True) -> dict:
    """Replay every exported true step under each setting (``name:key=value,...``; ``ref=<name>``
    names the CPU reference it is compared with): once as one batch of all steps, and once tiled
    to `worlds` worlds for the rate (each copy must equal the untiled result). Per setting: the
    share of steps that reach their goal, blow-ups, agreement with the CPU, rollouts/s, buffers."""
    import warp as wp

    arrays = np.load(tasks_path)
    base = config_of(arrays)
    tasks, _ = tasks_from_arrays(arrays)
    names = list(tasks)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report: dict = {"device_name": wp.get_device(resolve_device(base.device)).name, "steps": len(names),
                    "left_out": [str(x) for x in arrays["left_out"]] if "left_out" in arrays else [], "settings": {}}
    for text in settings:
        name, overrides = parse_setting(text)
        ref = overrides.pop("ref", None)
        config = base.with_(**overrides)
        entry: dict = {"overrides": overrides, "reference": ref}
        report["settings"][name] = entry
        try:
            start = time.perf_counter()
            rollout_batch([tasks[names[0]]], config, cuda_graph=cuda_graph)
            entry["warmup_s"] = time.perf_counter() - start
            start = time.perf_counter()
            once = rollout_batch([tasks[n] for n in names], config.with_(batch_size=max(len(names), 1)), cuda_graph=cuda_graph)
            entry["all_steps_s"] = time.perf_counter() - start
        except Exception as exc:  # noqa: BLE001 -- recorded; the other settings go on
            entry["error"] = f"{type(exc).__name__}: {exc}"[:500]
            print(f"[{name}] failed: {entry['error']}", flush=True)
            continue
        rows = {}
        for n, res in zip(names, once):
            task = tasks[n]
            row = {"reached": reached(task, res.executed[-1]), "blown_up": bool(res.blown_up),
                   "final_error_mm": 1000 * final_error(task, res.executed[-1])}
            key = f"{n}/cpu_{ref}"
            if ref and key in arrays:
                cpu = np.asarray(arrays[key])
                row["cpu_reached"] = reached(task, cpu[-1])
                row["cpu_blown_up"] = bool(arrays[f"{key}_blown_up"])
                row["agrees"] = row["cpu_reached"] == row["reached"] and row["cpu_blown_up"] == row["blown_up"]
            rows[n] = row
        entry["reached_share"] = float(np.mean([r["reached"] for r in rows.values()]))
        entry["blown_up"] = int(sum(r["blown_up"] for r in rows.values()))
        compared = [r for r in rows.values() if "agrees" in r]
        entry["cpu_compared"] = len(compared)
        entry["cpu_agrees"] = int(sum(r["agrees"] for r in compared))
        entry["cpu_reached_share"] = float(np.mean([r["cpu_reached"] for r in compared])) if compared else None
        entry["gpu_reached_share_on_compared"] = float(np.mean([r["reached"] for r in compared])) if compared else None
        entry["all_steps_stats"] = model_stats(once)
        entry["rows"] = rows
        print(f"[{name}] {len(names)} steps in {entry['all_steps_s']:.1f} s: reached {entry['reached_share']:.3f}, "
              f"blown up {entry['blown_up']}, CPU agrees {entry['cpu_agrees']}/{entry['cpu_compared']}", flush=True)
        if worlds > 0:
            reps = int(np.ceil(worlds / len(names)))
            tiled = [tasks[n] for n in names] * reps
            tiled = tiled[:worlds]
            start = time.perf_counter()
            res = rollout_batch(tiled, config.with_(batch_size=worlds), cuda_graph=cuda_graph)
            seconds = time.perf_counter() - start
            equal = all(np.array_equal(r.executed, once[i % len(names)].executed) for i, r in enumerate(res))
            diffs = [1000 * float(np.abs(r.executed[:, 4:] - once[i % len(names)].executed[:, 4:]).max()) for i, r in enumerate(res)]
            same_outcome = [reached(tiled[i], r.executed[-1]) == rows[names[i % len(names)]]["reached"] for i, r in enumerate(res)]
            entry["tiled"] = {"worlds": len(tiled), "seconds": seconds, "rollouts_per_s": len(tiled) / seconds,
                              "equal_to_untiled": bool(equal), "max_diff_to_untiled_mm": max(diffs),
                              "median_diff_to_untiled_mm": float(np.median(diffs)),
                              "worlds_over_0.1mm": int(sum(d > 0.1 for d in diffs)),
                              "reached_same_as_untiled": int(sum(same_outcome)), **model_stats(res)}
            print(f"[{name}] {len(tiled)} worlds: {seconds:.1f} s, {len(tiled) / seconds:.1f} rollouts/s, "
                  f"equal {equal}, {entry['tiled']}", flush=True)
        (out_dir / "gpu_replay.json").write_text(json.dumps(report, indent=1, default=str))
    return report


def profile_batch(task: RolloutTask, config: SimConfig, n: int, top: int = 25, cuda_graph: bool = False) -> str:
    """cProfile of one batch of `n` worlds: where the host time goes (sorted by own time)."""
    prof = cProfile.Profile()
    prof.enable()
    rollout_batch([task] * n, config.with_(batch_size=n), cuda_graph=cuda_graph)
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


def table(results: dict, worlds) -> str:
    head = ["scene", "tris", "substeps", "cpu err mm", "gpu err mm", "agrees", "single/s"] + [f"{n} worlds/s" for n in worlds]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, r in results.items():
        cells = [name, str(r["n_triangles"]), str(r["substeps"]), f"{r.get('cpu_final_error_mm', float('nan')):.2f}",
                 f"{r['gpu_final_error_mm']:.2f}", str(r.get("agrees", "")), f"{r['single_rollouts_per_s']:.2f}"]
        for n in worlds:
            b = r["batched"].get(str(n), {})
            cells.append(f"{b['rollouts_per_s']:.1f}" if "rollouts_per_s" in b else ("skip" if "skipped" in b else "err"))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run_bench(
    tasks_path, out_dir, worlds, n_single: int = 3, budget_s: float = 300.0, profile_worlds: int = 0, scenes=None,
    cuda_graph: bool = False, eager_worlds=(), settings=("exported",),
) -> dict:
    """Time every scene under every setting (the exported config with a setting's overrides);
    the budget is shared equally between settings, and within one as `bench_scene` says."""
    import warp as wp

    arrays = np.load(tasks_path)
    base = config_of(arrays)
    device = resolve_device(base.device)
    tasks, refs = tasks_from_arrays(arrays)
    if scenes:
        tasks = {n: tasks[n] for n in scenes}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    info = {"device": device, "device_name": wp.get_device(device).name, "warp": wp.__version__,
            "exported_config": dataclasses.asdict(base), "settings": {}}
    print(info["device_name"], flush=True)
    results: dict = {}
    start_all, compiling = time.perf_counter(), 0.0  # the budget is for timing; compiling is outside it

    def save():
        (out_dir / "gpu_bench.json").write_text(json.dumps({"info": info, "results": results}, indent=1, default=str))

    for j, text in enumerate(settings):
        name, overrides = parse_setting(text)
        config = base.with_(**overrides)
        info["settings"][name] = overrides
        start = time.perf_counter()
        try:
            rollout_batch([next(iter(tasks.values()))], config, cuda_graph=cuda_graph)  # compile before the clock starts
        except Exception as exc:  # noqa: BLE001 -- a setting this device cannot run is recorded, the rest go on
            info.setdefault("errors", {})[name] = f"{type(exc).__name__}: {exc}"[:500]
            print(f"[{name}] failed: {info['errors'][name]}", flush=True)
            compiling += time.perf_counter() - start
            continue
        info.setdefault("compile_s", {})[name] = time.perf_counter() - start
        compiling += info["compile_s"][name]
        print(f"[{name}] {overrides}: kernels compiled/loaded in {info['compile_s'][name]:.0f} s", flush=True)
        remaining_s = budget_s - (time.perf_counter() - start_all - compiling)
        deadline = time.perf_counter() + remaining_s / (len(settings) - j)
        results[name] = {}
        for i, (scene, task) in enumerate(tasks.items()):
            print(f"[{name}] {scene}", flush=True)
            # the first scene gets 40% of the setting's time, the others share what is left equally
            remaining = deadline - time.perf_counter()
            scene_deadline = time.perf_counter() + remaining * (0.4 if i == 0 else 1.0 / (len(tasks) - i))
            results[name][scene] = bench_scene(
                task, refs[scene], config, worlds, n_single, scene_deadline, cuda_graph,
                eager_worlds if i == 0 else (),
            )
            save()
    info["seconds"] = time.perf_counter() - start_all
    text = "\n\n".join(f"### {name} {info['settings'][name]}\n\n{table(rows, worlds)}" for name, rows in results.items())
    print(text, flush=True)
    (out_dir / "gpu_bench.md").write_text(f"{info['device_name']}, warp {info['warp']}\n\n{text}\n")
    save()
    if profile_worlds:
        first = next(iter(tasks.values()))
        name, overrides = parse_setting(settings[0])
        (out_dir / "gpu_profile.txt").write_text(
            profile_batch(first, base.with_(**overrides), profile_worlds, cuda_graph=cuda_graph)
        )
    return results


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="write tasks + CPU references to an .npz")
    ex.add_argument("--dataset", default=None, help="dataset folder (assemblies.parquet, trajectories.parquet, meshes/)")
    ex.add_argument("--out", required=True)
    ex.add_argument("--n-real", type=int, default=3)
    ex.add_argument("--config", default=None, help="project config whose sim section both devices use (default: SimConfig's)")
    be = sub.add_parser("bench", help="time rollouts of the exported tasks")
    be.add_argument("--tasks", required=True)
    be.add_argument("--out", required=True)
    be.add_argument("--worlds", type=int, nargs="+", default=[1, 64, 512, 2048])
    be.add_argument("--n-single", type=int, default=3)
    be.add_argument("--budget-s", type=float, default=300.0)
    be.add_argument("--scenes", nargs="*", default=None, help="names of the exported scenes to time (default: all)")
    be.add_argument("--cuda-graph", action="store_true", help="replay each interval as a CUDA graph")
    be.add_argument("--eager-worlds", type=int, nargs="*", default=[], help="first scene: also time these sizes without graphs")
    be.add_argument("--profile-worlds", type=int, default=0, help="also profile one batch of this many worlds")
    be.add_argument("--settings", nargs="+", default=["exported"],
                    help="name or name:key=value,... (SimConfig overrides of the exported config), each timed in turn")
    be.add_argument("--kernel-profile-worlds", type=int, default=0,
                    help="also time every kernel of one eager 2-interval batch of this many worlds (first scene)")
    eg = sub.add_parser("export-gt", help="write every true step of a split (+ CPU results of a run) to an .npz")
    eg.add_argument("--dataset", required=True)
    eg.add_argument("--out", required=True)
    eg.add_argument("--split", default="test")
    eg.add_argument("--config", default=None)
    eg.add_argument("--reference", nargs="*", default=[], help="name=ROLLOUTS.parquet of the same dataset (CPU results)")
    re_ = sub.add_parser("replay", help="replay the exported true steps under each setting")
    re_.add_argument("--tasks", required=True)
    re_.add_argument("--out", required=True)
    re_.add_argument("--worlds", type=int, default=2048, help="also time the steps tiled to this many worlds (0: no)")
    re_.add_argument("--no-cuda-graph", action="store_true")
    re_.add_argument("--settings", nargs="+", default=["exported"], help="name:key=value,...,ref=<reference name>")
    args = parser.parse_args(argv)

    def project_config(path):
        if not path:
            return SimConfig()
        from ..config import load_config

        return SimConfig.from_dict(load_config(path).get("sim"))

    if args.cmd == "export":
        export_tasks(args.dataset, args.out, project_config(args.config), args.n_real)
    elif args.cmd == "export-gt":
        refs = dict(item.split("=", 1) for item in args.reference)
        export_ground_truth(args.dataset, args.out, project_config(args.config), refs, args.split)
    elif args.cmd == "replay":
        run_replay(args.tasks, args.out, args.settings, args.worlds, not args.no_cuda_graph)
    else:
        run_bench(
            args.tasks, args.out, args.worlds, args.n_single, args.budget_s, args.profile_worlds, args.scenes,
            args.cuda_graph, args.eager_worlds, args.settings,
        )
        if args.kernel_profile_worlds:
            arrays = np.load(args.tasks)
            tasks, _ = tasks_from_arrays(arrays)
            first = tasks[args.scenes[0]] if args.scenes else next(iter(tasks.values()))
            name, overrides = parse_setting(args.settings[0])
            rows = profile_kernels(first, config_of(arrays).with_(**overrides), args.kernel_profile_worlds)
            Path(args.out, "gpu_kernels.json").write_text(json.dumps(rows, indent=1))
            for r in rows[:20]:
                print(f"{r['ms']:10.1f} ms {r['share']:6.3f} {r['launches']:7d}  {r['kernel']}", flush=True)


if __name__ == "__main__":
    main()
