"""`assemblybench bench-*`: speed measurements, one table per stage (the library is ``bench``)."""

from __future__ import annotations

import logging

from ..bench.machine import EVENTS
from ..config import build_section, load_config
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

    t = subparsers.add_parser("bench-training", help="trajectory-model training throughput and inference time")
    t.add_argument("--config", required=True, help="config YAML file, or its sections as JSON (model, train)")
    t.add_argument("--steps", type=int, default=4, help="optimiser steps timed (after one warm-up step)")
    t.add_argument("--inference", type=int, default=16, help="one-assembly forward passes timed")
    t.add_argument("--device", default="cpu")
    t.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    t.add_argument("--out", required=True, help="Markdown table to write (a CSV goes beside it)")
    t.add_argument("--log", help="log file (progress also goes to stderr)")
    t.set_defaults(func=run_training)

    m = subparsers.add_parser("machine-speed", help="append the machine's matrix-product and copy rates now to a CSV "
                              "(the workflow stamps each run's start and end)")
    m.add_argument("--event", default="manual", choices=EVENTS, help="what the row marks")
    m.add_argument("--out", required=True, help="CSV to append the row to (written with its header when new)")
    m.add_argument("--log", help="log file (the row also goes to stderr)")
    m.set_defaults(func=run_machine_speed)


def _write(table, out, title: str) -> None:
    from ..report.tables import write_tables

    log.info("\n%s", table.to_string(index=False))
    write_tables(table, out, csv=str(out).rsplit(".", 1)[0] + ".csv", title=title)


def run_dataset(args) -> int:
    from ..bench.dataset import bench_dataset

    log_to(args.log)
    config = load_config(args.config)
    table = bench_dataset(build_section(config, "dataset"), build_section(config, "planner"),
                          build_section(config, "trajectory"), int(config.get("seed", 0)), args.n, args.workers)
    _write(table, args.out, "Dataset build speed")
    return 0


def run_render(args) -> int:
    from ..bench.render import render_table

    log_to(args.log)
    _write(render_table(build_section(load_config(args.config), "bench")), args.out, "Diagram rendering speed")
    return 0


def run_rollouts(args) -> int:
    from ..bench.rollouts import rollouts_table

    log_to(args.log)
    config = load_config(args.config)
    bench = build_section(config, "bench")
    table = rollouts_table(build_section(config, "sim"), bench, args.dataset)
    _write(table, args.out, f"Rollout speed ({bench.rollouts_batch} worlds per batch)")
    return 0


def run_training(args) -> int:
    import torch

    from ..bench.training import training_table

    log_to(args.log)
    torch.set_num_threads(args.threads)
    table = training_table(load_config(args.config), args.steps, args.inference, args.device)
    _write(table, args.out, "Trajectory-model training and inference speed (synthetic batches)")
    return 0


def run_machine_speed(args) -> int:
    from ..bench.machine import record

    log_to(args.log, mode="a")  # one line per stamp, as the CSV has one row per stamp
    row = record(args.out, args.event)
    log.info("machine speed (%s): %s GFLOP/s on 1 thread, %s on %s cores, copies at %s GB/s, load %s", row["event"],
             row["matmul_gflops_1_thread"], row["matmul_gflops_all_cores"], row["cores"], row["copy_gb_s_1_thread"],
             row["load_1min"])
    return 0
