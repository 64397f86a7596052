"""`assemblybench dataset`: generate, import, check and plan the assemblies."""

from __future__ import annotations

import json
import logging

from ..config import build_section, load_config
from ..logs import log_to

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("dataset", help="build the dataset tables and meshes")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--out", required=True, help="dataset folder to write")
    p.add_argument("--workers", type=int, help="processes (default: dataset.workers)")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run)

    s = subparsers.add_parser("dataset-stats", help="statistics table and figure of a built dataset")
    s.add_argument("--dataset", required=True, help="dataset folder")
    s.add_argument("--table", required=True, help="Markdown table to write")
    s.add_argument("--csv", required=True, help="CSV table to write")
    s.add_argument("--figure", required=True, help="PNG figure to write (a PDF goes beside it)")
    s.add_argument("--log", help="log file")
    s.set_defaults(func=run_stats)


def run(args) -> int:
    from ..io.build import build_dataset

    log_to(args.log)
    config = load_config(args.config)
    cfg, planner, trajectory = (build_section(config, s) for s in ("dataset", "planner", "trajectory"))
    if args.workers:
        cfg.workers = args.workers
    counts = build_dataset(cfg, planner, trajectory, int(config.get("seed", 0)), args.out)
    log.info("dataset: %s", json.dumps(counts))
    return 0


def run_stats(args) -> int:
    from ..report.dataset_stats import write_dataset_stats

    log_to(args.log)
    write_dataset_stats(args.dataset, args.table, args.csv, args.figure)
    return 0
