"""`assemblybench bench-*`: speed measurements, one table per stage."""

from __future__ import annotations

import logging

from ..config import dataclass_from, load_config
from ..logs import log_to

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("bench-dataset", help="generation + planning throughput")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--n", type=int, default=10, help="fresh assemblies to build")
    p.add_argument("--workers", type=int, default=2, help="processes for the parallel measurement")
    p.add_argument("--out", required=True, help="Markdown table to write (a CSV goes beside it)")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run_dataset)
    register_sim_and_render(subparsers)
    register_training(subparsers)


def run_dataset(args) -> int:
    from ..benchmarks import bench_dataset
    from ..dataset import DatasetConfig
    from ..planning import PlannerConfig, TrajectoryConfig
    from ..report.tables import write_tables

    log_to(args.log)
    config = load_config(args.config)
    cfg = dataclass_from(DatasetConfig, config.get("dataset"))
    planner = PlannerConfig.from_dict(config.get("planner"))
    trajectory = TrajectoryConfig.from_dict(config.get("trajectory"))
    table = bench_dataset(cfg, planner, trajectory, int(config.get("seed", 0)), args.n, args.workers)
    log.info("\n%s", table.to_string(index=False))
    write_tables(table, args.out, csv=str(args.out).rsplit(".", 1)[0] + ".csv", title="Dataset build speed")
    return 0


def register_sim_and_render(subparsers) -> None:
    r = subparsers.add_parser("bench-render", help="line-art diagrams per second at each output size")
    r.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    r.add_argument("--out", required=True, help="Markdown table to write (a CSV goes beside it)")
    r.add_argument("--log", help="log file (progress also goes to stderr)")
    r.set_defaults(func=run_render)

    s = subparsers.add_parser("bench-rollouts", help="Newton rollouts per second, one at a time and batched")
    s.add_argument("--dataset", help="dataset folder: also time an insertion step of a real assembly")
    s.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    s.add_argument("--out", required=True, help="Markdown table to write (a CSV goes beside it)")
    s.add_argument("--log", help="log file (progress also goes to stderr)")
    s.set_defaults(func=run_rollouts)


def _write(table, out, title: str) -> None:
    from ..report.tables import write_tables

    log.info("\n%s", table.to_string(index=False))
    write_tables(table, out, csv=str(out).rsplit(".", 1)[0] + ".csv", title=title)


def run_render(args) -> int:
    import pandas as pd

    from ..manuals.bench import bench_render

    log_to(args.log)
    bench = load_config(args.config).get("bench", {})
    sizes = tuple(int(s) for s in bench.get("render_sizes", (224, 512)))
    result = bench_render(sizes=sizes, n_diagrams=int(bench.get("render_diagrams", 16)))
    rows = [{"metric": "triangles in the scene", "value": result["n_triangles"]}]
    for size in sizes:
        rows += [{"metric": f"diagrams per second, {size} px", "value": result[f"diagrams_per_s_{size}"]},
                 {"metric": f"ms per diagram, {size} px", "value": result[f"ms_per_diagram_{size}"]}]
    table = pd.DataFrame(rows)
    table["value"] = table["value"].map(lambda v: f"{v:.4g}")
    table.loc[len(table)] = {"metric": "OpenGL renderer", "value": result["gl_renderer"]}
    _write(table, args.out, "Diagram rendering speed")
    return 0


def dataset_bench_scene(dataset_root: str, split: str | None):
    """(name, RolloutTask) of a real insertion step: among the split's insertion steps that
    collide with earlier parts, the one whose scene has the median number of triangles."""
    from ..io.dataset import Dataset
    from .simulate import assembly_tasks, gt_predictions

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


def run_rollouts(args) -> int:
    import pandas as pd

    from ..sim.bench import bench_rollouts, reference_scenes
    from ..sim.config import SimConfig, resolve_device

    log_to(args.log)
    config = load_config(args.config)
    bench = config.get("bench", {})
    sim = SimConfig.from_dict(config.get("sim"))
    scenes = reference_scenes()
    if args.dataset:
        name, task = dataset_bench_scene(args.dataset, sim.split)
        scenes[f"dataset {name}"] = task
    result = bench_rollouts(sim, scenes, n_single=int(bench.get("rollouts_single", 2)),
                            n_batch=int(bench.get("rollouts_batch", 4)))
    rows = [{"scene": scene, **values} for scene, values in result.items()]
    table = pd.DataFrame(rows)
    for col in ("single_rollouts_per_s", "batched_rollouts_per_s", "batch_speedup", "final_error_mm"):
        table[col] = table[col].map(lambda v: f"{v:.3g}")
    table.insert(1, "device", resolve_device(sim.device))
    _write(table, args.out, f"Rollout speed ({int(bench.get('rollouts_batch', 4))} worlds per batch)")
    return 0


def register_training(subparsers) -> None:
    t = subparsers.add_parser("bench-training", help="trajectory-model training throughput and inference time")
    t.add_argument("--config", required=True, help="config YAML file, or its sections as JSON (model, train)")
    t.add_argument("--steps", type=int, default=4, help="optimiser steps timed (after one warm-up step)")
    t.add_argument("--inference", type=int, default=16, help="one-assembly forward passes timed")
    t.add_argument("--device", default="cpu")
    t.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    t.add_argument("--out", required=True, help="Markdown table to write (a CSV goes beside it)")
    t.add_argument("--log", help="log file (progress also goes to stderr)")
    t.set_defaults(func=run_training)


def run_training(args) -> int:
    """Training steps of train.batch_size synthetic assemblies of 2..model.max_parts parts, shaped
    like the default features (49 image tokens of 1280, text of 384), then inference one assembly at a time."""
    import pandas as pd
    import torch

    from .. import bench_training

    log_to(args.log)
    torch.set_num_threads(args.threads)
    config = load_config(args.config)
    batch = int((config.get("train") or {}).get("batch_size", 16))
    max_parts = int((config.get("model") or {}).get("max_parts", 20))
    r = bench_training.run(bench_training.build_parser().parse_args(
        ["--config", args.config, "--batch", str(batch), "--max-parts", str(max_parts), "--steps", str(args.steps),
         "--warmup", "1", "--inference", str(args.inference), "--device", args.device]))
    rows = [
        ("device", r["device"]), ("parameters", r["parameters"]), ("feature width D", r["dim"]),
        ("points per part", r["points"]), ("assemblies per optimiser step", r["batch"]),
        ("mean parts per assembly (training)", r["mean_parts"]), ("optimiser steps timed", r["steps"]),
        ("training assemblies per second", r["samples_per_s"]), ("training optimiser steps per second", r["steps_per_s"]),
        ("inference passes timed (one assembly each)", r["inference_assemblies"]),
        ("mean parts per assembly (inference)", r["inference_mean_parts"]),
        ("inference ms per assembly (all steps, all T poses)", r["inference_ms_per_assembly"]),
    ]
    table = pd.DataFrame(rows, columns=["metric", "value"])
    table["value"] = table["value"].map(lambda v: f"{v:.4g}" if isinstance(v, float) else str(v))
    _write(table, args.out, "Trajectory-model training and inference speed (synthetic batches)")
    return 0
