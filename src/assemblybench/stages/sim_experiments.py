"""`assemblybench simulate-gt-arm`, `friction-table` and `postprocess`: the simulator experiments.

``simulate-gt-arm`` replays the dataset's true trajectories like ``simulate-gt``
(same ``sim.tasks.simulate_table``), with Newton's default friction
(``--friction``) and/or every start offset sideways (``--offset``, by
``sim_experiments.offset_fraction`` of the assembly size; see
``experiments.friction``). ``friction-table`` scores four such replays (no friction
/ friction, true / offset starts) with the evaluate stage's simulated metrics
and writes the stuck shares and simulated PA / SR as (metric, value, n) rows.

``postprocess`` resolves the interpenetrations of one variant's predicted final
poses in Newton and writes the static PA / SR before and after, computed by the
evaluate stage's functions, the share of parts moved, their mean shift and the share of
assemblies whose post-processing failed.

With ``sim.max_assemblies`` > 0 every one of them covers the seeded subset of
``sim.split`` that the simulate stage uses (``sim.config.simulated_ids``), and
its rows count those assemblies only.
"""

from __future__ import annotations

import logging

from ..config import build_section, load_config
from ..experiments import EXPERIMENT_METRICS, SimExperimentsConfig
from ..experiments.friction import ARMS, friction_table, simulate_arm
from ..experiments.postprocess import postprocess_table
from ..io import schema
from ..logs import log_to
from ..metrics.config import MetricsConfig
from ..sim.config import SimConfig
from .simulate import add_workers_option, sim_section

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate-gt-arm", help="replay the true trajectories with friction and/or offset starts")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--out", required=True, help="ROLLOUTS table to write")
    p.add_argument("--friction", action="store_true", help="Newton's default friction (sim.friction_override)")
    p.add_argument("--offset", action="store_true", help="start every moving part sideways (sim_experiments.offset_fraction)")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", help="log file")
    add_workers_option(p)
    p.set_defaults(func=run_simulate_arm)

    f = subparsers.add_parser("friction-table", help="stuck shares and simulated PA of the friction ablation")
    f.add_argument("--dataset", required=True, help="dataset folder")
    for arm in ARMS:
        f.add_argument(f"--{arm.replace('_', '-')}", required=True, help=f"ROLLOUTS of the {arm.replace('_', ' ')} replay")
    f.add_argument("--out", required=True, help="(metric, value, n) table to write")
    f.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    f.add_argument("--log", help="log file")
    f.set_defaults(func=run_friction_table)

    q = subparsers.add_parser("postprocess", help="PA / SR of predicted final poses before and after resolving interpenetrations")
    q.add_argument("--dataset", required=True, help="dataset folder")
    q.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    q.add_argument("--variant", help="variant (default: sim_experiments.postprocess_variant)")
    q.add_argument("--setting", choices=["standard", "gt_order"], help="setting (default: sim_experiments.postprocess_setting)")
    q.add_argument("--out", required=True, help="(metric, value, n) table to write")
    q.add_argument("--poses-out", help="also write the post-processed final poses (PREDICTIONS schema, k = T-1 only)")
    q.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    q.add_argument("--log", help="log file")
    add_workers_option(q)
    q.set_defaults(func=run_postprocess)


def _setup(args) -> tuple[dict, SimConfig, MetricsConfig, SimExperimentsConfig, int]:
    log_to(args.log)
    config = load_config(args.config)
    return (config, sim_section(config, getattr(args, "workers", None)), build_section(config, "metrics"),
            build_section(config, "sim_experiments"), int(config.get("seed", 0)))


def run_simulate_arm(args) -> int:
    _, sim_cfg, _, xcfg, seed = _setup(args)
    fraction = xcfg.offset_fraction if args.offset else 0.0
    log.info("replay of the true trajectories: friction %s, start offset %.3g of the assembly size",
             "on" if args.friction else "off", fraction)
    if xcfg.friction_thickness is not None:
        sim_cfg = sim_cfg.with_(thickness=xcfg.friction_thickness)
    log.info("margin (sim.thickness) of this replay: %g", sim_cfg.thickness)
    simulate_arm(args.dataset, args.out, sim_cfg, args.friction, fraction, seed)
    return 0


def run_friction_table(args) -> int:
    _, sim_cfg, mcfg, _, seed = _setup(args)
    table = friction_table(args.dataset, {arm: getattr(args, arm) for arm in ARMS}, mcfg, seed, sim_cfg)
    schema.write_table(table, args.out, EXPERIMENT_METRICS)
    log.info("friction ablation:\n%s", table.to_string(index=False))
    return 0


def run_postprocess(args) -> int:
    _, sim_cfg, mcfg, xcfg, seed = _setup(args)
    variant = args.variant or xcfg.postprocess_variant
    setting = args.setting or xcfg.postprocess_setting
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    table, poses = postprocess_table(args.dataset, predictions, variant, setting, sim_cfg, mcfg, seed, args.predictions)
    schema.write_table(table, args.out, EXPERIMENT_METRICS)
    if args.poses_out:
        schema.write_table(poses, args.poses_out, schema.PREDICTIONS)
    log.info("physics post-processing of %s/%s:\n%s", variant, setting, table.to_string(index=False))
    return 0
