"""`assemblybench evaluate`, `evaluate-gt-sim` and `evaluate-text-effect`: the METRICS tables.

The tables are computed by ``metrics.evaluate``; see there for how every part is
accounted for and how the simulated subset enters.
"""

from __future__ import annotations

import logging
from pathlib import Path

from ..config import build_section, load_config
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to
from ..metrics.config import MetricsConfig
from ..metrics.evaluate import (
    dataset_meshes,
    evaluate_tables,
    ground_truth,
    gt_sim_tables,
    in_subset,
    simulated_subset,
    text_effect_table,
)
from ..sim.config import SimConfig

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="static and simulated metrics of one variant")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    p.add_argument("--rollouts", help="rollouts table (ROLLOUTS schema); without it only static metrics")
    p.add_argument("--out", required=True, help="METRICS table to write")
    p.add_argument("--failures", help="failures table to write (default: <out>_failures.parquet beside --out)")
    p.add_argument("--variant", help="evaluate this variant only (default: every variant in the table)")
    p.add_argument("--setting", choices=["standard", "gt_order"], help="evaluate this setting only")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run_evaluate)

    g = subparsers.add_parser("evaluate-gt-sim", help="simulated metrics of the ground truth trajectories")
    g.add_argument("--dataset", required=True, help="dataset folder")
    g.add_argument("--rollouts", required=True, help="rollouts of the true trajectories (variant ground_truth)")
    g.add_argument("--out", required=True, help="METRICS table to write")
    g.add_argument("--exceptions", required=True, help="table of true parts that fail in simulation")
    g.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    g.add_argument("--log", help="log file")
    g.set_defaults(func=run_evaluate_gt_sim)

    t = subparsers.add_parser("evaluate-text-effect", help="per-part chamfer gain of the full model over its no-text variant")
    t.add_argument("--full", required=True, help="METRICS table of the full model")
    t.add_argument("--ablation", required=True, help="METRICS table of the variant without text")
    t.add_argument("--out", required=True, help="TEXT_EFFECT table to write")
    t.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    t.add_argument("--log", help="log file")
    t.set_defaults(func=run_text_effect)


def _setup(args) -> tuple[MetricsConfig, int, SimConfig]:
    """The metrics section, the seed and the sim section (its split and max_assemblies choose the simulated subset)."""
    log_to(args.log)
    config = load_config(args.config)
    return build_section(config, "metrics"), int(config.get("seed", 0)), build_section(config, "sim")


def failures_path(out: str) -> Path:
    out = Path(out)
    return out.with_name(out.stem + "_failures.parquet")


def run_evaluate(args) -> int:
    cfg, seed, sim = _setup(args)
    dataset = Dataset(args.dataset)
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    rollouts = schema.read_table(args.rollouts, schema.ROLLOUTS) if args.rollouts else None
    variants = None
    if args.variant or args.setting:
        if not (args.variant and args.setting):
            raise ValueError("pass both --variant and --setting, or neither")
        variants = [(args.variant, args.setting)]
    metrics, failures = evaluate_tables(ground_truth(dataset, cfg.split, cfg.max_assemblies, seed), predictions, rollouts, cfg, seed, args.predictions,
                                        args.rollouts or "", variants, simulated_subset(dataset, sim, seed),
                                        meshes=dataset_meshes(dataset))
    schema.write_table(metrics, args.out, schema.METRICS)
    schema.write_table(failures, args.failures or failures_path(args.out), schema.REJECTS)
    log.info("wrote %s (%d rows) and %d failure records", args.out, len(metrics), len(failures))
    return 0


def run_evaluate_gt_sim(args) -> int:
    cfg, seed, sim = _setup(args)
    dataset = Dataset(args.dataset)
    # the replay covers the simulated subset only: score those assemblies
    gts = in_subset(ground_truth(dataset, cfg.split), simulated_subset(dataset, sim, seed))
    if not gts:
        raise ValueError(f"{args.dataset}: no assembly of metrics split {cfg.split!r} is in the simulated subset "
                         f"of sim split {sim.split!r}; make the two splits agree")
    metrics, table = gt_sim_tables(gts, schema.read_table(args.rollouts, schema.ROLLOUTS), cfg, seed, args.rollouts,
                                   meshes=dataset_meshes(dataset))
    schema.write_table(metrics, args.out, schema.METRICS)
    schema.write_table(table, args.exceptions, schema.GT_SIM_EXCEPTIONS)
    log.info("wrote %s and %s (%d exceptions)", args.out, args.exceptions, len(table))
    return 0


def run_text_effect(args) -> int:
    cfg, _, _ = _setup(args)
    full = schema.read_table(args.full, schema.METRICS)
    ablation = schema.read_table(args.ablation, schema.METRICS)
    for path, m in ((args.full, full), (args.ablation, ablation)):
        if m.variant.nunique() != 1:
            raise ValueError(f"{path}: expected the metrics of one variant, found {sorted(m.variant.unique())}")
    table = text_effect_table(full, ablation, cfg.text_effect_bins)
    schema.write_table(table, args.out, schema.TEXT_EFFECT)
    log.info("wrote %s (%d bins)", args.out, len(table))
    return 0
