"""`assemblybench simulate` and `simulate-gt`: Newton rollouts of every predicted step (ROLLOUTS).

The tasks and the chunked, cached driver are ``sim.tasks``; this module reads the
tables and the config and writes the rollouts.
"""

from __future__ import annotations

from ..config import build_section, load_config
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to
from ..sim.config import SimConfig
from ..sim.tasks import gt_predictions, simulate_table, subset_predictions


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="Newton rollouts of predicted trajectories (ROLLOUTS table)")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    p.add_argument("--setting", choices=["standard", "gt_order"], help="simulate this setting only")
    p.add_argument("--out", required=True, help="ROLLOUTS table to write")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    add_workers_option(p)
    p.set_defaults(func=run_simulate)

    g = subparsers.add_parser("simulate-gt", help="Newton rollouts of the dataset's true trajectories")
    g.add_argument("--dataset", required=True, help="dataset folder")
    g.add_argument("--out", required=True, help="ROLLOUTS table to write (variant ground_truth, setting gt_order)")
    g.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    g.add_argument("--log", help="log file")
    add_workers_option(g)
    g.set_defaults(func=run_simulate_gt)


def add_workers_option(parser) -> None:
    """--workers: the workflow passes the process count here, not in --config (sim.tasks.RUN_ONLY_KEYS)."""
    parser.add_argument("--workers", type=int, help="Newton processes, one chunk each (default: sim.workers)")


def sim_section(config: dict, workers: int | None) -> SimConfig:
    """The sim section of `config`, with --workers in place of sim.workers where given."""
    section = build_section(config, "sim")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers}: give 1 or more processes")
    return section.with_(workers=workers) if workers else section


def _sim_config(args) -> tuple[SimConfig, int]:
    config = load_config(args.config)
    return sim_section(config, getattr(args, "workers", None)), int(config.get("seed", 0))


def run_simulate(args) -> None:
    log_to(args.log)
    config, seed = _sim_config(args)
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    if args.setting:
        predictions = predictions[predictions.setting == args.setting]
    if predictions.empty:
        raise ValueError(f"{args.predictions}: no predictions{' for setting ' + args.setting if args.setting else ''}; "
                         "rebuild it with the predict stage")
    predictions = subset_predictions(predictions, Dataset(args.dataset), config, seed)
    if predictions.empty:
        raise ValueError(f"{args.predictions}: no predictions of the {config.max_assemblies} assemblies of split "
                         f"{config.split!r} chosen by sim.max_assemblies; predict that split")
    simulate_table(predictions, args.dataset, args.out, config)


def run_simulate_gt(args) -> None:
    log_to(args.log)
    config, seed = _sim_config(args)
    preds = gt_predictions(Dataset(args.dataset), config.split, config.max_assemblies, seed)
    simulate_table(preds, args.dataset, args.out, config)
