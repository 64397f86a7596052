"""Entry point of the train stage: the order model and/or the trajectory model of one variant.

Started by torchrun (``train.distributed.enabled``), every process runs this
entry point and joins one data-parallel job."""

from __future__ import annotations

import logging

from ..devices import torch_device
from ..io.dataset import Dataset
from ..models.config import ModelConfig, TrainConfig, load_variant
from ..models.data import load_samples, nested_subset
from ..training.distributed import DistributedConfig, session
from ..training.loop import fit
from ._common_ml import add_common, read_config, set_threads, setup_logging

log = logging.getLogger(__name__)


def run_train(args) -> None:
    setup_logging(args.log)
    set_threads(args.threads)
    config = read_config(args.config)
    seed = int(config.get("seed", 0))
    variant = load_variant(args.variants, args.variant)
    if not variant.learned:
        raise ValueError(f"{args.variants}: variant {variant.name!r} is the {variant.model} baseline; it has no model "
                         "to train (predict it directly)")
    model_cfg = ModelConfig.from_dict(config.get("model"))
    train_section = dict(config.get("train") or {})
    parallel = DistributedConfig.from_dict(train_section.pop("distributed", None))  # how, not what, it trains
    train_cfg = TrainConfig.from_dict(train_section, seed=seed)
    cached_mask = int((config.get("features") or {}).get("mask_steps", 2))
    if variant.mask_steps not in (0, cached_mask):
        raise ValueError(f"{args.variants}: variant {variant.name!r} masks up to {variant.mask_steps} diagrams but the "
                         f"features stage caches features.mask_steps = {cached_mask}; make them equal")
    dataset = Dataset(args.dataset)
    masked = variant.mask_steps > 0
    train = load_samples(dataset, args.features, "train", train_cfg.n_points, seed, masked, model_cfg.max_parts)
    train = nested_subset(train, train_cfg.n_train, seed)
    val = load_samples(dataset, args.features, "val", train_cfg.n_points, seed, masked, model_cfg.max_parts)
    kinds = ["order", "trajectory"] if args.model == "all" else [args.model]
    with session(parallel, torch_device(train_cfg.device)) as (ctx, device):
        for kind in kinds:
            path = fit(kind, variant, model_cfg, train_cfg, train, val, args.out, ctx=ctx,
                       accumulation=parallel.accumulation, device=device)
            if ctx.is_main:
                log.info("%s: %s model -> %s (%d train, %d val assemblies, %d process(es))", variant.name, kind, path,
                         len(train), len(val), ctx.world_size)


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a variant's order and/or trajectory model")
    p.add_argument("--variant", required=True, help="row name in the variants table")
    p.add_argument("--model", choices=["order", "trajectory", "all"], default="all")
    p.add_argument("--features", required=True, help="features folder")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--out", required=True, help="folder for <model>.pt, <model>_last.pt, <model>_curve.parquet")
    p.add_argument("--variants", required=True, help="config/variants.tsv")
    add_common(p)
    p.set_defaults(func=run_train)
