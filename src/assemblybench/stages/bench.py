"""`assemblybench bench-*`: speed measurements, one table per stage."""

from __future__ import annotations

import logging

from ..config import dataclass_from, load_config

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("bench-dataset", help="generation + planning throughput")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--n", type=int, default=10, help="fresh assemblies to build")
    p.add_argument("--workers", type=int, default=2, help="processes for the parallel measurement")
    p.add_argument("--out", required=True, help="Markdown table to write (a CSV goes beside it)")
    p.set_defaults(func=run_dataset)


def run_dataset(args) -> int:
    from ..benchmarks import bench_dataset
    from ..dataset import DatasetConfig
    from ..planning import PlannerConfig, TrajectoryConfig
    from ..report.tables import write_tables

    config = load_config(args.config)
    cfg = dataclass_from(DatasetConfig, {k: v for k, v in config.get("dataset", {}).items() if k != "generator"})
    planner = PlannerConfig.from_dict(config.get("planner"))
    trajectory = TrajectoryConfig.from_dict(config.get("trajectory"))
    table = bench_dataset(cfg, planner, trajectory, int(config.get("seed", 0)), args.n, args.workers)
    log.info("\n%s", table.to_string(index=False))
    write_tables(table, args.out, csv=str(args.out).rsplit(".", 1)[0] + ".csv", title="Dataset build speed")
    return 0
