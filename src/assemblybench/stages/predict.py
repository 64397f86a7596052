"""Entry point of the predict stage: PREDICTIONS of one variant on one split (``--split``, default test)."""

from __future__ import annotations

import logging

from ..devices import torch_device
from ..io import schema
from ..io.dataset import Dataset
from ..models.checkpoint import load_model
from ..models.config import ModelConfig, TrainConfig, load_variant
from ..models.data import load_samples
from ..models.predict import predict_baseline, predict_variant
from ._common_ml import add_common, read_config, set_threads, setup_logging

log = logging.getLogger(__name__)


def run_predict(args) -> None:
    setup_logging(args.log)
    set_threads(args.threads)
    config = read_config(args.config)
    seed = int(config.get("seed", 0))
    variant = load_variant(args.variants, args.variant)
    if not variant.learned:
        table, n_samples = _predict_baseline(args, variant, config, seed)
    else:
        table, n_samples = _predict_learned(args, variant, config, seed)
    schema.write_table(table, args.out, schema.PREDICTIONS)
    log.info("%s: %d prediction rows for %d %s assemblies -> %s", variant.name, len(table), n_samples, args.split, args.out)


def _predict_learned(args, variant, config: dict, seed: int):
    if not (args.order_model and args.trajectory_model):
        raise ValueError(f"variant {variant.name!r} is a learned model: give --order-model and --trajectory-model")
    device = torch_device(str(config.get("train", {}).get("device", "auto")))
    order_model, order_spec = load_model(args.order_model, device)
    trajectory_model, traj_spec = load_model(args.trajectory_model, device)
    for spec, path in ((order_spec, args.order_model), (traj_spec, args.trajectory_model)):
        if spec["variant"]["mask_steps"] != variant.mask_steps or spec["variant"]["use_text"] != variant.use_text:
            raise ValueError(f"{path}: trained for another variant configuration than {variant.name!r}; retrain it")
    n_points = int(traj_spec["train"]["n_points"])
    # an assembly beyond the model's size gets no rows; the evaluate stage counts it as failed
    max_parts = int(traj_spec["model"].get("max_parts", ModelConfig.max_parts))
    samples = load_samples(Dataset(args.dataset), args.features, args.split, n_points, seed, variant.mask_steps > 0,
                           max_parts, args.max_assemblies)
    return predict_variant(variant.name, order_model, trajectory_model, samples, seed, device), len(samples)


def _predict_baseline(args, variant, config: dict, seed: int):
    if args.order_model or args.trajectory_model:
        raise ValueError(f"variant {variant.name!r} is the {variant.model} baseline and takes no model files")
    train_cfg = TrainConfig.from_dict({k: v for k, v in (config.get("train") or {}).items() if k != "distributed"}, seed)
    max_parts = ModelConfig.from_dict(config.get("model")).max_parts
    dataset = Dataset(args.dataset)
    samples = load_samples(dataset, args.features, args.split, train_cfg.n_points, seed, False, max_parts,
                           args.max_assemblies)
    train = load_samples(dataset, args.features, "train", train_cfg.n_points, seed, False, max_parts) \
        if variant.model == "mean_pose" else []
    return predict_baseline(variant.name, variant.model, samples, train, seed), len(samples)


def register(subparsers) -> None:
    p = subparsers.add_parser("predict", help="predict a variant's trajectories (standard and GT-order settings)")
    p.add_argument("--variant", required=True)
    p.add_argument("--order-model", default=None, help="order.pt (learned variants only)")
    p.add_argument("--trajectory-model", default=None, help="trajectory.pt (learned variants only)")
    p.add_argument("--features", required=True)
    p.add_argument("--dataset", required=True)
    p.add_argument("--variants", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--max-assemblies", type=int, default=0,
                   help="predict a seeded subset of this many assemblies of the split (metrics.max_assemblies); 0: all")
    p.add_argument("--out", required=True, help="predictions.parquet")
    add_common(p)
    p.set_defaults(func=run_predict)
