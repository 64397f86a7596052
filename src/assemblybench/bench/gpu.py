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


def tasks_to_arrays(tasks: dict[str, RolloutTask], references: dict[str, RolloutResult] | None = None) -> dict:
    """Flat {name/field: array} of the tasks (and their reference results) for ``np.savez``."""
    out: dict[str, np.ndarray] = {"names": np.array(list(tasks))}
    for name, t in tasks.items():
        out[f"{name}/n_fixed"] = np.array(len(t.fixed_meshes))
        for j, m in enumerate(t.fixed_meshes):
            out[f"{name}/fixed{j}_v"] = np.asarray(m.vertices, np.float32)
            out[f"{name}/fixed{j}_f"] = np.asarray(m.faces, np.int32)
        out[f"{name}/fixed_poses"] = np.asarray(t.fixed_poses, float).reshape(-1, 7)
        out[f"{name}/moving_v"] = np.asarray(t.moving_mesh.vertices, np.float32)
        out[f"{name}/moving_f"] = np.asarray(t.moving_mesh.faces, np.int32)
        out[f"{name}/trajectory"] = np.asarray(t.trajectory, float)
        out[f"{name}/scale"] = np.array(float(t.scale))
        if references and name in references:
            r = references[name]
            out[f"{name}/ref_executed"] = r.executed
            out[f"{name}/ref_blown_up"] = np.array(r.blown_up)
            out[f"{name}/ref_substeps"] = np.array(r.substeps)
    return out


def tasks_from_arrays(arrays) -> tuple[dict[str, RolloutTask], dict[str, dict]]:
    """Inverse of `tasks_to_arrays`: ({name: task}, {name: reference fields, possibly empty})."""
    tasks, refs = {}, {}
    for name in [str(n) for n in arrays["names"]]:
        mesh = lambda p: trimesh.Trimesh(arrays[f"{name}/{p}_v"], arrays[f"{name}/{p}_f"], process=False)  # noqa: E731
        n_fixed = int(arrays[f"{name}/n_fixed"])
        tasks[name] = RolloutTask(
            fixed_meshes=[mesh(f"fixed{j}") for j in range(n_fixed)],
            fixed_poses=np.asarray(arrays[f"{name}/fixed_poses"], float),
            moving_mesh=mesh("moving"),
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
    args = parser.parse_args(argv)
    if args.cmd == "export":
        config = SimConfig()
        if args.config:
            from ..config import load_config

            config = SimConfig.from_dict(load_config(args.config).get("sim"))
        export_tasks(args.dataset, args.out, config, args.n_real)
    else:
        run_bench(
            args.tasks, args.out, args.worlds, args.n_single, args.budget_s, args.profile_worlds, args.scenes,
            args.cuda_graph, args.eager_worlds, args.settings,
        )


if __name__ == "__main__":
    main()
