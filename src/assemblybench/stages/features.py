"""Entry point of the features stage: cache frozen image and text features."""

from __future__ import annotations

import logging

from ..devices import resolve_device
from ..features.cache import FeaturesConfig, build_feature_cache
from ..io.dataset import Dataset
from ._common_ml import add_common, read_config, set_threads, setup_logging

log = logging.getLogger(__name__)


def run_features(args) -> None:
    setup_logging(args.log)
    set_threads(args.threads)
    config = read_config(args.config)
    cfg = FeaturesConfig.from_dict(config.get("features"), seed=int(config.get("seed", 0)))
    device = resolve_device(str(config.get("train", {}).get("device", "auto")))
    dataset = Dataset(args.dataset)
    index = build_feature_cache(dataset.ids(), args.manuals, args.out, cfg, device=str(device), up_axis=args.up_axis,
                                train_ids=dataset.ids("train"))
    log.info("features: %d assemblies, K = %s tokens of %s, text %s-d -> %s", len(index),
             index.n_tokens.iloc[0] if len(index) else "-", index.image_dim.iloc[0] if len(index) else "-",
             index.text_dim.iloc[0] if len(index) else "-", args.out)


def register(subparsers) -> None:
    p = subparsers.add_parser("features", help="cache frozen per-step image tokens and text embeddings")
    p.add_argument("--dataset", required=True, help="dataset folder (assemblies.parquet, ...)")
    p.add_argument("--manuals", required=True, help="manuals folder (steps.parquet + diagrams)")
    p.add_argument("--out", required=True, help="features folder to write (index.parquet + tokens/)")
    p.add_argument("--up-axis", default="z", choices=["x", "y", "z"],
                   help="manuals.up_axis: the manual frame turns about it")
    add_common(p)
    p.set_defaults(func=run_features)
